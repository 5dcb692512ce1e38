//! Enclosure forms: tighter bounds of a function over a box than the natural interval extension.
//!
//! Generated code supplies, for K quantities q_k(z) of a d-dimensional uncertain vector z (for a barrier,
//! z = (θ, θ̇) at the measured state x), three natural evaluators: the quantities over a box, their Jacobian
//! ∂q_k/∂z_j over a box, and one column of the Jacobian over a box. [`enclose`] combines them into the forms of
//! docs/method.md, "Enclosures and decomposition functions", and intersects them:
//!
//! - **natural**: the interval extension of q over the box (always part of the result);
//! - **remainder** (Khajenejad–Yong remainder-form decomposition, equivalently the Jacobian-based decomposition
//!   of Yang–Coogan, docs/method.md, "Remainder form"): with Jacobian bounds [J̲_j, J̄_j] and a sign pattern s,
//!   `UB(s) = q(c_up(s)) + Σ_j pen_j(s_j) w_j`, `LB(s) = q(c_lo(s)) − Σ_j pen_j(s_j) w_j`, where
//!   `pen_j(1) = max(−J̲_j, 0)`, `pen_j(0) = max(J̄_j, 0)`, `c_up(s)_j` is the upper end of coordinate j if
//!   s_j = 1 and the lower end otherwise, `c_lo(s)` the opposite corner. The least-penalty pattern picks
//!   `s_j = argmin pen_j`; [`BoundForm::Tightest`] intersects over every pattern of the mixed-sign entries
//!   (up to 2^[`MAX_PATTERN_BITS`]). Where q is monotone in every coordinate the penalty is zero and the form
//!   is the exact range;
//! - **centered** (mean-value form): `q(c) + Σ_j [J_j](B)·(B_j − c_j)` with c the midpoint;
//! - **mixed** (mixed-centered form, immrax's `mjacif`): coordinates are relaxed one at a time, and column j of
//!   the Jacobian is bounded over the box in which only the coordinates relaxed so far are intervals (the others
//!   at the centre), which is narrower than the full box.
//!
//! Every step is rounded outward, so every form is an enclosure of the real values of q over the box, and so is
//! their intersection. (The natural enclosure also contains every `f64` point value that generated code
//! computes; a tight Jacobian form may be exceeded by such a value by the value's own rounding error.)
//!
//! # Where the Jacobian-based forms are valid
//!
//! The remainder, centered and mixed forms rest on the mean-value theorem: they need q continuous on the box
//! with a bounded derivative enclosure. The corner argument of the remainder form is the most fragile: a
//! one-signed derivative enclosure makes the corner values the range only for a *continuous* function
//! (`1/t + t` on [−1, 1] has derivative 1 − 1/t² ≤ 0 wherever it exists, so a decreasing function's range
//! would be [q(1), q(−1)] = [2, −2], an empty interval, while the function takes every value outside (−2, 2)).
//! Two guards keep them valid:
//!
//! - the generated code tests, at every evaluation, each singular place of each quantity (a jump of `sign`,
//!   a kink of `abs`, `min`, `max`, a divisor or a negative power's base that may be 0, a pole of `tan`, the
//!   domain edge of `ln`, `sqrt` and real powers; `rcbf_symbolic::Kink` lists them) against the natural
//!   enclosure of its node over the box, and passes `natural_only = true` for a quantity with any singular
//!   place that may lie in the box. Such a quantity keeps its natural enclosure, which is valid on any box;
//! - [`enclose`] uses no Jacobian form for a quantity whose Jacobian row is unbounded in a coordinate of
//!   nonzero width.
//!
//! A quantity whose natural enclosure is then unbounded stays unbounded: the safety filter reports it as an
//! unbounded enclosure, naming the parameter responsible, and never bounds it by a form.

use rcbf_interval::Interval;

/// Which enclosure of a quantity to compute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum BoundForm {
    /// The natural interval extension only.
    Natural,
    /// Natural ∩ remainder form with the least-penalty sign pattern.
    Remainder,
    /// Natural ∩ mean-value (centered) form.
    Centered,
    /// Natural ∩ mixed-centered form (coordinates relaxed in order).
    Mixed,
    /// Natural ∩ least-penalty remainder ∩ centered ∩ mixed: the tightest combination whose cost stays linear
    /// in the number of uncertain coordinates (two corner evaluations, one centre evaluation, one Jacobian and
    /// one pass over the Jacobian's columns).
    #[default]
    Default,
    /// Default ∩ remainder over every sign pattern of the mixed-sign Jacobian entries ∩ mixed in reverse order:
    /// exponential in the number of mixed-sign entries (capped at 2^[`MAX_PATTERN_BITS`] patterns).
    Tightest,
}

impl BoundForm {
    /// The form's name in declarations (`bound = ...`).
    pub fn name(self) -> &'static str {
        match self {
            BoundForm::Natural => "natural",
            BoundForm::Remainder => "remainder",
            BoundForm::Centered => "centered",
            BoundForm::Mixed => "mixed",
            BoundForm::Default => "default",
            BoundForm::Tightest => "tightest",
        }
    }

    /// Every form, in order of increasing cost.
    pub const ALL: [BoundForm; 6] = [
        BoundForm::Natural,
        BoundForm::Remainder,
        BoundForm::Centered,
        BoundForm::Mixed,
        BoundForm::Default,
        BoundForm::Tightest,
    ];

    fn remainder(self) -> bool {
        matches!(
            self,
            BoundForm::Remainder | BoundForm::Default | BoundForm::Tightest
        )
    }
    fn centered(self) -> bool {
        matches!(
            self,
            BoundForm::Centered | BoundForm::Default | BoundForm::Tightest
        )
    }
    fn mixed(self) -> bool {
        matches!(
            self,
            BoundForm::Mixed | BoundForm::Default | BoundForm::Tightest
        )
    }
}

/// Why the enclosure of a declared `bound` quantity could not be given (returned by the generated
/// `NAME_enclosure` methods, which never return an inverted or NaN-bounded interval).
///
/// An *unbounded* enclosure is not an error: `[-inf, inf]` is a valid answer for a quantity with a pole in the
/// box, and [`Interval::is_finite`] tells it apart.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum EnclosureError {
    /// The quantity is undefined somewhere on the box: `ln` or `sqrt` of an argument whose enclosure reaches
    /// below 0 (or to 0, for `ln`), a real power of a base that may be ≤ 0, a division by exactly zero, or a
    /// NaN in the inputs.
    #[error(
        "the enclosure of `{quantity}` is undefined on this box (an argument outside the domain of ln, sqrt or \
         a real power, or a division by zero)"
    )]
    Undefined {
        /// The quantity's declared name.
        quantity: &'static str,
    },
    /// The enclosure forms disagreed (their intersection was empty). Every form encloses the same range, so
    /// this is a bug in rcbf: please report the model. The natural form (`BoundForm::Natural`) still works.
    #[error(
        "the enclosure forms of `{quantity}` disagree (an empty intersection): this is a bug in rcbf, please \
         report the model; the natural form is unaffected"
    )]
    Inconsistent {
        /// The quantity's declared name.
        quantity: &'static str,
    },
}

/// The result of a generated `NAME_enclosure` method from the natural enclosure and the final one (used by
/// generated code).
#[doc(hidden)]
pub fn checked(
    quantity: &'static str,
    natural: Interval,
    tight: Interval,
) -> Result<Interval, EnclosureError> {
    if natural.lo.is_nan() || natural.hi.is_nan() {
        Err(EnclosureError::Undefined { quantity })
    } else if tight.lo.is_nan() || tight.hi.is_nan() || tight.lo > tight.hi {
        Err(EnclosureError::Inconsistent { quantity })
    } else {
        Ok(tight)
    }
}

/// A state coordinate as the generated enclosure-form helpers read it: a measured value (`f64`, read as the
/// point interval) or a coordinate of a state box (`Interval`, read as it is). The helpers of a barrier are
/// generic over it, so that the enclosures at a measured state and over a state box run the same code (used by
/// generated code; not a public API).
#[doc(hidden)]
pub trait StateValue: Copy {
    /// The coordinate as an interval.
    fn interval(self) -> Interval;
}

impl StateValue for f64 {
    #[inline(always)]
    fn interval(self) -> Interval {
        Interval::point(self)
    }
}

impl StateValue for Interval {
    #[inline(always)]
    fn interval(self) -> Interval {
        self
    }
}

/// At most this many mixed-sign coordinates are enumerated by [`BoundForm::Tightest`] (2^8 = 256 patterns per
/// quantity); further mixed-sign coordinates keep their least-penalty choice.
pub const MAX_PATTERN_BITS: usize = 8;

/// Scratch space for [`enclose`], sized by the caller (generated code uses stack arrays): `corner` and `center`
/// have length d, the others length K.
pub struct Scratch<'a> {
    /// A point or partially relaxed box (d).
    pub corner: &'a mut [Interval],
    /// The centre point box (d).
    pub center: &'a mut [Interval],
    /// Quantity values at the last upper corner (K).
    pub vals: &'a mut [Interval],
    /// Quantity values at the last lower corner (K).
    pub vals_lo: &'a mut [Interval],
    /// A Jacobian column (K).
    pub col: &'a mut [Interval],
    /// Accumulator of the mixed form (K).
    pub acc: &'a mut [Interval],
    /// Quantity values at the centre (K).
    pub at_center: &'a mut [Interval],
}

/// What the caller computed over the box for [`enclose`] (the natural pass): K quantities over a box of
/// dimension d.
#[derive(Clone, Copy, Debug)]
pub struct NaturalPass<'a> {
    /// The natural enclosures of the quantities over the box (K).
    pub natural: &'a [Interval],
    /// The quantities that keep their natural enclosure (K): a singular place that may lie in the box (see the
    /// module docs), or a quantity the caller does not need tightened.
    pub natural_only: &'a [bool],
    /// The natural enclosure of ∂q_k/∂z_j over the box (K·d, row-major by quantity).
    pub jac: &'a [Interval],
}

/// The natural evaluators that [`enclose`] calls on other boxes than the caller's.
#[derive(Clone, Copy, Debug)]
pub struct Evaluators<E, C> {
    /// `eval(box, out)`: the natural enclosures of the K quantities over a box (used at points).
    pub eval: E,
    /// `jcol(box, j, out)`: the natural enclosure of column j of the Jacobian over a box.
    pub jcol: C,
}

fn valid(iv: Interval) -> bool {
    !iv.lo.is_nan() && !iv.hi.is_nan()
}

fn meet(into: &mut Interval, other: Interval) {
    if valid(other) && valid(*into) {
        into.lo = into.lo.max(other.lo);
        into.hi = into.hi.min(other.hi);
    }
}

/// Σ pen_j w_j rounded up.
fn penalty_up(terms: impl Iterator<Item = (f64, f64)>) -> f64 {
    let mut s = 0.0f64;
    for (pen, w) in terms {
        if pen > 0.0 && w > 0.0 {
            s = (s + (pen * w).next_up()).next_up();
        }
    }
    s
}

/// Tighter enclosures of K quantities over the box `bx` (dimension d).
///
/// - `pass`: what the caller computed over `bx` ([`NaturalPass`]): the natural enclosures (K), the quantities
///   that keep them (K: a kink inside the box, see the module docs, or a quantity the caller does not need
///   tightened), and the natural enclosure of the Jacobian (K·d);
/// - `f`: the natural evaluators over other boxes ([`Evaluators`]): of the quantities (used at points) and of
///   one column of the Jacobian.
///
/// `out` (K) receives the intersection of the selected forms. A quantity whose natural enclosure is undefined
/// (NaN) stays undefined; a Jacobian-based form that comes out undefined or infinite is simply not used, and a
/// quantity whose Jacobian row is unbounded in a coordinate of nonzero width uses none of them.
///
/// Returns `false` if some intersection came out empty. Every form encloses the same nonempty range, so that
/// can only happen when a form was applied where it is not valid (a bug, say a singular place that the
/// generated `natural_only` flags missed): the quantity is then set to [`Interval::NAN`] (undefined, which
/// every caller reports as an error) and, in builds with debug assertions, `enclose` panics. No inverted
/// interval ever leaves this function.
///
/// A tiny example with closures in place of generated code: q(z) = z − z² over z ∈ [0, 1], whose true range
/// is [0, 1/4]. The natural extension [0, 1] − [0, 1]² = [−1, 1] decouples the two occurrences of z; the
/// centered and mixed forms give q(1/2) + [1 − 2z]·[−1/2, 1/2] = [−1/4, 3/4].
///
/// ```
/// use rcbf_interval::Interval;
/// use rcbf_runtime::bounds::{enclose, BoundForm, Evaluators, NaturalPass, Scratch};
///
/// let q = |b: &[Interval], out: &mut [Interval]| out[0] = b[0] - b[0].sqr();
/// let dq = |b: &[Interval], _j: usize, out: &mut [Interval]| {
///     out[0] = Interval::ONE - Interval::point(2.0) * b[0]
/// };
/// let bx = [Interval::new(0.0, 1.0)];
/// let (mut natural, mut jac) = ([Interval::ZERO], [Interval::ZERO]);
/// q(&bx, &mut natural);
/// dq(&bx, 0, &mut jac);
/// assert_eq!(natural[0], Interval::new(-1.0, 1.0));
///
/// let mut out = [Interval::ZERO];
/// let mut sc = [[Interval::ZERO]; 7];
/// let [c, m, v, vl, col, acc, at] = &mut sc;
/// let scratch = Scratch { corner: c, center: m, vals: v, vals_lo: vl, col, acc, at_center: at };
/// let pass = NaturalPass { natural: &natural, natural_only: &[false], jac: &jac };
/// let f = Evaluators { eval: q, jcol: dq };
/// assert!(enclose(BoundForm::Default, &bx, pass, f, scratch, &mut out));
///
/// // Rigorous: the true range [0, 1/4] is inside; and twice as tight as the natural extension.
/// assert!(out[0].lo <= 0.0 && out[0].hi >= 0.25);
/// assert!(out[0].lo >= -0.25 - 1e-12 && out[0].hi <= 0.75 + 1e-12);
/// ```
#[must_use = "false means that the forms disagreed (a bug) and the quantities concerned are now undefined"]
pub fn enclose<E, C>(
    form: BoundForm,
    bx: &[Interval],
    pass: NaturalPass<'_>,
    f: Evaluators<E, C>,
    s: Scratch<'_>,
    out: &mut [Interval],
) -> bool
where
    E: FnMut(&[Interval], &mut [Interval]),
    C: FnMut(&[Interval], usize, &mut [Interval]),
{
    enclose_forms(form, bx, pass, f, s, out);
    let mut consistent = true;
    for v in out.iter_mut() {
        // Every form encloses the same nonempty range, so their intersection cannot be empty: an inverted result
        // means that one form was applied where it is not valid. That is a bug (fail loudly in tests), and
        // never an answer: the quantity becomes undefined, which every caller reports as an error.
        if v.lo > v.hi {
            debug_assert!(
                false,
                "rcbf: enclosure forms disagree ([{}, {}] is empty); please report this model",
                v.lo, v.hi
            );
            *v = Interval::NAN;
            consistent = false;
        }
    }
    consistent
}

fn enclose_forms<E, C>(
    form: BoundForm,
    bx: &[Interval],
    pass: NaturalPass<'_>,
    f: Evaluators<E, C>,
    s: Scratch<'_>,
    out: &mut [Interval],
) where
    E: FnMut(&[Interval], &mut [Interval]),
    C: FnMut(&[Interval], usize, &mut [Interval]),
{
    let NaturalPass {
        natural,
        natural_only,
        jac,
    } = pass;
    let Evaluators { mut eval, mut jcol } = f;
    let k_n = natural.len();
    let d = bx.len();
    out.copy_from_slice(natural);
    if form == BoundForm::Natural || d == 0 || k_n > 64 {
        return;
    }
    // Which quantities can use Jacobian-based forms at all (valid natural enclosure, not natural-only,
    // dependent on a coordinate of nonzero width, finite Jacobian row).
    let mut active = [false; 64];
    let mut any = false;
    for k in 0..k_n {
        let jk = &jac[k * d..(k + 1) * d];
        let depends = jk
            .iter()
            .zip(bx)
            .any(|(j, b)| !(j.lo == 0.0 && j.hi == 0.0) && b.lo != b.hi);
        // An unbounded Jacobian entry (a pole of the derivative, e.g. sqrt at 0) voids every Jacobian form of
        // the quantity, even where it is one-signed: the corner argument of the remainder form needs a
        // function continuous on the box, which an unbounded derivative does not certify.
        let jac_bounded = jk
            .iter()
            .zip(bx)
            .all(|(j, b)| b.lo == b.hi || (j.lo.is_finite() && j.hi.is_finite()));
        active[k] = valid(natural[k])
            && !natural_only[k]
            && depends
            && !natural[k].is_point()
            && jac_bounded;
        any |= active[k];
    }
    if !any {
        return;
    }
    let width = |j: usize| {
        let b = bx[j];
        if b.lo == b.hi {
            0.0
        } else {
            (b.hi - b.lo).next_up()
        }
    };

    // Remainder form, least-penalty pattern (and, for Tightest, every pattern of the mixed-sign entries).
    // The corner evaluated last for an upper and for a lower bound, as a bit mask of "upper end" coordinates:
    // quantities with the same sign pattern share the evaluation. With more than 64 coordinates the mask does
    // not fit and every corner is evaluated.
    let (mut last_up, mut last_lo) = (None, None);
    if form.remainder() {
        for k in 0..k_n {
            if !active[k] {
                continue;
            }
            let jk = &jac[k * d..(k + 1) * d];
            let pen = |j: usize, up: bool| {
                if up {
                    (-jk[j].lo).max(0.0)
                } else {
                    jk[j].hi.max(0.0)
                }
            };
            let choice = |j: usize| pen(j, true) <= pen(j, false);
            let mut mixed_coords = [0usize; MAX_PATTERN_BITS];
            let mut n_mixed = 0;
            if form == BoundForm::Tightest {
                for (j, jj) in jk.iter().enumerate() {
                    if jj.lo < 0.0 && jj.hi > 0.0 && width(j) > 0.0 && n_mixed < MAX_PATTERN_BITS {
                        mixed_coords[n_mixed] = j;
                        n_mixed += 1;
                    }
                }
            }
            let patterns = 1usize << n_mixed;
            for pat in 0..patterns {
                let s_of = |j: usize| -> bool {
                    match mixed_coords[..n_mixed].iter().position(|&c| c == j) {
                        Some(bit) if form == BoundForm::Tightest => pat >> bit & 1 == 1,
                        _ => choice(j),
                    }
                };
                let p = penalty_up((0..d).map(|j| (pen(j, s_of(j)), width(j))));
                let mask =
                    (d <= 64).then(|| (0..d).fold(0u64, |m, j| m | (u64::from(s_of(j)) << j)));
                // Upper bound at c_up(s), lower bound at the opposite corner.
                if mask.is_none() || mask != last_up {
                    for (j, c) in s.corner.iter_mut().enumerate() {
                        *c = Interval::point(if s_of(j) { bx[j].hi } else { bx[j].lo });
                    }
                    eval(s.corner, s.vals);
                    last_up = mask;
                }
                // With zero penalty the corner value is already a rigorous bound: no further widening.
                let ub = if p == 0.0 {
                    s.vals[k].hi
                } else {
                    (s.vals[k].hi + p).next_up()
                };
                if mask.is_none() || mask != last_lo {
                    for (j, c) in s.corner.iter_mut().enumerate() {
                        *c = Interval::point(if s_of(j) { bx[j].lo } else { bx[j].hi });
                    }
                    eval(s.corner, s.vals_lo);
                    last_lo = mask;
                }
                let lb = if p == 0.0 {
                    s.vals_lo[k].lo
                } else {
                    (s.vals_lo[k].lo - p).next_down()
                };
                if lb.is_finite() && ub.is_finite() {
                    meet(&mut out[k], Interval::new(lb, ub));
                }
            }
        }
    }
    // Every selected form is computed even where the remainder form has zero penalty (then it is the exact
    // range up to rounding): skipping the others could leave the result an ulp wider than one of them, and the
    // intersection is documented as no wider than any of its forms.
    if !(form.centered() || form.mixed()) {
        return;
    }

    // Centre point.
    for (c, b) in s.center.iter_mut().zip(bx) {
        *c = Interval::point(b.mid());
    }
    eval(s.center, s.at_center);

    if form.centered() {
        for k in 0..k_n {
            if !active[k] {
                continue;
            }
            let mut v = s.at_center[k];
            for j in 0..d {
                if width(j) > 0.0 {
                    v = v + jac[k * d + j] * (bx[j] - s.center[j]);
                }
            }
            if v.is_finite() {
                meet(&mut out[k], v);
            }
        }
    }

    if form.mixed() {
        let orders: &[bool] = if form == BoundForm::Tightest {
            &[false, true]
        } else {
            &[false]
        };
        for &reverse in orders {
            s.corner.copy_from_slice(s.center);
            s.acc.copy_from_slice(s.at_center);
            for step in 0..d {
                let j = if reverse { d - 1 - step } else { step };
                if width(j) == 0.0 {
                    continue;
                }
                s.corner[j] = bx[j];
                jcol(s.corner, j, s.col);
                let dz = bx[j] - s.center[j];
                for k in 0..k_n {
                    s.acc[k] = s.acc[k] + s.col[k] * dz;
                }
            }
            for k in 0..k_n {
                if active[k] && s.acc[k].is_finite() {
                    meet(&mut out[k], s.acc[k]);
                }
            }
        }
    }
}
