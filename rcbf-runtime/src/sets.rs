//! The sets a controller is robust over, each held once: the parameter set $\Theta$, the rate set $\Theta_d$ and
//! the input set $\mathcal U$.
//!
//! Every set has two uses. The affine rows (rCBF-L (8), rCLF-L (16)) and the QP's input rows read the set
//! itself; the mixed-monotone rows (rCBF-MM (5), rCLF-MM (14)) read its bounding box (Assumption 1 of the
//! paper), and so does the scaling of the QP. A [`Polytope`] already carries its certified box: exact for a
//! box, proven by dual certificates otherwise, computed by its constructors and never written afterwards. So
//! [`Sets`] stores one [`Polytope`] for $\Theta$ and one for $\Theta_d$ and one [`InputSet`] for $\mathcal U$,
//! and lends the boxes out of them: there is no second copy that a setter could forget to update.
//!
//! A setter validates its argument completely before it replaces anything (box checks, dimension, the
//! polytope's own construction), so a rejected set leaves the old one in place.

use crate::dimension::DimensionError;
use crate::error::{check_box, FilterError};
use crate::model::Model;
use crate::polytope::Polytope;
use crate::qp::InputSet;
use rcbf_interval::Interval;

/// $\Theta$, $\Theta_d$ and $\mathcal U$ of one controller, with their dimensions ($p$ parameters, $m$ inputs).
#[derive(Clone, Debug)]
pub(crate) struct Sets {
    theta: Polytope,
    rate: Polytope,
    input: InputSet,
    p: usize,
    m: usize,
}

impl Sets {
    /// The boxes the model declares. The input box must be finite, and so must the parameter and rate boxes
    /// (they become polytopes). Checked in this order: input box, parameter box, rate box.
    pub(crate) fn declared<M: Model>(model: &M) -> Result<Sets, FilterError> {
        let (p, m) = (model.n_param(), model.n_input());
        let input_box = model.default_input_box();
        check_box(input_box, "input box", m, true)?;
        let theta_box = model.default_param_box();
        let rate_box = model.default_rate_box();
        check_box(theta_box, "parameter box", p, true)?;
        check_box(rate_box, "rate box", p, true)?;
        Ok(Sets {
            theta: Polytope::from_box(theta_box)?,
            rate: Polytope::from_box(rate_box)?,
            input: InputSet::Box(input_box.to_vec()),
            p,
            m,
        })
    }

    /// $\Theta$ becomes the box `b` ($p$ finite intervals).
    pub(crate) fn set_param_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "parameter box", self.p, true)?;
        self.theta = Polytope::from_box(b)?;
        Ok(())
    }

    /// $\Theta_d$ becomes the box `b` ($p$ finite intervals).
    pub(crate) fn set_rate_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "rate box", self.p, true)?;
        self.rate = Polytope::from_box(b)?;
        Ok(())
    }

    /// $\Theta$ becomes `set` (dimension $p$).
    pub(crate) fn set_param_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        DimensionError::check("parameter polytope", self.p, set.dim())?;
        self.theta = set;
        Ok(())
    }

    /// $\Theta_d$ becomes `set` (dimension $p$).
    pub(crate) fn set_rate_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        DimensionError::check("rate polytope", self.p, set.dim())?;
        self.rate = set;
        Ok(())
    }

    /// $\mathcal U$ becomes the box `b` ($m$ finite intervals).
    pub(crate) fn set_input_box(&mut self, b: &[Interval]) -> Result<(), FilterError> {
        check_box(b, "input box", self.m, true)?;
        self.input = InputSet::Box(b.to_vec());
        Ok(())
    }

    /// $\mathcal U$ becomes `set` (dimension $m$).
    pub(crate) fn set_input_polytope(&mut self, set: Polytope) -> Result<(), FilterError> {
        DimensionError::check("input polytope", self.m, set.dim())?;
        self.input = InputSet::Polytope(set);
        Ok(())
    }

    /// $\Theta$.
    pub(crate) fn param_set(&self) -> &Polytope {
        &self.theta
    }

    /// $\Theta_d$.
    pub(crate) fn rate_set(&self) -> &Polytope {
        &self.rate
    }

    /// $\mathcal U$.
    pub(crate) fn input_set(&self) -> &InputSet {
        &self.input
    }

    /// The box of $\Theta$: the set itself when it is a box, else its certified bounding box.
    pub(crate) fn param_box(&self) -> &[Interval] {
        self.theta.bounding_box()
    }

    /// The box of $\Theta_d$ (as [`Sets::param_box`]).
    pub(crate) fn rate_box(&self) -> &[Interval] {
        self.rate.bounding_box()
    }

    /// The box of $\mathcal U$: the box itself, or the certified bounding box of the polytope.
    pub(crate) fn input_box(&self) -> &[Interval] {
        match &self.input {
            InputSet::Box(b) => b,
            InputSet::Polytope(p) => p.bounding_box(),
        }
    }
}
