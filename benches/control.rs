//! Benchmarks of the full control step (robust rows from the generated enclosures or affine splits, QP data,
//! solve and verification) with the dense active-set solver and with Clarabel.
//!
//! Run: `cargo bench --bench control`. Results and their reading are in `BENCHMARKS.md`.
//!
//! One iteration is one call of `RobustController::control` (or `SafetyFilter::filter`) at the next state of a
//! fixed sweep of 256 states, so that the timing mixes steps where the barrier row is active with steps where
//! it is not, as in a closed loop (the sweeps are the closed-loop region of each model; every state is checked
//! to be solved before timing). The dense solver is warm-started from the previous step's active set, as in a
//! control loop.
//!
//! * `acc_clf_cbf`: the known-mass ACC, rCLF-MM + rCBF-MM and rCLF-L + rCBF-L, QP (17).
//! * `acc_filter`: the same ACC, safety filter (10) with the MM row.
//! * `acc_clf_cbf_{mm,l}_binding`, `acc_filter_mm_binding`: the same on a sweep near the boundary where the
//!   barrier row is active at the answer at least at half of the states, and `acc_clf_cbf_mm_inactive` far from
//!   it where it is active nowhere: checked before timing (a row's margin at the answer within 1e-6 of 0), so
//!   that the figures say which workload they time. Per-call medians: the same command with
//!   `-- --sample-size 1` (one call per sample, so that a preemption spoils one sample, not a hundred calls).
//! * `shoulder_clf_cbf`: the three-joint shoulder exoskeleton (three inputs, three barriers, three
//!   parameters), rCLF-MM + rCBF-MM and rCLF-L + rCBF-L, QP (17) with H = I and p = 1; the sweep keeps the states
//!   of a grid in |φ_i| ≤ 0.8, |w_i| ≤ 1.5 where the QP is feasible (see the model's docs for where it is not).
//! * `acc_sampled_{mm,l}_{free,binding}`: the ACC's QP (17) as in `acc_clf_cbf_*` with the dense solver, the
//!   rows at the sampled state (`AtSample`, the default) and over the whole control period
//!   (`ControlCore::set_sample_period`, `Over10ms` and `Over100ms`: the enclosure of the states over the period
//!   and the barrier rows bounded over it), on the sweep of `acc_clf_cbf_*` (`free`: margins of 6–46 m, the
//!   barrier row active at 27 of the 256 states, 32 with the rows over 100 ms) and on a sweep close to the
//!   boundary (`binding`: margins of 0.3–2 m at 10–14 m/s, the barrier row active at every state; every state of
//!   both sweeps is solved with the rows over either period).
//! * `unicycle_filter_{binding,free}` (issue 17): the safety filter on `rcbf_models::zoo::ObstacleUnicycle`
//!   (one input, two parameters, the obstacle's position, that q and L_g h share), with today's row only
//!   (`(0, 1)`), and with the joint row (`ControlCore::set_joint`) at (rounds, cells) = (4, 1), (4, 4), (4, 16)
//!   (`JointRow::ON`) and (8, 16);
//!   `binding`: 256 states heading at the obstacle where today's row is active or infeasible (so the joint
//!   loop runs at every step), `free`: 256 states far from it where no row is active (so the joint row costs
//!   nothing but the check). Fallback steps are part of the timing (they are part of the workload: the joint
//!   row turns some of them into solved steps).
//! * `synthetic_mm`: the synthetic family of `models/build.rs` with p = 1, 4, 16, 64 uncertain parameters,
//!   rCLF-MM + rCBF-MM, dense solver: the cost of the step against p.

use divan::{black_box, Bencher};
use rcbf::{ControlStatus, Cost, Model, QpSolver, RobustController, SafetyFilter};
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};
use rcbf_models::{AccKnownMass, AccKnownMassAffine, Shoulder, ShoulderAffine};

fn main() {
    divan::main();
}

const SOLVERS: [QpSolver; 2] = [QpSolver::Dense, QpSolver::Clarabel];

/// Speeds 10–20 m/s at a robust margin h_rob = d − T_c (v − 10) of 6–46 m: inside the region where the
/// robust row can be met (v − 10 ≲ 4.5 + h_rob, see the model's docs), the barrier active at the small margins.
fn acc_states() -> Vec<[f64; 2]> {
    (0..256)
        .map(|k| {
            let s = k as f64 / 256.0;
            let v = 10.0 + 10.0 * s;
            let h = 6.0 + 40.0 * (7.0 * s).sin().abs();
            [v, 1.8 * (v - 10.0) + h]
        })
        .collect()
}

/// What a sweep must be, checked before timing: where a barrier row is active at the answer (its margin
/// within 1e-6 of 0, [`binds`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Active {
    /// Not checked (a mix, as in a closed loop).
    Any,
    /// At least half of the states: the workload where the filter changes the input.
    AtLeastHalf,
    /// At none of the states.
    Nowhere,
}

impl Active {
    fn check(self, active: usize, of: usize, what: &str) {
        match self {
            Active::Any => {}
            Active::AtLeastHalf => assert!(
                2 * active >= of,
                "{what}: a barrier row is active at {active} of {of} states, not at least half"
            ),
            Active::Nowhere => assert_eq!(active, 0, "{what}: a barrier row is active"),
        }
    }
}

/// Whether a barrier row of the last step is active at `u`: its margin within 1e-6 of 0.
fn binds<M: Model>(c: &rcbf::ControlCore<M>, u: &[f64]) -> bool {
    (0..c.model().n_barrier()).any(|i| c.margin(i, u).is_ok_and(|m| m.abs() <= 1e-6))
}

/// Times `step` over the sweep `states` after checking that every state is solved and that the barrier rows
/// are active where `active` says.
fn run_sweep<M: Model, const N: usize>(
    bencher: Bencher,
    mut c: RobustController<M>,
    states: Vec<[f64; N]>,
    active: Active,
) {
    let m = c.model().n_input();
    let reference = vec![0.0; m];
    let mut u = vec![0.0; m];
    let mut n_active = 0;
    for x in &states {
        let st = c
            .control(x, &reference, &mut u)
            .expect("every state solves");
        assert_eq!(st, ControlStatus::Solved, "at {x:?}");
        n_active += usize::from(binds(&c, &u));
    }
    active.check(n_active, states.len(), c.model().name());
    let mut k = 0;
    bencher.bench_local(|| {
        let x = &states[k];
        k = (k + 1) % states.len();
        black_box(&mut c)
            .control(black_box(x), black_box(&reference), black_box(&mut u[..]))
            .unwrap()
    });
}

fn acc_controller<M: Model>(model: M, solver: QpSolver) -> RobustController<M> {
    let mut c = RobustController::new(model).unwrap();
    c.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    c.set_clf_weight(2e-2).unwrap();
    c.set_solver(solver).unwrap();
    c
}

/// ACC, rCLF-MM + rCBF-MM.
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_clf_cbf_mm(bencher: Bencher, solver: QpSolver) {
    run_sweep(
        bencher,
        acc_controller(AccKnownMass::default(), solver),
        acc_states(),
        Active::Any,
    );
}

/// ACC, rCLF-L + rCBF-L.
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_clf_cbf_l(bencher: Bencher, solver: QpSolver) {
    run_sweep(
        bencher,
        acc_controller(AccKnownMassAffine::default(), solver),
        acc_states(),
        Active::Any,
    );
}

/// Speeds 10–20 m/s at robust margins of 50–90 m: the barrier row inactive everywhere (checked).
fn acc_free_states() -> Vec<[f64; 2]> {
    (0..256)
        .map(|k| {
            let s = k as f64 / 256.0;
            let v = 10.0 + 10.0 * s;
            let h = 50.0 + 40.0 * (7.0 * s).sin().abs();
            [v, 1.8 * (v - 10.0) + h]
        })
        .collect()
}

/// ACC, rCLF-MM + rCBF-MM, on the sweep near the boundary (`acc_binding_states`): the barrier row active at
/// the answer at least at half of the states (checked; at all of them in fact).
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_clf_cbf_mm_binding(bencher: Bencher, solver: QpSolver) {
    run_sweep(
        bencher,
        acc_controller(AccKnownMass::default(), solver),
        acc_binding_states(),
        Active::AtLeastHalf,
    );
}

/// ACC, rCLF-L + rCBF-L, on the sweep near the boundary.
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_clf_cbf_l_binding(bencher: Bencher, solver: QpSolver) {
    run_sweep(
        bencher,
        acc_controller(AccKnownMassAffine::default(), solver),
        acc_binding_states(),
        Active::AtLeastHalf,
    );
}

/// ACC, rCLF-MM + rCBF-MM, far from the boundary: the barrier row inactive at every state (checked).
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_clf_cbf_mm_inactive(bencher: Bencher, solver: QpSolver) {
    run_sweep(
        bencher,
        acc_controller(AccKnownMass::default(), solver),
        acc_free_states(),
        Active::Nowhere,
    );
}

/// ACC safety filter (10), rCBF-MM, nominal input 1000 N.
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_filter_mm(bencher: Bencher, solver: QpSolver) {
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    f.set_solver(solver).unwrap();
    let states = acc_states();
    let mut u = [0.0];
    let mut k = 0;
    bencher.bench_local(|| {
        let x = &states[k];
        k = (k + 1) % states.len();
        black_box(&mut f)
            .filter(black_box(x), black_box(&[1000.0]), black_box(&mut u[..]))
            .unwrap()
    });
}

/// ACC safety filter (10), rCBF-MM, nominal input 3000 N (hard acceleration) on the sweep near the boundary:
/// the filter changes the input, its row active at the answer, at least at half of the states (checked).
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn acc_filter_mm_binding(bencher: Bencher, solver: QpSolver) {
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    f.set_solver(solver).unwrap();
    let states = acc_binding_states();
    let nominal = [3000.0];
    let mut u = [0.0];
    let mut n_active = 0;
    for x in &states {
        let st = f.filter(x, &nominal, &mut u).expect("every state solves");
        assert_eq!(st, ControlStatus::Solved, "at {x:?}");
        n_active += usize::from(binds(&f, &u));
    }
    Active::AtLeastHalf.check(n_active, states.len(), "ACC filter");
    let mut k = 0;
    bencher.bench_local(|| {
        let x = &states[k];
        k = (k + 1) % states.len();
        black_box(&mut f)
            .filter(black_box(x), black_box(&nominal), black_box(&mut u[..]))
            .unwrap()
    });
}

/// Where the rows of the sampled-data entries are built: at the sampled state or over a period.
#[derive(Clone, Copy, Debug)]
enum Rows {
    AtSample,
    Over10ms,
    Over100ms,
}

impl Rows {
    fn period(self) -> Option<f64> {
        match self {
            Rows::AtSample => None,
            Rows::Over10ms => Some(0.01),
            Rows::Over100ms => Some(0.1),
        }
    }
}

const ROWS: [Rows; 3] = [Rows::AtSample, Rows::Over10ms, Rows::Over100ms];

/// Speeds 10–14 m/s at a robust margin h_rob of 0.3–2 m: the barrier row active (the CLF asks for speed), inside
/// the region where the rows over a period of up to 100 ms can be met.
fn acc_binding_states() -> Vec<[f64; 2]> {
    (0..256)
        .map(|k| {
            let s = k as f64 / 256.0;
            let v = 10.0 + 4.0 * s;
            let h = 0.3 + 1.7 * (7.0 * s).sin().abs();
            [v, 1.8 * (v - 10.0) + h]
        })
        .collect()
}

fn acc_sampled<M: Model>(bencher: Bencher, model: M, rows: Rows, binding: bool) {
    let mut c = acc_controller(model, QpSolver::Dense);
    c.set_sample_period(rows.period()).unwrap();
    let (states, active) = if binding {
        (acc_binding_states(), Active::AtLeastHalf)
    } else {
        (acc_states(), Active::Any)
    };
    run_sweep(bencher, c, states, active);
}

/// ACC, rCLF-MM + rCBF-MM, dense solver, free states: the rows at the sample or over the period.
#[divan::bench(args = ROWS, sample_size = 100)]
fn acc_sampled_mm_free(bencher: Bencher, rows: Rows) {
    acc_sampled(bencher, AccKnownMass::default(), rows, false);
}

/// ACC, rCLF-MM + rCBF-MM, dense solver, binding states.
#[divan::bench(args = ROWS, sample_size = 100)]
fn acc_sampled_mm_binding(bencher: Bencher, rows: Rows) {
    acc_sampled(bencher, AccKnownMass::default(), rows, true);
}

/// ACC, rCLF-L + rCBF-L, dense solver, free states.
#[divan::bench(args = ROWS, sample_size = 100)]
fn acc_sampled_l_free(bencher: Bencher, rows: Rows) {
    acc_sampled(bencher, AccKnownMassAffine::default(), rows, false);
}

/// ACC, rCLF-L + rCBF-L, dense solver, binding states.
#[divan::bench(args = ROWS, sample_size = 100)]
fn acc_sampled_l_binding(bencher: Bencher, rows: Rows) {
    acc_sampled(bencher, AccKnownMassAffine::default(), rows, true);
}

/// Grid states of the shoulder where `c` solves the QP.
fn shoulder_states<M: Model>(c: &mut RobustController<M>) -> Vec<[f64; 6]> {
    let mut out = Vec::new();
    let mut u = [0.0; 3];
    for k in 0..1024 {
        let s = k as f64 / 1024.0;
        let x = [
            0.8 * (3.0 * s).sin(),
            0.8 * (5.0 * s + 1.0).sin(),
            0.8 * (7.0 * s + 2.0).sin(),
            1.5 * (11.0 * s).cos(),
            1.5 * (13.0 * s + 1.0).cos(),
            1.5 * (17.0 * s + 2.0).cos(),
        ];
        if let Ok(ControlStatus::Solved) = c.control(&x, &[0.0; 3], &mut u) {
            out.push(x);
        }
        if out.len() == 256 {
            break;
        }
    }
    assert_eq!(out.len(), 256, "too few feasible shoulder states");
    out
}

fn shoulder<M: Model>(bencher: Bencher, model: M, solver: QpSolver) {
    let mut c = RobustController::new(model).unwrap();
    c.set_solver(solver).unwrap();
    let states = shoulder_states(&mut c);
    run_sweep(bencher, c, states, Active::Any);
}

/// Shoulder exoskeleton, rCLF-MM + rCBF-MM (three barriers, three inputs).
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn shoulder_clf_cbf_mm(bencher: Bencher, solver: QpSolver) {
    shoulder(bencher, Shoulder::default(), solver);
}

/// Shoulder exoskeleton, rCLF-L + rCBF-L.
#[divan::bench(args = SOLVERS, sample_size = 100)]
fn shoulder_clf_cbf_l(bencher: Bencher, solver: QpSolver) {
    shoulder(bencher, ShoulderAffine::default(), solver);
}

fn synthetic_states() -> Vec<[f64; 2]> {
    (0..256)
        .map(|k| {
            let s = k as f64 / 256.0;
            [-1.0 + 2.0 * s, (13.0 * s).sin()]
        })
        .collect()
}

fn synthetic<M: Model>(bencher: Bencher, model: M) {
    let mut c = RobustController::new(model).unwrap();
    c.set_solver(QpSolver::Dense).unwrap();
    run_sweep(bencher, c, synthetic_states(), Active::Any);
}

/// The synthetic family, rCLF-MM + rCBF-MM, dense solver, against the number of parameters p.
#[divan::bench(consts = [1, 4, 16, 64], sample_size = 100)]
fn synthetic_mm<const P: usize>(bencher: Bencher) {
    match P {
        1 => synthetic(bencher, SyntheticP1::default()),
        4 => synthetic(bencher, SyntheticP4::default()),
        16 => synthetic(bencher, SyntheticP16::default()),
        _ => synthetic(bencher, SyntheticP64::default()),
    }
}

/// The settings of the joint row timed by `unicycle_filter_*`: (rounds, cells), (0, 1) is off.
const JOINT: [(usize, usize); 5] = [(0, 1), (4, 1), (4, 4), (4, 16), (8, 16)];

fn unicycle(bencher: Bencher, joint: (usize, usize), binding: bool) {
    use rcbf::JointRow;
    use rcbf_models::zoo::ObstacleUnicycle;
    let mut f = SafetyFilter::new(ObstacleUnicycle::default()).unwrap();
    f.set_solver(QpSolver::Dense).unwrap();
    if joint.0 > 0 {
        f.set_joint(
            0,
            JointRow {
                rounds: joint.0,
                cells: joint.1,
            },
        )
        .unwrap();
    }
    // The workload, checked: a grid heading at the obstacle filtered to the states where today's row is
    // active (or no input exists) for `binding`, and to those where it is not for the free sweep (far away).
    let mut today = SafetyFilter::new(ObstacleUnicycle::default()).unwrap();
    let mut u = [0.0];
    let mut states: Vec<[f64; 3]> = Vec::new();
    for k in 0..4096 {
        let s = k as f64 / 4096.0;
        let px = if binding { 0.6 * s } else { -3.0 + 0.6 * s };
        let x = [px, 0.25 * (9.0 * s).sin() - 0.05, 0.3 * (13.0 * s).cos()];
        let st = today.filter(&x, &[0.0], &mut u).unwrap();
        let active = st != ControlStatus::Solved || binds(&today, &u);
        if active == binding && states.len() < 256 {
            states.push(x);
        }
    }
    assert_eq!(states.len(), 256, "too few states for the sweep");
    let mut k = 0;
    bencher.bench_local(|| {
        let x = &states[k];
        k = (k + 1) % states.len();
        black_box(&mut f)
            .filter(black_box(x), black_box(&[0.0]), black_box(&mut u[..]))
            .unwrap()
    });
}

#[divan::bench(args = JOINT, sample_size = 100)]
fn unicycle_filter_binding(bencher: Bencher, joint: (usize, usize)) {
    unicycle(bencher, joint, true);
}

#[divan::bench(args = JOINT, sample_size = 100)]
fn unicycle_filter_free(bencher: Bencher, joint: (usize, usize)) {
    unicycle(bencher, joint, false);
}
