//! The vertices of a polytope, by brute force over the square subsystems of its rows (see
//! [`Polytope::vertices`]); each system is factorised once by nalgebra's LU ([`crate::linalg::Lu`]) and its
//! solution refined with residuals in twice the working precision.

use super::{max_abs, Polytope, VERTEX_REACH_TOL, VERTEX_TOL};
use crate::linalg::Lu;

/// Pivots of the normalised square systems of [`Polytope::vertices`] below this count as singular (`64 eps`:
/// with iterative refinement, systems up to a condition number of about `1e14` are still solved accurately).
const PIVOT_TOL: f64 = 64.0 * f64::EPSILON;

impl Polytope {
    /// Number of row subsets that [`Polytope::vertices`] examines ($\binom{\mathrm{rows}}{\mathrm{dim}}$,
    /// saturating; $2^{\mathrm{dim}}$ corners for a box).
    pub fn vertex_enumeration_cost(&self) -> u64 {
        if self.is_box {
            return 1u64.checked_shl(self.dim as u32).unwrap_or(u64::MAX);
        }
        let (n, k) = (self.rows() as u64, self.dim as u64);
        if k > n {
            return 0;
        }
        let k = k.min(n - k);
        let mut c: u64 = 1;
        for i in 0..k {
            // c * (n - i) / (i + 1) stays an integer at every step.
            c = match c.checked_mul(n - i) {
                Some(v) => v / (i + 1),
                None => return u64::MAX,
            };
        }
        c
    }

    /// The vertices, by brute force: for a box its (deduplicated) corners; otherwise every subset of `dim` rows
    /// whose square system, normalised to largest entry 1 per row, is nonsingular (Gaussian elimination with
    /// partial pivoting; pivots below `64 eps` count as singular) gives a candidate. Each candidate is refined
    /// by two steps of iterative refinement with residuals computed in twice the working precision (FMA), so
    /// that it is accurate even next to rows of very different scales, and kept when it satisfies every row
    /// within [`VERTEX_TOL`] ([`Polytope::contains`]); candidates closer than `VERTEX_TOL * (1 + max |z|)` in
    /// max-norm are merged. Cost: [`Polytope::vertex_enumeration_cost`] systems — fine for `dim <= 6` and a few
    /// dozen rows.
    ///
    /// A posteriori check: every coordinate minimum and maximum of a polytope is attained at a vertex, so the
    /// list must reach Clarabel's coordinate optima from [`Polytope::new`] within
    /// `VERTEX_REACH_TOL * (1 + max_j |bbox_j|)` ([`VERTEX_REACH_TOL`]). If it does not (a vertex was lost, e.g.
    /// to a system too ill-conditioned for `f64`), the corners of [`Polytope::bounding_box`] are returned
    /// instead: points outside the set, but their hull contains it, so minima over them are conservative. The
    /// check is necessary, not sufficient: a lost vertex that is not extreme in any coordinate direction is
    /// not detected.
    pub fn vertices(&self) -> Vec<Vec<f64>> {
        if self.is_box {
            return self.bbox_corners();
        }
        let found = self.candidate_vertices();
        if self.vertices_reach(&found) {
            found
        } else {
            self.bbox_corners()
        }
    }

    /// The deduplicated corners of the bounding box.
    fn bbox_corners(&self) -> Vec<Vec<f64>> {
        let n = self.dim;
        let mut out: Vec<Vec<f64>> = Vec::new();
        for mask in 0u64..(1u64 << n) {
            let z = (0..n)
                .map(|j| {
                    if mask >> j & 1 == 1 {
                        self.bbox[j].hi
                    } else {
                        self.bbox[j].lo
                    }
                })
                .collect();
            push_vertex(z, &mut out);
        }
        out
    }

    /// Whether `v` reaches every coordinate optimum of the LPs (see [`Polytope::vertices`]).
    fn vertices_reach(&self, v: &[Vec<f64>]) -> bool {
        if v.is_empty() {
            return false;
        }
        let scale = 1.0 + self.bbox.iter().fold(0.0f64, |a, iv| a.max(iv.mag()));
        let tol = VERTEX_REACH_TOL * scale;
        self.reach.iter().enumerate().all(|(j, r)| {
            let lo = v.iter().map(|z| z[j]).fold(f64::INFINITY, f64::min);
            let hi = v.iter().map(|z| z[j]).fold(f64::NEG_INFINITY, f64::max);
            lo <= r.lo + tol && hi >= r.hi - tol
        })
    }

    /// The feasible basic solutions (see [`Polytope::vertices`]), before the a posteriori check.
    fn candidate_vertices(&self) -> Vec<Vec<f64>> {
        let n = self.dim;
        let mut out: Vec<Vec<f64>> = Vec::new();
        let r = self.rows();
        if n > r {
            return out;
        }
        // Normalised copies of the rows.
        let mut an = self.a.clone();
        let mut bn = self.b.clone();
        for (row, bk) in an.chunks_exact_mut(n).zip(bn.iter_mut()) {
            let m = max_abs(row);
            if m > 0.0 {
                row.iter_mut().for_each(|v| *v /= m);
                *bk /= m;
            }
        }
        let mut idx: Vec<usize> = (0..n).collect();
        let mut sys = vec![0.0; n * n];
        let mut rhs = vec![0.0; n];
        let mut z = vec![0.0; n];
        let mut d = vec![0.0; n];
        loop {
            for (i, &k) in idx.iter().enumerate() {
                sys[i * n..(i + 1) * n].copy_from_slice(&an[k * n..(k + 1) * n]);
                rhs[i] = bn[k];
            }
            if let Some(lu) = Lu::factor(&sys, n, PIVOT_TOL) {
                lu.solve(&rhs, &mut z);
                for _ in 0..2 {
                    if !z.iter().all(|v| v.is_finite()) {
                        break;
                    }
                    let res: Vec<f64> = (0..n)
                        .map(|i| residual(&sys[i * n..(i + 1) * n], rhs[i], &z))
                        .collect();
                    lu.solve(&res, &mut d);
                    if d.iter().all(|v| *v == 0.0) {
                        break;
                    }
                    z.iter_mut().zip(&d).for_each(|(z, d)| *z += d);
                }
                if self.contains(&z, VERTEX_TOL) {
                    push_vertex(z.clone(), &mut out);
                }
            }
            // Next combination in lexicographic order.
            let mut i = n;
            loop {
                if i == 0 {
                    return out;
                }
                i -= 1;
                if idx[i] < r - n + i {
                    break;
                }
            }
            idx[i] += 1;
            for l in i + 1..n {
                idx[l] = idx[l - 1] + 1;
            }
        }
    }
}

/// Appends `z` unless a vertex closer than `VERTEX_TOL * (1 + max |z|)` in max-norm is already there.
fn push_vertex(z: Vec<f64>, out: &mut Vec<Vec<f64>>) {
    let scale = 1.0 + max_abs(&z);
    let dup = out.iter().any(|w| {
        w.iter()
            .zip(&z)
            .all(|(a, b)| (a - b).abs() <= VERTEX_TOL * scale)
    });
    if !dup {
        out.push(z);
    }
}

/// `b - row . z`, with the products (FMA) and the sums compensated: as if computed in twice the working
/// precision, for iterative refinement.
fn residual(row: &[f64], b: f64, z: &[f64]) -> f64 {
    let (mut s, mut c) = (b, 0.0f64);
    for (&a, &x) in row.iter().zip(z) {
        let p = -a * x;
        let pe = (-a).mul_add(x, -p);
        let t = s + p;
        let bb = t - s;
        let se = (s - (t - bb)) + (p - bb);
        s = t;
        c += pe + se;
    }
    s + c
}
