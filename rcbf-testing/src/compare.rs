//! Recording the comparisons of enclosures with sampled values, and of point values with their references,
//! into lines and failures.

use crate::report::{Failure, Line, KEPT_PER_LINE};
use crate::sample::{judge, Acc, Seen, Verdict};
use rcbf_runtime::{BoundForm, Bounding, Interval};

/// A point z of a box as (x, θ, θ̇).
pub(crate) type Split<'a> = &'a dyn Fn(&[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>);

/// Where the points of a box are: the map from a sampled point z to (x, θ, θ̇), and the boxes, for failures.
pub(crate) struct Place<'a> {
    /// (x, θ, θ̇) of a point z of the box.
    pub(crate) split: Split<'a>,
    /// The boxes, as text.
    pub(crate) boxes: &'a dyn Fn() -> String,
}

/// The failures of one check run.
#[derive(Default)]
pub(crate) struct Sink {
    pub(crate) failures: Vec<Failure>,
}

impl Sink {
    /// Counts a failure on `line` and keeps it if the line has kept fewer than [`KEPT_PER_LINE`].
    pub(crate) fn fail(&mut self, line: &mut Line, f: impl FnOnce() -> Failure) {
        line.failures += 1;
        if line.failures <= KEPT_PER_LINE {
            self.failures.push(f());
        }
    }

    /// Compares the enclosure `e` of form `form` (an index into the accumulator's forms; `None`: no tightness
    /// ratio), named `label` in a failure, with the values `s` seen in its box, with no tolerance. A non-finite enclosure is accepted
    /// (counted as unbounded) when the model says the quantity is singular there: a value seen is not finite,
    /// or `point_natural` (the natural enclosure over the single point) is not finite at the point of the
    /// smallest or of the largest value seen.
    pub(crate) fn enclosure(
        &mut self,
        acc: &mut Acc,
        (form, label): (Option<usize>, &str),
        e: Interval,
        s: &Seen,
        place: &Place<'_>,
        point_natural: &mut dyn FnMut(&[f64]) -> Interval,
    ) {
        let label = Some(label.to_string());
        let at_extreme = if s.min.is_finite() {
            &s.min_at
        } else {
            &s.max_at
        };
        // A point value outside `e` is a failure only where the point's real value is provably outside too.
        // The point functions run in f64: along a chain of a few dozen operations their value can differ
        // from the real value of the declared expression by several ulps (the ACC's q at a vertex of Θ: 10
        // ulps), so an enclosure that is tight at a vertex — a Jacobian form of an expression affine in θ is —
        // can be sound and still miss the f64 value. The natural enclosure over the single point contains the
        // real value (outward rounding); when it also contains the f64 value (so that it agrees with the point
        // function) and meets `e`, the kit cannot show that `e` misses the real value: the miss is counted in
        // `Line::rounding`, not failed. A miss by more than the point's own rounding is a failure.
        let mut rounding = |v: f64, at: &[f64]| {
            let p = point_natural(at);
            p.is_finite() && p.lo <= v && v <= p.hi && p.lo <= e.hi && e.lo <= p.hi
        };
        let mut rounded = 0;
        let verdict = judge(e, s, &mut rounding, &mut rounded);
        acc.line.rounding += rounded;
        let outcome: Option<(f64, Vec<f64>, String)> = match verdict {
            Verdict::Ok => None,
            Verdict::Outside(v, at) => Some((
                v,
                at,
                format!("outside the enclosure over {}", (place.boxes)()),
            )),
            Verdict::Inverted => Some((
                f64::NAN,
                at_extreme.clone(),
                format!("inverted enclosure (lo > hi) over {}", (place.boxes)()),
            )),
            Verdict::NanInside(at) => Some((
                f64::NAN,
                at,
                format!(
                    "NaN value inside a finite enclosure over {}",
                    (place.boxes)()
                ),
            )),
            Verdict::NonFinite => {
                let singular = s.singular()
                    || !point_natural(&s.min_at).is_finite()
                    || !point_natural(&s.max_at).is_finite();
                if singular {
                    acc.line.unbounded += 1;
                    None
                } else {
                    Some((
                        f64::NAN,
                        at_extreme.clone(),
                        format!(
                            "non-finite enclosure where the quantity is regular (every value seen finite, the \
                             natural enclosure at the extreme points finite) over {}",
                            (place.boxes)()
                        ),
                    ))
                }
            }
        };
        if let (Some(k), None) = (form, &outcome) {
            acc.ratios[k].add(e, s);
        }
        if let Some((value, at, detail)) = outcome {
            let (state, theta, theta_dot) = (place.split)(&at);
            let value = if value.is_nan() {
                value_at(s, &at)
            } else {
                value
            };
            let quantity = acc.line.quantity.clone();
            let check = acc.line.check;
            self.fail(&mut acc.line, || Failure {
                quantity,
                check,
                form: label,
                state,
                theta,
                theta_dot,
                value,
                enclosure: Some(e),
                expected: None,
                detail,
            });
        }
    }
}

/// The value seen at `at` if it is one of the extremes.
fn value_at(s: &Seen, at: &[f64]) -> f64 {
    if at == s.min_at.as_slice() {
        s.min
    } else if at == s.max_at.as_slice() {
        s.max
    } else {
        f64::NAN
    }
}

/// Every `Bounding`: every form, joint and separate rates.
pub(crate) fn boundings() -> Vec<Bounding> {
    BoundForm::ALL
        .iter()
        .flat_map(|&form| [true, false].map(|joint| Bounding { form, joint }))
        .collect()
}

/// A bounding as text, for example `Default, joint`.
pub(crate) fn bounding_label(b: Bounding) -> String {
    format!(
        "{:?}, {}",
        b.form,
        if b.joint { "joint" } else { "separate" }
    )
}

/// Text of a box.
pub(crate) fn box_text(b: &[Interval]) -> String {
    let parts: Vec<String> = b
        .iter()
        .map(|iv| format!("[{:e}, {:e}]", iv.lo, iv.hi))
        .collect();
    format!("[{}]", parts.join(", "))
}
