//! Every model of `rcbf-models` and the tutorial's model through `rcbf_testing::check` at 10 000 points per
//! quantity on two threads, with the time each takes: `cargo run --release -p rcbf-testing --example check_models`
//! (the target is under 10 s for all of them on two cores). Arguments: the number of samples, and a
//! model's name to check that one only.

use rcbf::Model;
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Funnel, Shoulder, ShoulderAffine,
};
use rcbf_testing::{check, Config};
use std::time::Instant;

rcbf::rcbf_model! {
    /// The tutorial's model (examples/tutorial.rs).
    pub model Tutorial {
        state px, py;
        region px in [-5, 5], py in [-3, 3];
        input vx in [-1.0, 1.0], vy in [-1.0, 1.0];
        param ox in [-0.3, 0.3], rate in [-0.06, 0.06];
        param oy in [-0.3, 0.3], rate in [-0.06, 0.06];
        const r = 1.0;
        const gamma = 1.0;
        f = [0, 0];
        g = [[1, 0], [0, 1]];
        barrier clearance = (px - ox)^2 + (py - oy)^2 - r^2, alpha(h) = gamma*h;
    }
}

/// A model that the two threads share.
type Shared = Box<dyn Model + Sync>;
/// The state box given where a model declares no region.
type States = Option<Vec<(f64, f64)>>;

fn main() {
    let samples = std::env::args()
        .nth(1)
        .map_or(10_000, |s| s.parse().expect("a number of samples"));
    let synthetic = [(-3.0, 3.0); 2];
    let models: Vec<(Shared, States)> = vec![
        (Box::new(AccKnownMass::default()), None),
        (Box::new(AccKnownMassAffine::default()), None),
        (Box::new(AccUnknownMass::default()), None),
        (Box::new(AccUnknownMassPacejka::default()), None),
        (Box::new(AccUnknownMassAffine::default()), None),
        (Box::new(Shoulder::default()), None),
        (Box::new(ShoulderAffine::default()), None),
        (Box::new(Funnel::default()), None),
        (
            Box::new(BoundZoo::default()),
            Some(vec![(0.0, 30.0), (-5.0, 5.0)]),
        ),
        (Box::new(SyntheticP1::default()), Some(synthetic.to_vec())),
        (Box::new(SyntheticP4::default()), Some(synthetic.to_vec())),
        (Box::new(SyntheticP16::default()), Some(synthetic.to_vec())),
        (Box::new(SyntheticP64::default()), Some(synthetic.to_vec())),
        (Box::new(Tutorial::default()), None),
    ];
    let only = std::env::args().nth(2);
    let models: Vec<_> = models
        .into_iter()
        .filter(|(m, _)| only.as_deref().is_none_or(|o| o == m.name()))
        .collect();
    // Two threads (the two cores of the target), each taking the next model in turn.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let all = Instant::now();
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some((model, states)) = models.get(k) else {
                    break;
                };
                let mut config = Config::default().samples(samples).seed(1);
                if let Some(st) = states {
                    config = config.states(st);
                }
                let t = Instant::now();
                let report = check(model.as_ref(), &config);
                let secs = t.elapsed().as_secs_f64();
                results.lock().expect("no panic").push((k, secs, report));
            });
        }
    });
    let wall = all.elapsed().as_secs_f64();
    let mut results = results.into_inner().expect("no panic");
    results.sort_by_key(|r| r.0);
    let mut failed = 0;
    for (k, secs, report) in &results {
        let min_points = report.lines().iter().map(|l| l.points).min().unwrap_or(0);
        println!(
            "{:24} {secs:6.2} s  {} lines, fewest points {min_points}, {}",
            models[*k].0.name(),
            report.lines().len(),
            if report.passed() { "passed" } else { "FAILED" }
        );
        if !report.passed() {
            failed += 1;
            println!("{report}");
        }
    }
    println!("all models on two threads: {wall:.2} s wall, {failed} failed");
}
