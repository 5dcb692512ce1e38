//! Robust rows that hold over the whole control period (issue "Safe between samples").
//!
//! Stub: the period is stored and validated; the rows are not yet tightened.

use super::ControlCore;
use crate::error::FilterError;
use crate::model::Model;
use rcbf_interval::Interval;

/// The sample period and the work space of the rows over it, allocated when the period is set.
#[derive(Clone, Debug)]
pub(super) struct Sampled {
    /// The period $T$ (finite, positive).
    pub(super) period: f64,
    /// The enclosure $X_T$ of the states over the period (length $n$).
    #[allow(dead_code)] // read once the rows are tightened
    pub(super) x_box: Vec<Interval>,
}

impl Sampled {
    fn new(period: f64, n: usize) -> Sampled {
        Sampled {
            period,
            x_box: vec![Interval::ZERO; n],
        }
    }
}

impl<M: Model> ControlCore<M> {
    /// Make every barrier row hold over the whole period $T$ during which the input is held (`Some(T)`, in the
    /// time unit of the model), or only at the sampled state (`None`, the default): see the module
    /// documentation of [`crate::control`], "Safe between samples".
    ///
    /// Errors: [`FilterError::InvalidSamplePeriod`] for a period that is not finite and positive,
    /// [`FilterError::NoStateBox`] for a model without state-box enclosures. On an error the period is left
    /// unchanged.
    pub fn set_sample_period(&mut self, period: Option<f64>) -> Result<(), FilterError> {
        let Some(t) = period else {
            self.sampled = None;
            return Ok(());
        };
        if !(t.is_finite() && t > 0.0) {
            return Err(FilterError::InvalidSamplePeriod { period: t });
        }
        if !self.model.has_state_box() {
            return Err(FilterError::NoStateBox {
                model: self.model.name(),
            });
        }
        self.sampled = Some(Sampled::new(t, self.model.n_state()));
        Ok(())
    }

    /// The sample period over which the rows hold (`None`: at the sampled state only, the default).
    pub fn sample_period(&self) -> Option<f64> {
        self.sampled.as_ref().map(|s| s.period)
    }
}
