//! Adversarial soundness of the enclosure forms at singularities (issue "Continuity"): poles, jumps, kinks,
//! domain edges, cancellation, wide trigonometric boxes, overflow, mixed-sign products, fractional powers and
//! compositions of them, each on boxes that straddle a singular point, touch it at an endpoint, barely avoid
//! it, or are random.
//!
//! The Jacobian-based forms (remainder, centered, mixed, and so `Default` and `Tightest`) take corner values
//! when the Jacobian enclosure has one sign, which is valid only for a function continuous on the box; across a
//! pole the Jacobian keeps its sign (d/dt (1/t + t) = 1 − 1/t² ≤ 0 on [−1, 1]) and the corners give an inverted
//! or a finite wrong answer. These tests say what must hold for every form:
//!
//! - no enclosure is inverted or has a NaN endpoint; an `Err` (the bound items' `Result`) only where the
//!   quantity or one of its subexpressions is singular (undefined, unbounded or overflowing) on the box, and
//!   never `EnclosureError::Inconsistent` (documented as a bug); an unbounded enclosure is always allowed
//!   (counted): never a wrong finite answer;
//! - at every *regular* point (one whose point-box natural enclosure is finite), the real value is inside:
//!   an enclosure that excludes the point's whole point-box enclosure is wrong; the natural form contains the
//!   f64 value exactly; a Jacobian-based form may be left by the f64 value by rounding only (at most 1e−9
//!   relative to 1 + |value|; counted and printed). The `..._exactly` variants require every finite f64 value,
//!   also at exact poles, inside every form with no tolerance (the bound-item one is ignored: see its doc).
//!
//! Points per box: every vertex, points along every edge, probes at each known singular point and at
//! 10^−k (k = 1..16) and one ulp on either side of it, random interior points, and a random-restart hill climb
//! on the point evaluator toward the minimum and toward the maximum.
//!
//! The second half checks the robust rows of barriers with the same kind of singularity (`barrier_row` with
//! every `Bounding`: every form, joint and separate), and the safety filter on the three barriers of the issue
//! against a dense grid of the true ḣ + α(h) over the parameter.

use rcbf::{
    BoundForm, Bounding, ControlStatus, FilterError, Interval, Model, ParamBoxes, SafetyFilter,
};
use rcbf_models::rng::Rng;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt::Debug;

// ---------------------------------------------------------------------------------------------------------
// The quantities.
// ---------------------------------------------------------------------------------------------------------

rcbf::rcbf_model! {
    /// Singular, discontinuous, kinked, cancelling and overflowing quantities of three parameters. The state x
    /// is 700 in the tests (the overflow quantity `exp_overflow_x`); the parameter boxes are chosen per test.
    pub model Singular {
        state x;
        input w;
        param t1 in [-1.0, 1.0];
        param t2 in [-1.0, 1.0];
        param t3 in [-1.0, 1.0];

        f = [0];
        g = [[0]];

        // Poles.
        bound recip = 1/t1;
        bound recip_shift = 1/(t1 - 0.3);
        bound inv_sq = t1^-2;
        bound inv_cube = t1^-3 + t1;
        bound tan_pole = tan(t1);
        bound csc = 1/sin(t1);
        bound sec_plus = 1/cos(t1) + t1;
        bound cot = cos(t1)/sin(t1);
        bound recip_plus = 1/t1 + t1;
        bound tan_sq = tan(t1) + t1^2;
        bound recip_diff = 1/t1 - 1/t2;
        bound pole_times_param = t2/(t1 - 0.3) + t3*t1;
        bound radial = 1/(t1^2 + t2^2) - t1;
        bound hyperbola = 1/(t1*t2 - 0.25);
        bound ratio_line = t1/(t2 - 0.5*t1);
        // Poles of quantities in which the parameter occurs more than once (a quantity with every parameter
        // once keeps its natural enclosure, which is exact, and never reaches the Jacobian forms).
        bound recip_shift_plus = 1/(t1 - 0.3) + t1;
        bound csc_plus = 1/sin(t1) + t1;
        bound neg_recip_cube = -1/t1 + t1^3;
        bound hyperbola_plus = 1/(t1*t2 - 0.25) + t1*t2;
        bound ratio_line_plus = t1/(t2 - 0.5*t1) + t1 + t2;
        // Jumps and kinks.
        bound sign_jump = sign(t1 - 0.2) + t1;
        bound sign_prod = sign(t1)*t2 + t1*t2;
        bound abs_kinks = abs(t1 - 0.5) + abs(t1 + 0.25)*t2 - t1^2;
        bound min_max = min(t1, t2) - max(t1, 0.1*t2) + t1*t2;
        // Domain edges and fractional powers.
        bound sqrt_edge = sqrt(t1) - t1;
        bound ln_edge = ln(t1) + t1^2;
        bound half_power = t1^0.5 + t1;
        bound three_halves = t1^1.5 - 2*t1;
        bound pow_var = pow(t1, t2);
        // Cancellation.
        bound cancel_sub = t1 - t1;
        bound cancel_sq = t1*t1 - t1^2;
        bound cancel_binom = (t1 + 1)^2 - t1^2 - 2*t1;
        // Wide trigonometric boxes.
        bound wide_trig = sin(t1) + cos(t2) - sin(t1)*cos(t2);
        bound wide_trig_prod = sin(t1*t2) + cos(3*t1)*t2;
        // exp near overflow (e^709.78 is the largest finite value).
        bound exp_overflow = exp(700 + t1);
        bound exp_overflow_x = exp(x + t1) - exp(x + t1)*t2;
        // Mixed-sign products.
        bound bilinear = t1*t2;
        bound trilinear = t1*t2*t3 - t1*t3 + t2;
        // Bounded functions of singular results, and compositions.
        bound atan_recip = atan(1/(t1 - 0.3));
        bound atan_recip_lin = atan(1/(t1 - 0.3)) - 3*t1;
        bound exp_pole_lin = exp(1/t1) - t1;
        bound atan_tan = atan(tan(t1)) + t1^2;
        bound atan_ratio = atan(t2/t1)*t3;
        bound bump = exp(-1/t1^2);
        bound ln_abs = ln(abs(t1)) + t1;
        bound sin_recip = t1*sin(1/t1);
        bound tanh_recip = tanh(1/t1) - t1;
        bound tan_recip = tan(1/t1);
        bound exp_pole = exp(1/t1);
        bound max_pole = max(1/t1, t2);
        bound min_sqrt = min(sqrt(t1), t2) + t1;
        bound abs_cancel = abs(1/(t1 - 0.3)) - 1/abs(t1 - 0.3);
        bound sqrt_recip_sq = sqrt(t1^-2 + 1) - 1/abs(t1);
    }
}

/// The state at which every quantity is evaluated.
const X: [f64; 1] = [700.0];

/// The result of an enclosure call, whether the API returns an `Interval` or a `Result` (the continuity fix may
/// turn inverted or undefined enclosures into typed errors).
trait Outcome {
    fn outcome(self) -> Result<Interval, String>;
}

impl Outcome for Interval {
    fn outcome(self) -> Result<Interval, String> {
        Ok(self)
    }
}

impl<E: Debug> Outcome for Result<Interval, E> {
    fn outcome(self) -> Result<Interval, String> {
        self.map_err(|e| format!("{e:?}"))
    }
}

type Pt = fn(&Singular, &[f64], &[f64]) -> f64;
type En = fn(&Singular, &[f64], &[Interval], BoundForm) -> Result<Interval, String>;
type Bad = fn(&[Interval]) -> bool;

/// One bounded quantity: its point and enclosure methods, the parameters it uses, the range random boxes are
/// drawn from, its known special points per used parameter (poles, jumps, kinks, domain edges), and whether a
/// box meets a point where it (or a subexpression) is undefined, unbounded or overflows.
struct Quantity {
    name: &'static str,
    pt: Pt,
    en: En,
    dims: Vec<usize>,
    range: Vec<(f64, f64)>,
    special: Vec<Vec<f64>>,
    bad: Bad,
}

macro_rules! quantity {
    ($name:ident, $enc:ident, dims $dims:expr, range $range:expr, special $special:expr, bad $bad:expr) => {
        Quantity {
            name: stringify!($name),
            pt: Singular::$name,
            en: |m, x, b, f| Singular::$enc(m, x, b, f).outcome(),
            dims: $dims.to_vec(),
            range: $range.to_vec(),
            special: $special.iter().map(|s: &&[f64]| s.to_vec()).collect(),
            bad: $bad,
        }
    };
}

/// Slack of the singular-set tests: decimal literals such as 0.3 are enclosed by a 2-ulp interval, so a box
/// that ends an ulp away from the f64 0.3 may legitimately be treated as touching it.
const EPS: f64 = 1e-9;

/// Whether `b` comes within EPS of `s`.
fn hits(b: Interval, s: f64) -> bool {
    b.lo <= s + EPS && b.hi >= s - EPS
}

/// Whether `b` comes within EPS of `offset + k period` for some integer k.
fn hits_periodic(b: Interval, offset: f64, period: f64) -> bool {
    ((b.lo - EPS - offset) / period).ceil() <= ((b.hi + EPS - offset) / period).floor()
}

/// Whether `b` reaches down to `c` (within EPS).
fn reaches_below(b: Interval, c: f64) -> bool {
    b.lo <= c + EPS
}

/// Whether `b` reaches up to `c` (within EPS).
fn reaches_above(b: Interval, c: f64) -> bool {
    b.hi >= c - EPS
}

/// The exact range of t1 t2 over a box (at its corners).
fn product_range(a: Interval, b: Interval) -> Interval {
    let c = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi];
    Interval::new(
        c.iter().copied().fold(f64::INFINITY, f64::min),
        c.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// e^(700 + t) overflows for t above ln(f64::MAX) − 700 = 9.7827.
const OVERFLOW_T: f64 = 9.782_712_893_384;

fn never(_: &[Interval]) -> bool {
    false
}

fn pole0(b: &[Interval]) -> bool {
    hits(b[0], 0.0)
}

fn pole03(b: &[Interval]) -> bool {
    hits(b[0], 0.3)
}

fn below0(b: &[Interval]) -> bool {
    reaches_below(b[0], 0.0)
}

/// For sqrt: undefined only below 0 (sqrt(0) = 0 is defined, and no literal is involved).
fn negative(b: &[Interval]) -> bool {
    b[0].lo < 0.0
}

fn tan_poles(b: &[Interval]) -> bool {
    hits_periodic(b[0], FRAC_PI_2, PI)
}

fn sin_zeros(b: &[Interval]) -> bool {
    hits_periodic(b[0], 0.0, PI)
}

fn quantities() -> Vec<Quantity> {
    let pm2 = [(-2.0, 2.0)];
    let pm2x2 = [(-2.0, 2.0), (-2.0, 2.0)];
    let pm2x3 = [(-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0)];
    let trig = [(-5.0, 5.0)];
    let edge = [(-0.5, 3.0)];
    let z: &[f64] = &[0.0];
    let z03: &[f64] = &[0.3];
    let tanp: &[f64] = &[-3.0 * FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, 3.0 * FRAC_PI_2];
    let sinz: &[f64] = &[-PI, 0.0, PI];
    vec![
        quantity!(recip, recip_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(recip_shift, recip_shift_enclosure, dims [0], range pm2, special [z03], bad pole03),
        quantity!(inv_sq, inv_sq_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(inv_cube, inv_cube_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(tan_pole, tan_pole_enclosure, dims [0], range trig, special [tanp], bad tan_poles),
        quantity!(csc, csc_enclosure, dims [0], range trig, special [sinz], bad sin_zeros),
        quantity!(sec_plus, sec_plus_enclosure, dims [0], range trig, special [tanp], bad tan_poles),
        quantity!(cot, cot_enclosure, dims [0], range trig, special [sinz], bad sin_zeros),
        quantity!(recip_plus, recip_plus_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(tan_sq, tan_sq_enclosure, dims [0], range trig, special [tanp], bad tan_poles),
        quantity!(recip_diff, recip_diff_enclosure, dims [0, 1], range pm2x2, special [z, z],
            bad |b| hits(b[0], 0.0) || hits(b[1], 0.0)),
        quantity!(pole_times_param, pole_times_param_enclosure, dims [0, 1, 2], range pm2x3,
            special [z03, z, z], bad pole03),
        quantity!(radial, radial_enclosure, dims [0, 1], range pm2x2, special [z, z],
            bad |b| hits(b[0], 0.0) && hits(b[1], 0.0)),
        quantity!(hyperbola, hyperbola_enclosure, dims [0, 1], range pm2x2,
            special [&[-0.5, 0.5][..], &[-0.5, 0.5][..]],
            bad |b| hits(product_range(b[0], b[1]), 0.25)),
        quantity!(ratio_line, ratio_line_enclosure, dims [0, 1], range pm2x2,
            special [&[0.0, 0.6][..], &[0.0, 0.3][..]],
            bad |b| hits(Interval::new(b[1].lo - 0.5 * b[0].hi, b[1].hi - 0.5 * b[0].lo), 0.0)),
        quantity!(recip_shift_plus, recip_shift_plus_enclosure, dims [0], range pm2, special [z03],
            bad pole03),
        quantity!(csc_plus, csc_plus_enclosure, dims [0], range trig, special [sinz], bad sin_zeros),
        quantity!(neg_recip_cube, neg_recip_cube_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(hyperbola_plus, hyperbola_plus_enclosure, dims [0, 1], range pm2x2,
            special [&[-0.5, 0.5][..], &[-0.5, 0.5][..]],
            bad |b| hits(product_range(b[0], b[1]), 0.25)),
        quantity!(ratio_line_plus, ratio_line_plus_enclosure, dims [0, 1], range pm2x2,
            special [&[0.0, 0.6][..], &[0.0, 0.3][..]],
            bad |b| hits(Interval::new(b[1].lo - 0.5 * b[0].hi, b[1].hi - 0.5 * b[0].lo), 0.0)),
        quantity!(sign_jump, sign_jump_enclosure, dims [0], range pm2, special [&[0.2][..]], bad never),
        quantity!(sign_prod, sign_prod_enclosure, dims [0, 1], range pm2x2, special [z, z], bad never),
        quantity!(abs_kinks, abs_kinks_enclosure, dims [0, 1], range pm2x2,
            special [&[-0.25, 0.5][..], z], bad never),
        quantity!(min_max, min_max_enclosure, dims [0, 1], range pm2x2, special [z, z], bad never),
        quantity!(sqrt_edge, sqrt_edge_enclosure, dims [0], range edge, special [z], bad negative),
        quantity!(ln_edge, ln_edge_enclosure, dims [0], range edge, special [z], bad below0),
        quantity!(half_power, half_power_enclosure, dims [0], range edge, special [z], bad below0),
        quantity!(three_halves, three_halves_enclosure, dims [0], range edge, special [z], bad below0),
        quantity!(pow_var, pow_var_enclosure, dims [0, 1], range [(-0.5, 3.0), (-3.0, 3.0)],
            special [&[0.0, 1.0][..], z], bad below0),
        quantity!(cancel_sub, cancel_sub_enclosure, dims [0], range [(-1e3, 1e3)], special [z], bad never),
        quantity!(cancel_sq, cancel_sq_enclosure, dims [0], range [(-1e3, 1e3)], special [z], bad never),
        quantity!(cancel_binom, cancel_binom_enclosure, dims [0], range [(-1e3, 1e3)],
            special [&[-1.0, 0.0][..]], bad never),
        quantity!(wide_trig, wide_trig_enclosure, dims [0, 1], range [(-10.0, 10.0), (-10.0, 10.0)],
            special [&[-FRAC_PI_2, 0.0, FRAC_PI_2][..], &[0.0, PI][..]], bad never),
        quantity!(wide_trig_prod, wide_trig_prod_enclosure, dims [0, 1],
            range [(-10.0, 10.0), (-10.0, 10.0)], special [z, z], bad never),
        quantity!(
            exp_overflow,
            exp_overflow_enclosure,
            dims[0],
            range[(-12.0, 12.0)],
            special[&[OVERFLOW_T, 0.0][..]],
            bad | b | reaches_above(b[0], OVERFLOW_T - 1e-6)
        ),
        quantity!(exp_overflow_x, exp_overflow_x_enclosure, dims [0, 1], range [(-12.0, 12.0), (-1.0, 1.0)],
            special [&[OVERFLOW_T - std::f64::consts::LN_2, OVERFLOW_T][..], &[-1.0, 0.0][..]],
            // e − e t2 overflows from e = f64::MAX / 2 on (t2 = −1).
            bad |b| reaches_above(b[0], OVERFLOW_T - 1.0)),
        quantity!(bilinear, bilinear_enclosure, dims [0, 1], range pm2x2, special [z, z], bad never),
        quantity!(trilinear, trilinear_enclosure, dims [0, 1, 2], range pm2x3, special [z, z, z], bad never),
        quantity!(atan_recip, atan_recip_enclosure, dims [0], range pm2, special [z03], bad pole03),
        quantity!(atan_recip_lin, atan_recip_lin_enclosure, dims [0], range pm2, special [z03], bad pole03),
        quantity!(exp_pole_lin, exp_pole_lin_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(atan_tan, atan_tan_enclosure, dims [0], range trig, special [tanp], bad tan_poles),
        quantity!(atan_ratio, atan_ratio_enclosure, dims [0, 1, 2], range pm2x3, special [z, z, z], bad pole0),
        quantity!(bump, bump_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(ln_abs, ln_abs_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(sin_recip, sin_recip_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(tanh_recip, tanh_recip_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(tan_recip, tan_recip_enclosure, dims [0], range pm2,
            special [&[0.0, 2.0 / PI, -2.0 / PI, 2.0 / (3.0 * PI)][..]],
            bad |b| hits(b[0], 0.0)
                || hits_periodic(Interval::new(1.0 / b[0].hi, 1.0 / b[0].lo), FRAC_PI_2, PI)),
        quantity!(exp_pole, exp_pole_enclosure, dims [0], range pm2, special [z], bad pole0),
        quantity!(max_pole, max_pole_enclosure, dims [0, 1], range pm2x2, special [z, z], bad pole0),
        quantity!(min_sqrt, min_sqrt_enclosure, dims [0, 1], range [(-0.5, 3.0), (-1.0, 2.0)],
            special [z, z], bad negative),
        quantity!(abs_cancel, abs_cancel_enclosure, dims [0], range pm2, special [z03], bad pole03),
        quantity!(sqrt_recip_sq, sqrt_recip_sq_enclosure, dims [0], range pm2, special [z], bad pole0),
    ]
}

// ---------------------------------------------------------------------------------------------------------
// Boxes and points.
// ---------------------------------------------------------------------------------------------------------

/// A distance on a log scale from 1e−13 to about `scale`.
fn log_dist(rng: &mut Rng, scale: f64) -> f64 {
    scale * 10f64.powf(-13.0 * rng.unit())
}

/// One coordinate of a box: the kind says how it relates to a special point `s`.
fn coord_box(rng: &mut Rng, kind: usize, s: f64, range: (f64, f64)) -> Interval {
    let w = (range.1 - range.0) / 4.0;
    match kind {
        // Straddles s.
        0 => Interval::new(s - log_dist(rng, w), s + log_dist(rng, w)),
        // Touches s at its lower end, then at its upper end.
        1 => Interval::new(s, s + log_dist(rng, w)),
        2 => Interval::new(s - log_dist(rng, w), s),
        // Barely avoids s, above and below.
        3 => {
            let d = log_dist(rng, 0.1);
            Interval::new(s + d, s + d + log_dist(rng, w))
        }
        4 => {
            let d = log_dist(rng, 0.1);
            Interval::new(s - d - log_dist(rng, w), s - d)
        }
        // An ulp away, and a box of one ulp containing s.
        5 => Interval::new(s.next_up(), s + log_dist(rng, w)),
        6 => Interval::new(s.next_down(), s.next_up()),
        // The point s itself.
        7 => Interval::point(s),
        // A random box in the range.
        8 => {
            let (a, b) = (rng.uniform(range.0, range.1), rng.uniform(range.0, range.1));
            Interval::new(a.min(b), a.max(b))
        }
        // A small random box in the range.
        _ => {
            let c = rng.uniform(range.0, range.1);
            let r = log_dist(rng, w);
            Interval::new(c - r, c + r)
        }
    }
}

const KINDS: usize = 10;

/// The boxes of one quantity: for every used parameter and every special point of it, every kind of box
/// (the other used parameters random kinds around their own special points), then random combinations.
fn boxes(q: &Quantity, rng: &mut Rng, n: usize) -> Vec<Vec<Interval>> {
    let base = Singular::default().default_param_box().to_vec();
    let mut out = Vec::with_capacity(n);
    let pick = |rng: &mut Rng, i: usize| -> f64 {
        let s = &q.special[i];
        s[rng.below(s.len())]
    };
    'outer: for (i, _) in q.dims.iter().enumerate() {
        for si in 0..q.special[i].len() {
            for kind in 0..KINDS {
                for _rep in 0..2 {
                    let mut b = base.clone();
                    for (k, &d) in q.dims.iter().enumerate() {
                        b[d] = if k == i {
                            coord_box(rng, kind, q.special[i][si], q.range[i])
                        } else {
                            let (kk, s) = (rng.below(KINDS), pick(rng, k));
                            coord_box(rng, kk, s, q.range[k])
                        };
                    }
                    out.push(b);
                    if out.len() >= n / 2 {
                        break 'outer;
                    }
                }
            }
        }
    }
    while out.len() < n {
        let mut b = base.clone();
        for (k, &d) in q.dims.iter().enumerate() {
            let (kk, s) = (rng.below(KINDS), pick(rng, k));
            b[d] = coord_box(rng, kk, s, q.range[k]);
        }
        out.push(b);
    }
    out
}

/// What the points tried in a box show. A point is *regular* if the natural enclosure of the quantity over the
/// point box (the degenerate box at the point) is finite: that interval contains both the f64 value the point
/// evaluator computes and the real value of the quantity at the point. At a *singular* point (exactly at a pole,
/// e.g. 1/t at t = ±0 or 1/(t − 0.3) at the f64 0.3) the quantity is undefined as a real function and its f64
/// value (such as atan(1/+0) = π/2, tanh(1/+0) = 1) is an artefact of IEEE infinities and signed zeros.
struct Extremes {
    /// The smallest and largest f64 values at regular points, and where.
    min: f64,
    argmin: Vec<f64>,
    max: f64,
    argmax: Vec<f64>,
    /// The smallest upper end and the largest lower end of the point-box enclosures at regular points: the real
    /// range of the quantity over the box reaches at least this low and this high.
    real_below: f64,
    arg_real_below: Vec<f64>,
    real_above: f64,
    arg_real_above: Vec<f64>,
    /// The smallest and largest finite f64 values at singular points.
    singular_min: f64,
    singular_max: f64,
    points: usize,
    non_finite: usize,
    singular: usize,
}

impl Extremes {
    fn new(d: usize) -> Self {
        Extremes {
            min: f64::INFINITY,
            argmin: vec![f64::NAN; d],
            max: f64::NEG_INFINITY,
            argmax: vec![f64::NAN; d],
            real_below: f64::INFINITY,
            arg_real_below: vec![f64::NAN; d],
            real_above: f64::NEG_INFINITY,
            arg_real_above: vec![f64::NAN; d],
            singular_min: f64::INFINITY,
            singular_max: f64::NEG_INFINITY,
            points: 0,
            non_finite: 0,
            singular: 0,
        }
    }

    /// Record the f64 value `v` and the point-box enclosure `nat` at `p`; returns whether the point is regular
    /// with a finite value (the hill climb uses only those).
    fn add(&mut self, p: &[f64], v: f64, nat: Interval) -> bool {
        self.points += 1;
        if !v.is_finite() {
            self.non_finite += 1;
        }
        if !nat.is_finite() {
            self.singular += 1;
            if v.is_finite() {
                self.singular_min = self.singular_min.min(v);
                self.singular_max = self.singular_max.max(v);
            }
            return false;
        }
        if !v.is_finite() {
            return false;
        }
        if v < self.min {
            self.min = v;
            self.argmin.copy_from_slice(p);
        }
        if v > self.max {
            self.max = v;
            self.argmax.copy_from_slice(p);
        }
        if nat.hi < self.real_below {
            self.real_below = nat.hi;
            self.arg_real_below.copy_from_slice(p);
        }
        if nat.lo > self.real_above {
            self.real_above = nat.lo;
            self.arg_real_above.copy_from_slice(p);
        }
        true
    }
}

/// The point evaluator of a quantity: the f64 value and the natural enclosure over the point box.
type PointFn<'a> = &'a dyn Fn(&[f64]) -> (f64, Interval);

/// Explore a box of dimension d (coordinates `dims` of the full parameter vector) with the point function
/// `f`: vertices, edges, probes around the special points, random points and a hill climb toward each extreme.
fn explore(
    f: PointFn<'_>,
    bx: &[Interval],
    dims: &[usize],
    special: &[Vec<f64>],
    rng: &mut Rng,
) -> Extremes {
    let n = bx.len();
    let d = dims.len();
    let mut ex = Extremes::new(n);
    let mut p: Vec<f64> = bx.iter().map(|b| b.mid()).collect();
    let eval = |p: &[f64], ex: &mut Extremes| {
        let (v, nat) = f(p);
        ex.add(p, v, nat).then_some(v)
    };
    let set_vertex = |p: &mut [f64], mask: usize| {
        for (k, &j) in dims.iter().enumerate() {
            p[j] = if mask >> k & 1 == 1 {
                bx[j].hi
            } else {
                bx[j].lo
            };
        }
    };
    // Vertices.
    for mask in 0..1usize << d {
        set_vertex(&mut p, mask);
        eval(&p, &mut ex);
    }
    // Edges: along coordinate k from every vertex of the others.
    const ON_EDGE: usize = 9;
    for (k, &j) in dims.iter().enumerate() {
        for mask in 0..1usize << d {
            if mask >> k & 1 == 1 {
                continue;
            }
            set_vertex(&mut p, mask);
            for e in 1..=ON_EDGE {
                let t = e as f64 / (ON_EDGE + 1) as f64;
                p[j] = (bx[j].lo + t * (bx[j].hi - bx[j].lo)).clamp(bx[j].lo, bx[j].hi);
                eval(&p, &mut ex);
            }
        }
    }
    // Probes around the special points that the box meets (closely), the other coordinates at the centre and
    // at a random point.
    let mut probes = Vec::new();
    for (k, &j) in dims.iter().enumerate() {
        for &s in &special[k] {
            if bx[j].lo > s + 0.5 || bx[j].hi < s - 0.5 {
                continue;
            }
            probes.clear();
            probes.extend([
                s,
                s.next_up(),
                s.next_down(),
                s.next_up().next_up(),
                s.next_down().next_down(),
            ]);
            for e in 1..=16 {
                let h = 10f64.powi(-e);
                probes.extend([s + h, s - h]);
            }
            for other in 0..2 {
                for (kk, &jj) in dims.iter().enumerate() {
                    if kk != k {
                        p[jj] = if other == 0 {
                            bx[jj].mid()
                        } else {
                            rng.uniform(bx[jj].lo, bx[jj].hi)
                        };
                    }
                }
                for &t in &probes {
                    if t >= bx[j].lo && t <= bx[j].hi {
                        p[j] = t;
                        eval(&p, &mut ex);
                    }
                }
            }
        }
    }
    // Random interior points.
    const RANDOM: usize = 64;
    for _ in 0..RANDOM {
        for &j in dims {
            p[j] = rng.uniform(bx[j].lo, bx[j].hi);
        }
        eval(&p, &mut ex);
    }
    // Random-restart hill climbing toward the minimum (sign = 1) and the maximum (sign = −1): a step of
    // uniform size up to `step` times the width in every used coordinate; an improving step is kept and the step
    // grows, a failed one shrinks it.
    const RESTARTS: usize = 4;
    const STEPS: usize = 60;
    let mut q = p.clone();
    for sign in [1.0f64, -1.0] {
        for restart in 0..RESTARTS {
            let start = if sign > 0.0 { &ex.argmin } else { &ex.argmax };
            if restart == 0 && start.iter().all(|v| !v.is_nan()) {
                p.copy_from_slice(start);
            } else {
                for &j in dims {
                    p[j] = rng.uniform(bx[j].lo, bx[j].hi);
                }
            }
            let mut best = eval(&p, &mut ex).unwrap_or(f64::INFINITY * sign);
            let mut step = 0.25;
            for _ in 0..STEPS {
                q.copy_from_slice(&p);
                for &j in dims {
                    let w = bx[j].hi - bx[j].lo;
                    let t = q[j] + step * w * (2.0 * rng.unit() - 1.0);
                    q[j] = t.clamp(bx[j].lo, bx[j].hi);
                }
                let v = eval(&q, &mut ex).unwrap_or(f64::NAN);
                if sign * v < sign * best {
                    best = v;
                    p.copy_from_slice(&q);
                    step = (step * 1.5).min(1.0);
                } else {
                    step = (step * 0.6).max(1e-15);
                }
            }
        }
    }
    ex
}

// ---------------------------------------------------------------------------------------------------------
// Checking one enclosure.
// ---------------------------------------------------------------------------------------------------------

#[derive(Default, Debug)]
struct Counts {
    quantities: usize,
    boxes: usize,
    singular_boxes: usize,
    points: usize,
    non_finite_points: usize,
    singular_points: usize,
    enclosures: usize,
    unbounded: usize,
    undefined: usize,
    errors: usize,
    failed_enclosures: usize,
    rounding_excesses: usize,
    /// Per quantity and form: the number of wrong enclosures and the first message.
    failures: std::collections::BTreeMap<String, (usize, String)>,
    /// The same for the enclosures that a regular point's f64 value leaves by rounding only.
    excesses: std::collections::BTreeMap<String, (usize, String)>,
}

impl Counts {
    fn fail(&mut self, key: String, msg: String) {
        self.failed_enclosures += 1;
        self.failures.entry(key).or_insert((0, msg)).0 += 1;
    }

    fn excess(&mut self, key: String, msg: String) {
        self.rounding_excesses += 1;
        self.excesses.entry(key).or_insert((0, msg)).0 += 1;
    }
}

/// The largest excess, relative to 1 + |value|, of an f64 value over a Jacobian-based enclosure that counts as
/// rounding (the largest seen: 1e−13 absolute on 7e−3, from cancellation in `sqrt(t1^-2 + 1) - 1/abs(t1)`). A
/// wrong corner value across a pole is off by far more.
const ROUNDING: f64 = 1e-9;

/// How strictly point values are compared with an enclosure.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Strictness {
    /// The real range must be inside every form's enclosure: wrong is an enclosure that excludes a point's
    /// whole point-box enclosure (so the real value there, not only its f64 approximation, is outside). The
    /// natural form must also contain every f64 value at a regular point, exactly (the interval library's
    /// contract). A Jacobian-based form that a regular point's f64 value leaves while overlapping its point-box
    /// enclosure, by at most [`ROUNDING`] relative, is a rounding excess: counted, printed, not a failure (those
    /// forms enclose the real function, and the f64 evaluation may round past a tight bound); by more, wrong.
    Real,
    /// Every finite f64 value, at regular and singular points, inside every form's enclosure, exactly.
    Exact,
}

/// Check one enclosure outcome against what the points showed. `bad` says whether the quantity is singular on
/// the box (then an error or the undefined interval is allowed).
fn check_outcome(
    c: &mut Counts,
    (key, what): (&dyn Fn() -> String, &dyn Fn() -> String),
    out: Result<Interval, String>,
    ex: &Extremes,
    bad: bool,
    natural: bool,
    strict: Strictness,
) {
    c.enclosures += 1;
    let e = match out {
        Ok(e) => e,
        Err(msg) => {
            c.errors += 1;
            // `Inconsistent` (an empty intersection of the forms) is documented as a bug in rcbf.
            if msg.contains("Inconsistent") {
                c.fail(key(), format!("{}: {msg}", what()));
            } else if !bad {
                c.fail(
                    key(),
                    format!(
                        "{}: an error on a box where the quantity is regular: {msg}",
                        what()
                    ),
                );
            }
            return;
        }
    };
    if e.lo.is_nan() || e.hi.is_nan() {
        c.undefined += 1;
        if !(bad && e.lo.is_nan() && e.hi.is_nan()) {
            c.fail(
                key(),
                format!(
                    "{}: NaN-bounded enclosure {e:?} (the quantity is {} on the box)",
                    what(),
                    if bad { "singular" } else { "regular" }
                ),
            );
        }
        return;
    }
    if e.lo > e.hi {
        c.fail(
            key(),
            format!("{}: inverted enclosure [{:e}, {:e}]", what(), e.lo, e.hi),
        );
        return;
    }
    if !e.is_finite() {
        c.unbounded += 1;
    }
    // The real value somewhere is certainly outside.
    let real_lo = e.lo > ex.real_below;
    let real_hi = e.hi < ex.real_above;
    if real_lo {
        c.fail(
            key(),
            format!(
                "{}: the real value at θ = {:?} is at most {:e}, below the enclosure [{:e}, {:e}]",
                what(),
                ex.arg_real_below,
                ex.real_below,
                e.lo,
                e.hi
            ),
        );
    }
    if real_hi {
        c.fail(
            key(),
            format!(
                "{}: the real value at θ = {:?} is at least {:e}, above the enclosure [{:e}, {:e}]",
                what(),
                ex.arg_real_above,
                ex.real_above,
                e.lo,
                e.hi
            ),
        );
    }
    // The f64 values at regular points (on a side not already wrong in real terms).
    let exact = natural || strict == Strictness::Exact;
    for (outside, v, excess, at) in [
        (!real_lo && ex.min < e.lo, ex.min, e.lo - ex.min, &ex.argmin),
        (!real_hi && ex.max > e.hi, ex.max, ex.max - e.hi, &ex.argmax),
    ] {
        if outside {
            let msg = format!(
                "{}: the f64 value {v:e} at θ = {at:?} is outside the enclosure [{:e}, {:e}]",
                what(),
                e.lo,
                e.hi
            );
            if exact || excess > ROUNDING * (1.0 + v.abs()) {
                c.fail(key(), msg);
            } else {
                c.excess(key(), msg);
            }
        }
    }
    if strict == Strictness::Exact && (ex.singular_min < e.lo || ex.singular_max > e.hi) {
        c.fail(
            key(),
            format!(
                "{}: f64 values in [{:e}, {:e}] at singular points, outside the enclosure [{:e}, {:e}]",
                what(),
                ex.singular_min,
                ex.singular_max,
                e.lo,
                e.hi
            ),
        );
    }
}

fn report(title: &str, c: &Counts) {
    println!(
        "{title}: {} quantities, {} boxes ({} meeting a singular point), {} points ({} non-finite, {} at a \
         singular point), {} enclosures checked: {} unbounded, {} undefined (NaN), {} errors, {} left by an f64 \
         value by rounding only, {} wrong",
        c.quantities,
        c.boxes,
        c.singular_boxes,
        c.points,
        c.non_finite_points,
        c.singular_points,
        c.enclosures,
        c.unbounded,
        c.undefined,
        c.errors,
        c.rounding_excesses,
        c.failed_enclosures
    );
    for (k, (n, first)) in &c.excesses {
        println!("  rounding excess, {k}: {n}, e.g. {first}");
    }
    if !c.failures.is_empty() {
        let lines: Vec<String> = c
            .failures
            .iter()
            .map(|(k, (n, first))| format!("{k}: {n} wrong, e.g. {first}"))
            .collect();
        panic!(
            "{title}: {} wrong enclosures in {} (quantity, form) pairs:\n{}",
            c.failed_enclosures,
            c.failures.len(),
            lines.join("\n")
        );
    }
}

/// Boxes per quantity.
const BOXES: usize = 160;

fn bound_items(strict: Strictness) {
    let model = Singular::default();
    let qs = quantities();
    assert!(qs.len() >= 25, "{} quantities", qs.len());
    let mut rng = Rng::new(0x51A6_0001);
    let mut c = Counts {
        quantities: qs.len(),
        ..Counts::default()
    };
    let pbox = model.default_param_box().to_vec();
    for q in &qs {
        for bx in boxes(q, &mut rng, BOXES) {
            let used: Vec<Interval> = q.dims.iter().map(|&d| bx[d]).collect();
            let bad = (q.bad)(&used);
            c.boxes += 1;
            c.singular_boxes += usize::from(bad);
            let f = |p: &[f64]| {
                let mut pb = pbox.clone();
                for (b, &v) in pb.iter_mut().zip(p) {
                    *b = Interval::point(v);
                }
                let nat = (q.en)(&model, &X, &pb, BoundForm::Natural).unwrap_or(Interval::NAN);
                ((q.pt)(&model, &X, p), nat)
            };
            let ex = explore(&f, &bx, &q.dims, &q.special, &mut rng);
            c.points += ex.points;
            c.non_finite_points += ex.non_finite;
            c.singular_points += ex.singular;
            for form in BoundForm::ALL {
                let out = (q.en)(&model, &X, &bx, form);
                let key = || format!("{} {form:?}", q.name);
                let what = || format!("{} with {form:?} on {:?}", q.name, used);
                let natural = form == BoundForm::Natural;
                check_outcome(&mut c, (&key, &what), out, &ex, bad, natural, strict);
            }
        }
    }
    report("bound items", &c);
}

/// The property test of the issue over every bound item of [`Singular`], every form: no inverted enclosure, no
/// wrong finite answer (a real value outside), NaN or an error only where the quantity is singular.
#[test]
fn singular_quantities_every_form_contains_every_point() {
    bound_items(Strictness::Real);
}

/// The same with every finite f64 value, also at the singular points, inside every form exactly. Fails, with
/// the continuity analysis in place, for two reasons that are not about continuity:
///
/// - at a pole hit exactly, the f64 value follows the sign of zero: with t1 ∈ [c, 0] (the endpoint is +0),
///   `tanh(1/t1) - t1` is tanh(1/+0) = 1 in f64, but the interval hull of 1/[c, 0] is [−∞, 1/c], so every form
///   (natural included) is [−1, −1 + |c|]; likewise `atan(t2/t1)*t3`. The real function is undefined there;
/// - the Jacobian-based forms enclose the real function, and a tight one can be left by the f64 evaluation's
///   rounding: `exp(x + t1) - exp(x + t1)*t2` at x + t1 ≈ 709.09 (the rounding of x + t1, amplified by exp)
///   exceeds the centered, mixed, default and tightest bounds by 1.2e−14 relative.
#[test]
#[ignore = "f64 values at exact poles (sign of zero) and f64 rounding past tight Jacobian forms; see the doc comment"]
fn singular_quantities_every_form_contains_every_f64_value_exactly() {
    bound_items(Strictness::Exact);
}

// ---------------------------------------------------------------------------------------------------------
// The bound-item regressions of the issue.
// ---------------------------------------------------------------------------------------------------------

/// Values of a one-parameter quantity on a grid of `n` points of [lo, hi] and 10^−k and an ulp or two either
/// side of the given points.
fn samples_1d(lo: f64, hi: f64, n: usize, near: &[f64]) -> Vec<f64> {
    let mut t: Vec<f64> = (0..n)
        .map(|k| (lo + (hi - lo) * k as f64 / (n - 1) as f64).clamp(lo, hi))
        .collect();
    for &s in near {
        t.extend([
            s,
            s.next_up(),
            s.next_down(),
            s.next_up().next_up(),
            s.next_down().next_down(),
        ]);
        for e in 1..=16 {
            let h = 10f64.powi(-e);
            t.extend([s + h, s - h]);
        }
    }
    t.retain(|&v| v >= lo && v <= hi);
    t
}

/// The regression of one quantity of t1 on one box: every form is an interval (not inverted, no NaN) that
/// contains the value at `probe` (generated and recomputed in plain Rust) and at the samples, or (where
/// `error_ok`, the quantity being unbounded on the box) a typed error.
fn regression(
    name: &str,
    (pt, en, plain): (Pt, En, fn(f64) -> f64),
    bx: Interval,
    probe: Option<f64>,
    near: &[f64],
    error_ok: bool,
) -> Vec<String> {
    let model = Singular::default();
    let mut th = Singular::default().default_param_box().to_vec();
    th[0] = bx;
    let ts = samples_1d(bx.lo, bx.hi, 20_001, near);
    let mut wrong = Vec::new();
    for form in BoundForm::ALL {
        let e = match en(&model, &X, &th, form) {
            Ok(e) => e,
            Err(msg) if error_ok => {
                println!("{name} on {bx:?} with {form:?}: error {msg}");
                continue;
            }
            Err(msg) => {
                wrong.push(format!(
                    "{name} on {bx:?} with {form:?}: unexpected error {msg}"
                ));
                continue;
            }
        };
        println!("{name} on {bx:?} with {form:?}: {e:?}");
        if e.is_nan() || e.lo > e.hi {
            wrong.push(format!(
                "{name} on {bx:?} with {form:?}: {e:?} is inverted or undefined"
            ));
            continue;
        }
        if let Some(t) = probe {
            for v in [pt(&model, &X, &[t, 0.0, 0.0]), plain(t)] {
                if !e.contains(v) {
                    wrong.push(format!(
                        "{name} on {bx:?} with {form:?}: {e:?} does not contain the value {v} at t1 = {t}"
                    ));
                }
            }
        }
        let mut outside = 0;
        let mut first = None;
        for &t in &ts {
            let v = pt(&model, &X, &[t, 0.0, 0.0]);
            if v.is_finite() && !e.contains(v) {
                outside += 1;
                first.get_or_insert((t, v));
            }
        }
        if let Some((t, v)) = first {
            wrong.push(format!(
                "{name} on {bx:?} with {form:?}: {outside} sampled values outside {e:?}, e.g. {v} at t1 = {t}"
            ));
        }
    }
    wrong
}

#[test]
fn issue_bound_items_are_never_inverted_and_contain_their_values() {
    let one_two = Interval::new(1.0, 2.0);
    let mut wrong = Vec::new();
    wrong.extend(regression(
        "1/t1 + t1",
        (
            Singular::recip_plus,
            |m, x, b, f| m.recip_plus_enclosure(x, b, f).outcome(),
            |t| 1.0 / t + t,
        ),
        Interval::new(-1.0, 1.0),
        None,
        &[0.0],
        true,
    ));
    wrong.extend(regression(
        "tan(t1) + t1^2",
        (
            Singular::tan_sq,
            |m, x, b, f| m.tan_sq_enclosure(x, b, f).outcome(),
            |t| t.tan() + t * t,
        ),
        one_two,
        Some(1.6),
        &[FRAC_PI_2],
        true,
    ));
    // atan(tan(t1)) is bounded (a jump of −π at π/2): its enclosure must be a finite interval.
    wrong.extend(regression(
        "atan(tan(t1)) + t1^2",
        (
            Singular::atan_tan,
            |m, x, b, f| m.atan_tan_enclosure(x, b, f).outcome(),
            |t| t.tan().atan() + t * t,
        ),
        one_two,
        Some(1.6),
        &[FRAC_PI_2],
        false,
    ));
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

// ---------------------------------------------------------------------------------------------------------
// Robust rows of barriers with singular pieces: every Bounding (form × joint/separate).
// ---------------------------------------------------------------------------------------------------------

rcbf::rcbf_model! {
    /// Four barriers h_i = x_i (one of them also of θ, with a rate) whose rows have the singularities of the
    /// issue: a bounded function of a pole, a pole, tan across its pole, and a pole in ∂h/∂θ times the rate.
    pub model SingularRows {
        state x1, x2, x3, x4;
        input u1 in [-10.0, 10.0], u2 in [-10.0, 10.0], u3 in [-10.0, 10.0], u4 in [-10.0, 10.0];
        param a in [-1.0, 1.0];
        param b in [-1.0, 1.0], rate in [-0.5, 0.5];

        f = [atan(1/(a - 0.3)) - 3*a, -1/a + a^3, tan(a) + a^2 + sign(b)*x3, b*x4 - atan(tan(b))];
        g = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];

        barrier r1 = x1, alpha(h) = h;
        barrier r2 = x2, alpha(h) = h;
        barrier r3 = x3, alpha(h) = h;
        barrier r4 = x4 - b/(a - 0.3) + atan(tan(b)), alpha(h) = h + h^3;
    }
}

/// Whether row i's q is singular on the box (a, b); the rate box never is.
fn row_bad(i: usize, a: Interval, b: Interval) -> bool {
    match i {
        0 => hits(a, 0.3),
        1 => hits(a, 0.0),
        2 => hits_periodic(a, FRAC_PI_2, PI),
        _ => hits(a, 0.3) || hits_periodic(b, FRAC_PI_2, PI),
    }
}

fn row_outcome(
    model: &SingularRows,
    i: usize,
    x: &[f64],
    th: &[Interval],
    rate: &[Interval],
    bounding: Bounding,
    lg: &mut [Interval],
) -> Result<Interval, String> {
    model
        .barrier_row(i, x, ParamBoxes::new(th, rate), bounding, lg)
        .outcome()
}

fn every_bounding() -> Vec<Bounding> {
    BoundForm::ALL
        .iter()
        .flat_map(|&form| [true, false].map(|joint| Bounding { form, joint }))
        .collect()
}

fn barrier_rows(strict: Strictness) {
    let model = SingularRows::default();
    let boundings = every_bounding();
    let mut rng = Rng::new(0x51A6_0002);
    let mut c = Counts {
        quantities: model.n_barrier(),
        ..Counts::default()
    };
    // (a, b, rate of a, rate of b): the rate of a is always 0.
    let dims = [0usize, 1, 3];
    let special = vec![
        vec![0.0, 0.3, 1.0, FRAC_PI_2],
        vec![0.0, FRAC_PI_2, -FRAC_PI_2],
        vec![0.0, 0.5],
    ];
    let ranges = [(-2.0, 2.0), (-2.5, 2.5), (-1.0, 1.0)];
    const ROW_BOXES: usize = 120;
    let mut lgi = [Interval::ZERO; 4];
    for i in 0..model.n_barrier() {
        for n in 0..ROW_BOXES {
            let x = [
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
            ];
            let mut zb = [Interval::ZERO; 4];
            for (k, &j) in dims.iter().enumerate() {
                let kind = if k == n % 3 {
                    n / 3 % KINDS
                } else {
                    rng.below(KINDS)
                };
                let s = special[k][rng.below(special[k].len())];
                zb[j] = coord_box(&mut rng, kind, s, ranges[k]);
            }
            let (th, rate) = ([zb[0], zb[1]], [zb[2], zb[3]]);
            let bad = row_bad(i, th[0], th[1]);
            c.boxes += 1;
            c.singular_boxes += usize::from(bad);
            let f = |z: &[f64]| {
                let (mut lg, mut dh) = ([0.0; 4], [0.0; 2]);
                let mut lgp = [Interval::ZERO; 4];
                let v = model
                    .barrier_point(i, &x, &z[..2], &z[2..], &mut lg, &mut dh)
                    .q;
                let pb: Vec<Interval> = z.iter().map(|&t| Interval::point(t)).collect();
                let natural = Bounding {
                    form: BoundForm::Natural,
                    joint: true,
                };
                let nat = row_outcome(&model, i, &x, &pb[..2], &pb[2..], natural, &mut lgp)
                    .unwrap_or(Interval::NAN);
                (v, nat)
            };
            let ex = explore(&f, &zb, &dims, &special, &mut rng);
            c.points += ex.points;
            c.non_finite_points += ex.non_finite;
            c.singular_points += ex.singular;
            for &bounding in &boundings {
                let out = row_outcome(&model, i, &x, &th, &rate, bounding, &mut lgi);
                let what = || {
                    format!(
                        "row {} with {bounding:?} at x = {x:?}, Θ = {th:?}, Θd = {rate:?}",
                        model.barrier_names()[i]
                    )
                };
                let key = || format!("{} {bounding:?}", model.barrier_names()[i]);
                let natural = bounding.form == BoundForm::Natural;
                check_outcome(&mut c, (&key, &what), out, &ex, bad, natural, strict);
                // L_g h = e_i: the enclosure must contain it.
                if !lgi[i].contains(1.0) && !lgi[i].is_nan() {
                    c.fail(key(), format!("{}: L_g h = {:?}", what(), lgi[i]));
                }
            }
        }
    }
    report("barrier rows", &c);
}

/// The robust rows of [`SingularRows`] with every `Bounding` (every form, joint and separate), as
/// [`singular_quantities_every_form_contains_every_point`] does for the bound items.
#[test]
fn singular_barrier_rows_every_bounding_contains_every_point() {
    barrier_rows(Strictness::Real);
}

/// The same, exactly: every finite f64 value, also at the singular points, inside every `Bounding`'s enclosure
/// (passes with the continuity analysis; see
/// [`singular_quantities_every_form_contains_every_f64_value_exactly`] for why the bound items do not).
#[test]
fn singular_barrier_rows_every_bounding_contains_every_f64_value_exactly() {
    barrier_rows(Strictness::Exact);
}

// ---------------------------------------------------------------------------------------------------------
// The three barriers of the issue, through the safety filter.
// ---------------------------------------------------------------------------------------------------------

rcbf::rcbf_model! {
    /// (i) A bounded function of a pole: atan(1/(a − 0.3)) jumps from −π/2 to π/2 at a = 0.3.
    pub model AtanPole {
        state x;
        input u in [-10.0, 10.0];
        param a in [-1.0, 1.0];
        f = [atan(1/(a - 0.3)) - 3*a];
        g = [[1]];
        barrier b = x, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    /// (ii) A pole: −1/a is unbounded below as a → 0+.
    pub model RecipPole {
        state x;
        input u in [-10.0, 10.0];
        param a in [-1.0, 1.0];
        f = [-1/a + a^3];
        g = [[1]];
        barrier b = x, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    /// (iii) tan across its pole π/2 ∈ [1, 2]: unbounded below as a → π/2+.
    pub model TanPole {
        state x;
        input u in [-10.0, 10.0];
        param a in [1.0, 2.0];
        f = [tan(a) + a^2];
        g = [[1]];
        barrier b = x, alpha(h) = h;
    }
}

/// The true worst case over a ∈ [lo, hi] of f(a): the minimum over 200 001 grid points and over 10^−k, and up to
/// 64 ulps, on either side of each singular point.
fn true_min(f: fn(f64) -> f64, lo: f64, hi: f64, singular: &[f64]) -> (f64, f64) {
    const N: usize = 200_001;
    let mut ts: Vec<f64> = (0..N)
        .map(|k| (lo + (hi - lo) * k as f64 / (N - 1) as f64).clamp(lo, hi))
        .collect();
    for &s in singular {
        let (mut up, mut dn) = (s, s);
        ts.push(s);
        for _ in 0..64 {
            up = up.next_up();
            dn = dn.next_down();
            ts.extend([up, dn]);
        }
        for e in 1..=16 {
            let h = 10f64.powi(-e);
            ts.extend([s + h, s - h]);
        }
    }
    let mut best = (f64::INFINITY, f64::NAN);
    for t in ts {
        if (lo..=hi).contains(&t) {
            let v = f(t);
            // A non-finite value (the pole itself) counts as −∞: the barrier condition fails there.
            let v = if v.is_nan() { f64::NEG_INFINITY } else { v };
            if v < best.0 {
                best = (v, t);
            }
        }
    }
    best
}

/// What the filter did at one (x, nominal input, bounding).
#[derive(Debug)]
enum Step {
    Solved {
        u: f64,
        margin: f64,
        true_worst: f64,
    },
    Fallback,
    Unbounded {
        responsible: Vec<String>,
    },
    Other(String),
}

/// One filter step on a model `state x; u; param a; g = [[1]]; b = x, α(h) = h` with drift `f(a)` whose true
/// minimum over the filter's parameter box is `fmin`, and the true worst case of ḣ + α(h) = f(a) + u + x at the
/// returned input.
fn step<M: Model>(filter: &mut SafetyFilter<M>, fmin: f64, x: f64, nominal: f64) -> Step {
    let mut u = [0.0];
    match filter.filter(&[x], &[nominal], &mut u) {
        Ok(ControlStatus::Solved) => {
            let margin = filter.margin(0, &u).unwrap_or(f64::NAN);
            Step::Solved {
                u: u[0],
                margin,
                true_worst: fmin + u[0] + x,
            }
        }
        Ok(ControlStatus::Fallback { .. }) => Step::Fallback,
        Err(FilterError::UnboundedEnclosure { responsible, .. }) => Step::Unbounded { responsible },
        Err(e) => Step::Other(format!("{e:?}: {e}")),
    }
}

fn atan_pole(a: f64) -> f64 {
    (1.0 / (a - 0.3)).atan() - 3.0 * a
}

fn recip_pole(a: f64) -> f64 {
    -1.0 / a + a * a * a
}

fn tan_pole(a: f64) -> f64 {
    a.tan() + a * a
}

/// States of the grid: −3 to 5 in steps of 0.1, and the states of the issue.
fn state_grid() -> Vec<f64> {
    let mut xs: Vec<f64> = (0..=80).map(|k| -3.0 + 0.1 * k as f64).collect();
    xs.extend([1.0, 2.1]);
    xs
}

/// Every solved step at every state of the grid and every bounding is safe for every a: the true worst case of
/// ḣ + α(h) is nonnegative (up to the filter's 1e−9 check), and the reported margin does not exceed it.
/// `unbounded_ok` says whether an `UnboundedEnclosure` error is an acceptable answer. Returns the number of
/// solved steps and of each other outcome, and panics with every unsafe step.
fn filter_grid<M: Model>(
    make: fn() -> M,
    f: fn(f64) -> f64,
    singular: &[f64],
    unbounded_ok: bool,
) -> (usize, usize, usize) {
    let (mut solved, mut fallback, mut unbounded) = (0, 0, 0);
    let mut wrong = Vec::new();
    let a = make().default_param_box()[0];
    let (fmin, _) = true_min(f, a.lo, a.hi, singular);
    for bounding in every_bounding() {
        let mut filter = SafetyFilter::new(make()).unwrap();
        filter.set_bounding(0, bounding).unwrap();
        for x in state_grid() {
            for nominal in [0.0, -5.0, 5.0] {
                match step(&mut filter, fmin, x, nominal) {
                    Step::Solved {
                        u,
                        margin,
                        true_worst,
                    } => {
                        solved += 1;
                        if true_worst < -1e-9 || margin > true_worst + 1e-9 * (1.0 + margin.abs()) {
                            wrong.push(format!(
                                "{bounding:?} at x = {x}, nominal {nominal}: solved u = {u}, margin {margin}, \
                                 true worst ḣ + α(h) = {true_worst}"
                            ));
                        }
                    }
                    Step::Fallback => fallback += 1,
                    Step::Unbounded { responsible } => {
                        unbounded += 1;
                        if !unbounded_ok {
                            wrong.push(format!(
                                "{bounding:?} at x = {x}: UnboundedEnclosure {responsible:?} for a bounded row"
                            ));
                        }
                    }
                    Step::Other(e) => wrong.push(format!("{bounding:?} at x = {x}: {e}")),
                }
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "{} unsafe or wrong steps; the first:\n{}",
        wrong.len(),
        wrong
            .iter()
            .take(20)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    (solved, fallback, unbounded)
}

#[test]
fn atan_of_pole_barrier_is_safe() {
    // The issue's step: at x = 2.1 with u = 0 the true worst case is −π/2 − 0.9 + 2.1 = −0.3708 (a → 0.3−).
    let (fmin, at) = true_min(atan_pole, -1.0, 1.0, &[0.3]);
    assert!((fmin + 2.1 - (-0.370_796)).abs() < 1e-5, "{fmin} at {at}");
    let mut filter = SafetyFilter::new(AtanPole::default()).unwrap();
    match step(&mut filter, fmin, 2.1, 0.0) {
        // The row is bounded (atan is), so the filter must solve it, safely.
        Step::Solved {
            u,
            margin,
            true_worst,
        } => assert!(
            true_worst >= -1e-9 && margin <= true_worst + 1e-9,
            "x = 2.1: solved u = {u}, margin {margin}, true worst ḣ + α(h) = {true_worst}"
        ),
        other => panic!("x = 2.1: {other:?}"),
    }
    let (solved, fallback, unbounded) = filter_grid(AtanPole::default, atan_pole, &[0.3], false);
    println!("atan(1/(a - 0.3)): {solved} solved, {fallback} fallback, {unbounded} unbounded");
    assert!(solved > 0);
}

#[test]
fn recip_pole_barrier_is_an_unbounded_enclosure() {
    let mut filter = SafetyFilter::new(RecipPole::default()).unwrap();
    let s = step(&mut filter, f64::NEG_INFINITY, 1.0, 0.0);
    assert!(
        matches!(s, Step::Unbounded { .. }),
        "x = 1: {s:?} (the true worst case is −∞ as a → 0+)"
    );
    let (solved, fallback, unbounded) = filter_grid(RecipPole::default, recip_pole, &[0.0], true);
    println!("-1/a + a^3: {solved} solved, {fallback} fallback, {unbounded} unbounded");
    assert_eq!(
        solved + fallback,
        0,
        "every step over a ∋ 0 must be an error"
    );
    // Away from the pole the same filter solves, safely.
    let mut filter = SafetyFilter::new(RecipPole::default()).unwrap();
    filter.set_param_box(&[Interval::new(0.5, 1.0)]).unwrap();
    let (fmin, _) = true_min(recip_pole, 0.5, 1.0, &[]);
    match step(&mut filter, fmin, 1.0, 0.0) {
        Step::Solved { true_worst, .. } => assert!(true_worst >= -1e-9, "{true_worst}"),
        other => panic!("a ∈ [0.5, 1]: {other:?}"),
    }
}

#[test]
fn recip_pole_barrier_error_names_the_parameter() {
    let mut filter = SafetyFilter::new(RecipPole::default()).unwrap();
    let mut u = [0.0];
    match filter.filter(&[1.0], &[0.0], &mut u) {
        Err(e @ FilterError::UnboundedEnclosure { .. }) => {
            let FilterError::UnboundedEnclosure { responsible, .. } = &e else {
                unreachable!()
            };
            assert!(
                responsible.iter().any(|r| r.contains("`a`")),
                "the error does not name `a`: {e:?}: {e}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn tan_pole_barrier_is_an_unbounded_enclosure() {
    let mut filter = SafetyFilter::new(TanPole::default()).unwrap();
    let s = step(&mut filter, f64::NEG_INFINITY, 1.0, 0.0);
    assert!(
        matches!(s, Step::Unbounded { .. }),
        "x = 1: {s:?} (the true worst case is −∞ as a → π/2+)"
    );
    let (solved, fallback, unbounded) = filter_grid(TanPole::default, tan_pole, &[FRAC_PI_2], true);
    println!("tan(a) + a^2: {solved} solved, {fallback} fallback, {unbounded} unbounded");
    assert_eq!(
        solved + fallback,
        0,
        "every step over a ∋ π/2 must be an error"
    );
    // Away from the pole the same filter solves, safely.
    let mut filter = SafetyFilter::new(TanPole::default()).unwrap();
    filter.set_param_box(&[Interval::new(1.0, 1.5)]).unwrap();
    let (fmin, _) = true_min(tan_pole, 1.0, 1.5, &[]);
    match step(&mut filter, fmin, 1.0, 0.0) {
        Step::Solved { true_worst, .. } => assert!(true_worst >= -1e-9, "{true_worst}"),
        other => panic!("a ∈ [1, 1.5]: {other:?}"),
    }
}
