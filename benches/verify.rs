//! Benchmarks of the verifier (`rcbf::verify`): cells per second of the branch and bound.
//!
//! Run: `cargo bench --bench verify`. divan reports the time of one whole verification and, through its item
//! counter (the number of cells the run evaluates, counted once before timing), the cells per second. Each run
//! uses one worker thread, so the figure is per core; the search itself scales with the threads (its cells are
//! independent).
//!
//! * `acc_known_mass`: the known-mass ACC over v ∈ [0, 35], d ∈ [0, 100], depth 16, MM and affine: the band
//!   tests, the closed-form MM proof or the L bound, and the counterexample search in the refuted part.
//! * `shoulder`: the three-joint shoulder over its declared region (|φ_i| ≤ 1.1, |w_i| ≤ 6.5), 20 000 cells:
//!   three barriers, the joint property (the max-margin LP per cell where two bands meet), six states.
//! * `funnel`: the two walls of the funnel, band 0.3, depth 16: mostly joint proofs and joint counterexamples
//!   (two-input max-margin LPs).

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use rcbf::verify::{verify, Config};
use rcbf::Model;
use rcbf_models::{AccKnownMass, AccKnownMassAffine, Funnel, Shoulder};

fn main() {
    divan::main();
}

/// Times `verify(model, config())` with the count of its evaluated cells as divan's items.
fn run(bencher: Bencher, model: &(dyn Model + Sync), config: impl Fn() -> Config<'static>) {
    let cells = verify(model, &config())
        .expect("verify runs")
        .cells_evaluated;
    bencher
        .counter(ItemsCount::new(cells as usize))
        .bench_local(|| verify(black_box(model), &config()).expect("verify runs"));
}

/// The ACC models' declared region, v ∈ [0, 35], d ∈ [0, 100].
fn acc_config() -> Config<'static> {
    Config::new().max_depth(16).threads(1)
}

/// Known-mass ACC, rCBF-MM.
#[divan::bench(sample_count = 10)]
fn acc_known_mass_mm(bencher: Bencher) {
    run(bencher, &AccKnownMass::default(), acc_config);
}

/// Known-mass ACC, rCBF-L.
#[divan::bench(sample_count = 10)]
fn acc_known_mass_affine(bencher: Bencher) {
    run(bencher, &AccKnownMassAffine::default(), acc_config);
}

/// The shoulder, rCBF-MM, three barriers and the joint property.
#[divan::bench(sample_count = 5)]
fn shoulder(bencher: Bencher) {
    run(bencher, &Shoulder::default(), || {
        Config::new().max_cells(20_000).threads(1)
    });
}

/// The funnel's two walls and their joint property.
#[divan::bench(sample_count = 10)]
fn funnel(bencher: Bencher) {
    run(bencher, &Funnel::default(), || {
        Config::new().band(0.3).max_depth(16).threads(1)
    });
}
