//! The batch API (`rcbf::batch`) computes exactly what single calls compute: the rows of `assemble` and the
//! answers of `control`/`filter`, bit for bit, on the ACC models (MM and L) and the shoulder, with the dense
//! solver and with Clarabel, on one thread and on several; a state that fails gets the single call's error and
//! the others are still evaluated.

use rcbf::batch::{BatchError, RowBatch, StepBatch};
use rcbf::{
    ControlStatus, Cost, Fallback, FilterError, Interval, Model, QpSolver, RobustController,
    SafetyFilter,
};
use rcbf_models::{AccKnownMass, AccKnownMassAffine, Shoulder, ShoulderAffine};

use super::errors::SqrtOfState;

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

fn same_slice(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| same(*x, *y))
}

/// ACC states: near the boundary (the barrier row binds), far from it, and beyond the feasible region (the
/// fallback), state after state.
fn acc_states() -> Vec<f64> {
    let mut xs = Vec::new();
    for k in 0..120 {
        let s = k as f64 / 120.0;
        let v = 10.0 + 14.0 * s;
        let h = match k % 3 {
            0 => 0.3 + 1.7 * (7.0 * s).sin().abs(),
            1 => 6.0 + 60.0 * (5.0 * s).sin().abs(),
            _ => -2.0 + 3.0 * s,
        };
        xs.extend([v, 1.8 * (v - 10.0) + h]);
    }
    xs
}

fn shoulder_states() -> Vec<f64> {
    let mut xs = Vec::new();
    for k in 0..100 {
        let s = k as f64 / 100.0;
        xs.extend([
            0.8 * (3.0 * s).sin(),
            0.8 * (5.0 * s + 1.0).sin(),
            0.8 * (7.0 * s + 2.0).sin(),
            1.5 * (11.0 * s).cos(),
            1.5 * (13.0 * s + 1.0).cos(),
            1.5 * (17.0 * s + 2.0).cos(),
        ]);
    }
    xs
}

/// The batch's rows against `assemble` + `mm_row`/`affine_row` on a controller of the same settings, state by
/// state, bit for bit; errors equal.
fn rows_match_single<M: Model>(
    batch: &RowBatch,
    single: &mut RobustController<M>,
    states: &[f64],
) -> usize {
    let n = single.model().n_state();
    assert_eq!(batch.len(), states.len() / n);
    let mut ok = 0;
    for (k, x) in states.chunks(n).enumerate() {
        match single.assemble(x) {
            Err(e) => {
                assert_eq!(batch.status(k), Err(&e), "state {k}");
                for i in 0..single.model().n_barrier() {
                    assert!(batch.mm(k, i).is_none() && batch.affine(k, i).is_none());
                }
            }
            Ok(()) => {
                ok += 1;
                assert_eq!(batch.status(k), Ok(()), "state {k}");
                for i in 0..single.model().n_barrier() {
                    match single.method(i) {
                        rcbf::BarrierMethod::MixedMonotone => {
                            let (r, b) = (single.mm_row(i), batch.mm(k, i).expect("an MM row"));
                            assert!(
                                same_slice(&r.g_lo, b.g_lo)
                                    && same_slice(&r.g_hi, b.g_hi)
                                    && same(r.rhs, b.rhs),
                                "state {k}, barrier {i}: {r:?} against {b:?}"
                            );
                            assert!(batch.affine(k, i).is_none());
                        }
                        rcbf::BarrierMethod::Affine => {
                            let (r, b) =
                                (single.affine_row(i), batch.affine(k, i).expect("an L row"));
                            assert!(
                                same_slice(&r.phi, b.phi)
                                    && same_slice(&r.rho, b.rho)
                                    && same_slice(&r.psi, b.psi)
                                    && same_slice(&r.tau, b.tau)
                                    && same(r.sigma, b.sigma),
                                "state {k}, barrier {i}: {r:?} against {b:?}"
                            );
                            assert!(batch.mm(k, i).is_none());
                        }
                    }
                }
            }
        }
    }
    ok
}

/// Every field array of two row batches, bit for bit, and their statuses.
fn same_rows(a: &RowBatch, b: &RowBatch) -> bool {
    a.statuses() == b.statuses()
        && [
            (a.g_lo(), b.g_lo()),
            (a.g_hi(), b.g_hi()),
            (a.rhs(), b.rhs()),
            (a.phi(), b.phi()),
            (a.rho(), b.rho()),
            (a.psi(), b.psi()),
            (a.sigma(), b.sigma()),
            (a.tau(), b.tau()),
        ]
        .iter()
        .all(|(x, y)| same_slice(x, y))
}

fn rows_case<M: Model + Clone + Send>(model: M, states: &[f64]) {
    let mut c = RobustController::new(model.clone()).unwrap();
    let mut batch = RowBatch::new();
    batch.evaluate(&mut c, states).unwrap();
    let mut single = RobustController::new(model.clone()).unwrap();
    let ok = rows_match_single(&batch, &mut single, states);
    assert!(ok > 0, "{}: no state assembled", model.name());
    // Reused buffers: a second evaluation on a shorter batch, then the whole one again.
    let n = model.n_state();
    batch.evaluate(&mut c, &states[..5 * n]).unwrap();
    rows_match_single(&batch, &mut single, &states[..5 * n]);
    batch.evaluate(&mut c, states).unwrap();
    rows_match_single(&batch, &mut single, states);
    // Threads: the same arrays, whatever the number of controllers.
    for threads in [1, 2, 3] {
        let mut workers: Vec<_> = (0..threads)
            .map(|_| RobustController::new(model.clone()).unwrap())
            .collect();
        let mut par = RowBatch::new();
        par.evaluate_parallel(&mut workers, states).unwrap();
        assert!(
            same_rows(&batch, &par),
            "{}: {threads} threads",
            model.name()
        );
    }
    // The filter forms the same barrier rows (without the CLF row).
    let mut f = SafetyFilter::new(model.clone()).unwrap();
    let mut fb = RowBatch::new();
    fb.evaluate(&mut f, states).unwrap();
    let nb = model.n_barrier();
    for k in 0..batch.len() {
        if batch.status(k).is_ok() {
            for i in 0..nb {
                assert_eq!(batch.mm(k, i), fb.mm(k, i));
                assert_eq!(batch.affine(k, i), fb.affine(k, i));
            }
        }
    }
}

#[test]
fn rows_equal_single_calls_bit_for_bit() {
    rows_case(AccKnownMass::default(), &acc_states());
    rows_case(AccKnownMassAffine::default(), &acc_states());
    rows_case(Shoulder::default(), &shoulder_states());
    rows_case(ShoulderAffine::default(), &shoulder_states());
}

/// The batch's answers against single calls on one controller, each after `forget_warm_start`: status, u
/// and δ bit for bit; errors equal. Returns the number of solved and fallback states.
fn steps_match_single<M: Model>(
    batch: &StepBatch,
    single: &mut RobustController<M>,
    states: &[f64],
    reference: &[f64],
) -> (usize, usize) {
    let (n, m) = (single.model().n_state(), single.model().n_input());
    let mut u = vec![0.0; m];
    let (mut solved, mut fallback) = (0, 0);
    for (k, x) in states.chunks(n).enumerate() {
        single.forget_warm_start();
        match single.control(x, reference, &mut u) {
            Err(e) => assert_eq!(batch.status(k), Err(&e), "state {k}"),
            Ok(st) => {
                match st {
                    ControlStatus::Solved => solved += 1,
                    ControlStatus::Fallback { .. } => fallback += 1,
                }
                match (st, batch.status(k)) {
                    (ControlStatus::Solved, Ok(ControlStatus::Solved)) => {}
                    (
                        ControlStatus::Fallback { worst_margin: a },
                        Ok(ControlStatus::Fallback { worst_margin: b }),
                    ) => assert!(same(a, b), "state {k}"),
                    (a, b) => panic!("state {k}: {a:?} against {b:?}"),
                }
                assert!(
                    same_slice(&u, batch.u(k)),
                    "state {k}: {u:?} against {:?}",
                    batch.u(k)
                );
                assert!(same(single.delta(), batch.deltas()[k]), "state {k}");
            }
        }
    }
    (solved, fallback)
}

fn same_steps(a: &StepBatch, b: &StepBatch) -> bool {
    a.statuses().len() == b.statuses().len()
        && a.statuses()
            .iter()
            .zip(b.statuses())
            .all(|(x, y)| match (x, y) {
                (
                    Ok(ControlStatus::Fallback { worst_margin: p }),
                    Ok(ControlStatus::Fallback { worst_margin: q }),
                ) => same(*p, *q),
                _ => x == y,
            })
        && same_slice(a.inputs(), b.inputs())
        && same_slice(a.deltas(), b.deltas())
}

fn acc_controller<M: Model>(
    model: M,
    solver: QpSolver,
    weight: Option<f64>,
) -> RobustController<M> {
    let mut c = RobustController::new(model).unwrap();
    c.set_cost(Cost::Constant(vec![2.0 / (1650.0f64 * 1650.0)]))
        .unwrap();
    if let Some(p) = weight {
        c.set_clf_weight(p).unwrap();
    }
    c.set_solver(solver).unwrap();
    c
}

fn steps_case<M: Model + Send>(
    make: impl Fn() -> RobustController<M>,
    states: &[f64],
    reference: &[f64],
) {
    let mut c = make();
    let mut batch = StepBatch::new();
    batch.run(&mut c, states, reference).unwrap();
    let mut single = make();
    let (solved, _) = steps_match_single(&batch, &mut single, states, reference);
    assert!(solved > 0, "{}: nothing solved", c.model().name());
    for threads in [1, 2, 3] {
        let mut workers: Vec<_> = (0..threads).map(|_| make()).collect();
        let mut par = StepBatch::new();
        par.run_parallel(&mut workers, states, reference).unwrap();
        assert!(
            same_steps(&batch, &par),
            "{}: {threads} threads",
            c.model().name()
        );
    }
    // A second run on the same controller (warm from the first) gives the same answers.
    batch.run(&mut c, states, reference).unwrap();
    steps_match_single(&batch, &mut make(), states, reference);
}

#[test]
fn steps_equal_single_calls_bit_for_bit() {
    let xs = acc_states();
    for solver in [QpSolver::Dense, QpSolver::Clarabel] {
        // The CLF weight set by hand, and the default one (scaled at the batch's first state, as the first
        // step of a single controller scales it).
        for weight in [Some(2e-2), None] {
            steps_case(
                || acc_controller(AccKnownMass::default(), solver, weight),
                &xs,
                &[0.0],
            );
            steps_case(
                || acc_controller(AccKnownMassAffine::default(), solver, weight),
                &xs,
                &[0.0],
            );
        }
    }
    let sh = shoulder_states();
    for solver in [QpSolver::Dense, QpSolver::Clarabel] {
        steps_case(
            || {
                let mut c = RobustController::new(Shoulder::default()).unwrap();
                c.set_solver(solver).unwrap();
                c
            },
            &sh,
            &[0.0; 3],
        );
        steps_case(
            || {
                let mut c = RobustController::new(ShoulderAffine::default()).unwrap();
                c.set_solver(solver).unwrap();
                c
            },
            &sh,
            &[0.0; 3],
        );
    }
}

#[test]
fn the_filter_batch_takes_a_nominal_input_per_state() {
    let xs = acc_states();
    let n_states = xs.len() / 2;
    let nominal: Vec<f64> = (0..n_states).map(|k| -3000.0 + 50.0 * k as f64).collect();
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut batch = StepBatch::new();
    batch.run(&mut f, &xs, &nominal).unwrap();
    let mut single = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut u = [0.0];
    let mut changed = 0;
    for k in 0..n_states {
        single.forget_warm_start();
        let st = single.filter(&xs[2 * k..2 * k + 2], &nominal[k..k + 1], &mut u);
        assert_eq!(batch.status(k), st.as_ref().copied(), "state {k}");
        if st.is_ok() {
            assert!(same(u[0], batch.u(k)[0]), "state {k}");
            changed += usize::from(u[0] != nominal[k]);
        }
    }
    assert!(changed > 0, "the filter never changed the nominal input");
    let mut workers = [
        SafetyFilter::new(AccKnownMass::default()).unwrap(),
        SafetyFilter::new(AccKnownMass::default()).unwrap(),
    ];
    let mut par = StepBatch::new();
    par.run_parallel(&mut workers, &xs, &nominal).unwrap();
    assert!(same_steps(&batch, &par));
}

#[test]
fn a_failing_state_is_reported_and_the_others_are_evaluated() {
    // A NaN and an infinite state among good ones (the ACC), and states outside the domain of sqrt.
    let xs = [
        14.0,
        8.0,
        f64::NAN,
        10.0,
        20.0,
        60.0,
        12.0,
        f64::INFINITY,
        11.0,
        9.0,
    ];
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut rows = RowBatch::new();
    rows.evaluate(&mut f, &xs).unwrap();
    let mut single = SafetyFilter::new(AccKnownMass::default()).unwrap();
    for k in 0..5 {
        let expect = single.assemble(&xs[2 * k..2 * k + 2]).map(|_| ());
        assert_eq!(rows.status(k), expect.as_ref().copied(), "state {k}");
        assert_eq!(rows.status(k).is_err(), k == 1 || k == 3, "state {k}");
        if let Ok(r) = single.assemble(&xs[2 * k..2 * k + 2]) {
            let b = rows.mm(k, 0).unwrap();
            assert!(same_slice(&r[0].g_lo, b.g_lo) && same(r[0].rhs, b.rhs));
        }
    }
    assert!(matches!(rows.status(1), Err(FilterError::NonFinite { .. })));
    // A failed state's numbers are NaN, not another state's.
    assert!(rows.rhs()[1].is_nan() && rows.g_lo()[1].is_nan() && rows.rhs()[3].is_nan());
    assert!(rows.rhs()[2].is_finite());
    let mut steps = StepBatch::new();
    steps.run(&mut f, &xs, &[1000.0]).unwrap();
    for k in 0..5 {
        let mut u = [0.0];
        single.forget_warm_start();
        let st = single.filter(&xs[2 * k..2 * k + 2], &[1000.0], &mut u);
        assert_eq!(steps.status(k), st.as_ref().copied(), "state {k}");
        assert_eq!(steps.u(k)[0].is_nan(), st.is_err());
    }

    let xs = [0.25, -1.0, 0.5, -0.01, 0.75];
    let mut s = SafetyFilter::new(SqrtOfState::default()).unwrap();
    rows.evaluate(&mut s, &xs).unwrap();
    steps.run(&mut s, &xs, &[0.0]).unwrap();
    let mut single = SafetyFilter::new(SqrtOfState::default()).unwrap();
    for (k, x) in xs.iter().enumerate() {
        let e = single.assemble(&[*x]).err();
        assert_eq!(e.is_some(), *x < 0.0, "state {k}");
        assert_eq!(rows.status(k).err(), e.as_ref());
        assert_eq!(steps.status(k).err(), e.as_ref());
        if let Some(e) = e {
            assert!(e.to_string().contains("undefined at this state"), "{e}");
        }
    }
    // Two threads: the same statuses.
    let mut workers = [
        SafetyFilter::new(SqrtOfState::default()).unwrap(),
        SafetyFilter::new(SqrtOfState::default()).unwrap(),
    ];
    let mut par = RowBatch::new();
    par.evaluate_parallel(&mut workers, &xs).unwrap();
    assert!(same_rows(&rows, &par));

    // An infeasible state with `Fallback::Fail` is that state's error; the fallback is that state's status.
    let xs = [14.0, 8.0, 30.0, 1.0, 14.0, 40.0];
    let mut fail = SafetyFilter::with_fallback(AccKnownMass::default(), Fallback::Fail).unwrap();
    steps.run(&mut fail, &xs, &[0.0]).unwrap();
    assert!(steps.status(0).is_ok() && steps.status(2).is_ok());
    assert!(
        matches!(steps.status(1), Err(FilterError::Infeasible { .. })),
        "{:?}",
        steps.status(1)
    );
    let mut fb = SafetyFilter::new(AccKnownMass::default()).unwrap();
    steps.run(&mut fb, &xs, &[0.0]).unwrap();
    assert!(matches!(
        steps.status(1),
        Ok(ControlStatus::Fallback { .. })
    ));
}

#[test]
fn errors_of_the_whole_batch() {
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut rows = RowBatch::new();
    assert!(matches!(
        rows.evaluate(&mut f, &[1.0, 2.0, 3.0]),
        Err(BatchError::Dimension(_))
    ));
    let mut steps = StepBatch::new();
    assert!(matches!(
        steps.run(&mut f, &[1.0, 2.0, 3.0, 4.0], &[0.0, 0.0, 0.0]),
        Err(BatchError::Dimension(_))
    ));
    let mut none: [SafetyFilter<AccKnownMass>; 0] = [];
    assert_eq!(
        rows.evaluate_parallel(&mut none, &[1.0, 2.0]),
        Err(BatchError::NoWorkers)
    );
    // Controllers that differ in their sets: refused before any state is evaluated.
    let mut other = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut b = AccKnownMass::default().default_param_box().to_vec();
    b[0] = Interval::new(0.1, 0.15);
    other.set_param_box(&b).unwrap();
    let mut workers = [SafetyFilter::new(AccKnownMass::default()).unwrap(), other];
    assert!(matches!(
        steps.run_parallel(&mut workers, &[14.0, 8.0], &[0.0]),
        Err(BatchError::WorkersDiffer { worker: 1, .. })
    ));
    // Empty batches are fine.
    rows.evaluate(&mut f, &[]).unwrap();
    assert!(rows.is_empty());
    steps.run(&mut f, &[], &[0.0]).unwrap();
    assert!(steps.is_empty());
}

#[test]
fn the_rows_over_a_sample_period_are_those_of_single_calls() {
    // With a sample period the rows are formed over the states of the period (for the whole input box in
    // `assemble`, for the box the step narrows to in `control`): the batch passes that through unchanged.
    let xs = acc_states();
    let make = || {
        let mut c = acc_controller(AccKnownMass::default(), QpSolver::Dense, Some(2e-2));
        c.set_sample_period(Some(0.01)).unwrap();
        c
    };
    let mut c = make();
    let mut rows = RowBatch::new();
    rows.evaluate(&mut c, &xs).unwrap();
    assert!(rows_match_single(&rows, &mut make(), &xs) > 0);
    steps_case(make, &xs, &[0.0]);
    let make_l = || {
        let mut c = acc_controller(AccKnownMassAffine::default(), QpSolver::Dense, Some(2e-2));
        c.set_sample_period(Some(0.1)).unwrap();
        c
    };
    let mut c = make_l();
    rows.evaluate(&mut c, &xs).unwrap();
    assert!(rows_match_single(&rows, &mut make_l(), &xs) > 0);
    steps_case(make_l, &xs, &[0.0]);
}
