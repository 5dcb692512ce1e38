//! Shared helpers of the integration tests.

use rcbf::{Interval, Model};
use rcbf_models::rng::Rng;

pub(crate) const ACC_SRC: &str = include_str!("../../models/src/acc.rs");
pub(crate) const ZOO_SRC: &str = include_str!("zoo_model.rs");

/// Draw a point of a box.
pub(crate) fn draw(rng: &mut Rng, b: &[Interval], out: &mut [f64]) {
    for (o, iv) in out.iter_mut().zip(b) {
        *o = rng.uniform(iv.lo, iv.hi);
    }
}

/// A random sub-box of `b` that contains the point `p`.
pub(crate) fn sub_box_around(rng: &mut Rng, b: &[Interval], p: &[f64]) -> Vec<Interval> {
    b.iter()
        .zip(p)
        .map(|(iv, &x)| {
            let lo = rng.uniform(iv.lo, x);
            let hi = rng.uniform(x, iv.hi);
            Interval::new(lo.min(x), hi.max(x))
        })
        .collect()
}

/// States at which the test models are sampled.
pub(crate) fn state_box(model: &dyn Model) -> Vec<Interval> {
    match model.name() {
        "AccKnownMass" => vec![Interval::new(0.0, 30.0), Interval::new(0.0, 120.0)],
        "Zoo" => vec![Interval::new(-2.0, 2.0); 3],
        other => panic!("no state box for {other}"),
    }
}
