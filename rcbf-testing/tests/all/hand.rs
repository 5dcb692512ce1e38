//! The kit catches what it should, on a hand-written model: h = a·x with a ∈ [1, 2], x ∈ [0.5, 1], ẋ = u,
//! α(h) = h. Correct, it passes; with an enclosure of h one ulp too narrow at one vertex, a wrong ∂h/∂a, or
//! an inverted enclosure of L_g h, it fails, naming the quantity, the state and the point. A point function
//! that is a rounding away from the real value, where a tight and sound enclosure misses the f64 value, passes
//! with the misses counted.

use rcbf::{
    BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, Interval, LyapunovEnclosure,
    LyapunovPoint, Model, ParamBoxes,
};
use rcbf_testing::{check, Check, CheckError, Config, Report};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Bug {
    None,
    /// The upper end of the enclosure of h one ulp low: on the declared box the product 2·x is exact, so the
    /// enclosure misses the value at the vertex a = 2 (and only there).
    Narrow,
    /// ∂h/∂a = 1.01·x.
    WrongDerivative,
    /// The enclosure of L_g h inverted when the rate term is bounded separately.
    Inverted,
    /// Correct, but without a declared region.
    NoRegion,
    /// Correct, with the point function of h evaluated as (a·x·3)/3 in f64: the declared expression's real
    /// value is a·x, the f64 value can be an ulp away from it. The natural form follows that chain, outward
    /// rounded (so it contains both); the other forms of q and L_g h are the tight product, which is sound and
    /// can miss the f64 value at a vertex.
    PointRounding,
}

struct Hand(Bug);

/// [a.lo·x, a.hi·x] for x > 0, each end rounded outward only where the product is inexact (so that the
/// enclosure is as tight as an enclosure can be: one ulp less is wrong where the product is exact).
fn tight_product(a: Interval, x: f64) -> Interval {
    let lo = a.lo * x;
    let hi = a.hi * x;
    let lo = if a.lo.mul_add(x, -lo) < 0.0 {
        lo.next_down()
    } else {
        lo
    };
    let hi = if a.hi.mul_add(x, -hi) > 0.0 {
        hi.next_up()
    } else {
        hi
    };
    Interval::new(lo, hi)
}

static THETA: [Interval; 1] = [Interval::new(1.0, 2.0)];
static RATE: [Interval; 1] = [Interval::new(0.0, 0.0)];
static INPUT: [Interval; 1] = [Interval::new(-1.0, 1.0)];
static REGION: [Interval; 1] = [Interval::new(0.5, 1.0)];

impl Hand {
    /// The point value of h.
    fn h(&self, a: f64, x: f64) -> f64 {
        if self.0 == Bug::PointRounding {
            a * x * 3.0 / 3.0
        } else {
            a * x
        }
    }

    /// An enclosure of h over a ∈ `a`: the point function's chain outward-rounded where it differs from the
    /// product (`natural`), the tight product otherwise.
    fn h_box(&self, a: Interval, x: f64, natural: bool) -> Interval {
        if self.0 == Bug::PointRounding && natural {
            let three = Interval::point(3.0);
            a * Interval::point(x) * three / three
        } else {
            tight_product(a, x)
        }
    }

    fn dh(&self, x: f64) -> f64 {
        if self.0 == Bug::WrongDerivative {
            1.01 * x
        } else {
            x
        }
    }
}

impl Model for Hand {
    fn name(&self) -> &'static str {
        "Hand"
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["x"]
    }
    fn input_names(&self) -> &'static [&'static str] {
        &["u"]
    }
    fn param_names(&self) -> &'static [&'static str] {
        &["a"]
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        &["lin"]
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        &INPUT
    }
    fn default_param_box(&self) -> &'static [Interval] {
        &THETA
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        &RATE
    }
    fn default_region(&self) -> Option<&'static [Interval]> {
        (self.0 != Bug::NoRegion).then_some(&REGION[..])
    }
    fn f(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
    }
    fn g(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = 1.0;
    }
    fn barrier(&self, _i: usize, x: &[f64], theta: &[f64]) -> f64 {
        self.h(theta[0], x[0])
    }
    fn barrier_point(
        &self,
        _i: usize,
        x: &[f64],
        theta: &[f64],
        theta_dot: &[f64],
        lg_h: &mut [f64],
        dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        let h = self.h(theta[0], x[0]);
        lg_h[0] = theta[0];
        dh_dtheta[0] = self.dh(x[0]);
        let rate_term = dh_dtheta[0] * theta_dot[0];
        BarrierPoint {
            h,
            alpha_h: h,
            lf_h: 0.0,
            lf_h_alpha: h,
            rate_term,
            q: h + rate_term,
        }
    }
    fn barrier_method(&self, _i: usize) -> BarrierMethod {
        BarrierMethod::MixedMonotone
    }
    fn barrier_affine(
        &self,
        _i: usize,
        _x: &[f64],
        _phi: &mut [f64],
        _rho: &mut [f64],
        _psi: &mut [f64],
        _tau: &mut [f64],
    ) -> Option<f64> {
        None
    }
    fn lyapunov_affine(
        &self,
        _x: &[f64],
        _phi: &mut [f64],
        _rho: &mut [f64],
        _tau: &mut [f64],
    ) -> Option<f64> {
        None
    }
    fn barrier_bounding(&self, _i: usize) -> Bounding {
        Bounding::default()
    }
    fn barrier_enclosure(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
        dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        let xi = Interval::point(x[0]);
        // h, α(h) and L_f h + α(h) are natural enclosures whatever the bounding (as in generated code).
        let h0 = self.h_box(boxes.theta[0], x[0], true);
        let mut h = h0;
        if self.0 == Bug::Narrow {
            h.hi = h.hi.next_down();
        }
        let dh = if self.0 == Bug::WrongDerivative {
            Interval::point(1.01) * xi
        } else {
            xi
        };
        dh_dtheta[0] = dh;
        let rate_term = dh * boxes.theta_dot[0];
        let q = self.barrier_row(i, x, boxes, bounding, lg_h);
        BarrierEnclosure {
            h,
            alpha_h: h0,
            lf_h: Interval::ZERO,
            lf_h_alpha: h0,
            rate_term,
            q,
        }
    }
    fn barrier_row(
        &self,
        _i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        let xi = Interval::point(x[0]);
        lg_h[0] = boxes.theta[0];
        if self.0 == Bug::Inverted && !bounding.joint {
            lg_h[0] = Interval::new(boxes.theta[0].hi, boxes.theta[0].lo);
        }
        let dh = if self.0 == Bug::WrongDerivative {
            Interval::point(1.01) * xi
        } else {
            xi
        };
        let natural = bounding.form == rcbf::BoundForm::Natural;
        self.h_box(boxes.theta[0], x[0], natural) + dh * boxes.theta_dot[0]
    }
    fn lyapunov(&self, _x: &[f64], _theta: &[f64]) -> Option<f64> {
        None
    }
    fn lyapunov_point(
        &self,
        _x: &[f64],
        _theta: &[f64],
        _lg_v: &mut [f64],
    ) -> Option<LyapunovPoint> {
        None
    }
    fn lyapunov_enclosure(
        &self,
        _x: &[f64],
        _theta: &[Interval],
        _lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        None
    }
}

fn run(bug: Bug) -> Report {
    check(&Hand(bug), &Config::default().samples(2_000).seed(3))
}

/// The panic message of `assert_ok`.
fn panic_message(report: &Report) -> String {
    let err = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| report.assert_ok()))
        .expect_err("assert_ok must panic");
    err.downcast_ref::<String>().cloned().unwrap_or_default()
}

#[test]
fn the_correct_model_passes() {
    let report = run(Bug::None);
    println!("{report}");
    report.assert_ok();
    let d = report
        .line("lin: dh/da", Check::Derivative)
        .expect("checked");
    assert_eq!(d.points, 2_000);
    assert_eq!(d.skipped_total(), 0);
}

#[test]
fn one_ulp_too_narrow_fails_at_the_vertex() {
    let report = run(Bug::Narrow);
    assert!(!report.passed());
    let f = &report.failures()[0];
    assert_eq!(f.quantity, "lin: h");
    assert_eq!(f.check, Check::Soundness);
    // At the vertex a = 2 of the declared box, where h = 2x is exact and above the narrowed end.
    assert_eq!(f.theta, vec![2.0]);
    let e = f.enclosure.expect("an enclosure");
    assert_eq!(f.value, 2.0 * f.state[0]);
    assert_eq!(e.hi, f.value.next_down());
    let msg = panic_message(&report);
    assert!(msg.contains("lin: h"), "{msg}");
    assert!(msg.contains(&format!("x = {:?}", f.state)), "{msg}");
    assert!(msg.contains("θ = [2.0]"), "{msg}");
    // Nothing else fails.
    assert!(report.failures().iter().all(|f| f.quantity == "lin: h"));
}

#[test]
fn a_wrong_derivative_fails() {
    let report = run(Bug::WrongDerivative);
    assert!(!report.passed());
    let failing: Vec<_> = report.lines().iter().filter(|l| l.failures > 0).collect();
    assert_eq!(failing.len(), 1, "{report}");
    assert_eq!(failing[0].quantity, "lin: dh/da");
    assert_eq!(failing[0].check, Check::Derivative);
    let f = &report.failures()[0];
    let fd = f.expected.expect("the finite difference");
    assert!((fd - f.state[0]).abs() < 1e-6 && (f.value - 1.01 * f.state[0]).abs() < 1e-12);
    let msg = panic_message(&report);
    assert!(msg.contains("lin: dh/da (derivative)"), "{msg}");
    assert!(
        msg.contains(&format!("x = {:?}, θ = {:?}", f.state, f.theta)),
        "{msg}"
    );
}

#[test]
fn an_inverted_interval_fails() {
    let report = run(Bug::Inverted);
    assert!(!report.passed());
    let f = &report.failures()[0];
    assert_eq!(f.quantity, "lin: L_g h[u]");
    assert!(f.detail.contains("inverted"), "{f}");
    assert!(f.form.as_deref().unwrap_or("").contains("separate"), "{f}");
    let e = f.enclosure.expect("an enclosure");
    assert!(e.lo > e.hi);
    let msg = panic_message(&report);
    assert!(
        msg.contains("lin: L_g h[u]") && msg.contains("inverted"),
        "{msg}"
    );
    assert!(msg.contains(&format!("x = {:?}", f.state)), "{msg}");
    assert!(report
        .failures()
        .iter()
        .all(|f| f.quantity == "lin: L_g h[u]"));
}

#[test]
fn no_state_box_is_a_setup_error() {
    let r = check(&Hand(Bug::NoRegion), &Config::default());
    assert_eq!(r.setup_error(), Some(&CheckError::NoStateBox));
    assert!(!r.passed());
    assert!(r.to_string().contains("no state box"), "{r}");
    let r = check(
        &Hand(Bug::NoRegion),
        &Config::default().states(&[(0.0, 1.0), (0.0, 1.0)]),
    );
    assert_eq!(
        r.setup_error(),
        Some(&CheckError::Length {
            what: "state",
            expected: 1,
            got: 2
        })
    );
    let r = check(
        &Hand(Bug::NoRegion),
        &Config::default().states(&[(0.5, 1.0)]).samples(500),
    );
    r.assert_ok();
}

#[test]
fn a_miss_by_the_point_values_rounding_only_passes_and_is_counted() {
    let report = run(Bug::PointRounding);
    println!("{report}");
    report.assert_ok();
    let q = report.line("lin: q", Check::Soundness).expect("checked");
    assert!(
        q.rounding > 0,
        "the tight forms must miss the f64 value at some vertex: {q}"
    );
    assert!(
        q.to_string().contains("by the point's rounding only"),
        "{q}"
    );
    // The natural outputs follow the point function's chain: they contain every f64 value.
    let h = report.line("lin: h", Check::Soundness).expect("checked");
    assert_eq!(h.rounding, 0, "{h}");
}
