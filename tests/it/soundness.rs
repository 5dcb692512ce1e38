//! Soundness of the generated enclosures: for random states x, parameters θ ∈ Θ and rates θ̇ ∈ Θ_d, every
//! generated point value lies inside the generated enclosure over Θ × Θ_d at x — exactly, with no tolerance.
//! Half of the draws use the declared boxes, half a random sub-box around the sampled point (tight boxes are
//! where missing outward rounding shows).

use crate::common::*;
use crate::zoo::Zoo;
use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::{
    AccKnownMass, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka, Shoulder,
    ShoulderAffine,
};

/// States at which the models are sampled: those of `common::state_box`, and the shoulder and unknown-mass
/// ACC models (the ACC box of the known-mass model; joint angles ±1.5 rad, speeds ±5 rad/s).
fn state_box(model: &dyn Model) -> Vec<Interval> {
    match model.name() {
        "Shoulder" | "ShoulderAffine" => [
            vec![Interval::new(-1.5, 1.5); 3],
            vec![Interval::new(-5.0, 5.0); 3],
        ]
        .concat(),
        "AccKnownMassAffine"
        | "AccUnknownMass"
        | "AccUnknownMassPacejka"
        | "AccUnknownMassAffine" => crate::common::state_box(&AccKnownMass::default()),
        _ => crate::common::state_box(model),
    }
}

fn check(model: &dyn Model, draws: usize, seed: u64) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let mut rng = Rng::new(seed);
    let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; p], vec![0.0; p]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let (mut lgi, mut dhi) = (vec![Interval::ZERO; m], vec![Interval::ZERO; p]);
    let mut non_finite = 0usize;
    for draw_no in 0..draws {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        let (tb, rb) = if draw_no % 2 == 0 {
            (
                model.default_param_box().to_vec(),
                model.default_rate_box().to_vec(),
            )
        } else {
            (
                sub_box_around(&mut rng, model.default_param_box(), &th),
                sub_box_around(&mut rng, model.default_rate_box(), &thd),
            )
        };
        for i in 0..model.n_barrier() {
            let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
            // Every form, joint and separate: q and L_g h.
            for form in BoundForm::ALL {
                for joint in [true, false] {
                    let b = Bounding { form, joint };
                    let en = model.barrier_enclosure(
                        i,
                        &x,
                        ParamBoxes::new(&tb, &rb),
                        b,
                        &mut lgi,
                        &mut dhi,
                    );
                    assert!(
                        en.q.contains(pt.q),
                        "{}: q = {:e} outside {:?} with {b:?} at x={x:?} θ={th:?} θ̇={thd:?} Θ={tb:?} Θd={rb:?}",
                        model.barrier_names()[i],
                        pt.q,
                        en.q
                    );
                    for k in 0..m {
                        assert!(
                            lgi[k].contains(lg[k]),
                            "L_g h[{k}] = {} outside {:?} with {b:?}",
                            lg[k],
                            lgi[k]
                        );
                    }
                }
            }
            let natural = Bounding {
                form: BoundForm::Natural,
                joint: true,
            };
            let en = model.barrier_enclosure(
                i,
                &x,
                ParamBoxes::new(&tb, &rb),
                natural,
                &mut lgi,
                &mut dhi,
            );
            let pairs = [
                ("h", pt.h, en.h),
                ("alpha(h)", pt.alpha_h, en.alpha_h),
                ("L_f h", pt.lf_h, en.lf_h),
                ("L_f h + alpha(h)", pt.lf_h_alpha, en.lf_h_alpha),
                ("dh/dtheta * rate", pt.rate_term, en.rate_term),
            ];
            for (what, v, iv) in pairs {
                non_finite += usize::from(!iv.is_finite());
                assert!(
                    iv.contains(v),
                    "{}: {what} = {v:e} outside {iv:?} at x={x:?} θ={th:?} θ̇={thd:?} Θ={tb:?}",
                    model.barrier_names()[i]
                );
            }
            for k in 0..m {
                assert!(
                    lgi[k].contains(lg[k]),
                    "L_g h[{k}] = {} outside {:?}",
                    lg[k],
                    lgi[k]
                );
            }
            for q in 0..p {
                assert!(
                    dhi[q].contains(dh[q]),
                    "dh/dθ{q} = {} outside {:?}",
                    dh[q],
                    dhi[q]
                );
            }
        }
        if model.has_lyapunov() {
            let mut lgv = vec![0.0; m];
            let mut lgvi = vec![Interval::ZERO; m];
            let lp = model.lyapunov_point(&x, &th, &mut lgv).expect("declared");
            let le = model
                .lyapunov_enclosure(&x, &tb, &mut lgvi)
                .expect("declared");
            for (what, v, iv) in [
                ("V", lp.v, le.v),
                ("alpha(V)", lp.alpha_v, le.alpha_v),
                ("L_f V", lp.lf_v, le.lf_v),
                ("L_f V + alpha(V)", lp.lf_v_alpha, le.lf_v_alpha),
            ] {
                assert!(
                    iv.contains(v),
                    "{what} = {v:e} outside {iv:?} at x={x:?} θ={th:?}"
                );
            }
            for k in 0..m {
                assert!(
                    lgvi[k].contains(lgv[k]),
                    "L_g V[{k}] = {} outside {:?}",
                    lgv[k],
                    lgvi[k]
                );
            }
        }
    }
    // The enclosures of these models are finite on these boxes: a non-finite one would pass `contains` vacuously.
    assert_eq!(non_finite, 0, "{non_finite} non-finite enclosures");
}

#[test]
fn acc_enclosures_contain_every_sample() {
    check(&AccKnownMass::default(), 20_000, 21);
}

#[test]
fn acc_unknown_mass_enclosures_contain_every_sample() {
    check(&AccUnknownMass::default(), 20_000, 23);
    check(&AccUnknownMassPacejka::default(), 20_000, 24);
    check(&AccUnknownMassAffine::default(), 20_000, 25);
}

#[test]
fn shoulder_enclosures_contain_every_sample() {
    check(&Shoulder::default(), 20_000, 26);
    check(&ShoulderAffine::default(), 20_000, 27);
}

#[test]
fn zoo_enclosures_contain_every_sample() {
    check(&Zoo::default(), 20_000, 22);
}

#[test]
fn acc_enclosure_is_exact_where_it_should_be() {
    // h = d − T_c (v − v_l) is affine with each θ once: its natural enclosure is the exact range (up to
    // rounding), so the enclosure is tight and not merely sound.
    let acc = AccKnownMass::default();
    let (mut lgi, mut dhi) = ([Interval::ZERO], [Interval::ZERO; 4]);
    let x = [20.0, 30.0];
    let en = acc.barrier_enclosure(
        0,
        &x,
        ParamBoxes::new(acc.default_param_box(), acc.default_rate_box()),
        rcbf::Bounding::default(),
        &mut lgi,
        &mut dhi,
    );
    let lo = 30.0 - 1.8 * (20.0 - 10.0);
    let hi = 30.0 - 1.8 * (20.0 - 16.0);
    assert!(en.h.lo <= lo && en.h.lo > lo - 1e-12, "{:?}", en.h);
    assert!(en.h.hi >= hi && en.h.hi < hi + 1e-12, "{:?}", en.h);
    // The rate term is T_c · [−0.5, 0.5].
    assert!(
        en.rate_term.contains(-0.9)
            && en.rate_term.contains(0.9)
            && en.rate_term.width() < 1.8 + 1e-12
    );
}
