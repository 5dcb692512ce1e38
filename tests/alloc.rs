//! No heap allocation in a control step with the dense solver.
//!
//! A counting global allocator (this test binary only) counts every `alloc`, `alloc_zeroed` and `realloc` of
//! the current thread. After one warm-up step, 2000 control steps of each controller must allocate nothing:
//! the robust rows, the generated enclosures, the QP data, the dense solver and the verification all work in
//! buffers allocated at construction. The same holds when the vectors are nalgebra's (borrowed in place), and
//! for the batch API (`rcbf::batch`) after a first call of the same size; its parallel calls allocate only to
//! start their threads, the same number of times for 2000 states as for 16 000.
//!
//! The per-thread count sees only the calling thread; the parallel batch's threads are counted by a global
//! count, which the tests of this binary keep clean by running one at a time (`serial`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard};

use rcbf::batch::{RowBatch, StepBatch};
use rcbf::nalgebra::{DVector, Vector1, Vector2};
use rcbf::{ControlStatus, Cost, Model, QpSolver, RobustController, SafetyFilter};
use rcbf_models::{AccKnownMass, AccKnownMassAffine, Shoulder, ShoulderAffine};

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

/// Every allocation of every thread.
static ALL: AtomicU64 = AtomicU64::new(0);

fn bump() {
    // `try_with`: the thread-local may already be gone while the thread shuts down.
    let _ = COUNT.try_with(|c| c.set(c.get() + 1));
    ALL.fetch_add(1, Ordering::Relaxed);
}

/// Held by every test of this binary, so that the global count of one sees no other test's allocations.
fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

// SAFETY: every method forwards to the system allocator unchanged; counting has no effect on the memory.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    COUNT.with(|c| c.get())
}

/// Runs `steps` control steps along a deterministic sweep of states and returns the allocations counted.
fn count_steps<M: Model>(
    c: &mut RobustController<M>,
    states: &[Vec<f64>],
    reference: &[f64],
) -> u64 {
    let mut u = vec![0.0; c.model().n_input()];
    // Warm-up (nothing is lazily allocated, but a first call must not hide behind the count either way).
    c.control(&states[0], reference, &mut u)
        .expect("warm-up step");
    let before = allocations();
    let mut solved = 0;
    for x in states {
        match c.control(x, reference, &mut u) {
            Ok(ControlStatus::Solved) => solved += 1,
            Ok(ControlStatus::Fallback { .. }) => {}
            Err(e) => panic!("step failed at {x:?}: {e}"),
        }
    }
    let n = allocations() - before;
    assert!(solved > states.len() / 2, "too few solved steps ({solved})");
    n
}

fn acc_states() -> Vec<Vec<f64>> {
    (0..2000)
        .map(|k| {
            let s = k as f64 / 2000.0;
            vec![10.0 + 14.0 * s, 20.0 + 60.0 * (7.0 * s).sin().abs()]
        })
        .collect()
}

#[test]
fn control_steps_with_the_dense_solver_do_not_allocate() {
    let _serial = serial();
    let states = acc_states();
    let mut mm = RobustController::new(AccKnownMass::default()).unwrap();
    mm.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    mm.set_solver(QpSolver::Dense).unwrap();
    assert_eq!(
        count_steps(&mut mm, &states, &[0.0]),
        0,
        "rCLF-MM + rCBF-MM"
    );

    let mut l = RobustController::new(AccKnownMassAffine::default()).unwrap();
    l.set_solver(QpSolver::Dense).unwrap();
    assert_eq!(count_steps(&mut l, &states, &[0.0]), 0, "rCLF-L + rCBF-L");

    // The safety filter (10), with a state-dependent cost for the controller above.
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let before = allocations();
    let mut u = [0.0];
    for x in &states {
        f.filter(x, &[1000.0], &mut u).unwrap();
    }
    assert_eq!(allocations() - before, 0, "safety filter");

    let mut s = RobustController::new(AccKnownMass::default()).unwrap();
    s.set_cost(Cost::State(Box::new(|x, h| h[0] = 1.0 + x[0] * x[0])))
        .unwrap();
    assert_eq!(count_steps(&mut s, &states, &[0.0]), 0, "H(x)");

    // Three inputs, three barriers (the shoulder exoskeleton), MM and L, with the CLF row.
    let shoulder_states: Vec<Vec<f64>> = (0..2000)
        .map(|k| {
            let s = k as f64 / 2000.0;
            vec![
                0.5 * (3.0 * s).sin(),
                0.5 * (5.0 * s).sin(),
                0.5 * (7.0 * s).sin(),
                1.2 * (11.0 * s).cos(),
                1.2 * (13.0 * s).cos(),
                1.2 * (17.0 * s).cos(),
            ]
        })
        .collect();
    let mut sh = RobustController::new(Shoulder::default()).unwrap();
    sh.set_solver(QpSolver::Dense).unwrap();
    assert_eq!(
        count_steps(&mut sh, &shoulder_states, &[0.0; 3]),
        0,
        "shoulder MM"
    );
    let mut sl = RobustController::new(ShoulderAffine::default()).unwrap();
    sl.set_solver(QpSolver::Dense).unwrap();
    assert_eq!(
        count_steps(&mut sl, &shoulder_states, &[0.0; 3]),
        0,
        "shoulder L"
    );
}

/// The joint row (issue 17) on binding states of a unicycle heading at an uncertain obstacle: the cells, the
/// cuts and the second QP work in the buffers `set_joint` allocated.
#[test]
fn control_steps_with_the_joint_row_do_not_allocate() {
    let _serial = serial();
    use rcbf::JointRow;
    use rcbf_models::zoo::ObstacleUnicycle;
    let states: Vec<Vec<f64>> = (0..2000)
        .map(|k| {
            let s = k as f64 / 2000.0;
            vec![
                0.6 * s,
                0.25 * (9.0 * s).sin() - 0.05,
                0.3 * (13.0 * s).cos(),
            ]
        })
        .collect();
    let mut f = SafetyFilter::new(ObstacleUnicycle::default()).unwrap();
    f.set_joint(
        0,
        JointRow {
            rounds: 4,
            cells: 8,
        },
    )
    .unwrap();
    f.set_solver(QpSolver::Dense).unwrap();
    let mut u = [0.0];
    f.filter(&states[0], &[0.0], &mut u).unwrap();
    let before = allocations();
    let mut solved = 0;
    for x in &states {
        if f.filter(x, &[0.0], &mut u).unwrap() == ControlStatus::Solved {
            solved += 1;
        }
    }
    assert_eq!(allocations() - before, 0, "joint row");
    assert!(solved > 100, "too few solved steps ({solved})");
}

#[test]
fn control_steps_over_a_sample_period_do_not_allocate() {
    let _serial = serial();
    // The rows over the period (issue 16): the enclosure of the states, the rows over it and the rounds of
    // the step work in buffers allocated when the period is set.
    let states = acc_states();
    let mut mm = RobustController::new(AccKnownMass::default()).unwrap();
    mm.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    mm.set_solver(QpSolver::Dense).unwrap();
    mm.set_sample_period(Some(0.01)).unwrap();
    assert_eq!(
        count_steps(&mut mm, &states, &[0.0]),
        0,
        "rCLF-MM + rCBF-MM over the period"
    );
    let mut l = RobustController::new(AccKnownMassAffine::default()).unwrap();
    l.set_solver(QpSolver::Dense).unwrap();
    l.set_sample_period(Some(0.1)).unwrap();
    assert_eq!(
        count_steps(&mut l, &states, &[0.0]),
        0,
        "rCLF-L + rCBF-L over the period"
    );
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    f.set_sample_period(Some(0.1)).unwrap();
    let mut u = [0.0];
    f.filter(&states[0], &[1000.0], &mut u).unwrap();
    let before = allocations();
    for x in &states {
        f.filter(x, &[1000.0], &mut u).unwrap();
    }
    assert_eq!(allocations() - before, 0, "safety filter over the period");
    assert!(f.period_state_box().is_some());
}

#[test]
fn control_steps_with_nalgebra_vectors_do_not_allocate() {
    let _serial = serial();
    // The state, the reference and the answer as nalgebra vectors and views: borrowed in place, like slices.
    let states: Vec<Vector2<f64>> = acc_states()
        .iter()
        .map(|x| Vector2::new(x[0], x[1]))
        .collect();
    let mut c = RobustController::new(AccKnownMass::default()).unwrap();
    c.set_solver(QpSolver::Dense).unwrap();
    let mut f = SafetyFilter::new(AccKnownMassAffine::default()).unwrap();
    let (reference, nominal) = (DVector::from_element(1, 0.0), Vector1::new(1000.0));
    let mut u = DVector::from_element(3, 0.0);
    let mut v = Vector1::zeros();
    c.control(&states[0], &reference, &mut u.rows_mut(1, 1))
        .expect("warm-up step");
    f.filter(&states[0], &nominal, &mut v)
        .expect("warm-up step");
    let before = allocations();
    for x in &states {
        c.control(x, &reference, &mut u.rows_mut(1, 1)).unwrap();
        f.filter(&x.rows(0, 2), &nominal, &mut v).unwrap();
        c.margin(0, &v).unwrap();
    }
    assert_eq!(allocations() - before, 0, "nalgebra vectors");
}

#[test]
fn the_counter_counts() {
    let _serial = serial();
    // The test above can fail: a step that allocates is seen.
    let before = allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    drop(v);
    assert_eq!(allocations() - before, 1);
}

/// The ACC states of `acc_states`, `reps` times over, state after state.
fn flat_states(reps: usize) -> Vec<f64> {
    let xs = acc_states();
    (0..reps)
        .flat_map(|_| xs.iter().flatten().copied())
        .collect()
}

#[test]
fn batches_do_not_allocate_after_warm_up() {
    let _serial = serial();
    let xs = flat_states(1);
    // The rows: the filter (MM) and the controller (L, with its CLF row).
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut l = RobustController::new(AccKnownMassAffine::default()).unwrap();
    let mut rows = RowBatch::new();
    rows.evaluate(&mut f, &xs).unwrap();
    let before = allocations();
    rows.evaluate(&mut f, &xs).unwrap();
    assert_eq!(allocations() - before, 0, "MM rows");
    assert!(rows.statuses().iter().all(|s| s.is_ok()));
    rows.evaluate(&mut l, &xs).unwrap();
    let before = allocations();
    rows.evaluate(&mut l, &xs).unwrap();
    // A shorter batch reuses the same buffers.
    rows.evaluate(&mut l, &xs[..200]).unwrap();
    assert_eq!(allocations() - before, 0, "L rows");

    // The steps: the controller (MM, the dense solver, the default CLF weight scaled at the first run) and
    // the filter with a nominal input per state.
    let mut c = RobustController::new(AccKnownMass::default()).unwrap();
    c.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    c.set_solver(QpSolver::Dense).unwrap();
    let mut steps = StepBatch::new();
    steps.run(&mut c, &xs, &[0.0]).unwrap();
    let before = allocations();
    steps.run(&mut c, &xs, &[0.0]).unwrap();
    assert_eq!(allocations() - before, 0, "controller steps");
    let solved = steps
        .statuses()
        .iter()
        .filter(|s| matches!(s, Ok(ControlStatus::Solved)))
        .count();
    assert!(solved > steps.len() / 2, "too few solved steps ({solved})");
    let nominal: Vec<f64> = (0..steps.len()).map(|k| (k % 7) as f64 * 500.0).collect();
    steps.run(&mut f, &xs, &nominal).unwrap();
    let before = allocations();
    steps.run(&mut f, &xs, &nominal).unwrap();
    assert_eq!(allocations() - before, 0, "filter steps");
}

#[test]
fn parallel_batches_allocate_per_thread_not_per_state() {
    let _serial = serial();
    let (small, large) = (flat_states(1), flat_states(8));
    let mut workers: Vec<_> = (0..2)
        .map(|_| SafetyFilter::new(AccKnownMass::default()).unwrap())
        .collect();
    let mut rows = RowBatch::new();
    let mut steps = StepBatch::new();
    // Warm-up at the larger size: the buffers are sized for both.
    rows.evaluate_parallel(&mut workers, &large).unwrap();
    steps.run_parallel(&mut workers, &large, &[1000.0]).unwrap();
    let mut count = |xs: &[f64]| {
        let before = ALL.load(Ordering::SeqCst);
        rows.evaluate_parallel(&mut workers, xs).unwrap();
        steps.run_parallel(&mut workers, xs, &[1000.0]).unwrap();
        ALL.load(Ordering::SeqCst) - before
    };
    let (a, b) = (count(&small), count(&large));
    println!(
        "allocations of two parallel calls on two threads: {a} (2000 states), {b} (16000 states)"
    );
    // Spawning a scoped thread allocates a handful of objects in std (its handle, its result packet, the
    // closure, the test harness's output capture), and how many depends on scheduling: 12 to 14 for these
    // two calls on two threads have been seen, for either size. So the test bounds the count per spawned
    // thread instead of comparing the two sizes exactly: an allocation per state (or per chunk of states)
    // would give thousands here.
    let spawns = 2 * workers.len() as u64;
    const PER_SPAWN: u64 = 16;
    assert!(
        a <= PER_SPAWN * spawns && b <= PER_SPAWN * spawns,
        "allocations grow with the number of states: {a} (2000 states), {b} (16000 states)"
    );
    // One thread: nothing at all.
    let mut one = [SafetyFilter::new(AccKnownMass::default()).unwrap()];
    rows.evaluate_parallel(&mut one, &large).unwrap();
    steps.run_parallel(&mut one, &large, &[1000.0]).unwrap();
    let before = ALL.load(Ordering::SeqCst);
    rows.evaluate_parallel(&mut one, &large).unwrap();
    steps.run_parallel(&mut one, &large, &[1000.0]).unwrap();
    assert_eq!(ALL.load(Ordering::SeqCst) - before, 0, "one controller");
}
