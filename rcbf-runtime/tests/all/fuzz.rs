//! Fuzz targets for the QP layer, written as proptest properties over arbitrary sizes and data (NaN, ±inf,
//! huge and tiny values, matrices that are not positive definite, inverted intervals, wrong lengths).
//!
//! 1. [`DenseQp`]: any capacity, size and data give an error or a status, never a panic; an `Optimal` answer
//!    is finite with non-negative multipliers and small KKT residuals ([`DenseQp::kkt_residual`]) relative to
//!    the data's scale (norm-wise: primal 1e-8, stationarity and complementarity 1e-6); an `Infeasible` one
//!    names a non-empty subset of the rows.
//! 2. [`Polytope::new`] / [`Polytope::from_box`]: never a panic, a finite bounding box; for moderate data
//!    (see [`moderate`]) `Ok` only for a nonempty bounded set: it has a vertex, every vertex satisfies the rows
//!    and lies in the bounding box, and the bounding box is not larger than the vertices' box (an unbounded set
//!    passed off as bounded would show there); [`Polytope::min_linear`] agrees with the vertices;
//!    [`robust_l_value`] agrees with [`l_margin`].
//! 3. [`RobustQp`] with [`QpSolver::Dense`], [`QpSolver::Clarabel`] and [`QpSolver::Auto`], `solve` and
//!    `solve_max_margin`, two steps per QP (warm start), half of the cases with wild data (NaN, inf, huge,
//!    inverted `g_lo > g_hi`, wrong lengths and counts), half with moderate data, and half of the steps with
//!    rows that hold at a point of the input set. For all data: an error, or an `Ok` whose `u` lies in the
//!    input set and satisfies every row within the documented tolerance ([`VERIFY_TOL`] times the row's scale,
//!    doubled for the independent recomputation), the margins recomputed here from the row data (MM rows by
//!    the minimum over the box of `L_g h`, L rows over the vertices of `Theta x Theta_d`, [`l_margin`] /
//!    [`l_clf_max`]), with `delta >= 0`; a max-margin answer lies in the input set and reports the margins it
//!    achieves; an infeasible step names rows that exist. For moderate data and a well-conditioned `H` also:
//!    a max-margin `t > 0` means every barrier row holds, and after an `Infeasible` solve the max-margin `t`
//!    is not positive.
//!
//! Where the library is known to break a property, the property skips exactly that case with a
//! `KNOWN FAILURE` comment naming a `known_bug_*` test at the end of this file (ignored while the bug is
//! open, and failing; run the open ones with `cargo test -p rcbf-runtime --test all fuzz:: -- --ignored`). None is
//! open: every bug the targets found is fixed and pinned by a `regression_*` test.
//!
//! Number of cases per property: `PROPTEST_CASES` (defaults in the code, a few seconds in all in the dev
//! profile). Long run:
//!
//! ```sh
//! PROPTEST_CASES=1000000 cargo test --release -p rcbf-runtime --test all fuzz::
//! ```
//!
//! Failures are not persisted (`failure_persistence: None`); a failing case found by a long run is minimised by
//! proptest, printed, and belongs in a regression test below.

// The reference computations index several parallel slices (data, scales, rows) by the same input index, as in
// the library.
#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use proptest::test_runner::Config;
use rcbf_runtime::qp::VERIFY_TOL;
use rcbf_runtime::{
    l_clf_max, l_margin, robust_l_value, AffineClfRow, AffineRow, DenseQp, DenseStatus, InputSet,
    Interval, Polytope, PolytopeError, QpSolver, RobustQp, RobustQpError, RobustQpLayout,
    RobustRow, RowKind, Rows,
};

fn config(default_cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default_cases);
    let mut c = Config {
        failure_persistence: None,
        // Every case solves QPs: bound the time spent minimising a failure.
        max_shrink_time: 120_000,
        ..Config::with_cases(cases)
    };
    // A fixed seed unless PROPTEST_RNG_SEED is set, so that the suite (and CI) is deterministic; a long run
    // sets its own seed.
    if std::env::var_os("PROPTEST_RNG_SEED").is_none() {
        c.rng_seed = proptest::test_runner::RngSeed::Fixed(0x5EED_F022);
    }
    c
}

// ---------------------------------------------------------------------------------------------------------
// Numbers.

const SPECIAL: [f64; 20] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::EPSILON,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e154,
    -1e154,
    1e-300,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    1e15,
    -1e-15,
];

fn log_mag(e0: i32, e1: i32) -> impl Strategy<Value = f64> {
    (any::<bool>(), e0..e1, 1.0..10.0f64).prop_map(|(neg, e, m)| {
        let v = m * 10f64.powi(e);
        if neg {
            -v
        } else {
            v
        }
    })
}

/// Anything, including non-finite values.
fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => prop::sample::select(&SPECIAL[..]),
        1 => any::<f64>(),
        1 => log_mag(-320, 309),
    ]
}

/// Data entries: mostly moderate, some wide, a few wild.
fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => -10.0..10.0f64,
        3 => (-3i32..4).prop_map(f64::from),
        2 => log_mag(-12, 12),
        1 => wild_f64(),
    ]
}

/// A vector of `n` entries, sometimes of another length.
fn vec_n(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop_oneof![
        200 => prop::collection::vec(num(), n),
        1 => prop::collection::vec(num(), 0..n + 3),
    ]
}

/// Data of the robust QP: moderate values only (the regime where numerical quality is asserted), or
/// (`wild`) the full mix of [`num`].
fn num_in(wild: bool) -> BoxedStrategy<f64> {
    if wild {
        num().boxed()
    } else {
        prop_oneof![
            12 => -10.0..10.0f64,
            3 => (-3i32..4).prop_map(f64::from),
            2 => log_mag(-6, 6),
        ]
        .boxed()
    }
}

fn vec_in(n: usize, wild: bool) -> BoxedStrategy<Vec<f64>> {
    if wild {
        vec_n(n).boxed()
    } else {
        prop::collection::vec(num_in(false), n).boxed()
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Whether every value is 0 or of magnitude in [1e-6, 1e6]: the data for which the numerical-quality
/// properties (as opposed to the hard guarantees) are asserted.
fn moderate<'a>(v: impl IntoIterator<Item = &'a f64>) -> bool {
    v.into_iter()
        .all(|x| *x == 0.0 || (1e-6..=1e6).contains(&x.abs()))
}

fn moderate_poly(p: &Polytope) -> bool {
    moderate(p.a()) && moderate(p.b())
}

/// The smallest Cholesky pivot of the symmetric part of `h` (`m x m`) relative to its largest diagonal entry;
/// `None` if `h` is not positive definite or has the wrong length.
fn pivot_ratio(h: &[f64], m: usize) -> Option<f64> {
    if h.len() != m * m || m == 0 {
        return None;
    }
    let dmax = (0..m).fold(0.0f64, |a, i| a.max(h[i * m + i]));
    let mut l = vec![0.0; m * m];
    let mut ratio = f64::INFINITY;
    for j in 0..m {
        let mut d = h[j * m + j];
        for k in 0..j {
            d -= l[j * m + k] * l[j * m + k];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        ratio = ratio.min(d / dmax);
        let d = d.sqrt();
        l[j * m + j] = d;
        for i in j + 1..m {
            let mut v = 0.5 * (h[i * m + j] + h[j * m + i]);
            for k in 0..j {
                v -= l[i * m + k] * l[j * m + k];
            }
            l[i * m + j] = v / d;
        }
    }
    Some(ratio)
}

/// A symmetric matrix `n x n`: positive definite (`B B^T + eps I`, scaled), diagonal, identity, or arbitrary
/// entries (usually not positive definite, possibly not symmetric).
fn matrix(n: usize) -> impl Strategy<Value = Vec<f64>> {
    let pd = (
        prop::collection::vec(-1.0..1.0f64, n * n),
        prop_oneof![1e-12..1e-9f64, 1e-3..1.0f64],
        log_mag(-6, 6),
    )
        .prop_map(move |(b, eps, mag)| {
            let mut g = vec![0.0; n * n];
            for i in 0..n {
                for k in 0..n {
                    let v: f64 = (0..n).map(|l| b[i * n + l] * b[k * n + l]).sum();
                    g[i * n + k] = mag.abs() * (v + if i == k { eps } else { 0.0 });
                }
            }
            g
        });
    let diag = prop::collection::vec(num(), n).prop_map(move |d| {
        let mut g = vec![0.0; n * n];
        for i in 0..n {
            g[i * n + i] = d[i];
        }
        g
    });
    let eye = Just(
        (0..n * n)
            .map(|i| if i % (n + 1) == 0 { 1.0 } else { 0.0 })
            .collect(),
    );
    prop_oneof![
        6 => pd,
        2 => diag,
        1 => eye,
        2 => prop::collection::vec(num(), n * n),
        1 => prop::collection::vec(num(), 0..n * n + 2),
    ]
}

/// A cost matrix for the robust QP: [`matrix`] when `wild`, otherwise a well-conditioned positive definite
/// matrix with moderate entries (`B B^T + eps I`, eps >= 1e-3, scaled by 1e-3..1e3, tiny entries set to 0).
fn matrix_in(n: usize, wild: bool) -> BoxedStrategy<Vec<f64>> {
    if wild {
        return matrix(n).boxed();
    }
    (
        prop::collection::vec(-1.0..1.0f64, n * n),
        1e-3..1.0f64,
        log_mag(-3, 3),
    )
        .prop_map(move |(b, eps, mag)| {
            let mut g = vec![0.0; n * n];
            for i in 0..n {
                for k in 0..n {
                    let v: f64 = (0..n).map(|l| b[i * n + l] * b[k * n + l]).sum();
                    let v = v + if i == k { eps } else { 0.0 };
                    g[i * n + k] = if v.abs() < 1e-5 { 0.0 } else { mag.abs() * v };
                }
            }
            g
        })
        .boxed()
}

// ---------------------------------------------------------------------------------------------------------
// 1. DenseQp.

#[derive(Clone, Debug)]
struct DenseCase {
    cap: (usize, usize),
    g: Vec<f64>,
    c: Vec<f64>,
    steps: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Rows `a` (`rows x n`) and `b`: arbitrary, or satisfied by a point `zf` (a feasible problem), or with a
/// negative combination of the others added (an infeasible one).
fn dense_rows(n: usize, rows: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        prop::collection::vec(num(), rows * n),
        prop::collection::vec(num(), rows),
        prop::collection::vec(-3.0..3.0f64, n),
        prop::collection::vec(0.0..1.0f64, rows),
        0u8..5,
    )
        .prop_map(move |(a, b, zf, lam, mode)| match mode {
            0 | 1 => (a, b),
            2 | 3 => {
                let b = (0..rows)
                    .map(|i| {
                        let v: f64 = (0..n).map(|k| a[i * n + k] * zf[k]).sum();
                        v - lam[i]
                    })
                    .collect();
                (a, b)
            }
            _ => {
                let (mut a, mut b) = (a, b);
                if rows >= 1 {
                    let (mut row, mut rhs) = (vec![0.0; n], 0.0);
                    for i in 0..rows - 1 {
                        for k in 0..n {
                            row[k] -= lam[i] * a[i * n + k];
                        }
                        rhs -= lam[i] * b[i];
                    }
                    a[(rows - 1) * n..].copy_from_slice(&row);
                    b[rows - 1] = rhs + 0.5;
                }
                (a, b)
            }
        })
}

fn dense_case() -> impl Strategy<Value = DenseCase> {
    (1usize..=8, 0usize..=12)
        .prop_flat_map(|(cn, cr)| {
            (
                Just((cn, cr)),
                prop_oneof![10 => 0..=cn, 1 => Just(cn + 1)],
                prop_oneof![10 => 0..=cr, 1 => Just(cr + 1)],
            )
        })
        .prop_flat_map(|(cap, n, rows)| {
            let step = prop_oneof![
                10 => dense_rows(n, rows),
                1 => (prop::collection::vec(num(), 0..12), prop::collection::vec(num(), 0..4)),
            ];
            (
                Just(cap),
                matrix(n),
                prop::collection::vec(num(), n),
                prop::collection::vec(step, 1..4),
            )
        })
        .prop_map(|(cap, g, c, steps)| DenseCase { cap, g, c, steps })
}

/// Checks an `Optimal` answer of `qp` for the data `(g, c, a, b)` (the objective accepted by the solver).
fn check_optimal(
    qp: &DenseQp,
    z0: &[f64],
    g: &[f64],
    c: &[f64],
    a: &[f64],
    b: &[f64],
) -> Result<(), TestCaseError> {
    let n = c.len();
    let z = qp.z();
    let lam = qp.multipliers();
    prop_assert_eq!(z.len(), n);
    prop_assert_eq!(lam.len(), b.len());
    prop_assert!(
        z.iter().chain(lam).all(|v| v.is_finite()),
        "Optimal with z = {z:?}, multipliers {lam:?}"
    );
    prop_assert!(
        lam.iter().all(|l| l.is_finite() && *l >= 0.0),
        "Optimal with multipliers {lam:?}"
    );
    let (stat, prim, comp) = qp.kkt_residual(a, b);
    // Norm-wise scales. The method starts at the unconstrained minimiser z0 and moves from there with
    // rotations, so its rounding errors are relative to max(|z|, |z0|) in every coordinate (e.g. G = 1e-12,
    // c = 1, row z >= 0: z0 = -1e12 and z = 2^-13, one ulp of 1e12, instead of 0; or G = I and the rows
    // 2e12 z0 >= 0, -9 z0 + 3.2 z1 >= 6.7: z0 = -1.1e-16, an ulp of z1, times 2e12).
    let zmax = max_abs(z).max(max_abs(z0));
    let mut s_stat = 0.0f64;
    for i in 0..n {
        // The solver symmetrises from the lower triangle: use the same matrix.
        let mut s = c[i].abs();
        for k in 0..n {
            let gik = if k <= i { g[i * n + k] } else { g[k * n + i] };
            s += gik.abs() * zmax;
        }
        for (r, l) in lam.iter().enumerate() {
            s += (l * a[r * n + i]).abs();
        }
        s_stat = s_stat.max(s);
    }
    let mut s_row = 1.0f64;
    for (r, &br) in b.iter().enumerate() {
        let norm: f64 = (0..n).map(|k| a[r * n + k].abs()).sum();
        s_row = s_row.max(br.abs()).max(norm * zmax);
    }
    let lmax = max_abs(lam);
    // Primal feasibility norm-wise to 1e-8; stationarity and complementarity to 1e-6, since the multipliers
    // of an ill-conditioned active set (rows that are nearly dependent, or with entries from 1 to 1e11) carry
    // errors of the condition number times the rounding.
    let tol = 1e-6;
    // Products with subnormal entries of z carry an absolute error of about |G| (or |a|) times 5e-324.
    let floor = 1e-318 * (max_abs(g) + max_abs(a) * lmax.max(1.0)) * (n as f64 + 1.0);
    // Stationarity and complementarity for moderate data only: with entries from 1 to 1e154 (a row
    // [1e154, 0] with a multiplier 2.8e-152) the multipliers carry relative errors of 1e-6 and more.
    let quality = moderate(g) && moderate(c) && moderate(a) && moderate(b);
    prop_assert!(
        !quality || stat <= tol * s_stat + floor,
        "stationarity {stat:e} (scale {s_stat:e}), z = {z:?}, lambda = {lam:?}"
    );
    prop_assert!(
        prim <= 1e-8 * s_row,
        "primal violation {prim:e} (scale {s_row:e}), z = {z:?}"
    );
    let s_comp = if lmax > 0.0 { lmax * s_row } else { 0.0 };
    prop_assert!(
        !quality || comp <= tol * s_comp + floor,
        "complementarity {comp:e} (scale {:e}), z = {z:?}, lambda = {lam:?}",
        s_comp
    );
    Ok(())
}

fn dense_target(case: &DenseCase) -> Result<(), TestCaseError> {
    let mut qp = DenseQp::new(case.cap.0, case.cap.1);
    prop_assert_eq!(qp.capacity(), case.cap);
    let obj = qp.set_objective(&case.g, &case.c);
    // The unconstrained minimiser (a scale for the tolerances), from a second solver.
    let mut free = DenseQp::new(case.cap.0, 0);
    let z0 = match free
        .set_objective(&case.g, &case.c)
        .and_then(|_| free.solve(&[], &[]))
    {
        Ok(DenseStatus::Optimal) => free
            .z()
            .iter()
            .map(|v| if v.is_finite() { *v } else { 0.0 })
            .collect(),
        _ => vec![0.0; case.c.len()],
    };
    for (a, b) in &case.steps {
        let st = qp.solve(a, b);
        let _ = (qp.iterations(), qp.max_iterations(), qp.active_set());
        if obj.is_err() {
            prop_assert!(st.is_err(), "solve after a failed set_objective: {st:?}");
            continue;
        }
        match st {
            Ok(DenseStatus::Optimal) => check_optimal(&qp, &z0, &case.g, &case.c, a, b)?,
            Ok(DenseStatus::Infeasible) => {
                let conf = qp.conflict();
                prop_assert!(!conf.is_empty(), "Infeasible with an empty conflict");
                prop_assert!(
                    conf.iter().all(|&i| i < b.len()),
                    "conflict {conf:?} names rows beyond {}",
                    b.len()
                );
            }
            Ok(DenseStatus::MaxIterations) | Err(_) => {}
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// 2. Polytopes.

#[derive(Clone, Debug)]
struct PolyCase {
    dim: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
}

/// Rows of small integers (exact unit rows among them: the box path), arbitrary rows, or a box with random
/// positive row scalings plus cuts through a neighbourhood of its centre (bounded and nonempty by
/// construction, taking the LP path).
fn poly_case() -> impl Strategy<Value = PolyCase> {
    prop_oneof![10 => 1usize..=4, 1 => Just(0usize)]
        .prop_flat_map(|dim| {
            let d = dim.max(1);
            let small = prop::sample::select(vec![-2.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.5]);
            let entry = prop_oneof![3 => small, 2 => num()];
            let free = (0usize..=8).prop_flat_map(move |r| {
                (
                    prop::collection::vec(entry.clone(), r * d),
                    prop::collection::vec(num(), r),
                )
            });
            let boxed = (
                prop::collection::vec(-10.0..10.0f64, d),
                prop::collection::vec(prop_oneof![1e-9..1e-6f64, 1e-3..10.0f64], d),
                prop::collection::vec(0.1..10.0f64, 2 * d),
                prop::collection::vec((prop::collection::vec(-1.0..1.0f64, d), -0.5..2.0f64), 0..4),
            )
                .prop_map(move |(ctr, half, sc, cuts)| {
                    let (mut a, mut b) = (Vec::new(), Vec::new());
                    for j in 0..d {
                        for (k, sign) in [(j, 1.0), (d + j, -1.0)] {
                            let mut row = vec![0.0; d];
                            row[j] = sign * sc[k];
                            a.extend_from_slice(&row);
                            b.push(sc[k] * (sign * ctr[j] + half[j]));
                        }
                    }
                    for (nrm, off) in cuts {
                        let v: f64 = nrm.iter().zip(&ctr).map(|(x, y)| x * y).sum();
                        a.extend_from_slice(&nrm);
                        // The cut keeps the centre when off >= 0; a negative off may empty the set.
                        b.push(v + off * half.iter().fold(0.0f64, |m, h| m.max(*h)));
                    }
                    (a, b)
                });
            let rows = prop_oneof![3 => free, 3 => boxed];
            let wrong = (
                prop::collection::vec(num(), 0..10),
                prop::collection::vec(num(), 0..4),
            );
            (Just(dim), prop_oneof![20 => rows, 1 => wrong], vec_n(d))
        })
        .prop_map(|(dim, (a, b), c)| PolyCase { dim, a, b, c })
}

/// Checks an `Ok` polytope: a nonempty bounded set described by its rows. Returns its vertices, or an empty
/// list where the data are outside the checked regime.
///
/// For any data: a finite bounding box with `lo <= hi`. For moderate data (every entry of `A` and `b` 0 or of
/// magnitude in [1e-6, 1e6], see [`moderate`], and a set within 1e6 of the origin): at least one vertex, every vertex satisfies the rows and lies
/// in the bounding box (within 1e-9 relative), and the bounding box is no wider than the vertices' box plus the
/// padding. Outside that regime only the first holds for sure: `vertices` may return the bounding box's corners
/// (outside the set) when its a-posteriori check fails. The cases that broke these checks before (a zero row
/// with a huge right-hand side or an unconstrained coordinate passing as bounded, an LP bounding box missing
/// part of the set, a vertex missed next to a 1e9 row, `contains` fooled by overflow) are the
/// `regression_polytope_*` tests.
fn check_polytope(p: &Polytope) -> Result<Vec<Vec<f64>>, TestCaseError> {
    let n = p.dim();
    let bbox = p.bounding_box();
    prop_assert_eq!(bbox.len(), n);
    prop_assert!(
        bbox.iter().all(|iv| iv.is_finite() && iv.lo <= iv.hi),
        "bounding box {bbox:?}"
    );
    let v = p.vertices();
    let reach = bbox.iter().fold(0.0f64, |a, iv| a.max(iv.mag()));
    if !moderate_poly(p) || reach > 1e6 {
        return Ok(Vec::new());
    }
    prop_assert!(
        !v.is_empty(),
        "Ok polytope without a vertex: a = {:?}, b = {:?}",
        p.a(),
        p.b()
    );
    let scale = 1.0 + bbox.iter().fold(0.0f64, |a, iv| a.max(iv.mag()));
    // `vertices` falls back to the corners of the bounding box (outside the set, but a superset's hull) when
    // its a-posteriori check fails, e.g. for a set empty or nonempty only within the LP's accuracy.
    let corners = {
        let mut c: Vec<Vec<f64>> = Vec::new();
        for mask in 0u64..(1u64 << n) {
            let z: Vec<f64> = (0..n)
                .map(|j| {
                    if mask >> j & 1 == 1 {
                        bbox[j].hi
                    } else {
                        bbox[j].lo
                    }
                })
                .collect();
            if !c.contains(&z) {
                c.push(z);
            }
        }
        c
    };
    // (Corners closer than the merge tolerance come out as one: every point a corner is the test.)
    let fallback = v.iter().all(|z| corners.contains(z));
    for z in &v {
        prop_assert!(
            fallback || p.contains(z, 1e-9),
            "vertex {z:?} violates a row"
        );
        for (j, iv) in bbox.iter().enumerate() {
            // The box is certified from the LP's dual (`regression_polytope_bounding_box_misses_the_set`);
            // a vertex may lie just outside the set (the tolerance of `vertices`), hence a small slack.
            let tol = 1e-9 * scale;
            prop_assert!(
                iv.lo - tol <= z[j] && z[j] <= iv.hi + tol,
                "vertex {z:?} outside the bounding box {bbox:?}: a = {:?}, b = {:?}",
                p.a(),
                p.b()
            );
        }
    }
    if p.is_box().is_none() {
        // The box is the padded LP box: no larger than the vertices' box plus the padding and the LP error.
        for (j, iv) in bbox.iter().enumerate() {
            let lo = v.iter().map(|z| z[j]).fold(f64::INFINITY, f64::min);
            let hi = v.iter().map(|z| z[j]).fold(f64::NEG_INFINITY, f64::max);
            let slack = 1e-5 * scale;
            prop_assert!(
                iv.lo >= lo - slack && iv.hi <= hi + slack,
                "bounding box {iv:?} of coordinate {j} much wider than the vertices' [{lo:e}, {hi:e}]: \
                 a = {:?}, b = {:?}",
                p.a(),
                p.b()
            );
        }
    }
    Ok(v)
}

fn poly_target(case: &PolyCase) -> Result<(), TestCaseError> {
    let Ok(p) = Polytope::new(case.dim, case.a.clone(), case.b.clone()) else {
        return Ok(());
    };
    prop_assert_eq!(p.dim(), case.dim);
    prop_assert_eq!(p.rows(), case.b.len());
    let v = check_polytope(&p)?;
    let _ = p.vertex_enumeration_cost();
    if v.is_empty() {
        // Data outside the checked regime.
        return Ok(());
    }
    if let Ok(m) = p.min_linear(&case.c) {
        prop_assert_eq!(case.c.len(), p.dim());
        // Scaled like `min_linear`, so that terms near f64::MAX do not sum to NaN.
        let cmax = case.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let exact = if cmax == 0.0 {
            0.0
        } else {
            cmax * v
                .iter()
                .map(|z| {
                    z.iter()
                        .zip(&case.c)
                        .map(|(a, b)| a * (b / cmax))
                        .sum::<f64>()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let sc: f64 = p
            .bounding_box()
            .iter()
            .zip(&case.c)
            .map(|(iv, c)| iv.mag() * c.abs())
            .sum::<f64>()
            .max(1.0);
        let tol = if p.is_box().is_some() { 1e-12 } else { 1e-6 };
        // `vertices` merges vertices closer than VERTEX_TOL (1 + max |z|): allow that much.
        let merge = 1e-9
            * (1.0 + v.iter().flatten().fold(0.0f64, |a, z| a.max(z.abs())))
            * case.c.iter().map(|c| c.abs()).sum::<f64>();
        prop_assert!(
            m == exact
                || ((m - exact).abs() <= tol * sc + merge
                    && (p.is_box().is_none() || m <= exact + merge)),
            "min_linear {m:e} vs vertices {exact:e} (scale {sc:e})"
        );
    }
    Ok(())
}

fn from_box_target(b: &[Interval]) -> Result<(), TestCaseError> {
    if let Ok(p) = Polytope::from_box(b) {
        prop_assert!(p.is_box().is_some());
        prop_assert_eq!(p.bounding_box(), b);
        check_polytope(&p)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------------------
// 3. RobustQp.

/// A valid bounded polytope of dimension `d` (a perturbed box with cuts), or a box.
fn valid_poly(d: usize) -> impl Strategy<Value = Polytope> {
    let boxed = prop::collection::vec((-10.0..10.0f64, 0.0..5.0f64), d).prop_map(|v| {
        Polytope::from_box(
            &v.iter()
                .map(|&(c, h)| Interval::new(c - h, c + h))
                .collect::<Vec<_>>(),
        )
        .expect("a finite box")
    });
    let cut = (
        prop::collection::vec((-10.0..10.0f64, 0.01..5.0f64, 0.5..2.0f64), d),
        prop::collection::vec((prop::collection::vec(-1.0..1.0f64, d), 0.0..1.0f64), 1..3),
    )
        .prop_map(move |(bx, cuts)| {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for (j, &(c, h, s)) in bx.iter().enumerate() {
                for sign in [1.0, -1.0] {
                    let mut row = vec![0.0; d];
                    row[j] = sign * s;
                    a.extend_from_slice(&row);
                    b.push(s * (sign * c + h));
                }
            }
            for (nrm, off) in cuts {
                let v: f64 = nrm.iter().zip(&bx).map(|(x, (c, _, _))| x * c).sum();
                a.extend_from_slice(&nrm);
                b.push(v + off);
            }
            Polytope::new(d, a, b).unwrap_or_else(|_| {
                Polytope::from_box(&vec![Interval::new(-1.0, 1.0); d]).expect("a box")
            })
        });
    prop_oneof![boxed, cut]
}

fn input_box(m: usize, wild: bool) -> impl Strategy<Value = Vec<Interval>> {
    let width = if wild {
        prop_oneof![0.0..20.0f64, Just(0.0), log_mag(-10, 10)].boxed()
    } else {
        prop_oneof![4 => 0.01..20.0f64, 1 => Just(0.0), 1 => log_mag(-6, 2)].boxed()
    };
    let good = prop::collection::vec((num_in(wild), width), m).prop_map(|v| {
        v.iter()
            .map(|&(lo, w)| Interval::new(lo, lo + w.abs()))
            .collect()
    });
    let raw = prop::collection::vec((num(), wild_f64()), m)
        .prop_map(|v| v.iter().map(|&(a, b)| Interval::new(a, b)).collect());
    let len = prop::collection::vec(
        (-5.0..0.0f64, 0.0..5.0f64).prop_map(|(a, b)| Interval::new(a, b)),
        0..m + 2,
    );
    if wild {
        prop_oneof![30 => good, 1 => raw, 1 => len].boxed()
    } else {
        good.boxed()
    }
}

#[derive(Clone, Debug)]
enum InputSpec {
    Box(Vec<Interval>),
    Poly(Polytope),
}

#[derive(Clone, Debug)]
struct LayoutSpec {
    m: usize,
    input: InputSpec,
    mm_b: usize,
    mm_c: usize,
    l_b: Vec<(Polytope, Polytope)>,
    l_c: Vec<Polytope>,
    relax: Option<f64>,
    solver: QpSolver,
    /// The data regime of the steps (see [`num_in`]).
    wild: bool,
}

impl LayoutSpec {
    fn layout(&self) -> RobustQpLayout {
        RobustQpLayout {
            n_input: self.m,
            input_set: match &self.input {
                InputSpec::Box(b) => InputSet::Box(b.clone()),
                InputSpec::Poly(p) => InputSet::Polytope(p.clone()),
            },
            mm_barriers: self.mm_b,
            mm_clfs: self.mm_c,
            l_barriers: self.l_b.clone(),
            l_clfs: self.l_c.clone(),
            relax: self.relax,
        }
    }
}

fn l_sets() -> impl Strategy<Value = (Polytope, Polytope)> {
    (
        1usize..=3,
        prop_oneof![40 => Just(0usize), 1 => Just(1usize)],
    )
        .prop_flat_map(|(p, off)| {
            (
                valid_poly(p),
                valid_poly(if off == 0 { p } else { p % 3 + 1 }),
            )
        })
}

fn layout_spec() -> impl Strategy<Value = LayoutSpec> {
    (
        prop_oneof![40 => 1usize..=3, 1 => Just(0usize)],
        any::<bool>(),
    )
        .prop_flat_map(|(m, wild)| {
            let md = m.max(1);
            let relax = if wild {
                prop_oneof![
                    2 => Just(None),
                    4 => log_mag(-4, 4).prop_map(|p| Some(p.abs())),
                    1 => wild_f64().prop_map(Some),
                ]
                .boxed()
            } else {
                prop_oneof![1 => Just(None), 2 => log_mag(-3, 3).prop_map(|p| Some(p.abs()))]
                    .boxed()
            };
            (
                Just((m, wild)),
                prop_oneof![
                    3 => input_box(m, wild).prop_map(InputSpec::Box),
                    1 => valid_poly(md).prop_map(InputSpec::Poly),
                ],
                0usize..=3,
                0usize..=2,
                prop::collection::vec(l_sets(), 0..=2),
                prop::collection::vec((1usize..=3).prop_flat_map(valid_poly), 0..=1),
                relax,
                prop::sample::select(vec![QpSolver::Auto, QpSolver::Dense, QpSolver::Clarabel]),
            )
                .prop_map(|((m, wild), input, mm_b, mm_c, l_b, l_c, relax, solver)| {
                    LayoutSpec {
                        m,
                        input,
                        mm_b,
                        mm_c,
                        l_b,
                        l_c,
                        relax,
                        solver,
                        wild,
                    }
                })
        })
}

#[derive(Clone, Debug)]
struct MmSpec {
    g_lo: Vec<f64>,
    g_hi: Vec<f64>,
    rhs: f64,
}

#[derive(Clone, Debug)]
struct LSpec {
    phi: Vec<f64>,
    rho: Vec<f64>,
    psi: Vec<f64>,
    sigma: f64,
    tau: Vec<f64>,
    rhs: f64,
}

#[derive(Clone, Debug)]
struct StepSpec {
    h: Vec<f64>,
    k: Vec<f64>,
    mm_b: Vec<MmSpec>,
    mm_c: Vec<MmSpec>,
    l_b: Vec<LSpec>,
    l_c: Vec<LSpec>,
}

fn mm_spec(m: usize, wild: bool) -> impl Strategy<Value = MmSpec> {
    (vec_in(m, wild), vec_in(m, wild), num_in(wild), 0u8..40).prop_map(move |(a, b, rhs, mode)| {
        let (mut g_lo, mut g_hi) = (a, b);
        if (mode < 39 || !wild) && g_lo.len() == g_hi.len() {
            // Mostly valid rows (g_lo <= g_hi); mode >= 34: point rows; mode 39 (wild data only) keeps
            // the raw (often inverted) pairs.
            for j in 0..g_lo.len() {
                let (x, y) = (g_lo[j], g_hi[j]);
                if mode >= 34 {
                    g_hi[j] = x;
                } else if x > y {
                    g_lo[j] = y;
                    g_hi[j] = x;
                }
            }
        }
        MmSpec { g_lo, g_hi, rhs }
    })
}

fn l_spec(p: usize, m: usize, wild: bool) -> impl Strategy<Value = LSpec> {
    (
        vec_in(p, wild),
        prop_oneof![3 => vec_in(p * m, wild), 1 => Just(vec![0.0; p * m])],
        vec_in(p, wild),
        num_in(wild),
        vec_in(m, wild),
        num_in(wild),
    )
        .prop_map(|(phi, rho, psi, sigma, tau, rhs)| LSpec {
            phi,
            rho,
            psi,
            sigma,
            tau,
            rhs,
        })
}

fn count(n: usize, wild: bool) -> impl Strategy<Value = usize> {
    if wild {
        prop_oneof![100 => Just(n), 1 => Just(n + 1), 1 => Just(n.saturating_sub(1))].boxed()
    } else {
        Just(n).boxed()
    }
}

/// A point of the input set (for rows feasible by construction): `frac` of the way through a box, or between
/// two vertices of a polytope. `None` for an invalid box.
fn input_point(lay: &LayoutSpec, frac: &[f64]) -> Option<Vec<f64>> {
    match &lay.input {
        InputSpec::Box(b) => {
            if b.len() != lay.m || !b.iter().all(|iv| iv.is_finite() && iv.lo <= iv.hi) {
                return None;
            }
            Some(
                b.iter()
                    .zip(frac)
                    .map(|(iv, f)| (iv.lo + f * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi))
                    .collect(),
            )
        }
        InputSpec::Poly(p) => {
            let v = p.vertices();
            let (a, b) = (v.first()?, v.last()?);
            let f = frac[0];
            Some(a.iter().zip(b).map(|(x, y)| x + f * (y - x)).collect())
        }
    }
}

/// Makes the rows of `st` hold at the input `u` with margin `slack` (barrier rows; CLF rows too when they are
/// hard): the rhs of MM rows and sigma of L barrier rows, the rhs of hard L CLF rows.
fn make_feasible(lay: &LayoutSpec, st: &mut StepSpec, u: &[f64], slack: f64) {
    if !step_shape_ok(lay, st) || u.len() != lay.m {
        return;
    }
    for r in &mut st.mm_b {
        r.rhs = mm_eval(r, u).0 - slack;
    }
    if lay.relax.is_none() {
        for r in &mut st.mm_c {
            r.rhs = mm_eval(r, u).1 + slack;
        }
        for (r, theta) in st.l_c.iter_mut().zip(&lay.l_c) {
            r.rhs = l_clf_max(theta, &lc_view(r), u) + slack;
        }
    }
    for (r, (theta, theta_d)) in st.l_b.iter_mut().zip(&lay.l_b) {
        if theta_d.dim() != theta.dim() || u.len() != lay.m {
            continue;
        }
        let m0 = l_margin(theta, theta_d, &l_view(r), u);
        if m0.is_finite() {
            r.sigma += slack - m0;
        }
    }
}

fn step_spec(lay: &LayoutSpec) -> impl Strategy<Value = StepSpec> {
    let m = lay.m.max(1);
    let wild = lay.wild;
    let lb_p: Vec<usize> = lay.l_b.iter().map(|(t, _)| t.dim()).collect();
    let lc_p: Vec<usize> = lay.l_c.iter().map(|t| t.dim()).collect();
    let (mm_b, mm_c) = (lay.mm_b, lay.mm_c);
    let lay = lay.clone();
    (
        (
            matrix_in(m, wild),
            vec_in(m, wild),
            count(mm_b, wild).prop_flat_map(move |c| prop::collection::vec(mm_spec(m, wild), c)),
            count(mm_c, wild).prop_flat_map(move |c| prop::collection::vec(mm_spec(m, wild), c)),
            lb_p.iter().map(|&p| l_spec(p, m, wild)).collect::<Vec<_>>(),
            lc_p.iter().map(|&p| l_spec(p, m, wild)).collect::<Vec<_>>(),
        ),
        0u8..120,
        // Half of the steps have rows that hold at a point of the input set (with a margin `slack`).
        (
            any::<bool>(),
            prop::collection::vec(0.0..=1.0f64, m),
            prop_oneof![Just(0.0), 1e-6..1.0f64],
        ),
    )
        .prop_map(
            move |((h, k, mm_b, mm_c, mut l_b, mut l_c), drop, (feas, frac, slack))| {
                // Occasionally (wild data only) a wrong number of L rows.
                if wild && drop == 0 {
                    l_b.pop();
                } else if wild && drop == 1 {
                    l_c.pop();
                }
                let mut st = StepSpec {
                    h,
                    k,
                    mm_b,
                    mm_c,
                    l_b,
                    l_c,
                };
                if feas {
                    if let Some(u) = input_point(&lay, &frac) {
                        make_feasible(&lay, &mut st, &u, slack);
                    }
                }
                st
            },
        )
}

#[derive(Clone, Debug)]
struct QpCase {
    layout: LayoutSpec,
    steps: Vec<StepSpec>,
}

fn qp_case() -> impl Strategy<Value = QpCase> {
    layout_spec().prop_flat_map(|lay| {
        let steps = prop::collection::vec(step_spec(&lay), 1..=2);
        (Just(lay), steps).prop_map(|(layout, steps)| QpCase { layout, steps })
    })
}

fn mm_view(r: &MmSpec) -> RobustRow {
    RobustRow {
        g_lo: r.g_lo.clone(),
        g_hi: r.g_hi.clone(),
        rhs: r.rhs,
    }
}

fn l_view(r: &LSpec) -> AffineRow {
    AffineRow {
        phi: r.phi.clone(),
        rho: r.rho.clone(),
        psi: r.psi.clone(),
        sigma: r.sigma,
        tau: r.tau.clone(),
    }
}

fn lc_view(r: &LSpec) -> AffineClfRow {
    AffineClfRow {
        phi: r.phi.clone(),
        rho: r.rho.clone(),
        sigma: r.sigma,
        tau: r.tau.clone(),
        rhs: r.rhs,
    }
}

/// `(min_G G u, max_G G u, sum_j max(|g_lo u|, |g_hi u|))` of an MM row, in the library's order of summation.
fn mm_eval(r: &MmSpec, u: &[f64]) -> (f64, f64, f64) {
    let (mut lo, mut hi, mut mag) = (0.0, 0.0, 0.0);
    for j in 0..u.len() {
        let (a, b) = (r.g_lo[j] * u[j], r.g_hi[j] * u[j]);
        lo += a.min(b);
        hi += a.max(b);
        mag += a.abs().max(b.abs());
    }
    (lo, hi, mag)
}

/// The scale of the robust margin of an L row at `u`: the sum of the absolute values of its terms at the
/// worst corner of the bounding boxes (as in tests/all/qp_robust.rs).
fn l_scale(theta: &Polytope, theta_d: Option<&Polytope>, r: &LSpec, u: &[f64]) -> f64 {
    let m = u.len();
    let mut s = r.sigma.abs();
    for (i, iv) in theta.bounding_box().iter().enumerate() {
        let c = r.phi[i].abs() + (0..m).map(|j| (r.rho[i * m + j] * u[j]).abs()).sum::<f64>();
        s += c * iv.mag();
    }
    if let Some(td) = theta_d {
        for (i, iv) in td.bounding_box().iter().enumerate() {
            s += r.psi[i].abs() * iv.mag();
        }
    }
    s += r.tau.iter().zip(u).map(|(t, u)| (t * u).abs()).sum::<f64>();
    s.max(1.0)
}

/// Whether `u` lies in the input set (box: exactly, the answer is clamped; polytope: within `VERIFY_TOL`).
fn in_input_set(lay: &LayoutSpec, u: &[f64]) -> bool {
    u.len() == lay.m
        && u.iter().all(|v| v.is_finite())
        && match &lay.input {
            InputSpec::Box(b) => u.iter().zip(b).all(|(v, iv)| iv.lo <= *v && *v <= iv.hi),
            InputSpec::Poly(p) => p.contains(u, VERIFY_TOL),
        }
}

/// The largest magnitude of each input over the input set (the library's scaling `s_j`).
fn input_mag(lay: &LayoutSpec) -> Vec<f64> {
    match &lay.input {
        InputSpec::Box(b) => b.iter().map(|iv| iv.mag()).collect(),
        InputSpec::Poly(p) => p.bounding_box().iter().map(|iv| iv.mag()).collect(),
    }
}

const TOL: f64 = 2.0 * VERIFY_TOL;

/// Checks the answer `u`, `delta` of `solve` against every row.
fn check_solution(
    lay: &LayoutSpec,
    st: &StepSpec,
    u: &[f64],
    delta: f64,
) -> Result<(), TestCaseError> {
    prop_assert!(
        in_input_set(lay, u),
        "u = {u:?} outside the input set {:?}",
        lay.input
    );
    // A non-finite delta is an error (`regression_infinite_delta`).
    prop_assert!(delta >= 0.0 && delta.is_finite(), "delta = {delta:e}");
    if lay.relax.is_none() {
        prop_assert_eq!(delta, 0.0);
    }
    for (i, r) in st.mm_b.iter().enumerate() {
        let (lo, _, mag) = mm_eval(r, u);
        let margin = lo - r.rhs;
        let tol = TOL * 1f64.max(r.rhs.abs()).max(mag);
        prop_assert!(
            margin >= -tol,
            "MM barrier row {i} violated: margin {margin:e} (tol {tol:e}) at u = {u:?}"
        );
    }
    for (i, r) in st.mm_c.iter().enumerate() {
        let (_, hi, mag) = mm_eval(r, u);
        let margin = r.rhs + delta - hi;
        let tol = TOL * 1f64.max(r.rhs.abs()).max(mag).max(delta);
        prop_assert!(
            margin >= -tol,
            "MM CLF row {i} violated: margin {margin:e} (tol {tol:e}) at u = {u:?}, delta = {delta:e}"
        );
    }
    for (i, (r, (theta, theta_d))) in st.l_b.iter().zip(&lay.l_b).enumerate() {
        let margin = l_margin(theta, theta_d, &l_view(r), u);
        let tol = TOL * l_scale(theta, Some(theta_d), r, u);
        prop_assert!(
            margin >= -tol,
            "L barrier row {i} violated: margin {margin:e} (tol {tol:e}) at u = {u:?}"
        );
    }
    for (i, (r, theta)) in st.l_c.iter().zip(&lay.l_c).enumerate() {
        let lhs = l_clf_max(theta, &lc_view(r), u);
        let margin = r.rhs + delta - lhs;
        let tol = TOL * (l_scale(theta, None, r, u) + r.rhs.abs() + delta);
        prop_assert!(
            margin >= -tol,
            "L CLF row {i} violated: margin {margin:e} (tol {tol:e}) at u = {u:?}, delta = {delta:e}"
        );
    }
    Ok(())
}

/// Checks a max-margin answer: `u` in the set, the reported margins are the margins at `u`, and `t > 0`
/// means every barrier row holds.
fn check_max_margin(
    lay: &LayoutSpec,
    st: &StepSpec,
    u: &[f64],
    t: f64,
    mm_margins: &[f64],
    l_margins: &[f64],
) -> Result<(), TestCaseError> {
    prop_assert!(
        in_input_set(lay, u),
        "max-margin u = {u:?} outside the input set {:?}",
        lay.input
    );
    // `t` NaN: not checked (see the caller).
    prop_assert!(t.is_nan() || t <= 1.0 + 1e-9, "max-margin t = {t:e}");
    prop_assert_eq!(mm_margins.len(), st.mm_b.len());
    prop_assert_eq!(l_margins.len(), st.l_b.len());
    let s = input_mag(lay);
    for (i, r) in st.mm_b.iter().enumerate() {
        let (lo, _, mag) = mm_eval(r, u);
        let margin = lo - r.rhs;
        let exact_tol = 1e-12 * 1f64.max(r.rhs.abs()).max(mag);
        prop_assert!(
            mm_margins[i] == margin || (mm_margins[i] - margin).abs() <= exact_tol,
            "MM row {i}: reported margin {:e}, recomputed {margin:e}",
            mm_margins[i]
        );
        let row_scale = (0..lay.m).fold(1f64.max(r.rhs.abs()).max(mag), |a, j| {
            a.max(r.g_lo[j].abs().max(r.g_hi[j].abs()) * s[j])
        });
        if t > 1e-9 {
            prop_assert!(
                margin >= -TOL * row_scale,
                "max-margin t = {t:e} > 0 but MM row {i} has margin {margin:e} (scale {row_scale:e})"
            );
        }
    }
    for (i, (r, (theta, theta_d))) in st.l_b.iter().zip(&lay.l_b).enumerate() {
        let margin = l_margin(theta, theta_d, &l_view(r), u);
        let scale = l_scale(theta, Some(theta_d), r, u);
        prop_assert!(
            l_margins[i] == margin || (l_margins[i] - margin).abs() <= TOL * scale,
            "L row {i}: reported margin {:e}, recomputed {margin:e} (scale {scale:e})",
            l_margins[i]
        );
        if t > 1e-9 {
            prop_assert!(
                margin >= -TOL * scale,
                "max-margin t = {t:e} > 0 but L row {i} has margin {margin:e} (scale {scale:e})"
            );
        }
    }
    Ok(())
}

/// Whether the rows of a step match the layout in number and length (so that the reference margins can be
/// computed); the QP must reject the others.
fn step_shape_ok(lay: &LayoutSpec, st: &StepSpec) -> bool {
    let m = lay.m;
    let mm_ok = |rows: &[MmSpec], n: usize| {
        rows.len() == n && rows.iter().all(|r| r.g_lo.len() == m && r.g_hi.len() == m)
    };
    let l_ok = |r: &LSpec, p: usize, barrier: bool| {
        r.phi.len() == p
            && r.rho.len() == p * m
            && r.tau.len() == m
            && (!barrier || r.psi.len() == p)
    };
    mm_ok(&st.mm_b, lay.mm_b)
        && mm_ok(&st.mm_c, lay.mm_c)
        && st.l_b.len() == lay.l_b.len()
        && st.l_c.len() == lay.l_c.len()
        && st
            .l_b
            .iter()
            .zip(&lay.l_b)
            .all(|(r, (t, _))| l_ok(r, t.dim(), true))
        && st
            .l_c
            .iter()
            .zip(&lay.l_c)
            .all(|(r, t)| l_ok(r, t.dim(), false))
}

fn check_conflict(qp: &RobustQp, lay: &LayoutSpec) -> Result<(), TestCaseError> {
    let n_input_rows = match &lay.input {
        InputSpec::Box(_) => 2 * lay.m,
        InputSpec::Poly(p) => p.rows(),
    };
    for r in qp.conflict() {
        let n = match r.kind {
            RowKind::InputSet => n_input_rows,
            RowKind::MmBarrier => lay.mm_b,
            RowKind::MmClf => lay.mm_c,
            RowKind::LBarrier => lay.l_b.len(),
            RowKind::LClf => lay.l_c.len(),
        };
        prop_assert!(r.index < n, "conflict names {r:?}, beyond {n} rows");
    }
    Ok(())
}

/// Moderate data (see [`moderate`]) and a well-conditioned `H` (pivot ratio at least 1e-6).
fn moderate_step(lay: &LayoutSpec, st: &StepSpec) -> bool {
    let input = match &lay.input {
        InputSpec::Box(b) => b.iter().all(|iv| moderate(&[iv.lo, iv.hi])),
        InputSpec::Poly(p) => moderate_poly(p),
    };
    let mm = |r: &MmSpec| moderate(&r.g_lo) && moderate(&r.g_hi) && moderate(&[r.rhs]);
    let l = |r: &LSpec| {
        moderate(&r.phi)
            && moderate(&r.rho)
            && moderate(&r.psi)
            && moderate(&r.tau)
            && moderate(&[r.sigma, r.rhs])
    };
    input
        && lay.relax.is_none_or(|p| moderate(&[p]))
        && lay
            .l_b
            .iter()
            .all(|(t, d)| moderate_poly(t) && moderate_poly(d))
        && lay.l_c.iter().all(moderate_poly)
        && moderate(&st.h)
        && moderate(&st.k)
        && st.mm_b.iter().all(mm)
        && st.mm_c.iter().all(mm)
        && st.l_b.iter().all(l)
        && st.l_c.iter().all(l)
        && pivot_ratio(&st.h, lay.m).is_some_and(|r| r >= 1e-6)
}

fn qp_target(case: &QpCase) -> Result<(), TestCaseError> {
    let lay = &case.layout;
    let Ok(mut qp) = RobustQp::with_solver(lay.layout(), lay.solver) else {
        return Ok(());
    };
    prop_assert_eq!(qp.n_input(), lay.m);
    let _ = (qp.size(), format!("{qp:?}"), qp.solver_choice());
    for st in &case.steps {
        let mm_b: Vec<RobustRow> = st.mm_b.iter().map(mm_view).collect();
        let mm_c: Vec<RobustRow> = st.mm_c.iter().map(mm_view).collect();
        let l_b: Vec<AffineRow> = st.l_b.iter().map(l_view).collect();
        let l_c: Vec<AffineClfRow> = st.l_c.iter().map(lc_view).collect();
        let shape = step_shape_ok(lay, st) && st.k.len() == lay.m;
        let res = qp.solve(&st.h, &st.k, Rows::new(&mm_b, &mm_c, &l_b, &l_c));
        let infeasible = matches!(res, Err(RobustQpError::Infeasible));
        match res {
            Ok(sol) => {
                prop_assert!(shape, "solve accepted rows of the wrong shape");
                let (u, delta) = (sol.u.to_vec(), sol.delta);
                prop_assert!(matches!(sol.solver, QpSolver::Dense | QpSolver::Clarabel));
                check_solution(lay, st, &u, delta)?;
            }
            Err(e) => {
                let _ = e.to_string();
                check_conflict(&qp, lay)?;
            }
        }
        match qp.solve_max_margin(&st.k, Rows::new(&mm_b, &mm_c, &l_b, &l_c)) {
            Ok(sol) => {
                prop_assert!(shape, "solve_max_margin accepted rows of the wrong shape");
                let (u, t) = (sol.u.to_vec(), sol.t);
                let (mm, l) = (
                    sol.mm_barrier_margins.to_vec(),
                    sol.l_barrier_margins.to_vec(),
                );
                // The numerical-quality properties (t against the margins, t against an Infeasible solve)
                // are asserted for moderate data only. Outside, for instance, a huge reference makes t
                // meaningless (it broke the fallback, `regression_huge_reference`); u and the reported margins
                // are checked always.
                let quality = moderate_step(lay, st);
                check_max_margin(lay, st, &u, if quality { t } else { f64::NAN }, &mm, &l)?;
                // CLF rows are relaxed (or absent): an infeasible step has no input with positive margin.
                let clf_hard = lay.relax.is_none() && (lay.mm_c > 0 || !lay.l_c.is_empty());
                // (Spurious `Infeasible` with relaxed CLF rows: `regression_relaxation_spurious_infeasible`,
                // `regression_fixed_input_large_delta_spurious_infeasible`.)
                if infeasible && quality && !clf_hard {
                    prop_assert!(
                        t <= 1e-6,
                        "solve reported Infeasible but the max-margin input has t = {t:e}"
                    );
                }
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
    Ok(())
}

/// `robust_l_value` (the QP's formulation of one L row, solved by Clarabel) against `l_margin` (vertices).
#[derive(Clone, Debug)]
struct LValueCase {
    sets: (Polytope, Polytope),
    row: LSpec,
    u: Vec<f64>,
}

fn l_value_case() -> impl Strategy<Value = LValueCase> {
    (l_sets(), 1usize..=3).prop_flat_map(|(sets, m)| {
        let p = sets.0.dim();
        (Just(sets), l_spec(p, m, true), vec_n(m)).prop_map(|(sets, row, u)| LValueCase {
            sets,
            row,
            u,
        })
    })
}

fn l_value_target(case: &LValueCase) -> Result<(), TestCaseError> {
    let (theta, theta_d) = &case.sets;
    let r = &case.row;
    let v = robust_l_value(theta, theta_d, &l_view(r), &case.u);
    if let Ok(v) = v {
        let m = case.u.len();
        let data = moderate_poly(theta)
            && moderate_poly(theta_d)
            && moderate(&r.phi)
            && moderate(&r.rho)
            && moderate(&r.psi)
            && moderate(&r.tau)
            && moderate(&[r.sigma])
            && moderate(&case.u);
        let p = theta.dim();
        prop_assert!(
            theta_d.dim() == p
                && r.phi.len() == p
                && r.psi.len() == p
                && r.rho.len() == p * m
                && r.tau.len() == m
                && case.u.iter().all(|x| x.is_finite()),
            "robust_l_value accepted data of the wrong shape"
        );
        let exact = l_margin(theta, theta_d, &l_view(r), &case.u);
        // The formulation scales u by s_j = |u_j| (1 if 0) and normalises the rows: Clarabel's accuracy is
        // relative to the coefficients times s, not only to the terms at u.
        let s: Vec<f64> = case
            .u
            .iter()
            .map(|v| if *v != 0.0 { v.abs() } else { 1.0 })
            .collect();
        let mut scale = l_scale(theta, Some(theta_d), r, &case.u);
        for (i, iv) in theta.bounding_box().iter().enumerate() {
            let c: f64 =
                r.phi[i].abs() + (0..m).map(|j| (r.rho[i * m + j] * s[j]).abs()).sum::<f64>();
            scale += c * iv.mag();
        }
        scale += r
            .tau
            .iter()
            .zip(&s)
            .map(|(t, s)| (t * s).abs())
            .sum::<f64>();
        if !data {
            // Clarabel's accuracy is asserted for moderate data only (beyond, for instance, values above
            // 1e20 were clipped: `regression_robust_l_value_clips_at_1e20`).
            return Ok(());
        }
        prop_assert!(
            (v - exact).abs() <= 1e-6 * scale,
            "robust_l_value {v:e} vs l_margin {exact:e} (scale {scale:e})"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(5000))]

    #[test]
    fn fuzz_dense_qp(case in dense_case()) {
        dense_target(&case)?;
    }
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn fuzz_polytope(case in poly_case()) {
        poly_target(&case)?;
    }

    #[test]
    fn fuzz_polytope_from_box(b in prop::collection::vec(
        prop_oneof![
            8 => (num(), 0.0..10.0f64).prop_map(|(a, w)| Interval::new(a, a + w)),
            1 => (wild_f64(), wild_f64()).prop_map(|(a, b)| Interval::new(a, b)),
        ],
        0..5,
    )) {
        from_box_target(&b)?;
    }

    #[test]
    fn fuzz_robust_l_value(case in l_value_case()) {
        l_value_target(&case)?;
    }
}

proptest! {
    #![proptest_config(config(1000))]

    #[test]
    fn fuzz_robust_qp(case in qp_case()) {
        qp_target(&case)?;
    }
}

// ---------------------------------------------------------------------------------------------------------
// Known bugs found by the targets above (minimised). Each asserts the documented behaviour and fails today.

/// `DenseQp` reports `Optimal` with `z = [-inf]`, which violates the row `z >= 0`: the unconstrained
/// minimiser `-c / G = -2 * f64::MAX` overflows (finite, accepted data). Same with `G = [1e-300]`, `c = [1e10]`;
/// the fuzz target also saw `Optimal` with an infinite multiplier (`G ~ 1e-6`, `c = [0, 1e300]`).
#[test]
// Fixed: this was a known bug, kept as a regression test.
fn regression_dense_optimal_with_infinite_z() {
    // Fixed: the overflowing unconstrained minimiser is now a typed error of set_objective.
    let mut qp = DenseQp::new(1, 1);
    match qp.set_objective(&[0.5], &[f64::MAX]) {
        Err(rcbf_runtime::DenseError::NonFinite { .. }) => {}
        other => {
            other.unwrap();
            let st = qp.solve(&[1.0], &[0.0]);
            assert!(
                st != Ok(DenseStatus::Optimal) || (qp.z()[0].is_finite() && qp.z()[0] >= 0.0),
                "{st:?} with z = {:?}",
                qp.z()
            );
        }
    }
}

/// Two inputs fixed at 0 (the input box is a point), no rows: `u = 0` is the only input and it is feasible,
/// but the dense solver (`Auto`, `Dense`) reports `Infeasible` (Clarabel answers `[0, 0]`). Needs a far
/// reference and a non-diagonal `H`; with `H = I` or `k = [10, 0]` it is solved.
#[test]
// Fixed: this was a known bug, kept as a regression test.
fn regression_fixed_input_spurious_infeasible() {
    let h = [
        0.010588819897386302,
        0.0687347060552351,
        0.0687347060552351,
        0.5958244135185466,
    ];
    for solver in [QpSolver::Auto, QpSolver::Dense, QpSolver::Clarabel] {
        let layout = RobustQpLayout {
            n_input: 2,
            input_set: InputSet::Box(vec![Interval::ZERO; 2]),
            mm_barriers: 0,
            mm_clfs: 0,
            l_barriers: vec![],
            l_clfs: vec![],
            relax: None,
        };
        let mut qp = RobustQp::with_solver(layout, solver).unwrap();
        let r = qp
            .solve(&h, &[1000.0, 0.0], Rows::new(&[], &[], &[], &[]))
            .map(|s| s.u.to_vec());
        assert_eq!(r, Ok(vec![0.0, 0.0]), "{solver:?}");
    }
}

/// One input in [-1, 1], one MM barrier row `u >= 0.5`, `H = 1`: the answer is `u = 1` for any reference
/// `k >= 1`. It used to fail for `k >= 1e16` (`|k| / s` beyond 2^53): `solve` returned `Inaccurate` (the dense
/// answer, started from the far-away unconstrained minimiser, lost every digit) and `solve_max_margin` returned
/// `u = 0`, `t = -0.5`. Now `Auto` retries a dense answer that fails the check with Clarabel (whose objective is
/// divided by `max(1, |q|)`), and the max-margin objective clamps the scaled reference.
#[test]
fn regression_huge_reference() {
    for solver in [QpSolver::Auto, QpSolver::Clarabel] {
        for e in [0, 3, 6, 9, 12, 15, 16, 20, 100, 300] {
            for sign in [1.0, -1.0] {
                let layout = RobustQpLayout {
                    n_input: 1,
                    input_set: InputSet::Box(vec![Interval::new(-1.0, 1.0)]),
                    mm_barriers: 1,
                    mm_clfs: 0,
                    l_barriers: vec![],
                    l_clfs: vec![],
                    relax: None,
                };
                let mut qp = RobustQp::with_solver(layout, solver).unwrap();
                let rows = [RobustRow {
                    g_lo: vec![1.0],
                    g_hi: vec![1.0],
                    rhs: 0.5,
                }];
                let k = [sign * 10f64.powi(e)];
                let u = qp
                    .solve(&[1.0], &k, Rows::new(&rows, &[], &[], &[]))
                    .map(|s| s.u[0])
                    .unwrap_or_else(|err| panic!("{solver:?}, k = {:e}: {err}", k[0]));
                // The answer is the projection of k onto [0.5, 1] (up to the row margin and Clarabel's
                // accuracy), and the barrier row holds.
                let want = k[0].clamp(0.5, 1.0);
                assert!(
                    u >= 0.5 && (u - want).abs() <= 1e-5,
                    "{solver:?}, k = {:e}: u = {u}",
                    k[0]
                );
                if solver == QpSolver::Auto {
                    let mm = qp
                        .solve_max_margin(&k, Rows::new(&rows, &[], &[], &[]))
                        .unwrap();
                    assert!(
                        mm.t > 0.49 && mm.u[0] > 0.99,
                        "k = {:e}: t = {}, u = {:?}",
                        k[0],
                        mm.t,
                        mm.u
                    );
                }
            }
        }
    }
}

/// `robust_l_value` of the row `sigma = 1e21` (everything else zero) over point sets is 1e21 (`l_margin`
/// agrees). It used to return 1e20 (Clarabel treats bounds beyond 1e20 as infinite); the constant is now added
/// after the solve.
#[test]
fn regression_robust_l_value_clips_at_1e20() {
    let point = Polytope::from_box(&[Interval::ZERO]).unwrap();
    let row = AffineRow {
        phi: vec![0.0],
        rho: vec![0.0],
        psi: vec![0.0],
        sigma: 1e21,
        tau: vec![0.0],
    };
    assert_eq!(l_margin(&point, &point, &row, &[0.0]), 1e21);
    let v = robust_l_value(&point, &point, &row, &[0.0]).unwrap();
    assert!((v - 1e21).abs() <= 1e-6 * 1e21, "robust_l_value = {v:e}");
}

/// The set `{z in R : 0 z <= 1e18}` is the whole line: `Polytope::new` must reject it as unbounded. (It used to
/// accept it, with the bounding box `[-4.7e17, 4.7e17]` and no vertex, because the LP saw the huge right-hand
/// side; zero rows are now dropped as vacuous before any LP, and a coordinate no remaining row involves is
/// unbounded.)
#[test]
fn regression_polytope_zero_row_huge_rhs() {
    let p = Polytope::new(1, vec![0.0], vec![1e18]);
    assert!(
        matches!(p, Err(PolytopeError::Unbounded { .. })),
        "{:?}",
        p.map(|p| (p.bounding_box().to_vec(), p.vertices()))
    );
}

/// Relaxed CLF rows are always feasible (delta is free), so these steps must be solved, each with its known
/// optimum (`u` at the bound that lowers the CLF row, `delta` the smallest the row allows):
/// 1. Clarabel, moderate data: inputs in [0, 0.01]^2, `H = 0.88 I`, `p = 1`, one L CLF row over `Theta = {0}`
///    asking `9.43 u1 <= -364421 + delta` (`delta = 364421.07`);
/// 2. Clarabel, `H = 1e-11`, `p = 0.02`, an MM CLF row asking `delta >= 6000`;
/// 3. `Auto`, an L CLF row asking `delta >= 4 + 1.29 u`, `H = 1e-12`, `p = 1e20` (`delta = 4.0068`).
///
/// All three used to be reported `Infeasible`: `Structure::delta_scale` clamps the weight of the scaled
/// relaxation to 1e8, which left the needed scaled delta at 5e3 to 6e12, and the solvers lost the delta
/// direction. Fixed: a relaxed step reported infeasible is re-solved (`relax_rescue`) with the delta scale of
/// a barrier-feasible input, and `Infeasible` remains only for infeasible barrier rows. In case 3 the dense
/// solver alone still fails (its dependence test, relative in the metric of the objective, calls the row
/// `u >= 0` dependent on the CLF row when the weight of delta exceeds the cost by 1e32): with
/// `QpSolver::Dense` the step is `DenseFailed`, never `Infeasible`; `Auto` answers it with Clarabel.
#[test]
fn regression_relaxation_spurious_infeasible() {
    let point = |p: usize| Polytope::from_box(&vec![Interval::ZERO; p]).unwrap();
    let layout = |m: usize, lo: f64, hi: f64, mm_clfs: usize, l_clfs: Vec<Polytope>, p: f64| {
        RobustQpLayout {
            n_input: m,
            input_set: InputSet::Box(vec![Interval::new(lo, hi); m]),
            mm_barriers: 0,
            mm_clfs,
            l_barriers: vec![],
            l_clfs,
            relax: Some(p),
        }
    };
    let mut qp = RobustQp::with_solver(
        layout(2, 0.0, 0.01, 0, vec![point(1)], 1.0),
        QpSolver::Clarabel,
    )
    .unwrap();
    let rows = [AffineClfRow {
        phi: vec![0.0],
        rho: vec![0.0, 0.0],
        sigma: 0.0,
        tau: vec![0.0, 9.428277073215666],
        rhs: -364421.0662981148,
    }];
    let h = [0.8806402697964535, 0.0, 0.0, 0.8806402697964535];
    let r1 = qp
        .solve(&h, &[0.0, 0.0], Rows::new(&[], &[], &[], &rows))
        .map(|s| s.delta);
    let mut qp =
        RobustQp::with_solver(layout(1, -1.0, 1.0, 1, vec![], 0.02), QpSolver::Clarabel).unwrap();
    let rows = [RobustRow {
        g_lo: vec![0.0],
        g_hi: vec![0.0],
        rhs: -6000.0,
    }];
    let r2 = qp
        .solve(&[1e-11], &[0.0], Rows::new(&[], &rows, &[], &[]))
        .map(|s| s.delta);
    let rows = [AffineClfRow {
        phi: vec![0.0],
        rho: vec![0.0],
        sigma: 0.0,
        tau: vec![1.2937032701953701],
        rhs: -4.006804616392845,
    }];
    let mut qp = RobustQp::with_solver(
        layout(1, 0.0, 1.0, 0, vec![point(1)], 1e20),
        QpSolver::Dense,
    )
    .unwrap();
    let r3d = qp
        .solve(&[1e-12], &[0.0], Rows::new(&[], &[], &[], &rows))
        .map(|s| s.delta);
    assert!(
        matches!(r3d, Ok(_) | Err(RobustQpError::DenseFailed { .. })),
        "dense: {r3d:?}"
    );
    let mut qp =
        RobustQp::with_solver(layout(1, 0.0, 1.0, 0, vec![point(1)], 1e20), QpSolver::Auto)
            .unwrap();
    let r3 = qp
        .solve(&[1e-12], &[0.0], Rows::new(&[], &[], &[], &rows))
        .map(|s| s.delta);
    assert!(
        r1.is_ok() && r2.is_ok() && r3.is_ok(),
        "Clarabel: {r1:?}, {r2:?}; Auto: {r3:?}"
    );
    for (r, want) in [
        (r1, 364421.0662981148),
        (r2, 6000.0),
        (r3, 4.006804616392845),
    ] {
        let d = r.unwrap();
        assert!((d - want).abs() <= 1e-8 * want, "delta = {d}, want {want}");
    }
}

/// `{z : 1e-11 z0 <= 8, -4 z0 <= -5}` in the plane does not constrain `z1` at all: `Polytope::new` must reject it
/// as unbounded along coordinate 1. (It used to accept it with the bounding box `z1 in [-9.0e8, 9.0e8]` and no
/// vertex, trusting Clarabel's `Solved`; a coordinate with no nonzero entry is now unbounded without an LP, and
/// every LP bound must pass a dual certificate.)
#[test]
fn regression_polytope_unconstrained_coordinate() {
    let p = Polytope::new(2, vec![1e-11, 0.0, -4.0, 0.0], vec![8.0, -5.0]);
    assert!(
        matches!(p, Err(PolytopeError::Unbounded { coordinate: 1 })),
        "{:?}",
        p.map(|p| (p.bounding_box().to_vec(), p.vertices()))
    );
}

/// `{z : -2 z <= 2e8, 2 z <= 0}` is `[-1e8, 0]`: its bounding box must contain it. (It used to be
/// `[-99999994.2, 10.0]`: the LP error, about 1.6e-7 relative, exceeded the padding `BBOX_PAD = 1e-7`; the long
/// fuzz run also found it with moderate data, a 4-dimensional set whose vertex `z0 = 56182.157` lay above the
/// box's `56182.137`. The bounds now come from Clarabel's dual solutions, checked in outward-rounded interval
/// arithmetic, and are rigorous whatever the LP error.)
#[test]
fn regression_polytope_bounding_box_misses_the_set() {
    let p = Polytope::new(1, vec![-2.0, 2.0], vec![2e8, 0.0]).unwrap();
    let bb = p.bounding_box()[0];
    assert!(bb.lo <= -1e8 && bb.hi >= 0.0, "bounding box {bb:?}");
}

/// The triangle `{-2 z0 + z1 <= 0, -2 z0 - z1 <= 10, 1e9 z0 - z1 <= 0}` has the vertices `(0, 0)`, `(-2.5, -5)` and
/// `(-1e-8, -10)`: `vertices` must return the third too. (It used to miss it: the rounding error of z0 from the
/// elimination, multiplied by 1e9, failed the feasibility check on the row `1e9 z0 - z1 <= 0`; candidates are
/// now iteratively refined with compensated residuals.) Robust L rows over a polytopic set use these vertices
/// (verification and the dense path), so a missing vertex can be the worst case they never see.
#[test]
fn regression_polytope_vertices_missed() {
    let p = Polytope::new(
        2,
        vec![-2.0, 1.0, -2.0, -1.0, 1e9, -1.0],
        vec![0.0, 10.0, 0.0],
    )
    .unwrap();
    let v = p.vertices();
    assert!(
        v.iter().any(|z| (z[1] + 10.0).abs() < 1e-6),
        "vertices {v:?}, bounding box {:?}",
        p.bounding_box()
    );
}

/// Clarabel answers this step (inputs fixed at 0, an MM barrier row that asks `9.31 u1 >= 5.74`, hence
/// infeasible, an MM CLF row and an L barrier row with `tau = [f64::MAX, 0]`) with `delta = 8.9e9`, and
/// `solve` returns it as `Ok`, reporting the barrier margin -5.74 itself: the check of the barrier rows uses the
/// tolerance `VERIFY_TOL * max(1, |rhs|, mag, delta)`, and `delta` has nothing to do with a barrier row. Fixed:
/// only the CLF rows' tolerance includes `delta`; the step must be an error.
#[test]
fn regression_barrier_tolerance_includes_delta() {
    let th = Polytope::new(
        1,
        vec![
            0.5445455831556765,
            -0.5445455831556765,
            -0.3087708410444682,
            0.6010477031942923,
        ],
        vec![
            -2.411081815145178,
            3.556033113698228,
            2.609564570213161,
            -3.164309070082905,
        ],
    )
    .unwrap();
    let thd = Polytope::new(
        1,
        vec![
            1.6311298727029833,
            -1.6311298727029833,
            -0.8126998827525128,
            -0.8569524476397292,
        ],
        vec![
            -7.474325188294635,
            19.016694775394097,
            6.848651145794978,
            7.372819908748205,
        ],
    )
    .unwrap();
    let layout = RobustQpLayout {
        n_input: 2,
        input_set: InputSet::Box(vec![Interval::ZERO; 2]),
        mm_barriers: 1,
        mm_clfs: 1,
        l_barriers: vec![(th, thd)],
        l_clfs: vec![],
        relax: Some(0.04338304182199384),
    };
    let mut qp = RobustQp::with_solver(layout, QpSolver::Clarabel).unwrap();
    let h = [0.027916957031723966, 0.0, 0.0, 0.027916957031723966];
    let z = [0.0, 0.0];
    let b = [RobustRow {
        g_lo: z.to_vec(),
        g_hi: vec![0.0, 9.311084995877733],
        rhs: 5.738993936786984,
    }];
    let c = [RobustRow {
        g_lo: z.to_vec(),
        g_hi: vec![1e11, 0.0],
        rhs: 0.0,
    }];
    let l = [AffineRow {
        phi: vec![-9.225339656075827],
        rho: z.to_vec(),
        psi: vec![0.0],
        sigma: 0.0,
        tau: vec![f64::MAX, 0.0],
    }];
    match qp.solve(&h, &z, Rows::new(&b, &c, &l, &[])) {
        Ok(sol) => panic!(
            "Ok with u = {:?}, delta = {:e}, barrier margins {:?}",
            sol.u, sol.delta, sol.mm_barrier_margins
        ),
        Err(e) => println!("{e}"),
    }
}

/// A relaxed L CLF row that asks `0 <= -f64::MAX + delta` (everything else zero) is answered `Ok` with
/// `delta = inf` by the dense solver: `RobustSolution::delta` is documented as a relaxation `>= 0`, and an
/// infinite one passes the final check (`-MAX + inf >= 0`). One input fixed at 0, the other in
/// [3.77, 4.96]. Fixed: a non-finite `delta` is an error (`SolverFailed`); an `Ok` must have a finite one.
#[test]
fn regression_infinite_delta() {
    let layout = RobustQpLayout {
        n_input: 2,
        input_set: InputSet::Box(vec![
            Interval::ZERO,
            Interval::new(3.767003454066816, 4.9629366027643576),
        ]),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![],
        l_clfs: vec![Polytope::from_box(&[Interval::ZERO; 3]).unwrap()],
        relax: Some(0.09761072472553113),
    };
    let mut qp = RobustQp::with_solver(layout, QpSolver::Auto).unwrap();
    let h = [
        429882.25963264034,
        159947.78509187352,
        159947.78509187352,
        973301.89916579,
    ];
    let l = [AffineClfRow {
        phi: vec![0.0; 3],
        rho: vec![0.0; 6],
        sigma: 0.0,
        tau: vec![0.0, 0.0],
        rhs: -f64::MAX,
    }];
    if let Ok(sol) = qp.solve(&h, &[0.0, 0.0], Rows::new(&[], &[], &[], &l)) {
        assert!(sol.delta.is_finite(), "Ok with delta = {:e}", sol.delta);
    }
}

/// `{z : f64::MAX z <= 0, -z <= 1}` is `[-1, 0]`: `contains(&[2.0], 1e-9)` must be false. (It used to be true:
/// the row product overflowed to `inf` and `inf <= 1e-9 * inf` held, so `vertices` kept such points; rows are
/// now normalised by their largest entry before the test and a non-finite intermediate fails it.)
#[test]
fn regression_polytope_contains_overflow() {
    let p = Polytope::new(1, vec![f64::MAX, -1.0], vec![0.0, 1.0]).unwrap();
    assert!(!p.contains(&[2.0], 1e-9));
}

/// `DenseQp::solve` panics (index out of bounds at dense.rs:516, `self.r[i * s + q] = self.d[i]` in `add`, with
/// `q == n`: a fifth row is added to a full active set of four) on finite data whose products overflow: the
/// row `[-f64::MAX, 0, f64::MAX, 0] z >= 0` makes `d = J^T a` non-finite, and the dependence test
/// (`zn <= DEP_TOL^2 dn`) is false for NaN. The library's robust QP normalises its rows and is not affected.
#[test]
// Fixed: this was a known bug, kept as a regression test.
fn regression_dense_panic_on_overflowing_rows() {
    let g = [
        1.0,
        0.0,
        0.0,
        0.4494078014873049,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
        1e-12,
        0.0,
        0.4494078014873049,
        0.0,
        0.0,
        0.24534969581850455,
    ];
    let c = [0.0, 0.0, 0.0, 1.0];
    let a = [
        0.0,
        0.0,
        1.0,
        1.0,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        0.0,
        -1.0,
        -f64::MAX,
        0.0,
        f64::MAX,
        0.0,
    ];
    let mut qp = DenseQp::new(4, 5);
    qp.set_objective(&g, &c).unwrap();
    let _ = qp.solve(&a, &[0.0; 5]);
}

/// Two max-margin solves on one QP (one input in [8.2925978, 8.2926007], two MM barrier rows, one L barrier row
/// over a box): the second alone gives `u = 8.29260009`, `t = 0` and margins `[0, 0]`; after the first, it gives
/// `u = 8.29260074` (the upper bound) and `t = 7.8e-8 > 0`, while MM row 1 has the margin `-3.9e-6` there: `t`
/// is not the smallest margin at `u` (the dense solver's warm start from the previous active set).
#[test]
// Fixed (t is capped by the verified margins): this was a known bug, kept as a regression test.
fn regression_max_margin_warm_start() {
    let theta = Polytope::from_box(&[
        Interval::new(3.048592465208972, 5.727201023953962),
        Interval::new(-4.672737707433713, -3.5052530483408653),
        Interval::new(3.646986651491372, 8.243994684643063),
    ])
    .unwrap();
    let theta_d = Polytope::from_box(&[Interval::ZERO; 3]).unwrap();
    let layout = RobustQpLayout {
        n_input: 1,
        input_set: InputSet::Box(vec![Interval::new(8.292597848557136, 8.292600740715294)]),
        mm_barriers: 2,
        mm_clfs: 0,
        l_barriers: vec![(theta, theta_d)],
        l_clfs: vec![],
        relax: None,
    };
    let mut qp = RobustQp::with_solver(layout, QpSolver::Dense).unwrap();
    let b1 = [
        RobustRow {
            g_lo: vec![0.0],
            g_hi: vec![4.583495423507581],
            rhs: -1e-6,
        },
        RobustRow {
            g_lo: vec![0.0],
            g_hi: vec![4.727705153613079],
            rhs: -1e-6,
        },
    ];
    let l1 = [AffineRow {
        phi: vec![0.0; 3],
        rho: vec![5.071013862032151, -7.462683332122672, 3.5594747839152694],
        psi: vec![0.0; 3],
        sigma: -452.7709088680141,
        tau: vec![0.0],
    }];
    qp.solve_max_margin(&[0.0], Rows::new(&b1, &[], &l1, &[]))
        .unwrap();
    let b2 = [
        RobustRow {
            g_lo: vec![0.0],
            g_hi: vec![3.530517433253304],
            rhs: 0.0,
        },
        RobustRow {
            g_lo: vec![-6.040852775413508],
            g_hi: vec![0.0],
            rhs: -50.09437628078606,
        },
    ];
    let l2 = [AffineRow {
        phi: vec![0.0; 3],
        rho: vec![3.398174465140799, -6.834158154243777, 2.622048991944706],
        psi: vec![0.0; 3],
        sigma: -363.86005690124045,
        tau: vec![0.0],
    }];
    let sol = qp
        .solve_max_margin(&[0.0], Rows::new(&b2, &[], &l2, &[]))
        .unwrap();
    let worst = sol
        .mm_barrier_margins
        .iter()
        .chain(sol.l_barrier_margins)
        .fold(f64::INFINITY, |a, m| a.min(*m));
    assert!(
        sol.t <= 0.0 || worst >= -1e-9,
        "t = {:e} at u = {:?}, margins {:?} {:?}",
        sol.t,
        sol.u,
        sol.mm_barrier_margins,
        sol.l_barrier_margins
    );
}

/// Three inputs, the second fixed at 0, one relaxed L CLF row whose worst case asks `delta` of about 4.8e4: the
/// relaxation makes every step feasible, so `Auto` must answer. It used to report `Infeasible`: the dense
/// solver's iterates went out to 2e5 (the first input is cheap in scaled units), the fixed input drifted to
/// -6e-13 with its row `u1 <= 0` active, and the violated row `u1 >= 0` (exactly opposite) was taken as a
/// Farkas certificate, although its gap `b_p - r^T b_N` is zero. Fixed: the dense solver reports infeasibility
/// only when that gap exceeds the rounding of the certificate and of the iterates, and sets such an implied row
/// aside otherwise.
#[test]
fn regression_fixed_input_large_delta_spurious_infeasible() {
    let theta = Polytope::from_box(&[
        Interval::new(1.5144634377407042, 11.008357552516095),
        Interval::new(-1.0240842288624226, 0.5478487171137658),
    ])
    .unwrap();
    let layout = RobustQpLayout {
        n_input: 3,
        input_set: InputSet::Box(vec![
            Interval::new(0.0, 0.01),
            Interval::ZERO,
            Interval::new(0.0, 5.069551259221741),
        ]),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![],
        l_clfs: vec![theta],
        relax: Some(11.775483967548425),
    };
    let mut qp = RobustQp::with_solver(layout, QpSolver::Auto).unwrap();
    let h = [
        0.9878365142085223,
        0.39652814682126,
        -0.2504207482943732,
        0.39652814682126,
        0.8996478749214497,
        -0.26453169158654355,
        -0.2504207482943732,
        -0.26453169158654355,
        1.1182813660668707,
    ];
    let l = [AffineClfRow {
        phi: vec![0.0, 87910.10613314035],
        rho: vec![
            -6.856978485809773,
            -9.041686439945641,
            0.7612147589096254,
            0.028192789310948638,
            0.0,
            -2.0692656666787994,
        ],
        sigma: 0.0,
        tau: vec![-9.908539055988483, 3.814240646533293, -1.457553930744545],
        rhs: 0.0,
    }];
    let r = qp
        .solve(&h, &[0.0; 3], Rows::new(&[], &[], &[], &l))
        .map(|s| s.delta);
    assert!(r.is_ok(), "{r:?}");
}

/// `H = I` is positive definite, but with the input box [0, 1e-9] x [0, 5] `solve` (no rows) returns
/// `Err(NotPositiveDefinite)`: the scaled `S H S / c = diag(4e-20, 1)` failed the pivot test `1e-14` relative
/// to the largest diagonal entry. The pivot tests (here and in `DenseQp`) are now relative to the pivot's own
/// diagonal entry.
#[test]
fn regression_narrow_input_not_positive_definite() {
    let layout = RobustQpLayout {
        n_input: 2,
        input_set: InputSet::Box(vec![Interval::new(0.0, 1e-9), Interval::new(0.0, 5.0)]),
        mm_barriers: 0,
        mm_clfs: 0,
        l_barriers: vec![],
        l_clfs: vec![],
        relax: None,
    };
    let mut qp = RobustQp::with_solver(layout, QpSolver::Dense).unwrap();
    let r = qp
        .solve(
            &[1.0, 0.0, 0.0, 1.0],
            &[0.0; 2],
            Rows::new(&[], &[], &[], &[]),
        )
        .map(|s| s.u.to_vec());
    assert!(r.is_ok(), "{r:?}");
}

/// A fixed first input, a narrow second one, one L barrier row that holds for every input: after a
/// `solve_max_margin` (whose active rows warm-start the next solve) the dense solver reported the second step
/// `Infeasible`, its certificate the two rows of the fixed input and two other input rows. The active row
/// `z0 >= 0` held only to 1.1e-13 (rounding of an objective scaled by 955^2 against 1), just beyond the 1e-13
/// tolerance of the opposite row `-z0 >= 0`, whose Farkas gap is exactly 0. Fixed: a row whose certificate has
/// no gap beyond rounding is set aside, and at the end it is judged with the residual of the active rows.
#[test]
fn regression_fixed_input_after_max_margin_warm_start() {
    let th = Polytope::from_box(&[
        Interval::new(2.54372632375469, 2.8556640134320714),
        Interval::new(-6.571915690336291, -5.908746701844843),
    ])
    .unwrap();
    let thd = Polytope::from_box(&[
        Interval::new(-7.806866741748022, -2.5590718741389744),
        Interval::new(-11.44430367724014, -5.6559038884147474),
    ])
    .unwrap();
    for solver in [QpSolver::Dense, QpSolver::Auto, QpSolver::Clarabel] {
        let layout = RobustQpLayout {
            n_input: 3,
            input_set: InputSet::Box(vec![
                Interval::ZERO,
                Interval::new(954.5714802007445, 955.3524946444048),
                Interval::new(3.5189955266869957, 8.62882975277401),
            ]),
            mm_barriers: 0,
            mm_clfs: 0,
            l_barriers: vec![(th.clone(), thd.clone())],
            l_clfs: vec![],
            relax: Some(0.06915306861434342),
        };
        let mut qp = RobustQp::with_solver(layout, solver).unwrap();
        let rows1 = [AffineRow {
            phi: vec![0.0, 0.0],
            rho: vec![
                0.0,
                7.771304155107492,
                0.0,
                6.825839963707054,
                0.0,
                -2.06493739781666,
            ],
            psi: vec![0.0, 0.0],
            sigma: 0.0,
            tau: vec![0.0; 3],
        }];
        let h1 = [0.001, 0.0, 0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.001];
        qp.solve(&h1, &[0.0; 3], Rows::new(&[], &[], &rows1, &[]))
            .unwrap();
        qp.solve_max_margin(&[0.0; 3], Rows::new(&[], &[], &rows1, &[]))
            .unwrap();
        let rows2 = [AffineRow {
            phi: vec![0.0, 0.0],
            rho: vec![
                0.0,
                0.0,
                3.32313591897695,
                0.0,
                -2.6752803119116275,
                2.9623487423611223,
            ],
            psi: vec![0.0, 0.0],
            sigma: 0.0,
            tau: vec![0.0; 3],
        }];
        let h2 = [
            0.15339666238998287,
            0.12297065817793179,
            0.0501425915401978,
            0.12297065817793179,
            0.13839586543122792,
            0.014769535327528036,
            0.0501425915401978,
            0.014769535327528036,
            0.14209144590298614,
        ];
        let k2 = [-0.27646353654386807, 0.0, -7.020821428470737];
        let r = qp
            .solve(&h2, &k2, Rows::new(&[], &[], &rows2, &[]))
            .map(|s| s.u.to_vec());
        let u = r.unwrap_or_else(|e| panic!("{solver:?}: {e}"));
        assert_eq!(u[0], 0.0, "{solver:?}");
    }
}

/// `G = diag(3.3, 1e300)`, rows `z0 >= 0`, `1e-139 z0 - 1.36 z1 >= 8.32`, `-5.49 z0 >= 0.5`: infeasible
/// (`z0 >= 0` and `z0 <= -0.091`). `DenseQp::solve` used to return `Optimal` with a row violated by 0.5:
/// satisfying the second row by `z0` is 1e20 times cheaper than by `z1`, so the path runs through
/// `z0 = 8e139`, and the rounding allowance of that iterate swamped the other rows. The final check of every
/// row at the answer (`dense` module documentation, "Final check") catches the violated row, and the method
/// goes on from there to the certificate of `z0 >= 0` against `-5.49 z0 >= 0.5`.
#[test]
fn regression_dense_extreme_diagonal_ratio() {
    let mut qp = DenseQp::new(2, 4);
    qp.set_objective(&[3.302159279262534, 0.0, 0.0, 1e300], &[0.0, 0.0])
        .unwrap();
    let a = [
        0.0,
        0.0,
        5.8865899760389855,
        0.0,
        9.999999999999997e-140,
        -1.361189510376269,
        -5.4884130283837695,
        0.0,
    ];
    let b = [0.0, 0.0, 8.320904687931934, 0.5];
    assert_eq!(qp.solve(&a, &b), Ok(DenseStatus::Infeasible));
}
