//! Tutorial: declare your own model and run a certified robust safety filter on it.
//!
//! A robot in the plane drives to a goal past a circular obstacle whose centre is not known exactly: it lies
//! somewhere in a box and drifts inside it at a bounded speed. We declare the model with `rcbf_model!` (the
//! declaration below is the whole model: 17 lines), wrap a naive go-to-goal controller with [`SafetyFilter`], simulate the
//! closed loop with [`simulate`] while the true centre θ*(t) moves, and check that the robot never entered
//! the true obstacle.
//!
//! Run it:
//!
//! ```text
//! cargo run --release --example tutorial
//! ```
//!
//! and see what the macro derived (L_f h, L_g h, ∂h/∂θ, readable) without compiling anything:
//!
//! ```text
//! cargo run -q -p rcbf-cli -- derive examples/tutorial.rs
//! cargo run -q -p rcbf-cli -- expand examples/tutorial.rs     # the generated Rust, pretty-printed
//! ```
//!
//! and test what it generated against sampling, as the `tests` module at the end of this file does with
//! `rcbf::testing::check` (derivatives against finite differences, every enclosure against sampled values with
//! no tolerance):
//!
//! ```text
//! cargo test -p rcbf-examples --example tutorial -- --nocapture   # the kit's report, one line per quantity
//! cargo run -q -p rcbf-cli -- check examples/tutorial.rs --model Tutorial   # the same, interpreted
//! ```
//!
//! # The model
//!
//! The robot is a single integrator in the plane, ṗx = vx, ṗy = vy, with velocity commands in a box. The safe
//! set is the outside of the disc of radius r around the true centre (ox, oy):
//! h = (px − ox)² + (py − oy)² − r² ≥ 0. Its L_g h = [2(px − ox), 2(py − oy)] vanishes only at the centre, so
//! h has relative degree one in both inputs everywhere outside the obstacle. (For a unicycle, a barrier on the
//! robot's position would leave the turn rate out of L_g h; one would put the barrier on a point ahead of the
//! robot instead. The single integrator keeps the tutorial about rcbf.)
//!
//! The filter is robust over the whole box of centres, so it keeps the robot at distance r from every centre
//! in Θ: in front of the obstacle it steers around the box's corner. One subtlety of robust filters: where py
//! lies inside the interval of oy, the enclosure of ∂h/∂py = 2(py − oy) contains 0, so a sideways move earns
//! no robust credit and the filter can only brake (a robust version of the well-known CBF deadlock in front of
//! an obstacle). The start is therefore 0.6 m off the centre line, outside oy's interval [−0.3, 0.3].
//!
//! # Reading the declaration
//!
//! - `state px, py;` the state x, in this order (the slices passed to the filter follow it);
//! - `input vx in [...], vy in [...];` the inputs u with their box U (the filter needs a finite box);
//! - `param ox in [-0.3, 0.3], rate in [-0.06, 0.06];` an uncertain parameter θ_i: the true value θ*_i(t) lies
//!   in the first interval at every time (the box Θ) and its time derivative in the second (the box Θ_d). The
//!   filter is robust to every θ ∈ Θ, θ̇ ∈ Θ_d at once;
//! - `region px in [-5, 5], py in [-3, 3];` optional: the box of states over which the barrier is meant to
//!   work, which `rcbf verify` checks by default. The safe set, the outside of the disc, is unbounded; this
//!   box holds the start, the goal and the path between them, and the band 0 ≤ h ≤ ε next to the obstacle's
//!   edge for every centre in Θ and every ε ≤ 6 m² (there |px|, |py| ≤ 0.3 + √(r² + ε) ≤ 2.95 m);
//! - `const r = 1.0;` a known constant: a public `f64` field of the generated struct, adjustable at run time;
//! - `f = [...]; g = [[...], ...];` the control-affine dynamics ẋ = f(x, θ) + g(x, θ) u (f one entry per
//!   state, g one row per state and one column per input);
//! - `barrier clearance = ..., alpha(h) = gamma*h;` the safety function h(x, θ) ≥ 0 (here it depends on θ: the
//!   safe set moves with the obstacle) and the class-K function α of the condition ḣ + α(h) ≥ 0.
//!
//! # Reading `DERIVATION`
//!
//! The generated struct carries `Tutorial::DERIVATION` (printed below), the derived quantities after
//! simplification: for each barrier h, α(h), L_f h = ∂h/∂x f, L_g h[u] = ∂h/∂x g for each input, ∂h/∂θ_i for
//! each parameter, and L_f h + α(h) as one expression. At a measured state the filter encloses
//! q = L_f h + α(h) + ∂h/∂θ·θ̇ and each L_g h[u] over Θ × Θ_d and imposes the rCBF-MM row (paper (5))
//! min over G ∈ [L_g h] of G·u ≥ −(lower bound of q), so ḣ + α(h) ≥ 0 for every admissible θ, θ̇.

use rcbf::{simulate, SafetyFilter, SimConfig};

// The model: a point robot and a disc obstacle with an uncertain, drifting centre (ox, oy). The macro generates
// `struct Tutorial` (the constants are its public fields, `Default` gives the declared values) and `impl Model`.
rcbf::rcbf_model! {
    /// A point robot in the plane avoiding a disc whose centre is uncertain and drifting.
    pub model Tutorial {
        state px, py;                                   // position (m)
        region px in [-5, 5], py in [-3, 3];            // where the barrier is to be verified (see below)
        input vx in [-1.0, 1.0], vy in [-1.0, 1.0];     // velocity commands (m/s), the box U
        param ox in [-0.3, 0.3], rate in [-0.06, 0.06]; // obstacle centre (m) in Θ, its drift (m/s) in Θ_d
        param oy in [-0.3, 0.3], rate in [-0.06, 0.06];
        const r = 1.0;                                  // obstacle radius (m)
        const gamma = 1.0;                              // decay rate of the barrier (1/s)

        f = [0, 0];                                     // no drift
        g = [[1, 0], [0, 1]];                           // ẋ = f + g u: the inputs are the velocity

        barrier clearance = (px - ox)^2 + (py - oy)^2 - r^2, alpha(h) = gamma*h;
    }
}

/// The naive nominal controller: head straight for the goal at up to 1 m/s, through the obstacle if nothing
/// stops it.
fn go_to_goal(goal: [f64; 2], x: &[f64], u: &mut [f64]) {
    let (ex, ey) = (goal[0] - x[0], goal[1] - x[1]);
    let n = ex.hypot(ey).max(1.0); // proportional gain 1/s near the goal, speed 1 m/s far from it
    u[0] = ex / n;
    u[1] = ey / n;
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Tutorial::default();
    println!("What the macro derived:\n{}", Tutorial::DERIVATION);

    // The filter uses the declared boxes Θ, Θ_d and U; they can be replaced (`set_param_box`, ...).
    let mut filter = SafetyFilter::new(model.clone())?;

    // The true centre θ*(t): a slow Lissajous drift inside Θ = [-0.3, 0.3]², with speed components at most
    // 0.25·0.2 = 0.05 and 0.25·0.16 = 0.04 m/s, inside Θ_d = [-0.06, 0.06]².
    let theta_star = |t: f64, th: &mut [f64]| {
        th[0] = 0.25 * (0.2 * t).sin();
        th[1] = -0.25 * (0.16 * t + 0.5).cos();
    };

    // Start 4 m left of the obstacle; the goal is 4 m right of it, on the same line: the straight path crosses
    // the obstacle.
    let x0 = [-4.0, 0.6];
    let goal = [4.0, 0.6];
    let cfg = SimConfig {
        control_period: 0.01, // the filter runs at 100 Hz, the input is held in between
        substeps: 5,          // RK4 steps per control period
        duration: 30.0,
    };
    let fallback = [0.0, 0.0]; // stop if the QP failed (it must not: failures are counted below)

    let traj = simulate(
        &model,
        &x0,
        theta_star,
        |_t, x: &[f64], u: &mut [f64]| {
            let mut k = [0.0; 2];
            go_to_goal(goal, x, &mut k);
            filter.filter(x, &k, u) // u = argmin ‖u − k‖² subject to the robust row and U
        },
        &fallback,
        &cfg,
    )?;

    let last = traj.records.last().expect("at least one control step");
    let dist_goal = (last.x[0] - goal[0]).hypot(last.x[1] - goal[1]);
    // Closest approach to the true obstacle's boundary, in metres (at the control instants).
    let closest = traj
        .records
        .iter()
        .map(|rec| (rec.x[0] - rec.theta[0]).hypot(rec.x[1] - rec.theta[1]) - model.r)
        .fold(f64::INFINITY, f64::min);
    println!("control steps: {}", traj.records.len());
    println!("min over t of h(x(t), theta*(t)): {:.6} m^2", traj.min_h(0));
    println!("closest approach to the true obstacle: {closest:.4} m");
    println!("QP failures: {}", traj.failures());
    println!(
        "final position ({:.3}, {:.3}), {:.3} m from the goal",
        last.x[0], last.x[1], dist_goal
    );

    // Fail loudly if the example breaks. Theory gives h(x(t), θ*(t)) ≥ 0 for the continuous-time filter; the
    // input is held over 10 ms, which may cost a sliver of that, so allow ε = 1e-3 m².
    const EPS: f64 = 1e-3;
    if traj.failures() > 0 {
        return Err(format!("{} QP failures", traj.failures()).into());
    }
    if traj.min_h(0) < -EPS {
        return Err(format!("unsafe: min h = {} < -{EPS}", traj.min_h(0)).into());
    }
    if dist_goal > 0.1 {
        return Err(format!("the robot did not reach the goal ({dist_goal:.3} m away)").into());
    }
    println!("safe: min h >= -{EPS} (and no QP failure); goal reached");
    Ok(())
}

/// The test a user writes for their own model: the generated derivatives and every enclosure against
/// sampling over the declared region (`cargo test -p rcbf-examples --example tutorial`).
#[cfg(test)]
mod tests {
    use super::Tutorial;
    use rcbf::testing::{check, Config};

    #[test]
    fn the_generated_code_passes_the_checks() {
        let report = check(&Tutorial::default(), &Config::default().seed(1));
        println!("{report}");
        report.assert_ok();
    }
}
