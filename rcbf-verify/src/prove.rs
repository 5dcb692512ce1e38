//! The proofs on a cell: the enclosures of a barrier's row over the cell ([`CellRow`]), the rigorous lower
//! bound of the row at a fixed input ([`CellRow::lower`]), the best input of an MM row in closed form, and the
//! candidate input of the joint property from the runtime's max-margin LP.
//!
//! Every bound here is computed in [`Interval`] arithmetic (outward rounding) and only its lower end is read,
//! so "lower bound ≥ 0" is a proof for every state of the cell and every $\theta \in \Theta$,
//! $\dot\theta \in \Theta_d$. The candidate inputs may come from anywhere (plain `f64`, an LP): only the check
//! is rigorous.

use rcbf_interval::Interval;
use rcbf_runtime::{BarrierMethod, Model, ParamBoxes, RobustRow, Rows};

use crate::config::Setup;
use crate::workspace::Workspace;

/// The enclosures of one barrier's row over a cell $X$ (and $\Theta \times \Theta_d$).
#[derive(Clone, Debug)]
pub(crate) enum CellRow {
    /// rCBF-MM: $[q]$ and $[L_g h]$ over $X \times \Theta \times \Theta_d$.
    Mm { q: Interval, g: Vec<Interval> },
    /// rCBF-L: the split's pieces $[\phi], [\rho], [\psi], [\sigma], [\tau]$ over $X$.
    Affine {
        phi: Vec<Interval>,
        rho: Vec<Interval>,
        psi: Vec<Interval>,
        sigma: Interval,
        tau: Vec<Interval>,
    },
}

fn finite(v: &[Interval]) -> bool {
    v.iter().all(|iv| iv.is_finite())
}

/// $\min_{G_k \in [g]} G_k u_k$ rounded down: the lower end of the interval product.
fn term_lo(g: Interval, u: f64) -> f64 {
    (g * Interval::point(u)).lo
}

/// The inputs at which the concave piecewise-linear $u_k \mapsto \min(\underline g u_k, \overline g u_k)$ can
/// be largest on $[\underline u_k, \overline u_k]$: the two ends and 0 when it lies inside.
pub(crate) fn input_candidates(u: Interval) -> impl Iterator<Item = f64> {
    let zero = (u.lo < 0.0 && 0.0 < u.hi).then_some(0.0);
    [u.lo, u.hi].into_iter().chain(zero)
}

impl CellRow {
    /// The enclosures of barrier `i` over the cell `x`; `None` when one is not finite (a pole or an undefined
    /// operation somewhere on the cell: not provable there).
    pub(crate) fn compute<M: Model + ?Sized>(
        model: &M,
        setup: &Setup,
        i: usize,
        x: &[Interval],
    ) -> Option<CellRow> {
        let (m, p) = (setup.m, setup.p);
        match setup.methods[i] {
            BarrierMethod::MixedMonotone => {
                let mut g = vec![Interval::ZERO; m];
                let boxes = ParamBoxes::new(&setup.theta, &setup.theta_dot);
                let q = model.barrier_row_box(i, x, boxes, setup.bounding[i], &mut g);
                (q.lo.is_finite() && !q.hi.is_nan() && finite(&g)).then_some(CellRow::Mm { q, g })
            }
            BarrierMethod::Affine => {
                let (mut phi, mut rho, mut psi, mut tau) = (
                    vec![Interval::ZERO; p],
                    vec![Interval::ZERO; p * m],
                    vec![Interval::ZERO; p],
                    vec![Interval::ZERO; m],
                );
                let sigma =
                    model.barrier_affine_box(i, x, &mut phi, &mut rho, &mut psi, &mut tau)?;
                let ok = sigma.is_finite() && [&phi, &rho, &psi, &tau].iter().all(|v| finite(v));
                ok.then_some(CellRow::Affine {
                    phi,
                    rho,
                    psi,
                    sigma,
                    tau,
                })
            }
        }
    }

    /// A rigorous lower bound of $\dot h + \alpha(h) = q + L_g h\,u$ over the cell, $\Theta$ and $\Theta_d$ at the
    /// fixed input `u` ($-\infty$ when it cannot be bounded).
    ///
    /// MM: $\underline q + \sum_k \min(\underline{G_k} u_k, \overline{G_k} u_k)$, each product and sum rounded
    /// down (the lower end of the interval expression). L: the interval value of
    /// $\sum_i ([\phi_i] + \sum_k [\rho_{ik}] u_k)\,\Theta_i + \sum_i [\psi_i]\,\Theta_{d,i} + [\sigma] + \sum_k
    /// [\tau_k] u_k$ over the boxes $\Theta$, $\Theta_d$, which contain the polytopes if the filter uses any.
    pub(crate) fn lower(&self, setup: &Setup, u: &[f64]) -> f64 {
        let m = setup.m;
        let v = match self {
            CellRow::Mm { q, g } => {
                let mut acc = Interval::point(q.lo);
                for (gk, &uk) in g.iter().zip(u) {
                    acc = acc + *gk * Interval::point(uk);
                }
                acc.lo
            }
            CellRow::Affine {
                phi,
                rho,
                psi,
                sigma,
                tau,
            } => {
                let mut acc = *sigma;
                for (ip, (&ph, (&ps, (&th, &thd)))) in phi
                    .iter()
                    .zip(psi.iter().zip(setup.theta.iter().zip(&setup.theta_dot)))
                    .enumerate()
                {
                    let mut c = ph;
                    for (k, &uk) in u.iter().enumerate() {
                        c = c + rho[ip * m + k] * Interval::point(uk);
                    }
                    acc = acc + c * th + ps * thd;
                }
                for (tk, &uk) in tau.iter().zip(u) {
                    acc = acc + *tk * Interval::point(uk);
                }
                acc.lo
            }
        };
        if v.is_nan() {
            f64::NEG_INFINITY
        } else {
            v
        }
    }

    /// The row as an MM row: itself, or for an L row the relaxation
    /// $[q] = \sum_i [\phi_i]\Theta_i + \sum_i [\psi_i]\Theta_{d,i} + [\sigma]$,
    /// $[G_k] = \sum_i [\rho_{ik}]\Theta_i + [\tau_k]$ (valid, looser than the L bound at a fixed input).
    pub(crate) fn as_mm(&self, setup: &Setup) -> (Interval, Vec<Interval>) {
        let m = setup.m;
        match self {
            CellRow::Mm { q, g } => (*q, g.clone()),
            CellRow::Affine {
                phi,
                rho,
                psi,
                sigma,
                tau,
            } => {
                let mut q = *sigma;
                let mut g = tau.clone();
                for (ip, (&th, &thd)) in setup.theta.iter().zip(&setup.theta_dot).enumerate() {
                    q = q + phi[ip] * th + psi[ip] * thd;
                    for (k, gk) in g.iter_mut().enumerate() {
                        *gk = *gk + rho[ip * m + k] * th;
                    }
                }
                (q, g)
            }
        }
    }

    /// The best input of the row as an MM row ([`CellRow::as_mm`]) in closed form: the maximum over a box
    /// $\mathcal U$ of $\underline q + \sum_k \min(\underline{G_k} u_k, \overline{G_k} u_k)$ separates per input,
    /// and each summand, concave and piecewise linear in $u_k$, is largest at an end of $[\underline u_k,
    /// \overline u_k]$ or at 0. Exact for an MM row (up to the rounding of the comparison), a good candidate for
    /// an L row.
    pub(crate) fn best_u(&self, setup: &Setup) -> Vec<f64> {
        let (_, g) = self.as_mm(setup);
        g.iter()
            .zip(&setup.input)
            .map(|(&gk, &uk)| {
                let mut best = (f64::NEG_INFINITY, uk.lo);
                for c in input_candidates(uk) {
                    let t = term_lo(gk, c);
                    if t > best.0 {
                        best = (t, c);
                    }
                }
                best.1
            })
            .collect()
    }
}

/// The corners of the input box, when there are at most 16 (tried as candidates for L rows, whose best input
/// need not be the MM relaxation's).
pub(crate) fn input_corners(setup: &Setup) -> Vec<Vec<f64>> {
    let m = setup.m;
    if m > 4 {
        return Vec::new();
    }
    (0..1usize << m)
        .map(|bits| {
            (0..m)
                .map(|k| {
                    if bits >> k & 1 == 1 {
                        setup.input[k].hi
                    } else {
                        setup.input[k].lo
                    }
                })
                .collect()
        })
        .collect()
}

/// The first of `candidates` at which the row's rigorous lower bound is $\ge 0$.
pub(crate) fn prove_with<'c>(
    row: &CellRow,
    setup: &Setup,
    candidates: impl IntoIterator<Item = &'c Vec<f64>>,
) -> Option<Vec<f64>> {
    candidates
        .into_iter()
        .find(|u| row.lower(setup, u) >= 0.0)
        .cloned()
}

/// The joint candidate on a cell: the input of the runtime's max-margin LP over the MM forms of the rows
/// ([`CellRow::as_mm`]: `RobustRow { g_lo, g_hi, rhs: -q.lo }`), which maximises the smallest normalised margin.
/// Its arithmetic is plain `f64`: the caller checks the answer rigorously. `None` when the LP fails.
pub(crate) fn joint_candidate(
    ws: &mut Workspace,
    setup: &Setup,
    rows: &[&CellRow],
) -> Option<Vec<f64>> {
    let mm: Vec<RobustRow> = rows
        .iter()
        .map(|r| {
            let (q, g) = r.as_mm(setup);
            RobustRow {
                g_lo: g.iter().map(|iv| iv.lo).collect(),
                g_hi: g.iter().map(|iv| iv.hi).collect(),
                rhs: -q.lo,
            }
        })
        .collect();
    let reference: Vec<f64> = setup.input.iter().map(|iv| iv.mid()).collect();
    let qp = ws.qp(setup, mm.len(), 0)?;
    let sol = qp
        .solve_max_margin(&reference, Rows::new(&mm, &[], &[], &[]))
        .ok()?;
    Some(
        sol.u
            .iter()
            .zip(&setup.input)
            .map(|(&u, iv)| u.clamp(iv.lo, iv.hi))
            .collect(),
    )
}
