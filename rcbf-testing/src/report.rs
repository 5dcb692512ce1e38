//! The result of a check: one [`Line`] per quantity and kind of check, the [`Failure`]s with their states and
//! points, and the text a test prints.

use rcbf_runtime::Interval;
use std::fmt;

/// Why a check could not run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// The model declares no `region` and no state box was given ([`crate::Config::states`]).
    #[error("no state box: the model declares no region; give one with Config::states")]
    NoStateBox,
    /// A box of the wrong length.
    #[error("the {what} box has {got} intervals, the model has {expected}")]
    Length {
        /// Which box (state, parameter, rate).
        what: &'static str,
        /// The model's number of states or parameters.
        expected: usize,
        /// The number given.
        got: usize,
    },
    /// An interval of a box that is not finite or has lo > hi.
    #[error(
        "the {what} box's interval {index} is [{lo}, {hi}]: each must be finite with lo <= hi"
    )]
    BadBox {
        /// Which box.
        what: &'static str,
        /// The index of the interval.
        index: usize,
        /// Its lower end.
        lo: f64,
        /// Its upper end.
        hi: f64,
    },
}

/// The kind of a check.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Check {
    /// A generated derivative against central finite differences of the generated function.
    Derivative,
    /// Point values that the model computes twice (h from `barrier` and `barrier_point`, the rate term from
    /// ∂h/∂θ, L_f h + α(h) from its parts) against each other.
    Consistency,
    /// Enclosures over Θ × Θ_d at a state x against point values, with no tolerance.
    Soundness,
    /// Enclosures over a state box X × Θ × Θ_d against point values, with no tolerance.
    StateBox,
    /// The affine split against ḣ + α(h) (or V̇ + α_V(V)) from the point functions.
    Affine,
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Check::Derivative => "derivative",
            Check::Consistency => "consistency",
            Check::Soundness => "soundness",
            Check::StateBox => "state box",
            Check::Affine => "affine split",
        })
    }
}

/// One failed comparison: the quantity, where, and the numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// The quantity, as `barrier: what` (for example `ttc: L_f h`), `V: what` or `bound: name`.
    pub quantity: String,
    /// The kind of check.
    pub check: Check,
    /// The form or bounding that failed (for example `Default, joint`), if the check has one.
    pub form: Option<String>,
    /// The state x.
    pub state: Vec<f64>,
    /// The parameter point θ.
    pub theta: Vec<f64>,
    /// The rate point θ̇ (empty where the quantity does not depend on it).
    pub theta_dot: Vec<f64>,
    /// The point value of the quantity there (NaN for an enclosure that is wrong as an interval).
    pub value: f64,
    /// The enclosure it was compared with, if any.
    pub enclosure: Option<Interval>,
    /// The value it was compared with otherwise (a finite difference, the other evaluation).
    pub expected: Option<f64>,
    /// What is wrong, with the boxes where there are some.
    pub detail: String,
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({}", self.quantity, self.check)?;
        if let Some(form) = &self.form {
            write!(f, ", {form}")?;
        }
        write!(
            f,
            "): {} at x = {:?}, θ = {:?}",
            self.detail, self.state, self.theta
        )?;
        if !self.theta_dot.is_empty() {
            write!(f, ", θ̇ = {:?}", self.theta_dot)?;
        }
        write!(f, ": value {:e}", self.value)?;
        if let Some(e) = self.enclosure {
            write!(f, ", enclosure [{:e}, {:e}]", e.lo, e.hi)?;
        }
        if let Some(e) = self.expected {
            write!(f, ", expected {e:e}")?;
        }
        Ok(())
    }
}

/// How wide one form's enclosures were: width ÷ sampled width (the spread of the point values seen in the
/// box), over the boxes where the sampled width is positive and the enclosure finite.
#[derive(Clone, Debug, PartialEq)]
pub struct Tightness {
    /// The form or bounding.
    pub form: String,
    /// The median ratio (1 is the sampled range: the true range may be wider than the sampled one, so a
    /// ratio is an upper estimate of the overestimation).
    pub median: f64,
    /// The largest ratio.
    pub worst: f64,
    /// The number of boxes in the ratios.
    pub boxes: usize,
}

/// The summary of one quantity under one kind of check.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// The quantity (as in [`Failure::quantity`]).
    pub quantity: String,
    /// The kind of check.
    pub check: Check,
    /// Points compared (every point against every enclosure of its box, for the enclosure checks).
    pub points: usize,
    /// Boxes (parameter boxes at a state, or state boxes) for the enclosure checks; 0 otherwise.
    pub boxes: usize,
    /// Failed comparisons (every one counted; [`Report::failures`] keeps the first few of each line).
    pub failures: usize,
    /// Points or enclosures left out, and why (for example points near a kink for a derivative).
    pub skipped: Vec<(String, usize)>,
    /// Enclosures that were not finite where the model says the quantity is singular (a point value that is
    /// not finite, or a natural enclosure over a single point that is not): accepted, and counted here.
    pub unbounded: usize,
    /// Extreme values seen outside an enclosure by no more than the point value's own rounding: the natural
    /// enclosure over that single point (outward-rounded, so it contains the real value) contains the f64
    /// value and meets the enclosure, so the real value may be inside. Accepted, and counted here; a miss by
    /// more is a failure.
    pub rounding: usize,
    /// The largest error relative to its tolerance (1 is the tolerance) for the derivative, consistency and
    /// affine checks, with where it was.
    pub worst: Option<(f64, String)>,
    /// Per form, the ratio of the enclosure's width to the sampled width (enclosure checks).
    pub tightness: Vec<Tightness>,
}

impl Line {
    pub(crate) fn new(quantity: String, check: Check) -> Line {
        Line {
            quantity,
            check,
            points: 0,
            boxes: 0,
            failures: 0,
            skipped: Vec::new(),
            unbounded: 0,
            rounding: 0,
            worst: None,
            tightness: Vec::new(),
        }
    }

    pub(crate) fn skip(&mut self, why: &str) {
        match self.skipped.iter_mut().find(|(w, _)| w == why) {
            Some((_, n)) => *n += 1,
            None => self.skipped.push((why.to_string(), 1)),
        }
    }

    /// The number of points or enclosures skipped, for every reason.
    pub fn skipped_total(&self) -> usize {
        self.skipped.iter().map(|(_, n)| n).sum()
    }

    pub(crate) fn record_worst(&mut self, ratio: f64, at: impl FnOnce() -> String) {
        if self.worst.as_ref().is_none_or(|(w, _)| ratio > *w) {
            self.worst = Some((ratio, at()));
        }
    }
}

impl fmt::Display for Line {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let status = if self.failures == 0 { "ok" } else { "FAILED" };
        write!(
            f,
            "{status:6} {:12} {}: {} points",
            self.check.to_string(),
            self.quantity,
            self.points
        )?;
        if self.boxes > 0 {
            write!(f, " in {} boxes", self.boxes)?;
        }
        if self.failures > 0 {
            write!(f, ", {} failures", self.failures)?;
        }
        if self.unbounded > 0 {
            write!(f, ", {} unbounded where singular", self.unbounded)?;
        }
        if self.rounding > 0 {
            write!(
                f,
                ", {} outside by the point's rounding only",
                self.rounding
            )?;
        }
        for (why, n) in &self.skipped {
            write!(f, ", {n} skipped ({why})")?;
        }
        if let Some((w, at)) = &self.worst {
            write!(f, "; worst error {w:.2e} of the tolerance at {at}")?;
        }
        if !self.tightness.is_empty() {
            f.write_str("; width/sampled median|worst:")?;
            for t in &self.tightness {
                write!(f, " {} {:.3}|{:.3}", t.form, t.median, t.worst)?;
            }
        }
        Ok(())
    }
}

/// The result of [`crate::check`].
#[derive(Clone, Debug)]
pub struct Report {
    pub(crate) model: String,
    pub(crate) seed: u64,
    pub(crate) error: Option<CheckError>,
    pub(crate) lines: Vec<Line>,
    pub(crate) failures: Vec<Failure>,
}

/// The number of failures kept per line (every one is counted in [`Line::failures`]).
pub(crate) const KEPT_PER_LINE: usize = 5;

impl Report {
    /// Whether the check ran and every comparison passed.
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.lines.iter().all(|l| l.failures == 0)
    }

    /// Why the check could not run, if it could not.
    pub fn setup_error(&self) -> Option<&CheckError> {
        self.error.as_ref()
    }

    /// Panics unless [`Report::passed`], with the whole report: every failing quantity, with the states and
    /// points of its first failures.
    #[track_caller]
    pub fn assert_ok(&self) {
        assert!(self.passed(), "rcbf::testing found failures:\n{self}");
    }

    /// The first failures of each line (at most five per line; [`Line::failures`] counts all).
    pub fn failures(&self) -> &[Failure] {
        &self.failures
    }

    /// One summary per quantity and kind of check, in the order checked: per barrier the derivatives, the
    /// consistency checks, the enclosures at a state, over a state box and the affine split; then the Lyapunov
    /// function's and the `bound` items'.
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }

    /// The summary of `quantity` (as in [`Line::quantity`]) under `check`, if it was checked.
    pub fn line(&self, quantity: &str, check: Check) -> Option<&Line> {
        self.lines
            .iter()
            .find(|l| l.quantity == quantity && l.check == check)
    }

    /// The model's name.
    pub fn model(&self) -> &str {
        &self.model
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(e) = &self.error {
            return writeln!(f, "{}: cannot check: {e}", self.model);
        }
        let failed: usize = self.lines.iter().map(|l| l.failures).sum();
        let points: usize = self.lines.iter().map(|l| l.points).sum();
        writeln!(
            f,
            "{}: {} checks, {points} comparisons, {failed} failures (seed {})",
            self.model,
            self.lines.len(),
            self.seed
        )?;
        for l in &self.lines {
            writeln!(f, "  {l}")?;
        }
        if !self.failures.is_empty() {
            writeln!(f, "failures (the first {KEPT_PER_LINE} of each check):")?;
            for x in &self.failures {
                writeln!(f, "  {x}")?;
            }
        }
        Ok(())
    }
}
