//! Cells: boxes of the region with their classification ([`Leaf`]), the choice of the coordinate to bisect,
//! the coordinates each barrier depends on, and the deterministic pseudo-random points of a cell.

use rcbf_interval::Interval;

use crate::config::Setup;
use crate::sample::{lerp, SplitMix};

/// The classification of a cell for one barrier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    /// The cell holds no point of the barrier's band (the enclosure of $h$ over the cell and $\Theta$ lies
    /// above ε, or below 0).
    Excluded,
    /// One input $u \in \mathcal U$ meets the barrier's robust row at every state of the cell, for every
    /// $\theta \in \Theta$, $\dot\theta \in \Theta_d$ (proven in outward-rounded arithmetic).
    Proven,
    /// The cell holds a counterexample: a state of the band where no input meets the row as the filter forms
    /// it.
    Refuted,
    /// Neither, at the depth, cell or time limit.
    Undecided,
}

impl Status {
    /// The word used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Status::Excluded => "excluded",
            Status::Proven => "proven",
            Status::Refuted => "refuted",
            Status::Undecided => "undecided",
        }
    }
}

/// The classification of a cell for the joint property (one input for every barrier whose band meets it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointStatus {
    /// Fewer than two bands meet the cell.
    NotApplicable,
    /// One input meets the rows of every barrier whose band meets the cell, on the whole cell.
    Proven,
    /// A state of the cell, in two bands or more, where no input meets all their rows at once.
    Refuted,
    /// Neither.
    Undecided,
}

impl JointStatus {
    /// The word used in reports.
    pub fn name(self) -> &'static str {
        match self {
            JointStatus::NotApplicable => "n/a",
            JointStatus::Proven => "proven",
            JointStatus::Refuted => "refuted",
            JointStatus::Undecided => "undecided",
        }
    }
}

/// A cell of the search; the cells that were not split are the report's leaves.
#[derive(Clone, Debug, PartialEq)]
pub struct Leaf {
    /// The box, one interval per state.
    pub cell: Vec<Interval>,
    /// How many bisections of the region made it: its volume is $2^{-\text{depth}}$ of the region's.
    pub depth: u32,
    /// Per barrier.
    pub status: Vec<Status>,
    /// The joint property.
    pub joint: JointStatus,
    /// Per barrier, for a proven one, the input that proves it on the whole cell (it meets the row with the
    /// cell's enclosures, checked in outward-rounded arithmetic).
    pub certificate: Vec<Option<Vec<f64>>>,
    /// For a proven joint property, the input that meets every band's row on the whole cell.
    pub joint_certificate: Option<Vec<f64>>,
    /// Whether the cell itself was evaluated (false only for the region itself when the budget or the time
    /// limit allowed no evaluation at all; its open statuses are then [`Status::Undecided`]).
    pub evaluated: bool,
}

impl Leaf {
    /// The cell's nominal volume as a fraction of the region's: $2^{-\text{depth}}$ (every bisection halves it).
    pub fn volume(&self) -> f64 {
        volume(self.depth)
    }

    /// The overall class used in pictures: refuted if any barrier or the joint property is, else undecided if
    /// any is, else proven; `None` when no band meets the cell.
    pub fn overall(&self) -> Option<Status> {
        let mut any = false;
        let mut worst = Status::Proven;
        let rank = |s: Status| match s {
            Status::Refuted => 2,
            Status::Undecided => 1,
            _ => 0,
        };
        let joint = match self.joint {
            JointStatus::Refuted => Some(Status::Refuted),
            JointStatus::Undecided => Some(Status::Undecided),
            JointStatus::Proven => Some(Status::Proven),
            JointStatus::NotApplicable => None,
        };
        for s in self.status.iter().copied().chain(joint) {
            if s != Status::Excluded {
                any = true;
                if rank(s) > rank(worst) {
                    worst = s;
                }
            }
        }
        any.then_some(worst)
    }

    /// The root cell: the region, every barrier open.
    pub(crate) fn root(setup: &Setup) -> Leaf {
        Leaf {
            cell: setup.region.clone(),
            depth: 0,
            status: vec![Status::Undecided; setup.nb],
            joint: JointStatus::Undecided,
            certificate: vec![None; setup.nb],
            joint_certificate: None,
            evaluated: false,
        }
    }

    /// The two halves along coordinate `k`, inheriting what stays true on a sub-box (exclusions and proofs)
    /// and nothing else (a counterexample lies in one half only).
    pub(crate) fn halves(&self, k: usize) -> [Leaf; 2] {
        let iv = self.cell[k];
        let mid = iv.mid();
        let child = |part: Interval| {
            let mut cell = self.cell.clone();
            cell[k] = part;
            Leaf {
                cell,
                depth: self.depth + 1,
                status: self
                    .status
                    .iter()
                    .map(|&s| match s {
                        Status::Refuted => Status::Undecided,
                        other => other,
                    })
                    .collect(),
                // A sub-box meets no more bands than its parent, and the parent's joint input still works.
                joint: match self.joint {
                    JointStatus::Proven => JointStatus::Proven,
                    JointStatus::NotApplicable => JointStatus::NotApplicable,
                    _ => JointStatus::Undecided,
                },
                certificate: self.certificate.clone(),
                joint_certificate: self.joint_certificate.clone(),
                evaluated: false,
            }
        };
        [
            child(Interval::new(iv.lo, mid)),
            child(Interval::new(mid, iv.hi)),
        ]
    }

    /// The coordinate to bisect: the widest relative to the region's width among those that an open barrier
    /// depends on (lowest index on ties); `None` when none can be split (zero width, or too narrow for a
    /// midpoint strictly inside).
    pub(crate) fn split_coordinate(&self, setup: &Setup, open: &[bool]) -> Option<usize> {
        let mut wanted = vec![false; setup.n];
        for (i, _) in open.iter().enumerate().filter(|(_, o)| **o) {
            for (w, r) in wanted.iter_mut().zip(&setup.relevant[i]) {
                *w |= *r;
            }
        }
        let mut best: Option<(usize, f64)> = None;
        for (k, (&iv, &want)) in self.cell.iter().zip(&wanted).enumerate() {
            let mid = iv.mid();
            if !(want && iv.lo < mid && mid < iv.hi) {
                continue;
            }
            let rel = iv.width() / setup.region[k].width();
            if best.is_none_or(|(_, b)| rel > b) {
                best = Some((k, rel));
            }
        }
        best.map(|(k, _)| k)
    }

    /// The cell's centre.
    pub(crate) fn centre(&self) -> Vec<f64> {
        self.cell.iter().map(|iv| iv.mid()).collect()
    }

    /// The `j`-th pseudo-random point of the cell (`j >= 1`; 0 is the centre): a function of the cell's
    /// endpoints and `j` only, so the same on every run and thread.
    pub(crate) fn sample(&self, j: usize) -> Vec<f64> {
        if j == 0 {
            return self.centre();
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15u64 ^ (j as u64).wrapping_mul(0xd1b5_4a32_d192_ed03);
        for iv in &self.cell {
            seed = SplitMix(seed ^ iv.lo.to_bits()).next_u64();
            seed = SplitMix(seed ^ iv.hi.to_bits()).next_u64();
        }
        let mut rng = SplitMix(seed);
        self.cell.iter().map(|&iv| lerp(iv, rng.unit())).collect()
    }
}

/// $2^{-\text{depth}}$.
pub(crate) fn volume(depth: u32) -> f64 {
    0.5f64.powi(depth as i32)
}
