//! A small deterministic random number generator (SplitMix64) for tests, examples and scenarios, so that every
//! run is reproducible from its seed without an external dependency.

/// SplitMix64.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi] (both endpoints reachable: a draw returns an endpoint with probability 1/16 each,
    /// because the corners of a box are where enclosures are most often wrong).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        match self.next_u64() % 16 {
            0 => lo,
            1 => hi,
            _ => {
                let v = lo + (hi - lo) * self.unit();
                v.clamp(lo, hi)
            }
        }
    }

    /// A uniform index below `n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}
