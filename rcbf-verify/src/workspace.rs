//! The per-thread state of the search: the max-margin QPs that the joint proofs and refutations solve, built
//! once per thread and shape.

use std::collections::HashMap;

use rcbf_runtime::{InputSet, RobustQp, RobustQpLayout};

use crate::config::Setup;

/// Per-thread state: the QPs of the max-margin LPs, one per number of MM and L rows, built on first use.
#[derive(Default)]
pub(crate) struct Workspace {
    qps: HashMap<(usize, usize), Option<RobustQp>>,
}

impl Workspace {
    /// The QP with `mm` MM barrier rows and `l` L barrier rows (over the boxes $\Theta$, $\Theta_d$) and the
    /// box $\mathcal U$; `None` when it cannot be built.
    pub(crate) fn qp(&mut self, setup: &Setup, mm: usize, l: usize) -> Option<&mut RobustQp> {
        self.qps
            .entry((mm, l))
            .or_insert_with(|| {
                RobustQp::new(RobustQpLayout {
                    n_input: setup.m,
                    input_set: InputSet::Box(setup.input.clone()),
                    mm_barriers: mm,
                    mm_clfs: 0,
                    l_barriers: vec![(setup.theta_set.clone(), setup.theta_dot_set.clone()); l],
                    l_clfs: Vec::new(),
                    relax: None,
                })
                .ok()
            })
            .as_mut()
    }
}
