//! Benchmarks of the batch API (`rcbf::batch`): states per second for the robust rows and for the full
//! controller step on the known-mass ACC, on one thread and on two.
//!
//! Run: `cargo bench --bench batch`. Results and their reading are in `BENCHMARKS.md`, "Batches".
//!
//! One iteration is one batch call on `N_STATES` = 4096 states; divan's `ItemsCount` turns its time into states
//! per second. The sweeps are those of `benches/control.rs`, sampled 4096 times instead of 256:
//! `binding` (speeds 10–14 m/s at robust margins of 0.3–2 m: the barrier row active at the controller's answer
//! at least at half of the states) and `inactive` (speeds 10–20 m/s at margins of 50–90 m: active nowhere),
//! both checked before timing with the controller of the `step_*` entries.
//!
//! * `rows_mm`, `rows_l`: `RowBatch` on a `SafetyFilter` of `AccKnownMass` (rCBF-MM) and of
//!   `AccKnownMassAffine` (rCBF-L): the barrier rows only.
//! * `step_mm`, `step_l`: `StepBatch` on the `RobustController` of `benches/control.rs` (rCLF + rCBF, H = 1/m²,
//!   p = 2e-2, the dense solver): the QP (17) at every state, each solved without the previous state's warm
//!   start.
//! * `loop_rows_mm`, `loop_step_mm`, `loop_step_mm_cold`: the same work as single calls in a loop
//!   (`RobustController::assemble` on the controller without its CLF row; `control` warm-started from the
//!   previous state, as in a control loop; `control` after `forget_warm_start`, what the batch does), so that
//!   the batch's own cost and that of forgetting the warm start can be read off.
//! * `rows_mm_small`: 256 states, where starting a thread costs more than it saves.
//!
//! The `threads` of each case is the number of controllers given to `evaluate_parallel` / `run_parallel`
//! (one: no thread is started; the calling thread does everything).

use divan::counter::ItemsCount;
use divan::{black_box, Bencher};
use rcbf::batch::{BatchController, RowBatch, StepBatch};
use rcbf::{ControlStatus, Cost, Model, QpSolver, RobustController, SafetyFilter};
use rcbf_models::{AccKnownMass, AccKnownMassAffine};

fn main() {
    divan::main();
}

const N_STATES: usize = 4096;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Sweep {
    Binding,
    Inactive,
}

/// A sweep and a number of threads.
#[derive(Clone, Copy)]
struct Case(Sweep, usize);

impl std::fmt::Debug for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sweep = match self.0 {
            Sweep::Binding => "binding",
            Sweep::Inactive => "inactive",
        };
        write!(
            f,
            "{sweep}, {} thread{}",
            self.1,
            if self.1 == 1 { "" } else { "s" }
        )
    }
}

const CASES: [Case; 4] = [
    Case(Sweep::Binding, 1),
    Case(Sweep::Binding, 2),
    Case(Sweep::Inactive, 1),
    Case(Sweep::Inactive, 2),
];

const SWEEPS: [Sweep; 2] = [Sweep::Binding, Sweep::Inactive];

/// The sweep's states, state after state (`benches/control.rs`: `acc_binding_states`, `acc_free_states`).
fn states(sweep: Sweep, count: usize) -> Vec<f64> {
    (0..count)
        .flat_map(|k| {
            let s = k as f64 / count as f64;
            let (v, h) = match sweep {
                Sweep::Binding => (10.0 + 4.0 * s, 0.3 + 1.7 * (7.0 * s).sin().abs()),
                Sweep::Inactive => (10.0 + 10.0 * s, 50.0 + 40.0 * (7.0 * s).sin().abs()),
            };
            [v, 1.8 * (v - 10.0) + h]
        })
        .collect()
}

fn acc_controller<M: Model>(model: M) -> RobustController<M> {
    let mut c = RobustController::new(model).unwrap();
    c.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    c.set_clf_weight(2e-2).unwrap();
    c.set_solver(QpSolver::Dense).unwrap();
    c
}

/// The sweep's states, checked with the controller of `model`: every state solved, the barrier row active at
/// the answer (margin within 1e-6 of 0) at least at half of them (`binding`) or at none (`inactive`).
fn checked_states<M: Model>(model: M, sweep: Sweep, count: usize) -> Vec<f64> {
    let xs = states(sweep, count);
    let mut c = acc_controller(model);
    let mut u = [0.0];
    let mut active = 0;
    for x in xs.chunks(2) {
        let st = c.control(x, &[0.0], &mut u).expect("every state solves");
        assert_eq!(st, ControlStatus::Solved, "at {x:?}");
        active += usize::from(c.margin(0, &u).is_ok_and(|m| m.abs() <= 1e-6));
    }
    match sweep {
        Sweep::Binding => assert!(2 * active >= count, "active at {active} of {count} states"),
        Sweep::Inactive => assert_eq!(active, 0, "active at {active} states"),
    }
    xs
}

fn rows<C: BatchController + Send>(bencher: Bencher, mut workers: Vec<C>, xs: Vec<f64>) {
    let mut b = RowBatch::new();
    b.evaluate_parallel(&mut workers, &xs).unwrap();
    assert!(b.statuses().iter().all(|s| s.is_ok()));
    bencher
        .counter(ItemsCount::new(xs.len() / 2))
        .bench_local(|| {
            b.evaluate_parallel(black_box(&mut workers), black_box(&xs))
                .unwrap()
        });
}

fn steps<C: BatchController + Send>(bencher: Bencher, mut workers: Vec<C>, xs: Vec<f64>) {
    let mut b = StepBatch::new();
    b.run_parallel(&mut workers, &xs, &[0.0]).unwrap();
    assert!(b
        .statuses()
        .iter()
        .all(|s| matches!(s, Ok(ControlStatus::Solved))));
    bencher
        .counter(ItemsCount::new(xs.len() / 2))
        .bench_local(|| {
            b.run_parallel(black_box(&mut workers), black_box(&xs), black_box(&[0.0]))
                .unwrap()
        });
}

fn filters<M: Model + Clone>(model: &M, threads: usize) -> Vec<SafetyFilter<M>> {
    (0..threads)
        .map(|_| SafetyFilter::new(model.clone()).unwrap())
        .collect()
}

/// `RowBatch`, rCBF-MM rows (`SafetyFilter<AccKnownMass>`).
#[divan::bench(args = CASES, sample_count = 60, sample_size = 1)]
fn rows_mm(bencher: Bencher, case: Case) {
    let xs = checked_states(AccKnownMass::default(), case.0, N_STATES);
    rows(bencher, filters(&AccKnownMass::default(), case.1), xs);
}

/// `RowBatch`, rCBF-L rows (`SafetyFilter<AccKnownMassAffine>`).
#[divan::bench(args = CASES, sample_count = 60, sample_size = 1)]
fn rows_l(bencher: Bencher, case: Case) {
    let xs = checked_states(AccKnownMassAffine::default(), case.0, N_STATES);
    rows(bencher, filters(&AccKnownMassAffine::default(), case.1), xs);
}

/// `RowBatch`, rCBF-MM rows, 256 states.
#[divan::bench(consts = [1, 2], sample_count = 200, sample_size = 1)]
fn rows_mm_small<const T: usize>(bencher: Bencher) {
    let xs = checked_states(AccKnownMass::default(), Sweep::Binding, 256);
    rows(bencher, filters(&AccKnownMass::default(), T), xs);
}

/// `StepBatch`, rCLF-MM + rCBF-MM, dense solver.
#[divan::bench(args = CASES, sample_count = 30, sample_size = 1)]
fn step_mm(bencher: Bencher, case: Case) {
    let xs = checked_states(AccKnownMass::default(), case.0, N_STATES);
    let workers = (0..case.1)
        .map(|_| acc_controller(AccKnownMass::default()))
        .collect();
    steps(bencher, workers, xs);
}

/// `StepBatch`, rCLF-L + rCBF-L, dense solver.
#[divan::bench(args = CASES, sample_count = 30, sample_size = 1)]
fn step_l(bencher: Bencher, case: Case) {
    let xs = checked_states(AccKnownMassAffine::default(), case.0, N_STATES);
    let workers = (0..case.1)
        .map(|_| acc_controller(AccKnownMassAffine::default()))
        .collect();
    steps(bencher, workers, xs);
}

/// Single calls: `RobustController::assemble` on the controller without its CLF row (the filter's rows).
#[divan::bench(args = SWEEPS, sample_count = 60, sample_size = 1)]
fn loop_rows_mm(bencher: Bencher, sweep: Sweep) {
    let xs = checked_states(AccKnownMass::default(), sweep, N_STATES);
    let mut c = RobustController::without_clf(AccKnownMass::default()).unwrap();
    bencher.counter(ItemsCount::new(N_STATES)).bench_local(|| {
        for x in black_box(&xs).chunks_exact(2) {
            black_box(&mut c).assemble(x).unwrap();
        }
    });
}

fn loop_step(bencher: Bencher, sweep: Sweep, cold: bool) {
    let xs = checked_states(AccKnownMass::default(), sweep, N_STATES);
    let mut c = acc_controller(AccKnownMass::default());
    let mut u = [0.0];
    bencher.counter(ItemsCount::new(N_STATES)).bench_local(|| {
        for x in black_box(&xs).chunks_exact(2) {
            if cold {
                c.forget_warm_start();
            }
            black_box(&mut c).control(x, &[0.0], &mut u).unwrap();
        }
    });
}

/// Single calls: `control`, warm-started from the previous state as in a control loop.
#[divan::bench(args = SWEEPS, sample_count = 30, sample_size = 1)]
fn loop_step_mm(bencher: Bencher, sweep: Sweep) {
    loop_step(bencher, sweep, false);
}

/// Single calls: `control` after `forget_warm_start`, as the batch solves each state.
#[divan::bench(args = SWEEPS, sample_count = 30, sample_size = 1)]
fn loop_step_mm_cold(bencher: Bencher, sweep: Sweep) {
    loop_step(bencher, sweep, true);
}
