//! Deterministic sample points: a small generator and the point at a fraction of an interval (a leaf module:
//! the cells, the configuration and the refutation all draw points with it).

use rcbf_interval::Interval;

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
