//! Counterexamples: at a state, is it in a band, and can an input meet the robust row there as the filter
//! forms it? ([`PointRow`], [`point_in_band`], [`PointRow::margin`], [`joint_margin`]), and the worst
//! parameter of a counterexample ([`worst_parameter`]).
//!
//! The rows are those of the filter at the state: for MM the enclosures of [`Model::barrier_row`] over
//! $\Theta \times \Theta_d$ with the barrier's bounding, for L the split of [`Model::barrier_affine`] with the
//! boxes $\Theta$, $\Theta_d$.

use rcbf_interval::Interval;
use rcbf_runtime::{AffineRow, BarrierMethod, Model, ParamBoxes, RobustRow, Rows};

use crate::config::Setup;
use crate::prove::{input_candidates, input_corners};
use crate::sample::SplitMix;
use crate::workspace::Workspace;

/// Tolerance on the normalised margin $t$ of the max-margin LP below which it counts as negative:
/// $10^{-6}(4m + 1) + 10^{-9}$. The LP is regularised by $\tfrac{\epsilon}{2}(\|\tilde u - \tilde k\|^2 + t^2)$
/// with $\epsilon = 10^{-6}$, and the runtime documents that its $t$ is then within $\tfrac{\epsilon}{2}(4m+1)$
/// of the largest achievable; twice that, plus the solver's own accuracy, keeps a feasible state from being
/// reported as a counterexample because of the regularisation.
pub(crate) fn lp_tolerance(m: usize) -> f64 {
    1e-6 * (4 * m + 1) as f64 + 1e-9
}

/// Relative tolerance of an L row's margin computed in `f64` (the maximum over the inputs of the exact
/// minimum over the boxes): a counterexample needs a margin below $-10^{-9}$ times the magnitude of the row's
/// terms, far above the rounding of a sum of a few products.
const L_TOL: f64 = 1e-9;

/// A barrier's row at one state, as the filter forms it.
#[derive(Clone, Debug)]
pub(crate) enum PointRow {
    Mm(RobustRow),
    Affine(AffineRow),
}

/// The parameter points at which $h$ and the true row are evaluated: every vertex of the box (when there are at
/// most `cap`), else `cap` pseudo-random vertices; and the centre.
fn vertices(b: &[Interval], cap: usize, seed: u64) -> Vec<Vec<f64>> {
    let p = b.len();
    let mut out = vec![b.iter().map(|iv| iv.mid()).collect::<Vec<f64>>()];
    let vertex = |bits: u64| -> Vec<f64> {
        (0..p)
            .map(|i| {
                if bits >> (i % 64) & 1 == 1 {
                    b[i].hi
                } else {
                    b[i].lo
                }
            })
            .collect()
    };
    if p < 63 && (1usize << p) <= cap {
        out.extend((0..1u64 << p).map(vertex));
    } else {
        let mut rng = SplitMix(seed);
        for _ in 0..cap {
            let v: Vec<f64> = (0..p)
                .map(|i| {
                    if rng.next_u64() & 1 == 1 {
                        b[i].hi
                    } else {
                        b[i].lo
                    }
                })
                .collect();
            out.push(v);
        }
    }
    out
}

/// Whether the state `x` is in barrier `i`'s band: some $\theta \in \Theta$ with $0 \le h(x, \theta) \le
/// \varepsilon$ (or $h \ge 0$ for the safe set). Decided from point values of $h$ at the centre and the
/// vertices of $\Theta$ (at most 64 of them), not from the enclosure, which may reach into $[0, \varepsilon]$
/// without any $\theta$ doing so: a sample in $[0, \varepsilon]$ is such a $\theta$, and so is, by continuity of
/// $h$ in $\theta$, a point between a sample below 0 and one above ε. So a state counts only if it is in the
/// band.
pub(crate) fn point_in_band<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    i: usize,
    x: &[f64],
) -> bool {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for th in vertices(&setup.theta, 64, 0x7e7a) {
        let h = model.barrier(i, x, &th);
        if !h.is_nan() {
            lo = lo.min(h);
            hi = hi.max(h);
        }
    }
    hi >= 0.0 && (setup.safe_set || lo <= setup.eps[i])
}

impl PointRow {
    /// Barrier `i`'s row at `x`; `None` when it is not finite (the filter reports an error there, not an
    /// infeasible step).
    pub(crate) fn at<M: Model + ?Sized>(
        model: &M,
        setup: &Setup,
        i: usize,
        x: &[f64],
    ) -> Option<PointRow> {
        let (m, p) = (setup.m, setup.p);
        match setup.methods[i] {
            BarrierMethod::MixedMonotone => {
                let mut lg = vec![Interval::ZERO; m];
                let boxes = ParamBoxes::new(&setup.theta, &setup.theta_dot);
                let q = model.barrier_row(i, x, boxes, setup.bounding[i], &mut lg);
                let ok = q.lo.is_finite() && lg.iter().all(|g| g.is_finite());
                ok.then(|| {
                    PointRow::Mm(RobustRow {
                        g_lo: lg.iter().map(|g| g.lo).collect(),
                        g_hi: lg.iter().map(|g| g.hi).collect(),
                        rhs: -q.lo,
                    })
                })
            }
            BarrierMethod::Affine => {
                let mut r = AffineRow {
                    phi: vec![0.0; p],
                    rho: vec![0.0; p * m],
                    psi: vec![0.0; p],
                    sigma: 0.0,
                    tau: vec![0.0; m],
                };
                r.sigma =
                    model.barrier_affine(i, x, &mut r.phi, &mut r.rho, &mut r.psi, &mut r.tau)?;
                let ok = r.sigma.is_finite()
                    && [&r.phi, &r.rho, &r.psi, &r.tau]
                        .iter()
                        .all(|v| v.iter().all(|x| x.is_finite()));
                ok.then_some(PointRow::Affine(r))
            }
        }
    }

    /// The row's value at `u` in `f64`, minimised over the boxes: MM $\min_G G u - \mathrm{rhs}$; L the closed
    /// form $\sum_i \min(\underline\theta_i c_i, \overline\theta_i c_i) + \sum_i \min(\underline{\dot\theta}_i
    /// \psi_i, \overline{\dot\theta}_i \psi_i) + \sigma + \tau u$ with $c = \phi + \rho u$.
    pub(crate) fn value(&self, setup: &Setup, u: &[f64]) -> f64 {
        match self {
            PointRow::Mm(r) => r.min_gu(u) - r.rhs,
            PointRow::Affine(r) => {
                let m = setup.m;
                let mut v = r.sigma;
                for (ip, (th, thd)) in setup.theta.iter().zip(&setup.theta_dot).enumerate() {
                    let rho = &r.rho[ip * m..(ip + 1) * m];
                    let c = r.phi[ip] + rho.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
                    v += (th.lo * c).min(th.hi * c) + (thd.lo * r.psi[ip]).min(thd.hi * r.psi[ip]);
                }
                v + r.tau.iter().zip(u).map(|(a, b)| a * b).sum::<f64>()
            }
        }
    }

    /// The magnitude of the row's terms at `u` (the scale of [`L_TOL`]).
    fn magnitude(&self, setup: &Setup, u: &[f64]) -> f64 {
        match self {
            PointRow::Mm(r) => {
                r.rhs.abs() + r.g_lo.iter().chain(&r.g_hi).map(|g| g.abs()).sum::<f64>()
            }
            PointRow::Affine(r) => {
                let m = setup.m;
                let mut s = r.sigma.abs();
                for (ip, (th, thd)) in setup.theta.iter().zip(&setup.theta_dot).enumerate() {
                    let rho = &r.rho[ip * m..(ip + 1) * m];
                    let c = r.phi[ip].abs()
                        + rho.iter().zip(u).map(|(a, b)| (a * b).abs()).sum::<f64>();
                    s += th.mag() * c + thd.mag() * r.psi[ip].abs();
                }
                s + r.tau.iter().zip(u).map(|(a, b)| (a * b).abs()).sum::<f64>()
            }
        }
    }

    /// The robust margin at this state, the largest value of the row over $u \in \mathcal U$, with the input
    /// that attains it and whether it is a counterexample (`refuted`).
    ///
    /// MM: in closed form, per input over the ends of $\mathcal U_k$ and 0, and `refuted` when an upper bound
    /// of the exact margin computed with upward rounding is below 0 (no tolerance: no input meets this row).
    /// L with one input: the maximum of the concave piecewise-linear value over the ends of $\mathcal U$ and the
    /// breakpoints $-\phi_i / \rho_i$ inside it; with several inputs the runtime's max-margin LP (and the corners
    /// of $\mathcal U$). `refuted` when the margin is below $-10^{-9}$ times the magnitude of the row's terms
    /// (and, from the LP, its normalised margin below [`lp_tolerance`]).
    pub(crate) fn margin(&self, ws: &mut Workspace, setup: &Setup) -> PointMargin {
        match self {
            PointRow::Mm(r) => {
                let mut u = Vec::with_capacity(setup.m);
                let mut upper = Interval::point(-r.rhs);
                for ((&lo, &hi), &uk) in r.g_lo.iter().zip(&r.g_hi).zip(&setup.input) {
                    let (mut best, mut best_up, mut arg) =
                        (f64::NEG_INFINITY, f64::NEG_INFINITY, uk.lo);
                    for c in input_candidates(uk) {
                        let t = (lo * c).min(hi * c);
                        let up = (Interval::point(lo) * Interval::point(c))
                            .hi
                            .min((Interval::point(hi) * Interval::point(c)).hi);
                        best_up = best_up.max(up);
                        if t > best {
                            best = t;
                            arg = c;
                        }
                    }
                    upper = upper + Interval::point(best_up);
                    u.push(arg);
                }
                let margin = self.value(setup, &u);
                PointMargin {
                    margin,
                    refuted: upper.hi < 0.0,
                    u,
                }
            }
            PointRow::Affine(r) => {
                let m = setup.m;
                let mut cands: Vec<Vec<f64>> = input_corners(setup);
                let mut lp_ok = true;
                if m == 1 {
                    let uk = setup.input[0];
                    cands.extend(input_candidates(uk).map(|c| vec![c]));
                    for ip in 0..setup.p {
                        if r.rho[ip] != 0.0 {
                            let b = -r.phi[ip] / r.rho[ip];
                            if uk.contains(b) {
                                cands.push(vec![b]);
                            }
                        }
                    }
                } else {
                    lp_ok = false;
                    if let Some((t, u)) = joint_lp(ws, setup, &[self]) {
                        lp_ok = t < -lp_tolerance(m);
                        cands.push(u);
                    }
                }
                let mut best = (f64::NEG_INFINITY, vec![0.0; m]);
                for u in cands {
                    let v = self.value(setup, &u);
                    if v > best.0 {
                        best = (v, u);
                    }
                }
                let (margin, u) = best;
                let tol = L_TOL * self.magnitude(setup, &u).max(1.0);
                PointMargin {
                    margin,
                    refuted: lp_ok && margin < -tol,
                    u,
                }
            }
        }
    }
}

/// The robust margin of one row at a state.
#[derive(Clone, Debug)]
pub(crate) struct PointMargin {
    /// The largest value of the row over $\mathcal U$ found (row units).
    pub(crate) margin: f64,
    /// The input that attains it.
    pub(crate) u: Vec<f64>,
    /// Whether no input meets the row (see [`PointRow::margin`]).
    pub(crate) refuted: bool,
}

/// The runtime's max-margin LP over `rows` (MM first, then L, in the layout's order): the smallest normalised
/// margin $t$ and the input; `None` when the LP fails.
pub(crate) fn joint_lp(
    ws: &mut Workspace,
    setup: &Setup,
    rows: &[&PointRow],
) -> Option<(f64, Vec<f64>)> {
    let mm: Vec<RobustRow> = rows
        .iter()
        .filter_map(|r| match r {
            PointRow::Mm(r) => Some(r.clone()),
            PointRow::Affine(_) => None,
        })
        .collect();
    let l: Vec<AffineRow> = rows
        .iter()
        .filter_map(|r| match r {
            PointRow::Affine(r) => Some(r.clone()),
            PointRow::Mm(_) => None,
        })
        .collect();
    let reference: Vec<f64> = setup.input.iter().map(|iv| iv.mid()).collect();
    let qp = ws.qp(setup, mm.len(), l.len())?;
    let sol = qp
        .solve_max_margin(&reference, Rows::new(&mm, &[], &l, &[]))
        .ok()?;
    let u = sol
        .u
        .iter()
        .zip(&setup.input)
        .map(|(&u, iv)| u.clamp(iv.lo, iv.hi))
        .collect();
    sol.t.is_finite().then_some((sol.t, u))
}

/// The joint margin at a state of several bands: the max-margin LP's $t$ and input, and whether it is a
/// counterexample: $t$ below [`lp_tolerance`] and, re-checked, some row's value at the input below 0.
pub(crate) fn joint_margin(
    ws: &mut Workspace,
    setup: &Setup,
    rows: &[&PointRow],
) -> Option<PointMargin> {
    let (t, u) = joint_lp(ws, setup, rows)?;
    let worst = rows
        .iter()
        .map(|r| r.value(setup, &u))
        .fold(f64::INFINITY, f64::min);
    Some(PointMargin {
        margin: t,
        refuted: t < -lp_tolerance(setup.m) && worst < 0.0,
        u,
    })
}

/// The worst parameter of a counterexample: among the vertices and centre of $\Theta \times \Theta_d$ (at most
/// 4096 pairs, else pseudo-random vertices) and 16 fixed interior points, the pair and barrier with the smallest
/// true point value
/// $q(x, \theta, \dot\theta) + L_g h(x, \theta)\,u$ of [`Model::barrier_point`] at the input `u`.
pub(crate) fn worst_parameter<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    barriers: &[usize],
    x: &[f64],
    u: &[f64],
) -> (usize, Vec<f64>, Vec<f64>, f64) {
    let (m, p) = (setup.m, setup.p);
    let mut lg = vec![0.0; m];
    let mut dh = vec![0.0; p];
    let mut both = setup.theta.clone();
    both.extend_from_slice(&setup.theta_dot);
    let mut best = (barriers[0], Vec::new(), Vec::new(), f64::INFINITY);
    // The vertices, and 16 fixed pseudo-random interior points: the true value need not be smallest at a
    // vertex (it is linear in θ̇ but not in general in θ).
    let mut points = vertices(&both, 4096, 0x3057);
    let mut rng = SplitMix(0x1e55);
    for _ in 0..16 {
        points.push(
            both.iter()
                .map(|&iv| crate::sample::lerp(iv, rng.unit()))
                .collect(),
        );
    }
    for v in points {
        let (th, thd) = v.split_at(p);
        for &i in barriers {
            let pt = model.barrier_point(i, x, th, thd, &mut lg, &mut dh);
            let val = pt.q + lg.iter().zip(u).map(|(g, u)| g * u).sum::<f64>();
            if val < best.3 || best.1.is_empty() {
                best = (i, th.to_vec(), thd.to_vec(), val);
            }
        }
    }
    best
}
