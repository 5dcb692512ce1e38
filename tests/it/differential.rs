//! Generated code against the IR evaluator (`rcbf_symbolic::eval_*`) on the same derived expressions.
//!
//! Both evaluate the same DAG with the same operations in the same order, so the results must agree to the
//! bit, in `f64` and in intervals. A code-generation bug (a wrong operand, a swapped output slot, a dropped
//! node) shows as a mismatch.

use crate::common::*;
use crate::zoo::Zoo;
use rcbf::{BarrierMethod, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Shoulder, ShoulderAffine,
};
use rcbf_symbolic::{eval_f64_many, eval_interval_many, Env};

const ACC_UNKNOWN_SRC: &str = include_str!("../../models/src/acc_unknown.rs");
const SHOULDER_SRC: &str = include_str!("../../models/src/shoulder.rs");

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

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

fn same_iv(a: Interval, b: Interval) -> bool {
    same(a.lo, b.lo) && same(a.hi, b.hi)
}

fn check(model: &dyn Model, src: &str, consts: &[f64], seed: u64) {
    // The declaration of this model among the invocations of the file.
    let bodies = rcbf_codegen::find_invocations(src).expect("parse");
    let analysed: Vec<_> = bodies
        .into_iter()
        .flat_map(|b| rcbf_codegen::analyse(b).expect("analyse"))
        .filter(|(low, _)| low.decl.name == model.name())
        .collect();
    assert_eq!(analysed.len(), 1, "one declaration of {}", model.name());
    assert_eq!(
        consts.len(),
        analysed[0].0.sym.n_const,
        "constants of {}",
        model.name()
    );
    let (low, der) = &analysed[0];
    let g = &low.sym.graph;
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let mut rng = Rng::new(seed);
    let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; p], vec![0.0; p]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let (mut lgi, mut dhi) = (vec![Interval::ZERO; m], vec![Interval::ZERO; p]);
    let mut fv = vec![0.0; n];
    let mut gv = vec![0.0; n * m];
    let cint: Vec<Interval> = consts.iter().map(|&c| Interval::point(c)).collect();
    for _ in 0..500 {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        let env = Env {
            x: &x,
            u: &[],
            theta: &th,
            theta_dot: &thd,
            consts,
        };
        model.f(&x, &th, &mut fv);
        model.g(&x, &th, &mut gv);
        let want = eval_f64_many(g, &der.f, &env);
        assert!(
            fv.iter().zip(&want).all(|(a, b)| same(*a, *b)),
            "f: {fv:?} vs {want:?}"
        );
        let want = eval_f64_many(g, &der.g, &env);
        assert!(
            gv.iter().zip(&want).all(|(a, b)| same(*a, *b)),
            "g: {gv:?} vs {want:?}"
        );
        let tb = sub_box_around(&mut rng, model.default_param_box(), &th);
        let rb = sub_box_around(&mut rng, model.default_rate_box(), &thd);
        let xi: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
        let ienv = Env {
            x: &xi,
            u: &[],
            theta: &tb,
            theta_dot: &rb,
            consts: &cint,
        };
        for (i, bd) in der.barriers.iter().enumerate() {
            let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
            let mut roots = vec![bd.h, bd.alpha_h, bd.lf_h, bd.lf_h_alpha, bd.rate_term];
            roots.extend(&bd.lg_h);
            roots.extend(&bd.dh_dtheta);
            let w = eval_f64_many(g, &roots, &env);
            let got = [pt.h, pt.alpha_h, pt.lf_h, pt.lf_h_alpha, pt.rate_term];
            for (k, (a, b)) in got.iter().chain(&lg).chain(&dh).zip(&w).enumerate() {
                assert!(
                    same(*a, *b),
                    "barrier {i} output {k}: generated {a} vs IR {b}"
                );
            }
            let en = model.barrier_enclosure(
                i,
                &x,
                ParamBoxes::new(&tb, &rb),
                rcbf::Bounding {
                    form: rcbf::BoundForm::Natural,
                    joint: true,
                },
                &mut lgi,
                &mut dhi,
            );
            let w = eval_interval_many(g, &roots, &ienv);
            let got = [en.h, en.alpha_h, en.lf_h, en.lf_h_alpha, en.rate_term];
            for (k, (a, b)) in got.iter().chain(&lgi).chain(&dhi).zip(&w).enumerate() {
                assert!(
                    same_iv(*a, *b),
                    "barrier {i} enclosure {k}: generated {a:?} vs IR {b:?}"
                );
            }
        }
        if let Some(ld) = &der.lyapunov {
            let mut lgv = vec![0.0; m];
            let lp = model.lyapunov_point(&x, &th, &mut lgv).expect("declared");
            let mut roots = vec![ld.v, ld.alpha_v, ld.lf_v, ld.lf_v_alpha];
            roots.extend(&ld.lg_v);
            let w = eval_f64_many(g, &roots, &env);
            let got = [lp.v, lp.alpha_v, lp.lf_v, lp.lf_v_alpha];
            for (k, (a, b)) in got.iter().chain(&lgv).zip(&w).enumerate() {
                assert!(same(*a, *b), "lyapunov output {k}: generated {a} vs IR {b}");
            }
            let mut lgvi = vec![Interval::ZERO; m];
            let le = model
                .lyapunov_enclosure(&x, &tb, &mut lgvi)
                .expect("declared");
            let w = eval_interval_many(g, &roots, &ienv);
            let got = [le.v, le.alpha_v, le.lf_v, le.lf_v_alpha];
            for (k, (a, b)) in got.iter().chain(&lgvi).zip(&w).enumerate() {
                assert!(
                    same_iv(*a, *b),
                    "lyapunov enclosure {k}: generated {a:?} vs IR {b:?}"
                );
            }
        }
    }
}

#[test]
fn acc_generated_code_matches_ir_evaluator() {
    let a = AccKnownMass::default();
    check(&a, ACC_SRC, &[a.m, a.tc, a.vd, a.gamma], 11);
}

#[test]
fn acc_unknown_mass_generated_code_matches_ir_evaluator() {
    let a = AccUnknownMass::default();
    let consts = [a.mus, a.grav, a.cs, a.es, a.sf, a.tc, a.vd, a.gamma];
    check(&a, ACC_UNKNOWN_SRC, &consts, 15);
    let p = AccUnknownMassPacejka::default();
    let consts = [p.mus, p.grav, p.cs, p.es, p.sf, p.tc, p.vd, p.gamma];
    check(&p, ACC_UNKNOWN_SRC, &consts, 16);
    let l = AccUnknownMassAffine::default();
    check(&l, ACC_UNKNOWN_SRC, &[l.tc, l.vd, l.gamma], 17);
}

#[test]
fn shoulder_generated_code_matches_ir_evaluator() {
    let s = Shoulder::default();
    let consts = [
        s.inertia, s.k, s.phie, s.taue, s.phimax, s.accmax, s.gamma, s.cv,
    ];
    check(&s, SHOULDER_SRC, &consts, 18);
    let a = ShoulderAffine::default();
    let consts = [
        a.inertia, a.k, a.phie, a.taue, a.phimax, a.accmax, a.gamma, a.cv,
    ];
    check(&a, SHOULDER_SRC, &consts, 19);
}

#[test]
fn zoo_generated_code_matches_ir_evaluator() {
    let z = Zoo::default();
    check(&z, ZOO_SRC, &[z.k], 12);
}

/// The lean `barrier_row` returns exactly the `q` and `L_g h` of the full `barrier_enclosure`, for every form.
fn check_row(model: &dyn Model, seed: u64) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let mut rng = Rng::new(seed);
    let (mut x, mut th, mut thd) = (vec![0.0; n], vec![0.0; p], vec![0.0; p]);
    let (mut lg1, mut lg2, mut dh) = (
        vec![Interval::ZERO; m],
        vec![Interval::ZERO; m],
        vec![Interval::ZERO; p],
    );
    for _ in 0..300 {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        let tb = sub_box_around(&mut rng, model.default_param_box(), &th);
        let rb = sub_box_around(&mut rng, model.default_rate_box(), &thd);
        for i in 0..model.n_barrier() {
            for form in rcbf::BoundForm::ALL {
                for joint in [true, false] {
                    let b = rcbf::Bounding { form, joint };
                    let e = model.barrier_enclosure(
                        i,
                        &x,
                        ParamBoxes::new(&tb, &rb),
                        b,
                        &mut lg1,
                        &mut dh,
                    );
                    let q = model.barrier_row(i, &x, ParamBoxes::new(&tb, &rb), b, &mut lg2);
                    assert!(same_iv(q, e.q), "{b:?}: row {q:?} vs enclosure {:?}", e.q);
                    assert!(lg1.iter().zip(&lg2).all(|(a, c)| same_iv(*a, *c)));
                }
            }
        }
    }
}

#[test]
fn barrier_row_matches_barrier_enclosure() {
    check_row(&AccKnownMass::default(), 13);
    check_row(&Zoo::default(), 14);
    check_row(&AccUnknownMass::default(), 20);
    check_row(&AccUnknownMassPacejka::default(), 21);
    check_row(&AccUnknownMassAffine::default(), 22);
    check_row(&Shoulder::default(), 23);
    check_row(&ShoulderAffine::default(), 24);
}

/// For models declared with `method = affine`: the generated split (7) of ḣ + α(h) and (15) of V̇ + α_V(V)
/// against the generated point functions, q + L_g h·u and L_f V + α_V(V) + L_g V·u, at random x, θ, θ̇, u.
/// Both are sums of the same terms in a different order, so they agree up to rounding (relative 1e-10 of the
/// sum of the magnitudes of the terms), not to the bit; a wrong or missing coefficient is off by O(1).
fn check_affine_split(model: &dyn Model, seed: u64) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let ubox = model.default_input_box();
    let mut rng = Rng::new(seed);
    let (mut x, mut th, mut thd, mut u) = (vec![0.0; n], vec![0.0; p], vec![0.0; p], vec![0.0; m]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let (mut phi, mut rho, mut psi, mut tau) =
        (vec![0.0; p], vec![0.0; p * m], vec![0.0; p], vec![0.0; m]);
    let via = |phi: &[f64],
               rho: &[f64],
               psi: &[f64],
               tau: &[f64],
               sigma: f64,
               th: &[f64],
               thd: &[f64],
               u: &[f64]| {
        let mut terms = vec![sigma];
        for i in 0..p {
            terms.push(phi[i] * th[i]);
            terms.push(psi[i] * thd[i]);
            for k in 0..m {
                terms.push(rho[i * m + k] * th[i] * u[k]);
            }
        }
        for k in 0..m {
            terms.push(tau[k] * u[k]);
        }
        (
            terms.iter().sum::<f64>(),
            terms.iter().map(|t| t.abs()).sum::<f64>(),
        )
    };
    let mut checked = 0usize;
    for _ in 0..500 {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        draw(&mut rng, ubox, &mut u);
        for i in 0..model.n_barrier() {
            assert_eq!(model.barrier_method(i), BarrierMethod::Affine);
            let sigma = model
                .barrier_affine(i, &x, &mut phi, &mut rho, &mut psi, &mut tau)
                .expect("declared affine");
            let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
            let direct = pt.q + lg.iter().zip(&u).map(|(a, b)| a * b).sum::<f64>();
            let (v, scale) = via(&phi, &rho, &psi, &tau, sigma, &th, &thd, &u);
            assert!(
                (direct - v).abs() <= 1e-10 * (1.0 + scale + direct.abs()),
                "{} barrier {i}: split {v} vs direct {direct} at x={x:?} θ={th:?} θ̇={thd:?} u={u:?}",
                model.name()
            );
            checked += 1;
        }
        let sigma = model
            .lyapunov_affine(&x, &mut phi, &mut rho, &mut tau)
            .expect("declared affine");
        let lp = model.lyapunov_point(&x, &th, &mut lg).expect("declared");
        let direct = lp.lf_v_alpha + lg.iter().zip(&u).map(|(a, b)| a * b).sum::<f64>();
        let (v, scale) = via(&phi, &rho, &vec![0.0; p], &tau, sigma, &th, &thd, &u);
        assert!(
            (direct - v).abs() <= 1e-10 * (1.0 + scale + direct.abs()),
            "{} lyapunov: split {v} vs direct {direct} at x={x:?} θ={th:?} u={u:?}",
            model.name()
        );
        checked += 1;
    }
    assert!(checked >= 1000);
}

#[test]
fn affine_splits_match_the_point_functions() {
    check_affine_split(&AccKnownMassAffine::default(), 27);
    check_affine_split(&AccUnknownMassAffine::default(), 25);
    check_affine_split(&ShoulderAffine::default(), 26);
}
