//! Sampling and bitwise comparison helpers.

use rcbf::Interval;
use rcbf_models::rng::Rng;

/// Equal to the bit (any two NaNs count as equal: their payloads are not part of the contract).
pub(crate) fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Both endpoints equal to the bit.
pub(crate) fn same_iv(a: Interval, b: Interval) -> bool {
    same(a.lo, b.lo) && same(a.hi, b.hi)
}

/// Assert two point vectors equal to the bit.
#[track_caller]
pub(crate) fn assert_same(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            same(*x, *y),
            "{what}[{k}]: interpreted {x:e} ({:#x}), compiled {y:e} ({:#x})",
            x.to_bits(),
            y.to_bits()
        );
    }
}

/// Assert two interval vectors equal to the bit.
#[track_caller]
pub(crate) fn assert_same_iv(what: &str, a: &[Interval], b: &[Interval]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            same_iv(*x, *y),
            "{what}[{k}]: interpreted {x:?}, compiled {y:?}"
        );
    }
}

/// A point of the box: uniform, an endpoint with probability 1/8, and 0 (where the box holds it, often a
/// singular place) with probability 1/16.
pub(crate) fn draw(rng: &mut Rng, bx: &[Interval], out: &mut [f64]) {
    for (o, b) in out.iter_mut().zip(bx) {
        *o = if b.lo <= 0.0 && 0.0 <= b.hi && rng.below(16) == 0 {
            0.0
        } else {
            rng.uniform(b.lo, b.hi)
        };
    }
}

/// A random sub-box of `bx` that contains the point `at`, each side between 1e-9 and 1 times the box's width
/// (log-uniform), sometimes degenerate, sometimes the whole coordinate.
pub(crate) fn sub_box(rng: &mut Rng, bx: &[Interval], at: &[f64]) -> Vec<Interval> {
    bx.iter()
        .zip(at)
        .map(|(b, &c)| match rng.below(8) {
            0 => Interval::point(c),
            1 => *b,
            _ => {
                let w = b.hi - b.lo;
                let lo = c - w * 10f64.powf(-9.0 * rng.unit());
                let hi = c + w * 10f64.powf(-9.0 * rng.unit());
                Interval::new(lo.max(b.lo), hi.min(b.hi))
            }
        })
        .collect()
}

/// Points of a box to sample in it: its corners (at most 64) and random points.
pub(crate) fn points_in(rng: &mut Rng, bx: &[Interval], random: usize) -> Vec<Vec<f64>> {
    let n = bx.len();
    let mut out = Vec::new();
    let corners = 1usize << n.min(6);
    for c in 0..corners {
        out.push(
            bx.iter()
                .enumerate()
                .map(|(j, b)| if j < 6 && c >> j & 1 == 1 { b.hi } else { b.lo })
                .collect(),
        );
    }
    for _ in 0..random {
        let mut x = vec![0.0; n];
        draw(rng, bx, &mut x);
        out.push(x);
    }
    out
}
