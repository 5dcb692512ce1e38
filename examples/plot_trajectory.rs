//! A closed loop on a model of one's own, with a seeded true parameter θ*(t) from `rcbf::scenario` and the
//! picture of the run from `Trajectory::plot`.
//!
//! A linearised pendulum (angle φ, rate ω) with uncertain, drifting damping β and stiffness κ, driven by a
//! nominal PD controller towards φ = 0.8 rad, beyond the limit φ ≤ φ_max = 0.5 rad that the robust safety
//! filter enforces through the barrier h = φ_max − φ − λω. The true parameters sweep their boxes at the rate
//! bounds (bang-bang), which the simulator checks against Θ and Θ_d at every integration stage.
//!
//! Run it (the picture is written to `results/plot_trajectory.png` and `.svg`):
//!
//! ```text
//! cargo run --release --example plot_trajectory
//! ```
//!
//! In a crate of one's own, `Trajectory::plot` needs the facade's feature `plot` (`rcbf = { version = "...",
//! features = ["plot"] }`); this repository's examples have it through their dev-dependencies.

use rcbf::scenario::{Kind, Scenario};
use rcbf::{simulate_with, Model, ParamSets, SafetyFilter, SimConfig};

rcbf::rcbf_model! {
    /// A linearised pendulum with uncertain damping and stiffness, kept below an angle limit.
    pub model Pendulum {
        state phi, omega;                                   // angle (rad), angular rate (rad/s)
        input tau in [-2.0, 2.0];                           // torque per inertia (rad/s²)
        param beta in [0.2, 0.6], rate in [-0.1, 0.1];      // damping (1/s), drifting
        param kappa in [1.0, 2.0], rate in [-0.2, 0.2];     // stiffness (1/s²), drifting
        const phi_max = 0.5;                                // angle limit (rad)
        const lambda = 0.2;                                 // weight of the rate in the barrier (s)
        const gamma = 2.0;                                  // decay rate of the barrier (1/s)

        f = [omega, -kappa*phi - beta*omega];
        g = [[0], [1]];

        barrier limit = phi_max - phi - lambda*omega, alpha(h) = gamma*h;
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Pendulum::default();
    let mut filter = SafetyFilter::new(model.clone())?;

    // θ*(t) at the rate bounds, switching at random times drawn from the seed, inside the declared boxes.
    let mut theta_star = Scenario::generate(
        Kind::BangBang,
        7,
        model.default_param_box(),
        model.default_rate_box(),
        10.0,
    )?;

    let cfg = SimConfig {
        control_period: 0.01,
        substeps: 5,
        duration: 10.0,
    };
    let traj = simulate_with(
        &model,
        &[0.0, 0.0],
        &mut theta_star,
        ParamSets::declared(&model),
        |_t, x: &[f64], u: &mut [f64]| {
            // The nominal PD controller, aiming past the limit.
            let k = [(8.0 * (0.8 - x[0]) - 2.0 * x[1]).clamp(-2.0, 2.0)];
            filter.filter(x, &k, u)
        },
        &[0.0],
        &cfg,
    )?;

    let max_phi = traj
        .records
        .iter()
        .map(|r| r.x[0])
        .fold(f64::NEG_INFINITY, f64::max);
    println!("control steps: {}", traj.records.len());
    println!("max over the control instants of phi: {max_phi:.4} rad (limit 0.5)");
    println!("min over t of h(x(t), theta*(t)): {:.6}", traj.min_h(0));
    println!("QP failures: {}", traj.failures());
    if traj.min_h(0) < 0.0 || traj.failures() > 0 {
        return Err("the filter did not keep the pendulum below its limit".into());
    }

    std::fs::create_dir_all("results")?;
    traj.plot("results/plot_trajectory")?;
    println!("wrote results/plot_trajectory.png and results/plot_trajectory.svg");
    Ok(())
}
