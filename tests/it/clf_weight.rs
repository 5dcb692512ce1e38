//! The default CLF weight (issue 18): scaled from the model at the first state, it stabilises an inverted pendulum whose input is
//! in newton metres, on which the old default p = 1 lets the relaxation δ absorb the CLF row and the pendulum
//! falls. The closed loop is integrated here (RK4, the input held over each control period) so that the test
//! depends on the controller alone.

use rcbf::{ControlStatus, Model, RobustController};

rcbf::rcbf_model! {
    /// An inverted pendulum: φ the angle from upright, ω its rate, a = g/l uncertain, torque u in N·m on an
    /// inertia of 20 kg·m² (so the input's cost, ½u², is large against the CLF's units).
    pub model InvertedPendulum {
        state phi, w;
        input u in [-200, 200];
        param a in [9, 11];
        const j = 20.0;
        f = [w, a*sin(phi)];
        g = [[0], [1/j]];
        barrier speed = 25 - w^2, alpha(h) = h;
        lyapunov upright = 2*phi^2 + 2*phi*w + w^2, alpha(V) = V;
        region phi in [-1, 1], w in [-2, 2];
    }
}

const PERIOD: f64 = 0.01;
const STEPS: usize = 800;
/// The true g/l, inside the declared interval.
const A_TRUE: f64 = 10.0;

/// ẋ at `x` under the held input `u`.
fn rhs(model: &InvertedPendulum, x: &[f64; 2], u: f64) -> [f64; 2] {
    let (mut f, mut g) = ([0.0; 2], [0.0; 2]);
    model.f(x, &[A_TRUE], &mut f);
    model.g(x, &[A_TRUE], &mut g);
    [f[0] + g[0] * u, f[1] + g[1] * u]
}

/// The closed loop from φ = 0.3 at rest for 8 s; returns V at the start, V at the end and the largest |φ|.
fn run(mut c: RobustController<InvertedPendulum>) -> (f64, f64, f64) {
    let model = InvertedPendulum::default();
    let mut x = [0.3, 0.0];
    let v0 = model.lyapunov(&x, &[A_TRUE]).expect("V");
    let mut worst = 0.0f64;
    for _ in 0..STEPS {
        let mut u = [0.0];
        let status = c.control(&x, &[0.0], &mut u).expect("a control step");
        assert_eq!(status, ControlStatus::Solved, "at {x:?}");
        let dt = PERIOD;
        let add = |a: &[f64; 2], k: &[f64; 2], s: f64| [a[0] + s * k[0], a[1] + s * k[1]];
        let k1 = rhs(&model, &x, u[0]);
        let k2 = rhs(&model, &add(&x, &k1, dt / 2.0), u[0]);
        let k3 = rhs(&model, &add(&x, &k2, dt / 2.0), u[0]);
        let k4 = rhs(&model, &add(&x, &k3, dt), u[0]);
        for i in 0..2 {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        worst = worst.max(x[0].abs());
    }
    (v0, model.lyapunov(&x, &[A_TRUE]).expect("V"), worst)
}

#[test]
fn p_equal_one_lets_the_pendulum_fall() {
    let mut c = RobustController::new(InvertedPendulum::default()).expect("controller");
    c.set_clf_weight(1.0).expect("weight");
    let (v0, v_end, worst) = run(c);
    // The relaxation absorbed the CLF row: the pendulum left the upright position (it is stopped only by the
    // speed barrier and gravity).
    assert!(worst > 1.0, "largest |phi| {worst}");
    assert!(v_end > v0, "V went from {v0} to {v_end}");
}

#[test]
fn the_default_weight_stabilises_the_pendulum() {
    let c = RobustController::new(InvertedPendulum::default()).expect("controller");
    let (v0, v_end, worst) = run(c);
    // It never leaves φ = 0.3 further and ends within a tenth of its V (a fixed weight cannot make the
    // upright position asymptotically stable: near it L_g V vanishes and the relaxation becomes the cheaper
    // side again, so the loop settles in a small ball, which shrinks as p grows).
    assert!(worst <= 0.3 + 1e-9, "largest |phi| {worst}");
    assert!(v_end < 0.1 * v0, "V went from {v0} to {v_end}");
    // Ten times the default weight: ten times closer (the ball scales as 1/p).
    let mut c = RobustController::new(InvertedPendulum::default()).expect("controller");
    c.set_clf_weight(10.0 * default_weight()).expect("weight");
    let (_, v_stiffer, _) = run(c);
    assert!(
        v_stiffer < 0.2 * v_end,
        "V at the end {v_stiffer} with 10p, {v_end} with p"
    );
}

/// The default weight of the pendulum scaled at x0 = (0.3, 0), by the formula of `set_clf_weight`: c = 200²
/// (H = I), G = |L_g V|·s = |2φ + 2ω|/20·200 = 6 there.
fn default_weight() -> f64 {
    let (c, g) = (200.0f64 * 200.0, 0.6 / 20.0 * 200.0);
    100.0 * c / (2.0 * g * g)
}

#[test]
fn the_default_weight_is_the_documented_scale() {
    // The controller with the default (scaled at its first state, [0.3, 0]) and one given that weight by hand
    // take the same steps; one given twice that weight does not.
    let mut a = RobustController::new(InvertedPendulum::default()).expect("controller");
    let mut b = RobustController::new(InvertedPendulum::default()).expect("controller");
    b.set_clf_weight(default_weight()).expect("weight");
    let mut c = RobustController::new(InvertedPendulum::default()).expect("controller");
    c.set_clf_weight(2.0 * default_weight()).expect("weight");
    let (mut ua, mut ub, mut uc) = ([0.0], [0.0], [0.0]);
    let mut differs = false;
    for x in [[0.3, 0.0], [0.1, -0.2], [-0.5, 0.4], [0.02, 0.01]] {
        a.control(&x, &[0.0], &mut ua).expect("step");
        b.control(&x, &[0.0], &mut ub).expect("step");
        c.control(&x, &[0.0], &mut uc).expect("step");
        assert!(
            (ua[0] - ub[0]).abs() <= 1e-9 * (1.0 + ub[0].abs()),
            "{ua:?} {ub:?} at {x:?}"
        );
        differs |= (ua[0] - uc[0]).abs() > 1e-6 * (1.0 + uc[0].abs());
    }
    // And the weight matters at these states (so the comparison above can fail).
    assert!(differs);
}
