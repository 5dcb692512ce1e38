//! The joint bound of a robust row in $u$, and the subdivision of a parameter box.
//!
//! # The joint bound
//!
//! The robust condition of a barrier at a state $x$ is
//! $m(u) = \min_{z \in Z} F(z, u) \ge 0$ with $z = (\theta, \dot\theta)$, $Z = \Theta \times \Theta_d$ and
//! $F(z, u) = q(z) + L_g h(z)\,u$. The rCBF-MM row (5) bounds $q$ and $L_g h$ separately over $Z$:
//! $m(u) \ge \underline q + \min_{G \in [L_g h]} G u$, which loses the dependence of both on the same $z$.
//! The joint bound keeps it: by the mean-value theorem along the coordinates relaxed one at a time (the
//! mixed-centred form of `bounds`, applied to $F(\cdot, u)$ for a fixed $u$), with $z^0$ the centre of $Z$ and
//! $B_j$ the box in which coordinates $1..j$ range over $Z$ and the others sit at $z^0$,
//!
//! $$F(z, u) = F(z^0, u) + \sum_j \partial_j F(\xi_j, u)\,(z_j - z^0_j), \qquad \xi_j \in B_j,$$
//!
//! and $\partial_j F(\xi, u) = \partial_j q(\xi) + \sum_k \partial_j (L_g h)_k(\xi)\,u_k \in
//! G_j(u) = \[\partial_j q\](B_j) + \sum_k \[\partial_j (L_g h)_k\](B_j)\,u_k$, an interval whose ends are concave
//! (lower) and convex (upper) piecewise-linear functions of $u$. Hence, for every $u$,
//!
//! $$m(u) \ge L(u) = \underline{\Big(\[F\](z^0, u) + \sum_j G_j(u)\,(Z_j - z^0_j)\Big)},$$
//!
//! evaluated in outward-rounded interval arithmetic ([`lower_bound`]). $L$ is concave in $u$ (real
//! arithmetic: a sum of minima of affine functions), so $\{u : L(u) \ge 0\}$ is convex, and it is an
//! intersection of finitely many half-spaces, one per choice of branch in each minimum. The controller enforces
//! it by cutting planes ([`cut`]): at a candidate $u^*$ the affine piece $\ell$ that is active there satisfies
//! $\ell \ge L$ everywhere and $\ell(u^*) = L(u^*)$ (up to rounding), so adding $\ell(u) \ge 0$ removes
//! $u^*$ when $L(u^*) < 0$ and removes no point of $\{L \ge 0\}$. A cut is an outer approximation: the
//! controller accepts an answer only after [`lower_bound`] (rigorous) certifies it.
//!
//! The premise of the mean-value theorem (q and $L_g h$ continuous on $Z$ with bounded derivatives) is checked
//! exactly as for the enclosure forms: the generated `Model::barrier_joint` tests every singular place of $q$
//! and of each $L_g h$ entry over $Z$ and returns `false` (no joint bound) when one may lie in $Z$, and
//! [`joint_columns`] returns `false` when a column or a centre value is not finite.
//!
//! # Subdivision
//!
//! $m(u) \ge 0$ holds iff $\min_{z \in C} F(z, u) \ge 0$ on every cell $C$ of a partition (or cover) of $Z$,
//! so the joint bound of a cover is the minimum over the cells of their joint bounds, still concave in $u$;
//! on a cell of half the width the remainder of the mean-value form falls by about half. For a `bound` item
//! the enclosure over $Z$ is the hull of the enclosures over the cells ([`subdivide`]).

use rcbf_interval::Interval;

/// The most coordinates of $z$ that [`subdivide`] and the controller's cells handle (larger boxes are not
/// subdivided).
pub const MAX_DIM: usize = 32;

/// The most cells of [`subdivide`].
pub const MAX_CELLS: usize = 64;

/// The expansion point of coordinate `b`: its midpoint as a point interval (the centre the enclosure forms use).
#[inline]
pub fn centre(b: Interval) -> Interval {
    Interval::point(b.mid())
}

/// $Z_j - z^0_j$ for the centre $z^0$ of [`centre`]; `[0, 0]` for a coordinate of zero width.
#[inline]
pub fn offset(b: Interval) -> Interval {
    if b.lo == b.hi {
        Interval::ZERO
    } else {
        b - centre(b)
    }
}

/// The data of the joint bound from the generated evaluators (used by generated code; not a public API).
///
/// `zb` is the box $Z$ (dimension d); `eval(box, out)` writes the natural enclosures of the barrier's K
/// quantities over a box, `jcol(box, j, out)` column j of their Jacobian; `idx` (length $1 + m$) names which of
/// the K quantities are $q$ and the $L_g h$ entries. Writes `center` ($1 + m$: $[q](z^0)$, $[L_g h](z^0)$) and
/// `cols` ($d(1 + m)$, row-major by coordinate: the mixed-centred columns $[\partial_j q](B_j)$,
/// $[\partial_j L_g h](B_j)$, zero for a coordinate of zero width). `corner` (d) and `vals` (K) are scratch.
/// Returns `false` if a value is not finite (then no joint bound may be formed).
#[doc(hidden)]
#[allow(clippy::too_many_arguments)]
pub fn joint_columns<E, C>(
    zb: &[Interval],
    idx: &[usize],
    corner: &mut [Interval],
    vals: &mut [Interval],
    mut eval: E,
    mut jcol: C,
    center: &mut [Interval],
    cols: &mut [Interval],
) -> bool
where
    E: FnMut(&[Interval], &mut [Interval]),
    C: FnMut(&[Interval], usize, &mut [Interval]),
{
    let w = idx.len();
    for (c, b) in corner.iter_mut().zip(zb) {
        *c = centre(*b);
    }
    eval(corner, vals);
    for (o, &k) in center.iter_mut().zip(idx) {
        *o = vals[k];
        if !o.is_finite() {
            return false;
        }
    }
    for (j, b) in zb.iter().enumerate() {
        let col = &mut cols[j * w..(j + 1) * w];
        if b.lo == b.hi {
            col.fill(Interval::ZERO);
            continue;
        }
        corner[j] = *b;
        jcol(corner, j, vals);
        for (o, &k) in col.iter_mut().zip(idx) {
            *o = vals[k];
            if !o.is_finite() {
                return false;
            }
        }
    }
    true
}

/// The interval $\[F\](z^0, u) + \sum_j G_j(u)(Z_j - z^0_j)$ of the module docs, outward-rounded: its lower end
/// is [`lower_bound`]. `center` ($1 + m$), `cols` ($d(1+m)$), `dz` (d, from [`offset`]), `u` (m).
pub fn enclosure(center: &[Interval], cols: &[Interval], dz: &[Interval], u: &[f64]) -> Interval {
    let w = center.len();
    let mut s = center[0];
    for (c, &uk) in center[1..].iter().zip(u) {
        s = s + *c * Interval::point(uk);
    }
    for (j, d) in dz.iter().enumerate() {
        if d.lo == 0.0 && d.hi == 0.0 {
            continue;
        }
        let col = &cols[j * w..(j + 1) * w];
        let mut g = col[0];
        for (c, &uk) in col[1..].iter().zip(u) {
            g = g + *c * Interval::point(uk);
        }
        s = s + g * *d;
    }
    s
}

/// A rigorous lower bound of $\min_{z \in Z} F(z, u)$ (module docs): the lower end of [`enclosure`].
pub fn lower_bound(center: &[Interval], cols: &[Interval], dz: &[Interval], u: &[f64]) -> f64 {
    enclosure(center, cols, dz, u).lo
}

/// $\min(a\,v)$ over the ends of the interval `a` for a fixed `v`, as the chosen end: the end that gives the
/// lower product.
#[inline]
fn low_end(a: Interval, v: f64) -> f64 {
    if v >= 0.0 {
        a.lo
    } else {
        a.hi
    }
}

#[inline]
fn high_end(a: Interval, v: f64) -> f64 {
    if v >= 0.0 {
        a.hi
    } else {
        a.lo
    }
}

/// The affine piece of the concave bound that is active at `u`: writes its gradient to `a` (m) and returns
/// its constant, so that $\ell(v) = \mathrm{const} + a \cdot v$. In real arithmetic $\ell \ge L$ everywhere and
/// $\ell(u) = L(u)$; computed in plain `f64` (a cut only guides the solver, it certifies nothing).
pub fn cut(
    center: &[Interval],
    cols: &[Interval],
    dz: &[Interval],
    u: &[f64],
    a: &mut [f64],
) -> f64 {
    let w = center.len();
    let mut c0 = center[0].lo;
    for ((ak, c), &uk) in a.iter_mut().zip(&center[1..]).zip(u) {
        *ak = low_end(*c, uk);
    }
    for (j, d) in dz.iter().enumerate() {
        if d.lo == 0.0 && d.hi == 0.0 {
            continue;
        }
        let col = &cols[j * w..(j + 1) * w];
        // G_j(u) = [glo(u), ghi(u)], each end affine on the orthant of u.
        let (mut glo, mut ghi) = (col[0].lo, col[0].hi);
        for (c, &uk) in col[1..].iter().zip(u) {
            glo += low_end(*c, uk) * uk;
            ghi += high_end(*c, uk) * uk;
        }
        // min over g in [glo, ghi], e in [d.lo, d.hi] of g e is at a corner: glo with e >= 0 or ghi with
        // e <= 0 (the other two corners are never below these). Only those two pairs keep the piece above
        // the bound: glo's piece is >= glo (times e >= 0), ghi's piece is <= ghi (times e <= 0).
        let cands = [
            (glo, d.hi, false),
            (ghi, d.lo, true),
            (glo, d.lo, false),
            (ghi, d.hi, true),
        ];
        let mut best = (f64::INFINITY, 0.0, false);
        for (g, e, hi) in cands {
            let allowed = if hi { e <= 0.0 } else { e >= 0.0 };
            if allowed && g * e < best.0 {
                best = (g * e, e, hi);
            }
        }
        let (_, e, hi) = best;
        let c_end = if hi { col[0].hi } else { col[0].lo };
        c0 += c_end * e;
        for ((ak, c), &uk) in a.iter_mut().zip(&col[1..]).zip(u) {
            let end = if hi {
                high_end(*c, uk)
            } else {
                low_end(*c, uk)
            };
            *ak += end * e;
        }
    }
    c0
}

/// The hull of `enclose` over a cover of `bx` by at most `cells` boxes (at most [`MAX_CELLS`]; `bx` of at most
/// [`MAX_DIM`] coordinates, else `enclose(bx)`), bisecting only the coordinates that matter: first, for each
/// coordinate of nonzero width, the enclosure with that coordinate collapsed to its midpoint measures how much
/// of the width it causes (d more evaluations; [`subdivide_along`] skips them when the coordinates are
/// known); a coordinate that causes none is never split. Then, until there are `cells` cells, the cell whose
/// enclosure is widest is bisected at the midpoint of the coordinate with the largest
/// (effect × the cell's share of its width). Each cell's enclosure is intersected with its parent's (both
/// contain the cell's range). Deterministic, no allocation.
///
/// Valid for any rigorous `enclose` (the range over `bx` is the union of the ranges over the cells). A
/// quantity undefined on a cell (an enclosure with a NaN end) makes the result undefined; a result that is
/// unbounded stays unbounded.
///
/// ```
/// use rcbf_interval::Interval;
/// // t − t² over [0, 1] (range [0, 1/4]); natural extension [−1, 1], with 8 cells much tighter.
/// let nat = |b: &[Interval]| b[0] - b[0].sqr();
/// let whole = rcbf_runtime::joint::subdivide(&[Interval::new(0.0, 1.0)], 8, nat);
/// assert!(whole.lo <= 0.0 && whole.hi >= 0.25 && whole.width() < 1.0);
/// ```
pub fn subdivide<F>(bx: &[Interval], cells: usize, mut enclose: F) -> Interval
where
    F: FnMut(&[Interval]) -> Interval,
{
    let d = bx.len();
    let whole = enclose(bx);
    if cells.min(MAX_CELLS) <= 1 || d == 0 || d > MAX_DIM || whole.is_nan() {
        return whole;
    }
    let mut effect = [0.0f64; MAX_DIM];
    let mut probe = [Interval::ZERO; MAX_DIM];
    probe[..d].copy_from_slice(bx);
    for j in 0..d {
        if bx[j].lo == bx[j].hi {
            continue;
        }
        probe[j] = Interval::point(bx[j].mid());
        let e = enclose(&probe[..d]);
        probe[j] = bx[j];
        effect[j] = if e.is_nan() {
            1.0
        } else {
            (whole.width() - e.width()).max(0.0)
        };
    }
    split(bx, cells, &effect[..d], whole, enclose)
}

/// [`subdivide`] along the coordinates `coords` only (indices into `bx`, equal weight), without the probes.
pub fn subdivide_along<F>(
    bx: &[Interval],
    coords: &[usize],
    cells: usize,
    mut enclose: F,
) -> Interval
where
    F: FnMut(&[Interval]) -> Interval,
{
    let d = bx.len();
    let whole = enclose(bx);
    if cells.min(MAX_CELLS) <= 1 || d == 0 || d > MAX_DIM || whole.is_nan() {
        return whole;
    }
    let mut effect = [0.0f64; MAX_DIM];
    for &j in coords {
        if j < d {
            effect[j] = 1.0;
        }
    }
    split(bx, cells, &effect[..d], whole, enclose)
}

/// The hull of `enclose` over `n` cells of equal width along coordinate `j` of `bx` (at most [`MAX_CELLS`];
/// `bx` of at most [`MAX_DIM`] coordinates): `n` evaluations and nothing else, the cheapest subdivision when
/// the coordinate that matters is known (a `bound` item of one uncertain parameter). The cell ends are the
/// rounded points lo + k (hi − lo)/n, clamped and increasing, so that the cells cover `bx` exactly.
pub fn subdivide_uniform<F>(bx: &[Interval], j: usize, n: usize, mut enclose: F) -> Interval
where
    F: FnMut(&[Interval]) -> Interval,
{
    let d = bx.len();
    let n = n.clamp(1, MAX_CELLS);
    if n == 1 || j >= d || d > MAX_DIM || bx[j].lo == bx[j].hi {
        return enclose(bx);
    }
    let mut cell = [Interval::ZERO; MAX_DIM];
    cell[..d].copy_from_slice(bx);
    let (lo, hi) = (bx[j].lo, bx[j].hi);
    let mut out: Option<Interval> = None;
    let mut a = lo;
    for k in 1..=n {
        let b = if k == n {
            hi
        } else {
            (lo + (hi - lo) * (k as f64 / n as f64)).clamp(a, hi)
        };
        cell[j] = Interval::new(a, b);
        let e = enclose(&cell[..d]);
        if e.is_nan() {
            return e;
        }
        out = Some(out.map_or(e, |o| o.hull(e)));
        a = b;
    }
    out.unwrap_or(Interval::NAN)
}

fn split<F>(
    bx: &[Interval],
    cells: usize,
    effect: &[f64],
    whole: Interval,
    mut enclose: F,
) -> Interval
where
    F: FnMut(&[Interval]) -> Interval,
{
    let d = bx.len();
    let cells = cells.min(MAX_CELLS);
    let mut boxes = [[Interval::ZERO; MAX_DIM]; MAX_CELLS];
    let mut enc = [Interval::ZERO; MAX_CELLS];
    boxes[0][..d].copy_from_slice(bx);
    enc[0] = whole;
    let mut n = 1;
    while n < cells {
        // The widest cell (first on ties), and its coordinate of largest effect × share of the width.
        let mut c = 0;
        for k in 1..n {
            if enc[k].width() > enc[c].width() {
                c = k;
            }
        }
        let mut j = usize::MAX;
        let mut best = 0.0;
        for (i, b) in bx.iter().enumerate() {
            let full = b.width();
            let r = if full > 0.0 {
                effect[i] * boxes[c][i].width() / full
            } else {
                0.0
            };
            if r > best {
                best = r;
                j = i;
            }
        }
        if j == usize::MAX {
            break;
        }
        let cell = boxes[c][j];
        let m = cell.mid();
        if !(m > cell.lo && m < cell.hi) {
            break;
        }
        let parent = enc[c];
        boxes[n] = boxes[c];
        boxes[c][j] = Interval::new(cell.lo, m);
        boxes[n][j] = Interval::new(m, cell.hi);
        for k in [c, n] {
            let e = enclose(&boxes[k][..d]);
            enc[k] = if e.is_nan() {
                e
            } else {
                e.intersect(parent).unwrap_or(e)
            };
        }
        n += 1;
    }
    let mut out = enc[0];
    for e in &enc[1..n] {
        if e.is_nan() {
            return *e;
        }
        out = out.hull(*e);
    }
    out
}
