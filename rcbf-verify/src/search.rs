//! The branch and bound: [`verify`], the evaluation of one cell (band tests, proofs, joint proof,
//! counterexamples) and the levels of cells evaluated in parallel.
//!
//! **Determinism.** A cell's classification depends only on the cell (its endpoints fix its sample points),
//! the model and the configuration. The cells of one depth are evaluated in parallel in fixed chunks, and the
//! results are collected in the order of the cells (rayon's indexed collect), so the leaves, their classes and
//! the counterexamples are the same for every thread count; the worst counterexamples are chosen by a total
//! order (margin, then the state's coordinates). The cell budget cuts in that same order. Only a time limit,
//! when it is reached, makes the result depend on the machine.

use std::time::{Duration, Instant};

use rayon::prelude::*;
use rcbf_runtime::{BarrierMethod, Model};

use crate::cell::{JointStatus, Leaf, Status};
use crate::config::Progress;
use crate::config::{Config, Setup};
use crate::error::VerifyError;
use crate::prove::{input_corners, joint_candidate, prove_with, CellRow};
use crate::refute::{joint_margin, point_in_band, worst_parameter, PointMargin, PointRow};
use crate::report::{BarrierReport, Counterexample, JointReport, Report, Stop};
use crate::workspace::Workspace;

/// Cells per parallel chunk: the progress callback, the time limit and the cell budget are looked at between
/// chunks.
const CHUNK: usize = 2048;

/// A counterexample as found, before its worst parameter is computed (only for those reported).
#[derive(Clone, Debug)]
struct Found {
    /// The barrier, or `None` for a joint counterexample.
    barrier: Option<usize>,
    barriers: Vec<usize>,
    x: Vec<f64>,
    margin: f64,
    u: Vec<f64>,
    depth: u32,
}

/// The evaluation of one cell.
struct Outcome {
    leaf: Leaf,
    /// The coordinate to bisect, when the cell is split.
    split: Option<usize>,
    found: Vec<Found>,
}

/// The band test: barrier `i` is excluded from `cell` when the enclosure of $h$ over it and $\Theta$ lies
/// above ε (band only) or below 0.
fn excluded<M: Model + ?Sized>(model: &M, setup: &Setup, i: usize, leaf: &Leaf) -> bool {
    let h = model.barrier_box(i, &leaf.cell, &setup.theta);
    (!setup.safe_set && h.lo > setup.eps[i]) || h.hi < 0.0
}

/// Applies the band tests to `leaf`; returns the barriers whose band meets it.
fn band_tests<M: Model + ?Sized>(model: &M, setup: &Setup, leaf: &mut Leaf) -> Vec<usize> {
    for i in 0..setup.nb {
        if leaf.status[i] != Status::Excluded && excluded(model, setup, i, leaf) {
            leaf.status[i] = Status::Excluded;
            leaf.certificate[i] = None;
        }
    }
    let band: Vec<usize> = (0..setup.nb)
        .filter(|&i| leaf.status[i] != Status::Excluded)
        .collect();
    if band.len() < 2 {
        leaf.joint = JointStatus::NotApplicable;
        leaf.joint_certificate = None;
    }
    band
}

/// Whether `u` meets every row of `rows` rigorously on the cell.
fn meets_all(rows: &[&CellRow], setup: &Setup, u: &[f64]) -> bool {
    rows.iter().all(|r| r.lower(setup, u) >= 0.0)
}

/// Marks the joint property (and with it every band's barrier) proven by `u`.
fn joint_proven(leaf: &mut Leaf, band: &[usize], u: &[f64]) {
    leaf.joint = JointStatus::Proven;
    leaf.joint_certificate = Some(u.to_vec());
    for &i in band {
        if leaf.status[i] != Status::Proven {
            leaf.status[i] = Status::Proven;
            leaf.certificate[i] = Some(u.to_vec());
        }
    }
}

/// Evaluates one cell: band tests, the proof of every open barrier, the joint proof, then counterexamples at
/// the centre and the sample points; decides whether to split it.
fn evaluate<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    ws: &mut Workspace,
    mut leaf: Leaf,
) -> Outcome {
    leaf.evaluated = true;
    let band = band_tests(model, setup, &mut leaf);
    let mut rows: Vec<Option<Option<CellRow>>> = vec![None; setup.nb];
    let row = |i: usize, rows: &mut Vec<Option<Option<CellRow>>>| {
        if rows[i].is_none() {
            rows[i] = Some(CellRow::compute(model, setup, i, &leaf.cell));
        }
    };
    // Proofs per barrier.
    let corners = input_corners(setup);
    for &i in &band {
        if leaf.status[i] == Status::Proven {
            continue;
        }
        row(i, &mut rows);
        if let Some(Some(r)) = &rows[i] {
            let mut cands = vec![r.best_u(setup)];
            if matches!(r, CellRow::Affine { .. }) {
                cands.extend(corners.iter().cloned());
            }
            if let Some(u) = prove_with(r, setup, &cands) {
                leaf.status[i] = Status::Proven;
                leaf.certificate[i] = Some(u);
            }
        }
    }
    // The joint proof: the inputs that proved single barriers, then the max-margin LP's. Not tried while an MM
    // barrier of the band is unproven: its best input on the cell is exact for its bound, so no joint input
    // can meet that bound either.
    let mm_open = band.iter().any(|&i| {
        leaf.status[i] != Status::Proven && setup.methods[i] == BarrierMethod::MixedMonotone
    });
    let joint_needed = band.len() >= 2 && leaf.joint != JointStatus::Proven && !mm_open;
    let mut joint_rows_ok = false;
    if joint_needed {
        for &i in &band {
            row(i, &mut rows);
        }
        let rs: Vec<&CellRow> = band
            .iter()
            .filter_map(|&i| rows[i].as_ref().and_then(|r| r.as_ref()))
            .collect();
        joint_rows_ok = rs.len() == band.len();
        if joint_rows_ok {
            let mut cands: Vec<Vec<f64>> = band
                .iter()
                .filter_map(|&i| leaf.certificate[i].clone())
                .collect();
            if !cands.iter().any(|u| meets_all(&rs, setup, u)) {
                cands.clear();
                cands.extend(joint_candidate(ws, setup, &rs));
            }
            if let Some(u) = cands.iter().find(|u| meets_all(&rs, setup, u)) {
                let u = u.clone();
                joint_proven(&mut leaf, &band, &u);
            }
        }
    }
    let mut found = Vec::new();
    let open = |leaf: &Leaf| {
        band.iter().any(|&i| leaf.status[i] == Status::Undecided)
            || (band.len() >= 2 && leaf.joint == JointStatus::Undecided)
    };
    // Counterexamples at the centre and the sample points.
    for j in 0..=setup.samples {
        if !open(&leaf) {
            break;
        }
        let x = leaf.sample(j);
        let mut point: Vec<Option<(PointRow, PointMargin)>> = vec![None; setup.nb];
        let mut in_band = vec![false; setup.nb];
        for &i in &band {
            in_band[i] = point_in_band(model, setup, i, &x);
            if in_band[i] {
                if let Some(r) = PointRow::at(model, setup, i, &x) {
                    let pm = r.margin(ws, setup);
                    point[i] = Some((r, pm));
                }
            }
        }
        for &i in &band {
            let Some((_, pm)) = &point[i] else { continue };
            match leaf.status[i] {
                Status::Undecided if pm.refuted => {
                    leaf.status[i] = Status::Refuted;
                    found.push(Found {
                        barrier: Some(i),
                        barriers: vec![i],
                        x: x.clone(),
                        margin: pm.margin,
                        u: pm.u.clone(),
                        depth: leaf.depth,
                    });
                }
                Status::Undecided if j == 0 => {
                    // The point optimum at the centre as a candidate for the cell (an L row's best input
                    // need not be its MM relaxation's).
                    if let Some(Some(r)) = &rows[i] {
                        if r.lower(setup, &pm.u) >= 0.0 {
                            leaf.status[i] = Status::Proven;
                            leaf.certificate[i] = Some(pm.u.clone());
                        }
                    }
                }
                _ => {}
            }
        }
        if band.len() >= 2 && leaf.joint == JointStatus::Undecided {
            let at: Vec<usize> = band
                .iter()
                .copied()
                .filter(|&i| point[i].is_some())
                .collect();
            let alone_fails = at
                .iter()
                .any(|&i| point[i].as_ref().is_some_and(|(_, pm)| pm.refuted));
            if at.len() >= 2 && alone_fails {
                // One of the rows cannot be met even alone: no input meets them all (no LP needed; the
                // counterexample is that barrier's).
                leaf.joint = JointStatus::Refuted;
            } else if at.len() >= 2 {
                let prs: Vec<&PointRow> = at
                    .iter()
                    .filter_map(|&i| point[i].as_ref().map(|(r, _)| r))
                    .collect();
                if let Some(jm) = joint_margin(ws, setup, &prs) {
                    if jm.refuted {
                        // Every row alone can be met here (`alone_fails` is false): a joint counterexample.
                        leaf.joint = JointStatus::Refuted;
                        found.push(Found {
                            barrier: None,
                            barriers: at.clone(),
                            x: x.clone(),
                            margin: jm.margin,
                            u: jm.u.clone(),
                            depth: leaf.depth,
                        });
                    } else if j == 0 && joint_rows_ok {
                        let rs: Vec<&CellRow> = band
                            .iter()
                            .filter_map(|&i| rows[i].as_ref().and_then(|r| r.as_ref()))
                            .collect();
                        if meets_all(&rs, setup, &jm.u) {
                            joint_proven(&mut leaf, &band, &jm.u);
                        }
                    }
                }
            }
        }
    }
    let done = band.iter().all(|&i| leaf.status[i] == Status::Proven)
        && (band.len() < 2 || leaf.joint == JointStatus::Proven);
    let split = if done || leaf.depth >= setup.max_depth {
        None
    } else {
        let joint_open = band.len() >= 2 && leaf.joint != JointStatus::Proven;
        let wanted: Vec<bool> = (0..setup.nb)
            .map(|i| {
                leaf.status[i] != Status::Excluded
                    && (leaf.status[i] != Status::Proven || joint_open)
            })
            .collect();
        leaf.split_coordinate(setup, &wanted)
    };
    Outcome { leaf, split, found }
}

/// The `k` best counterexamples, by a total order: margin, then the state, then the depth.
#[derive(Debug, Default)]
struct Best {
    k: usize,
    count: u64,
    list: Vec<Found>,
}

impl Best {
    fn new(k: usize) -> Best {
        Best {
            k,
            count: 0,
            list: Vec::new(),
        }
    }

    fn push(&mut self, f: Found) {
        self.count += 1;
        if self.k == 0 {
            return;
        }
        self.list.push(f);
        if self.list.len() >= 2 * self.k + 16 {
            self.trim();
        }
    }

    fn trim(&mut self) {
        self.list.sort_by(|a, b| {
            a.margin
                .total_cmp(&b.margin)
                .then_with(|| {
                    a.x.iter()
                        .zip(&b.x)
                        .map(|(p, q)| p.total_cmp(q))
                        .find(|o| o.is_ne())
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
                .then(a.depth.cmp(&b.depth))
        });
        self.list.truncate(self.k);
    }
}

/// The counterexample with its worst parameter.
fn finish<M: Model + ?Sized>(model: &M, setup: &Setup, f: Found) -> Counterexample {
    let (worst_barrier, worst_theta, worst_theta_dot, worst_value) =
        worst_parameter(model, setup, &f.barriers, &f.x, &f.u);
    Counterexample {
        x: f.x,
        barriers: f.barriers,
        margin: f.margin,
        u: f.u,
        worst_barrier,
        worst_theta,
        worst_theta_dot,
        worst_value,
        depth: f.depth,
    }
}

/// Verifies `model` over the configured region: per barrier on its band (or safe set), and jointly where
/// bands meet. See the crate documentation for the method and for what a proof implies.
///
/// Errors only for a configuration that cannot be run ([`VerifyError`]); whatever happens on a cell
/// (undefined or unbounded enclosures, a failing LP) leaves that cell unproven.
pub fn verify<M: Model + Sync + ?Sized>(
    model: &M,
    config: &Config<'_>,
) -> Result<Report, VerifyError> {
    let setup = config.resolve(model)?;
    let threads = config.threads.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| VerifyError::ThreadPool {
            threads,
            reason: e.to_string(),
        })?;
    let progress = config.progress.as_deref();
    let start = Instant::now();
    let mut report = pool.install(|| run(model, &setup, progress, start));
    report.threads = pool.current_num_threads();
    report.elapsed = start.elapsed();
    Ok(report)
}

fn run<M: Model + Sync + ?Sized>(
    model: &M,
    setup: &Setup,
    progress: Option<&(dyn Fn(&Progress) + Sync + '_)>,
    start: Instant,
) -> Report {
    // `parents[k]` is the cell that was split into `level[2 k]` and `level[2 k + 1]` (the halves of a cell are
    // always adjacent), kept with its classification in case the search stops before its halves are decided.
    let mut level = vec![Leaf::root(setup)];
    let mut parents: Vec<Leaf> = Vec::new();
    let mut leaves = Vec::new();
    let mut best: Vec<Best> = (0..setup.nb).map(|_| Best::new(setup.worst)).collect();
    let mut joint_best = Best::new(setup.worst);
    let mut evaluated = 0u64;
    let mut stopped = None;
    let mut depth = 0u32;
    while !level.is_empty() {
        let level_len = level.len();
        let mut outcomes: Vec<Outcome> = Vec::with_capacity(level_len);
        let found_before = best.iter().map(|b| b.count).sum::<u64>() + joint_best.count;
        let mut found_here = 0u64;
        let mut cells = level.into_iter();
        while outcomes.len() < level_len {
            let time_up = setup.time_limit.is_some_and(|t| start.elapsed() >= t);
            let left = setup.max_cells.saturating_sub(evaluated);
            if time_up || left == 0 {
                stopped = Some(if time_up {
                    Stop::TimeLimit
                } else {
                    Stop::CellLimit
                });
                break;
            }
            // An even number of cells (unless the level is the root), so that the two halves of a cell are
            // evaluated both or neither: the budget may be exceeded by one cell.
            let mut take = CHUNK.min(left.min(usize::MAX as u64) as usize);
            take += take % 2;
            let chunk: Vec<Leaf> = cells.by_ref().take(take).collect();
            evaluated += chunk.len() as u64;
            let done: Vec<Outcome> = chunk
                .into_par_iter()
                .map_init(Workspace::default, |ws, leaf| {
                    evaluate(model, setup, ws, leaf)
                })
                .collect();
            found_here += done.iter().map(|o| o.found.len() as u64).sum::<u64>();
            outcomes.extend(done);
            if let Some(cb) = progress {
                cb(&Progress {
                    depth,
                    max_depth: setup.max_depth,
                    cells_evaluated: evaluated,
                    max_cells: setup.max_cells,
                    level_done: outcomes.len(),
                    level_len,
                    counterexamples: found_before + found_here,
                    elapsed: start.elapsed(),
                });
            }
        }
        let evaluated_here = outcomes.len();
        let mut next = Vec::new();
        let mut next_parents = Vec::new();
        for mut o in outcomes {
            for f in o.found.drain(..) {
                match f.barrier {
                    Some(i) => best[i].push(f),
                    None => joint_best.push(f),
                }
            }
            match o.split {
                // When the search stops, a cell evaluated at this depth is a leaf even if it was to be split.
                Some(k) if stopped.is_none() => {
                    next.extend(o.leaf.halves(k));
                    next_parents.push(o.leaf);
                }
                _ => leaves.push(o.leaf),
            }
        }
        if stopped.is_some() {
            // The cells not evaluated are replaced by the cells they were split from (decided as far as they
            // got: a refuted parent stays refuted); the root, if it was not evaluated, stays as it is.
            if parents.is_empty() {
                leaves.extend(cells.map(|mut leaf| {
                    band_tests(model, setup, &mut leaf);
                    leaf
                }));
            } else {
                leaves.extend(parents.drain(evaluated_here / 2..));
            }
            break;
        }
        level = next;
        parents = next_parents;
        depth += 1;
    }
    let finish_all = |mut b: Best| {
        b.trim();
        let worst: Vec<Counterexample> = b
            .list
            .into_iter()
            .map(|f| finish(model, setup, f))
            .collect();
        (b.count, worst)
    };
    let barriers = best
        .into_iter()
        .enumerate()
        .map(|(i, b)| {
            let (counterexamples, worst) = finish_all(b);
            BarrierReport {
                name: model.barrier_names()[i].to_string(),
                method: setup.methods[i],
                eps: setup.eps[i],
                fractions: Default::default(),
                counterexamples,
                worst,
            }
        })
        .collect();
    let joint = (setup.nb >= 2).then(|| {
        let (counterexamples, worst) = finish_all(joint_best);
        JointReport {
            fractions: Default::default(),
            counterexamples,
            worst,
        }
    });
    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut report = Report {
        model: model.name().to_string(),
        states: names(model.state_names()),
        inputs: names(model.input_names()),
        params: names(model.param_names()),
        region: setup.region.clone(),
        theta: setup.theta.clone(),
        theta_dot: setup.theta_dot.clone(),
        input: setup.input.clone(),
        safe_set: setup.safe_set,
        max_depth: setup.max_depth,
        barriers,
        joint,
        deepest: leaves.iter().map(|l| l.depth).max().unwrap_or(0),
        leaves,
        cells_evaluated: evaluated,
        elapsed: Duration::ZERO,
        threads: 0,
        stopped,
    };
    report.tally();
    report
}
