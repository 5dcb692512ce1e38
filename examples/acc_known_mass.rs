//! Adaptive cruise control with known mass (paper §4.1): a nominal cruise controller that tracks
//! v_d = 24 m/s, wrapped by the robust safety filter (10) with the rCBF-MM row (5) of the time-to-collision
//! barrier h = d − T_c (v − v_l). The lead vehicle's speed v_l(t) varies inside Θ = [10, 16] m/s at up to
//! 0.5 m/s² (bang-bang in its rate, the hardest case for a rate bound); the friction coefficients are fixed at
//! the corner of Θ that resists motion least. The run starts 0.5 m inside the robust safe set.
//!
//! Prints min_t h(x(t), θ*(t)), the number of QP failures and the median time per control step, and writes
//! `results/acc_known_mass.csv`.
//!
//! Run: `cargo run --release --example acc_known_mass`

use rcbf::{simulate, Model, SafetyFilter, SimConfig};
use rcbf_models::scenario::{Profile, Scenario};
use rcbf_models::{AccKnownMass, CruiseController};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = AccKnownMass::default();
    let mut filter = SafetyFilter::new(model.clone())?;
    let nominal = CruiseController::default();

    // θ* = (f0, f1, f2, v_l(t)): least friction, and a lead vehicle that brakes and accelerates at the rate
    // bound, switching every few seconds.
    let scenario = Scenario {
        profiles: vec![
            Profile::Constant(0.05),
            Profile::Constant(4.0),
            Profile::Constant(0.2),
            Profile::BangBang {
                start: 13.0,
                sign: -1.0,
                switches: vec![4.0, 9.0, 15.0, 22.0, 26.0, 33.0],
                lo: 10.0,
                hi: 16.0,
                up: 0.5,
                down: -0.5,
            },
        ],
    };

    // Start 0.5 m inside the robust safe set: h(x0, θ) ≥ 0.5 for every θ ∈ Θ (the worst case is v_l = 10).
    let v0 = 14.0;
    let d0 = model.tc * (v0 - 10.0) + 0.5;
    let x0 = [v0, d0];
    let cfg = SimConfig {
        control_period: 0.01,
        substeps: 10,
        duration: 40.0,
    };
    let fallback = [-4855.95]; // full braking if the QP ever failed (it must not)
    let mut step_times = Vec::new();
    let traj = simulate(
        &model,
        &x0,
        |t, th: &mut [f64]| scenario.theta(t, th),
        |_t, x: &[f64], u: &mut [f64]| {
            let k = [nominal.control(filter.model(), x)];
            let start = Instant::now();
            let r = filter.filter(x, &k, u);
            step_times.push(start.elapsed().as_secs_f64());
            r
        },
        &fallback,
        &cfg,
    )?;

    std::fs::create_dir_all("results")?;
    traj.save_csv("results/acc_known_mass.csv")?;
    step_times.sort_by(f64::total_cmp);
    let median = step_times[step_times.len() / 2];
    let last = traj.records.last().expect("at least one step");
    println!(
        "model: {} ({} states, {} parameters)",
        model.name(),
        model.n_state(),
        model.n_param()
    );
    println!(
        "control steps: {}, control period {} s",
        traj.records.len(),
        cfg.control_period
    );
    println!("initial h(x0, theta) over the box: >= 0.5 m (worst case v_l = 10 m/s)");
    println!("min over t of h(x(t), theta*(t)): {:.6} m", traj.min_h(0));
    println!("QP failures: {}", traj.failures());
    println!(
        "median time per control step (bounds + QP): {:.1} us",
        median * 1e6
    );
    println!(
        "final speed {:.3} m/s, final lead speed {:.3} m/s",
        last.x[0], last.theta[3]
    );
    println!("wrote results/acc_known_mass.csv");
    if traj.failures() > 0 || traj.min_h(0) < -0.05 {
        return Err("the robust filter failed or violated the true safe set".into());
    }
    Ok(())
}
