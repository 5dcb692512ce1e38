//! Cells: boxes of the region with their classification ([`Leaf`]), the choice of the coordinate to bisect,
//! the coordinates each barrier depends on, and the deterministic pseudo-random points of a cell.

use rcbf_interval::Interval;
use rcbf_runtime::{BarrierMethod, Model, ParamBoxes};

use crate::config::Setup;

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

/// The point at fraction `t` of `iv`, kept inside it.
pub(crate) fn lerp(iv: Interval, t: f64) -> f64 {
    (iv.lo + t * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi)
}

/// SplitMix64: a small deterministic generator for the sample points.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitMix(pub(crate) u64);

impl SplitMix {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A number in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The bits of every enclosure the verifier reads for barrier `i` over `x`.
fn fingerprint<M: Model + ?Sized>(model: &M, setup: &Setup, i: usize, x: &[Interval]) -> Vec<u64> {
    let (m, p) = (setup.m, setup.p);
    let mut out = Vec::new();
    let mut push = |iv: Interval| {
        out.push(iv.lo.to_bits());
        out.push(iv.hi.to_bits());
    };
    push(model.barrier_box(i, x, &setup.theta));
    match setup.methods[i] {
        BarrierMethod::MixedMonotone => {
            let mut lg = vec![Interval::ZERO; m];
            let boxes = ParamBoxes::new(&setup.theta, &setup.theta_dot);
            push(model.barrier_row_box(i, x, boxes, setup.bounding[i], &mut lg));
            lg.iter().for_each(|&g| push(g));
        }
        BarrierMethod::Affine => {
            let (mut phi, mut rho, mut psi, mut tau) = (
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; p * m],
                vec![Interval::ZERO; p],
                vec![Interval::ZERO; m],
            );
            let sigma = model.barrier_affine_box(i, x, &mut phi, &mut rho, &mut psi, &mut tau);
            push(sigma.unwrap_or(Interval::NAN));
            for v in [phi, rho, psi, tau] {
                v.iter().for_each(|&g| push(g));
            }
        }
    }
    out
}

/// The state coordinates that barrier `i`'s enclosures depend on.
///
/// A coordinate counts when collapsing it to its midpoint changes any enclosure the verifier reads (of $h$,
/// of the row's $q$ and $L_g h$, or of the affine split), over the region and over four small boxes at fixed
/// pseudo-random places in it. Bisecting a coordinate that no open barrier depends on would only multiply the
/// cells (the three joints of the shoulder each depend on two of its six states), so the search splits only
/// the coordinates that count. This is a choice of the order of the splits, not part of any proof: a
/// coordinate wrongly left out only makes a barrier harder to prove, never a proof wrong. When no coordinate
/// counts (a barrier whose enclosures do not depend on the state), every coordinate does.
pub(crate) fn relevant<M: Model + ?Sized>(model: &M, setup: &Setup, i: usize) -> Vec<bool> {
    let n = setup.n;
    let mut boxes = vec![setup.region.clone()];
    let mut rng = SplitMix(0x0bad_5eed ^ i as u64);
    for _ in 0..4 {
        boxes.push(
            setup
                .region
                .iter()
                .map(|&iv| {
                    let w = (iv.hi - iv.lo) / 8.0;
                    let lo = lerp(Interval::new(iv.lo, iv.hi - w), rng.unit());
                    Interval::new(lo, (lo + w).min(iv.hi))
                })
                .collect(),
        );
    }
    let mut out = vec![false; n];
    for bx in &boxes {
        let base = fingerprint(model, setup, i, bx);
        for k in 0..n {
            if out[k] || bx[k].is_point() {
                continue;
            }
            let mut b = bx.clone();
            b[k] = Interval::point(bx[k].mid());
            if fingerprint(model, setup, i, &b) != base {
                out[k] = true;
            }
        }
    }
    if !out.iter().any(|&r| r) {
        out = setup.region.iter().map(|iv| !iv.is_point()).collect();
    }
    out
}
