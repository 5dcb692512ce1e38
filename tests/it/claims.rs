//! The claims of the paper's §4, each asserted on a simulation of the scenarios in `rcbf_models::paper` (the
//! same definitions as `cargo run --release --example paper`, which prints the numbers).
//!
//! (a) RaCBF violates the true TTC constraint when started near the boundary with v_l constant (Fig. 1 left);
//! (b) both adaptive methods violate it with v_l time-varying (Fig. 1 right);
//! (c) rCBF-MM and rCBF-L never violate it in any ACC scenario (Figs. 1, 2): min_t h(x, θ*) ≥ −ε, ε the
//!     sampled-data bound of `paper::acc_epsilon`, with no QP failure and no fallback step;
//! (d) the shoulder without a barrier exceeds φ_max, with rCBF-MM and rCBF-L it does not (variant data
//!     τ_e = −0.11); on the paper's data (τ_e = 0.11) the rest point 1.0022 lies outside the safe set, every
//!     method ends above φ_max, and what holds is asserted instead (Fig. 3);
//! (e) rCBF-L is less conservative than rCBF-MM where both apply, measured by the largest input u ∈ U that the
//!     robust barrier row admits at a state (the largest admissible traction force of the ACC).
//!
//! A violation counts when h(x, θ*) falls below −[`VIOLATION`] under the controller's own solved inputs
//! (before its first failed step); the oracle CBF of the same scenario, whose row holds at the control
//! instants only, stays above −[`ORACLE_TOL`], so the threshold separates method from sampling.

use rcbf::{Model, RobustController};
use rcbf_models::paper::{self, Method, PaperScenario, RunResult};
use rcbf_models::rng::Rng;
use rcbf_models::{AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine};

/// A violation of the true TTC constraint: h(x, θ*) < −VIOLATION (m).
const VIOLATION: f64 = 0.05;
/// The oracle's largest sampled-data dip below h = 0 accepted (m).
const ORACLE_TOL: f64 = 2e-3;

fn run(s: &PaperScenario, m: Method) -> RunResult {
    paper::run(s, m).unwrap_or_else(|e| panic!("{} / {}: {e}", s.name, m.label()))
}

fn assert_violates(s: &PaperScenario, m: Method) {
    let r = run(s, m);
    let before = r.min_h_before_failure();
    assert!(
        before < -VIOLATION,
        "{}: {} kept h(x, theta*) >= {before} before its first failure (min over the run {})",
        s.name,
        m.label(),
        r.min_h
    );
}

fn assert_oracle_safe(s: &PaperScenario) {
    let r = run(s, Method::OracleCbf);
    assert_eq!(
        r.failures + r.fallbacks,
        0,
        "{}: the oracle's QP failed",
        s.name
    );
    assert!(
        r.min_h >= -ORACLE_TOL,
        "{}: oracle min h {}",
        s.name,
        r.min_h
    );
}

#[test]
fn a_racbf_violates_the_true_ttc_constraint_with_a_constant_lead_speed() {
    let s = paper::fig1_left();
    assert_violates(&s, Method::Racbf);
    assert_oracle_safe(&s);
}

#[test]
fn b_both_adaptive_methods_violate_it_with_a_time_varying_lead_speed() {
    let s = paper::fig1_right();
    assert_violates(&s, Method::Acbf);
    assert_violates(&s, Method::Racbf);
    assert_oracle_safe(&s);
}

#[test]
fn c_the_robust_methods_never_violate_it_in_any_acc_scenario() {
    for s in [paper::fig1_left(), paper::fig1_right(), paper::fig2()] {
        for m in [Method::RcbfMm, Method::RcbfL] {
            let r = run(&s, m);
            let speeds = r.trajectory.records.iter().map(|rec| rec.x[0]);
            let (lo, hi) = speeds.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
            let eps = paper::acc_epsilon(s.plant, lo, hi);
            assert!(eps > 0.0 && eps < 0.5, "epsilon {eps}");
            assert_eq!(r.failures, 0, "{} / {}: QP failures", s.name, m.label());
            assert_eq!(r.fallbacks, 0, "{} / {}: fallback steps", s.name, m.label());
            eprintln!(
                "{} / {}: min h = {:.4} m, epsilon = {eps:.4} m",
                s.name,
                m.label(),
                r.min_h
            );
            assert!(
                r.min_h >= -eps,
                "{} / {}: min h(x, theta*) = {} < -epsilon = {}",
                s.name,
                m.label(),
                r.min_h,
                -eps
            );
        }
    }
}

/// The dense QP fails near rest, where L_g V = −2w²/I vanishes (a defect of `RobustQp`'s δ scaling documented
/// in `rcbf_models::paper`): accept failed steps only where every |w_i| < 1e−4 rad/s, where the simulator's full
/// damping exerts a torque below 2e−3 N·m.
fn assert_failures_only_at_rest(r: &RunResult) {
    for rec in &r.trajectory.records {
        if matches!(rec.status, rcbf::StepStatus::Failed(_)) {
            let w = rec.x[3..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(
                w < 1e-4,
                "{} / {}: failure at t = {}, |w| = {w}: {:?}",
                r.scenario,
                r.method.label(),
                rec.t,
                rec.status
            );
        }
    }
}

/// Largest φ_i over the control instants and joints.
fn max_phi(r: &RunResult) -> f64 {
    (0..3)
        .map(|i| r.max_state(i))
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn d_the_shoulder_exceeds_phi_max_without_a_barrier_and_not_with_one() {
    let phi_max = rcbf_models::Shoulder::default().phimax;
    // Variant data: the rest point 0.9978 is inside the safe set.
    for s in [paper::fig3(), paper::fig3_varying()] {
        let free = run(&s, Method::ClfOnly);
        assert!(
            max_phi(&free) > phi_max + 0.01 && free.min_h < 0.0,
            "{}: without a barrier phi reached only {} (min h {})",
            s.name,
            max_phi(&free),
            free.min_h
        );
        for m in [Method::RcbfMm, Method::RcbfL] {
            let r = run(&s, m);
            assert_eq!(
                r.fallbacks,
                0,
                "{} / {}: infeasible rows",
                s.name,
                m.label()
            );
            assert_failures_only_at_rest(&r);
            assert!(
                max_phi(&r) <= phi_max && r.min_h >= 0.0,
                "{} / {}: phi reached {} (min h {})",
                s.name,
                m.label(),
                max_phi(&r),
                r.min_h
            );
        }
    }
    // The paper's data: every trajectory that settles ends at phi* = phi_e + tau_e/K = 1.0022 > phi_max, so
    // with a barrier too phi exceeds phi_max (no damping input moves an equilibrium). What holds: the robust
    // controllers keep h >= 0 as long as their rows are feasible, the rows become infeasible near phi_max
    // (fallback steps), and phi then creeps to the rest point, overshooting it by less than 0.003 rad, whereas
    // without a barrier phi overshoots phi_max by more than 0.02 rad.
    let rest = {
        let m = rcbf_models::Shoulder::default();
        m.phie + m.taue / m.k
    };
    for s in [paper::fig3_literal(), paper::fig3_literal_varying()] {
        let free = run(&s, Method::ClfOnly);
        assert!(
            max_phi(&free) > phi_max + 0.02,
            "{}: {}",
            s.name,
            max_phi(&free)
        );
        for m in [Method::RcbfMm, Method::RcbfL] {
            let r = run(&s, m);
            assert!(
                r.fallbacks > 0,
                "{} / {}: no infeasible step",
                s.name,
                m.label()
            );
            assert!(
                r.min_h_before_failure() >= 0.0,
                "{} / {}: h < 0 while the rows were feasible",
                s.name,
                m.label()
            );
            assert!(
                max_phi(&r) > phi_max && max_phi(&r) < rest + 0.003,
                "{} / {}: phi reached {}",
                s.name,
                m.label(),
                max_phi(&r)
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// (e) Conservatism.

rcbf::rcbf_model! {
    /// ACC with unknown mass and known friction: θ = (v_l, 1/m) enters L_f h (through F_r/m) and L_g h
    /// (through 1/m), so the rCBF-MM row, which bounds L_f h + α(h) and L_g h u separately, is not exact.
    pub model AccMassOnly {
        state v, d;
        input u in [-4855.95, 4855.95];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param minv in [0.0005263, 0.0007143];
        const f0 = 0.1;
        const f1 = 5.0;
        const f2 = 0.25;
        const tc = 1.8;
        const gamma = 1.0;

        f = [-minv*(f0 + f1*v + f2*v^2), vl - v];
        g = [[minv], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
    }

    /// [`AccMassOnly`] with the rCBF-L row.
    pub model AccMassOnlyAffine {
        state v, d;
        input u in [-4855.95, 4855.95];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param minv in [0.0005263, 0.0007143];
        const f0 = 0.1;
        const f1 = 5.0;
        const f2 = 0.25;
        const tc = 1.8;
        const gamma = 1.0;

        f = [-minv*(f0 + f1*v + f2*v^2), vl - v];
        g = [[minv], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h, method = affine;
    }
}

const U_MAX: f64 = 4855.95;

/// The largest u ∈ U that the controller's robust barrier row admits at x (its margin decreases in u because
/// L_g h < 0 for every θ), or `None` when not even full braking satisfies it.
fn largest_admissible<M: Model>(c: &mut RobustController<M>, x: &[f64]) -> Option<f64> {
    c.assemble(x).expect("rows");
    let margin = |c: &RobustController<M>, u: f64| c.margin(0, &[u]).expect("margin");
    if margin(c, -U_MAX) < 0.0 {
        return None;
    }
    if margin(c, U_MAX) >= 0.0 {
        return Some(U_MAX);
    }
    let (mut lo, mut hi) = (-U_MAX, U_MAX);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if margin(c, mid) >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// (largest admissible u under L − under MM) at random states near the robust boundary: (min, max) over the
/// states where both admit an input; panics if only one of them does.
fn gap<A: Model, B: Model>(mm: A, l: B, seed: u64) -> (f64, f64) {
    let mut cm = RobustController::without_clf(mm).expect("controller");
    let mut cl = RobustController::without_clf(l).expect("controller");
    let mut rng = Rng::new(seed);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..2000 {
        let v = rng.uniform(0.0, 30.0);
        let d = (1.8 * (v - 10.0) + rng.uniform(-1.0, 5.0)).max(0.0);
        let x = [v, d];
        match (
            largest_admissible(&mut cm, &x),
            largest_admissible(&mut cl, &x),
        ) {
            (Some(a), Some(b)) => {
                lo = lo.min(b - a);
                hi = hi.max(b - a);
            }
            (None, None) => {}
            (a, b) => {
                // Different feasibility is allowed only in L's favour.
                assert!(a.is_none() && b.is_some(), "x = {x:?}: MM {a:?}, L {b:?}");
            }
        }
    }
    (lo, hi)
}

#[test]
fn e_rcbf_l_is_less_conservative_than_rcbf_mm_where_both_apply() {
    // Same Θ, Θ_d, one parameter in both L_f h and L_g h: L admits more traction everywhere it matters. The
    // exact gap is (1 − 1/m_max ÷ 1/m_min) F_r(v) ≈ 0.263 F_r(v) where the row limits acceleration (F_r(v) is
    // what the heaviest car needs to hold its speed, the lightest car bounds the acceleration term).
    let (lo, hi) = gap(AccMassOnly::default(), AccMassOnlyAffine::default(), 1);
    eprintln!("mass only: L - MM in [{lo:.3e}, {hi:.3}] N");
    assert!(lo >= -1e-6 * U_MAX, "L admits less than MM somewhere: {lo}");
    assert!(hi > 20.0, "L never admits noticeably more: {hi} N");
    // The paper's known-mass ACC: each parameter occurs once, so the MM row is exact and the two coincide (to
    // the outward rounding of the MM bounds).
    let (lo, hi) = gap(AccKnownMass::default(), AccKnownMassAffine::default(), 2);
    eprintln!("known mass: L - MM in [{lo:.3e}, {hi:.3e}] N");
    assert!(
        lo >= -1e-6 * U_MAX && hi <= 1e-6 * U_MAX,
        "known mass: [{lo}, {hi}]"
    );
    // The paper's unknown-mass pair of Fig. 2 has different boxes: the L model's |f0| ≤ 1 N (|f0/m| ≤ 7.15e−4)
    // is wider than the magic formula's range (±6.16e−4 m/s²), so there the L row is the more conservative,
    // by Δ(f0/m) / (1/m) ≈ 1e−4 × [1400, 1900] = 0.14 to 0.19 N (the worst-case mass depends on the sign of u).
    let (lo, hi) = gap(
        AccUnknownMass::default(),
        AccUnknownMassAffine::default(),
        3,
    );
    eprintln!("unknown mass (Fig. 2 pair): L - MM in [{lo:.3e}, {hi:.3e}] N");
    assert!(
        lo >= -0.25 && hi <= 1e-6 * U_MAX,
        "unknown mass: [{lo}, {hi}]"
    );
}
