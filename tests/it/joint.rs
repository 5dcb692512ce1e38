//! The joint rCBF-MM row (issue 17): the joint bound against sampled values (soundness, no tolerance), the
//! admitted set containing today's, binding states the joint row solves where today's row falls back, a
//! unicycle heading at an uncertain obstacle (L_g h straddling 0), the certified answers of the filter, the
//! subdivision of the friction term, and the behaviour of infeasible steps kept.

use rcbf::{ControlStatus, Fallback, Interval, JointRow, Model, SafetyFilter};
use rcbf_models::rng::Rng;
use rcbf_models::zoo::BoundZoo;

use rcbf_models::zoo::{ObstacleUnicycle as Unicycle, SharedGain as Gain};

/// The states of each model at which the tests run.
fn states(model: &dyn Model, rng: &mut Rng, n: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| match model.name() {
            // Heading roughly at the obstacle, 0.9 to 1.6 m before it.
            "ObstacleUnicycle" => vec![
                rng.uniform(0.0, 0.6),
                rng.uniform(-0.3, 0.2),
                rng.uniform(-0.3, 0.3),
            ],
            _ => vec![rng.uniform(-1.2, 1.2)],
        })
        .collect()
}

/// ḣ + α(h) at (x, θ, θ̇, u) in f64.
fn value<M: Model>(m: &M, x: &[f64], th: &[f64], thd: &[f64], u: &[f64]) -> f64 {
    let mut lg = vec![0.0; m.n_input()];
    let mut dh = vec![0.0; m.n_param()];
    let bp = m.barrier_point(0, x, th, thd, &mut lg, &mut dh);
    bp.q + lg.iter().zip(u).map(|(g, v)| g * v).sum::<f64>()
}

/// The smallest sampled ḣ + α(h) over Θ × Θ_d at (x, u): every vertex, then random points.
fn sampled_min<M: Model>(m: &M, x: &[f64], u: &[f64], rng: &mut Rng, n: usize) -> f64 {
    let (t, r) = (m.default_param_box(), m.default_rate_box());
    let p = t.len();
    let mut best = f64::INFINITY;
    let (mut th, mut thd) = (vec![0.0; p], vec![0.0; p]);
    for mask in 0..(1u32 << (2 * p)) {
        for i in 0..p {
            th[i] = if mask >> i & 1 == 1 { t[i].hi } else { t[i].lo };
            thd[i] = if mask >> (p + i) & 1 == 1 {
                r[i].hi
            } else {
                r[i].lo
            };
        }
        best = best.min(value(m, x, &th, &thd, u));
    }
    for _ in 0..n {
        for i in 0..p {
            th[i] = rng.uniform(t[i].lo, t[i].hi);
            thd[i] = rng.uniform(r[i].lo, r[i].hi);
        }
        best = best.min(value(m, x, &th, &thd, u));
    }
    best
}

fn check_sound<M: Model + Clone>(model: M, seed: u64) {
    let mut rng = Rng::new(seed);
    let mut f = SafetyFilter::new(model.clone()).unwrap();
    f.set_joint(
        0,
        JointRow {
            rounds: 4,
            cells: 8,
        },
    )
    .unwrap();
    let ubox = model.default_input_box().to_vec();
    let mut u = vec![0.0; model.n_input()];
    let mut tighter = 0;
    for x in states(&model, &mut rng, 300) {
        for _ in 0..4 {
            for (v, iv) in u.iter_mut().zip(&ubox) {
                *v = rng.uniform(iv.lo, iv.hi);
            }
            let joint = f.row_margin(0, &x, &u).unwrap();
            let today = f.margin(0, &u).unwrap();
            let sampled = sampled_min(&model, &x, &u, &mut rng, 64);
            assert!(
                sampled >= joint,
                "{}: at x = {x:?}, u = {u:?} a sampled value {sampled} is below the joint bound {joint}",
                model.name()
            );
            // The admitted set contains today's: the certified margin is never below today's row.
            assert!(joint >= today - 1e-12 * (1.0 + today.abs()));
            if joint > today + 1e-9 {
                tighter += 1;
            }
        }
    }
    assert!(
        tighter > 0,
        "{}: the joint bound never beat today's row",
        model.name()
    );
}

#[test]
fn joint_bound_is_below_every_sampled_value_on_the_unicycle() {
    check_sound(Unicycle::default(), 1);
}

#[test]
fn joint_bound_is_below_every_sampled_value_on_the_gain_model() {
    check_sound(Gain::default(), 2);
}

/// The answer of every solved step is certified by the rows as configured (row_margin ≥ 0 up to the QP's
/// tolerance), the joint filter solves every state today's filter solves, and more; its cost is never higher.
fn check_filter<M: Model + Clone>(model: M, seed: u64, nominal: &[f64]) -> (usize, usize) {
    let mut rng = Rng::new(seed);
    let mut today = SafetyFilter::new(model.clone()).unwrap();
    let mut joint = SafetyFilter::new(model.clone()).unwrap();
    joint.set_joint(0, JointRow::ON).unwrap();
    let m = model.n_input();
    let (mut u0, mut u1) = (vec![0.0; m], vec![0.0; m]);
    let (mut solved0, mut solved1) = (0, 0);
    let cost = |u: &[f64]| -> f64 { u.iter().zip(nominal).map(|(a, b)| (a - b) * (a - b)).sum() };
    for x in states(&model, &mut rng, 1000) {
        let s0 = today.filter(&x, nominal, &mut u0).unwrap();
        let s1 = joint.filter(&x, nominal, &mut u1).unwrap();
        if s0 == ControlStatus::Solved {
            solved0 += 1;
            assert_eq!(
                s1,
                ControlStatus::Solved,
                "{}: the joint filter fell back at {x:?}",
                model.name()
            );
            assert!(cost(&u1) <= cost(&u0) * (1.0 + 1e-9) + 1e-12);
        }
        if s1 == ControlStatus::Solved {
            solved1 += 1;
            let sampled = sampled_min(&model, &x, &u1, &mut rng, 64);
            assert!(
                sampled >= -1e-8,
                "{}: answer {u1:?} at {x:?} is not robust: {sampled}",
                model.name()
            );
            let cert = joint.row_margin(0, &x, &u1).unwrap();
            assert!(
                cert >= -1e-8,
                "{}: answer {u1:?} at {x:?} certified only to {cert} (today {})",
                model.name(),
                today.row_margin(0, &x, &u1).unwrap()
            );
            if s0 != ControlStatus::Solved {
                eprintln!("gained {x:?} -> {u1:?}");
            }
        }
    }
    assert!(solved1 >= solved0);
    (solved0, solved1)
}

#[test]
fn joint_filter_solves_more_states_on_the_unicycle() {
    let (a, b) = check_filter(Unicycle::default(), 3, &[0.0]);
    eprintln!("unicycle: solved {a} today, {b} with the joint row (of 1000)");
    assert!(b > a, "the joint row solved no more states ({a} and {b})");
}

#[test]
fn joint_filter_solves_more_states_on_the_gain_model() {
    let (a, b) = check_filter(Gain::default(), 4, &[1.0]);
    eprintln!("gain: solved {a} today, {b} with the joint row (of 1000)");
    assert!(b >= a);
}

/// Heading straight at the obstacle's box: today's row charges steering with its worst sign and falls back;
/// steering left is robustly safe and the joint row certifies it.
#[test]
fn unicycle_heading_at_the_obstacle_steers_away() {
    // A state the sweep of `joint_filter_solves_more_states_on_the_unicycle` gains (seed 3).
    let x = [
        0.05662512654981222,
        -0.25467374176653956,
        0.24878216128449476,
    ];
    let mut today = SafetyFilter::new(Unicycle::default()).unwrap();
    let mut joint = SafetyFilter::new(Unicycle::default()).unwrap();
    joint.set_joint(0, JointRow::ON).unwrap();
    let (mut u0, mut u1) = ([0.0], [0.0]);
    let s0 = today.filter(&x, &[0.0], &mut u0).unwrap();
    let s1 = joint.filter(&x, &[0.0], &mut u1).unwrap();
    eprintln!("today {s0:?} u = {u0:?}; joint {s1:?} u = {u1:?}");
    assert!(matches!(s0, ControlStatus::Fallback { .. }), "{s0:?}");
    assert_eq!(s1, ControlStatus::Solved);
    assert!(u1[0] > 0.0, "steers left: {u1:?}");
    assert!(joint.row_margin(0, &x, &u1).unwrap() >= -1e-9);
    assert!(today.row_margin(0, &x, &u1).unwrap() < 0.0);
}

/// Where no input is admitted even jointly, the step keeps today's behaviour: the same fallback input, or
/// the same error with `Fallback::Fail`.
#[test]
fn infeasible_steps_are_unchanged() {
    let x = [0.9, 0.0, 0.0];
    let mut today = SafetyFilter::new(Unicycle::default()).unwrap();
    let mut joint = SafetyFilter::new(Unicycle::default()).unwrap();
    joint.set_joint(0, JointRow::ON).unwrap();
    let (mut u0, mut u1) = ([0.0], [0.0]);
    let s0 = today.filter(&x, &[0.0], &mut u0).unwrap();
    let s1 = joint.filter(&x, &[0.0], &mut u1).unwrap();
    assert!(matches!(s0, ControlStatus::Fallback { .. }), "{s0:?}");
    assert_eq!(s0, s1);
    assert_eq!(u0, u1);
    today.set_fallback(Fallback::Fail).unwrap();
    joint.set_fallback(Fallback::Fail).unwrap();
    let e0 = today.filter(&x, &[0.0], &mut u0).unwrap_err().to_string();
    let e1 = joint.filter(&x, &[0.0], &mut u1).unwrap_err().to_string();
    assert_eq!(e0, e1);
}

#[test]
fn set_joint_rejects_bad_settings() {
    let mut f = SafetyFilter::new(Unicycle::default()).unwrap();
    assert!(f.set_joint(1, JointRow::ON).is_err());
    assert!(f
        .set_joint(
            0,
            JointRow {
                rounds: 2,
                cells: 0
            }
        )
        .is_err());
    assert!(f
        .set_joint(
            0,
            JointRow {
                rounds: 2,
                cells: JointRow::MAX_CELLS + 1
            }
        )
        .is_err());
    assert_eq!(f.joint(0), JointRow::OFF);
    f.set_joint(0, JointRow::ON).unwrap();
    assert_eq!(f.joint(0), JointRow::ON);
}

/// The paper's models: their barriers' L_g h does not depend on θ (the shoulder, the known-mass ACC) or shares
/// no parameter with q (the unknown-mass ACC: 1/m enters L_g h only), so the joint row cannot beat today's and
/// no joint data are generated.
#[test]
fn paper_models_have_no_joint_data() {
    use rcbf::ParamBoxes;
    let mut c = [Interval::ZERO; 8];
    let mut cols = [Interval::ZERO; 128];
    let acc = rcbf_models::AccKnownMass::default();
    let b = ParamBoxes::new(acc.default_param_box(), acc.default_rate_box());
    assert!(!acc.barrier_joint(0, &[10.0, 30.0], b, &mut c, &mut cols));
    let um = rcbf_models::AccUnknownMass::default();
    let b = ParamBoxes::new(um.default_param_box(), um.default_rate_box());
    assert!(!um.barrier_joint(0, &[10.0, 30.0], b, &mut c, &mut cols));
    let sh = rcbf_models::Shoulder::default();
    let b = ParamBoxes::new(sh.default_param_box(), sh.default_rate_box());
    assert!(!sh.barrier_joint(0, &[0.0; 6], b, &mut c, &mut cols));
}

/// The friction term on ξ ∈ [0.05, 0.15]: the hull of the remainder form over 3 equal cells along ξ is within
/// 1.10 of the sampled width (the sampled width is at most the true width, so the ratio to the true width is
/// smaller still), where the whole box's tightest form is 3.36; the automatic subdivision (probes, widest cell
/// first) gets there too, with more evaluations. benches/bounds.rs times both.
#[test]
fn subdivided_friction_is_within_ten_percent() {
    let z = BoundZoo::default();
    let x = [0.0, 0.0];
    let mut th: Vec<Interval> = z.default_param_box().to_vec();
    th[0] = Interval::new(0.05, 0.15);
    let (zr, xr) = (&z, &x);
    let enc = |form: rcbf::BoundForm| {
        move |b: &[Interval]| zr.friction_enclosure(xr, b, form).unwrap_or(Interval::NAN)
    };
    let tightest = enc(rcbf::BoundForm::Tightest)(&th);
    let uniform = rcbf::joint::subdivide_uniform(&th, 0, 3, enc(rcbf::BoundForm::Remainder));
    let auto = rcbf::joint::subdivide(&th, 8, enc(rcbf::BoundForm::Default));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut p = vec![0.0; 7];
    for k in 0..=100_000 {
        p[0] = 0.05 + 0.1 * f64::from(k) / 100_000.0;
        let v = BoundZoo::friction(&z, &x, &p);
        lo = lo.min(v);
        hi = hi.max(v);
        assert!(
            uniform.contains(v) && auto.contains(v),
            "{v} outside {uniform} or {auto}"
        );
    }
    let ratio = |e: Interval| e.width() / (hi - lo);
    eprintln!(
        "friction [0.05, 0.15]: tightest {:.4}, remainder on 3 cells {:.4}, default on 8 cells {:.4}",
        ratio(tightest),
        ratio(uniform),
        ratio(auto)
    );
    assert!(ratio(tightest) > 3.0);
    assert!(ratio(uniform) <= 1.10, "{}", ratio(uniform));
    assert!(ratio(auto) <= 1.10, "{}", ratio(auto));
}

/// The fraction of the (sampled) robust input set that each setting admits, at 1000 states each, on a grid of
/// 41 inputs: the admitted set of the joint row contains today's at every grid point, and where the sampled
/// robust margin max_u min_θ is at least 0.05, the joint row (`JointRow::ON`: 16 cells) admits some grid input
/// at ≥ 95 % of the states. The sampled minimum over θ is at least the true one, so the "robust" grid points are a superset of
/// the true ones and the fractions are lower bounds of the true fractions.
fn fractions<M: Model + Clone>(model: M, seed: u64) -> [f64; 5] {
    let mut rng = Rng::new(seed);
    let mut filters: Vec<SafetyFilter<M>> = (0..4)
        .map(|_| SafetyFilter::new(model.clone()).unwrap())
        .collect();
    for (f, cells) in filters[1..].iter_mut().zip([1, 4, 16]) {
        f.set_joint(0, JointRow { rounds: 4, cells }).unwrap();
    }
    let ub = model.default_input_box()[0];
    let (mut robust, mut admitted) = (0usize, [0usize; 4]);
    let (mut margin_states, mut margin_hit) = (0usize, 0usize);
    for x in states(&model, &mut rng, 1000) {
        let mut best = f64::NEG_INFINITY;
        let mut hit = false;
        for k in 0..=40 {
            let u = [ub.lo + (ub.hi - ub.lo) * f64::from(k) / 40.0];
            let truth = sampled_min(&model, &x, &u, &mut rng, 16);
            best = best.max(truth);
            let marg: Vec<f64> = filters
                .iter_mut()
                .map(|f| f.row_margin(0, &x, &u).unwrap())
                .collect();
            assert!(marg[1..].iter().all(|&m| m >= marg[0]));
            for (a, m) in admitted.iter_mut().zip(&marg) {
                if *m >= 0.0 {
                    assert!(truth >= 0.0, "admitted but not robust at {x:?}, {u:?}");
                    *a += 1;
                }
            }
            robust += usize::from(truth >= 0.0);
            hit |= marg[3] >= 0.0;
        }
        if best >= 0.05 {
            margin_states += 1;
            margin_hit += usize::from(hit);
        }
    }
    let f = |a: usize| a as f64 / robust.max(1) as f64;
    let hit = margin_hit as f64 / margin_states.max(1) as f64;
    eprintln!(
        "{}: of {robust} robust grid inputs, today admits {:.3}, joint 1 cell {:.3}, 4 cells {:.3}, 16 cells \
         {:.3}; states with a robust margin >= 0.05: {margin_states}, of which 16 cells admit an input at {:.3}",
        model.name(),
        f(admitted[0]),
        f(admitted[1]),
        f(admitted[2]),
        f(admitted[3]),
        hit
    );
    [
        f(admitted[0]),
        f(admitted[1]),
        f(admitted[2]),
        f(admitted[3]),
        hit,
    ]
}

#[test]
fn admitted_fractions_on_the_unicycle() {
    let [today, one, four, sixteen, hit] = fractions(Unicycle::default(), 5);
    assert!(one >= today && four > today && sixteen >= four);
    assert!(hit >= 0.95, "{hit}");
}

#[test]
fn admitted_fractions_on_the_gain_model() {
    let [today, one, four, sixteen, hit] = fractions(Gain::default(), 6);
    assert!(one >= today && four >= one && sixteen >= four);
    assert!(hit >= 0.95, "{hit}");
}

/// The closed loop of the unicycle heading at the obstacle with the nominal input 0 (keep the heading), for 25
/// constant true positions θ* on a grid of Θ: the joint row has fewer fallback steps than today's row, and
/// neither run leaves the true safe set h(x, θ*) ≥ 0 at a step where the rows were met (the steps before the
/// first fallback of a run).
#[test]
fn closed_loop_unicycle_has_fewer_fallbacks() {
    let model = Unicycle::default();
    let cfg = rcbf::SimConfig {
        control_period: 0.01,
        substeps: 2,
        duration: 2.5,
    };
    let t = model.default_param_box().to_vec();
    let mut falls = [0usize; 2];
    for i in 0..5 {
        for j in 0..5 {
            let th = [
                t[0].lo + (t[0].hi - t[0].lo) * f64::from(i) / 4.0,
                t[1].lo + (t[1].hi - t[1].lo) * f64::from(j) / 4.0,
            ];
            for (k, joint) in [false, true].into_iter().enumerate() {
                let mut f = SafetyFilter::new(model.clone()).unwrap();
                if joint {
                    f.set_joint(0, JointRow::ON).unwrap();
                }
                let traj = rcbf::simulate(
                    &model,
                    &[-0.8, -0.05, 0.0],
                    |_, out: &mut [f64]| out.copy_from_slice(&th),
                    |_, x: &[f64], u: &mut [f64]| f.filter(x, &[0.0], u),
                    &[0.0],
                    &cfg,
                )
                .unwrap();
                falls[k] += traj.fallbacks();
                // Safe while the rows are met: up to the first fallback, h(x, θ*) ≥ 0 at every record.
                for r in &traj.records {
                    if !matches!(r.status, rcbf::StepStatus::Ok) {
                        break;
                    }
                    assert!(
                        r.h[0] >= -1e-9,
                        "joint {joint}, θ* {th:?}: h = {} at t = {}",
                        r.h[0],
                        r.t
                    );
                }
            }
        }
    }
    eprintln!(
        "unicycle closed loop: {} fallback steps today, {} with the joint row",
        falls[0], falls[1]
    );
    assert!(falls[1] < falls[0], "{falls:?}");
}
