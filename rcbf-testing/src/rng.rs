//! A small deterministic generator (SplitMix64), so that a check is reproducible from its seed without a
//! dependency.

/// SplitMix64.
#[derive(Clone, Debug)]
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform index below `n` (`n > 0`).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// A point of [lo, hi]: an endpoint with probability 1/16 each (corners are where enclosures are most
    /// often wrong), otherwise uniform.
    pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        match self.next_u64() % 16 {
            0 => lo,
            1 => hi,
            _ => (lo + (hi - lo) * self.unit()).clamp(lo, hi),
        }
    }
}
