//! Regression tests of the soundness issue's three barriers with poles (quick check by the lead).

use rcbf::{BoundForm, FilterError, Interval, SafetyFilter};

rcbf::rcbf_model! {
    pub model PoleAtan {
        state x;
        input u in [-10, 10];
        param a in [-1, 1];
        f = [atan(1/(a - 0.3)) - 3*a];
        g = [[1]];
        barrier b = x, alpha(h) = h;
        bound q1 = 1/a + a;
        bound q2 = tan(a) + a^2;
        bound q3 = atan(tan(a)) + a^2;
    }
}
rcbf::rcbf_model! {
    pub model PoleRecip {
        state x;
        input u in [-10, 10];
        param a in [-1, 1];
        f = [-1/a + a^3];
        g = [[1]];
        barrier b = x, alpha(h) = h;
    }
}
rcbf::rcbf_model! {
    pub model PoleTan {
        state x;
        input u in [-10, 10];
        param a in [1, 2];
        f = [tan(a) + a^2];
        g = [[1]];
        barrier b = x, alpha(h) = h;
    }
}

/// The true worst case of ḣ + α(h) = f(x, a) + u + x over a dense grid of a in [lo, hi].
fn worst(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let n = 400_000;
    (0..=n)
        .map(|k| f(lo + (hi - lo) * k as f64 / n as f64))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_jump_under_atan_is_never_bounded_by_a_jacobian_form() {
    // Before the continuity analysis: Solved, u = 0, margin +0.0601, true worst -0.3708.
    let mut f = SafetyFilter::new(PoleAtan::default()).unwrap();
    let mut u = [0.0];
    f.filter(&[2.1], &[0.0], &mut u).unwrap();
    let w = worst(
        |a| (1.0 / (a - 0.3)).atan() - 3.0 * a + u[0] + 2.1,
        -1.0,
        1.0,
    );
    assert!(w >= 0.0, "u = {u:?}, true worst {w}");
    assert!(f.margin(0, &u).unwrap() <= w);
}

#[test]
fn a_pole_of_the_row_is_an_unbounded_enclosure_naming_the_parameter() {
    // Before: Solved with margin +1.0 (true worst -999 at a = 1e-3) and +3.557 (true worst -4906).
    let mut u = [0.0];
    let mut f = SafetyFilter::new(PoleRecip::default()).unwrap();
    match f.filter(&[1.0], &[0.0], &mut u) {
        Err(FilterError::UnboundedEnclosure { responsible, .. }) => {
            assert_eq!(responsible, vec!["`a` in [-1, 1]".to_string()]);
        }
        other => panic!("{other:?}"),
    }
    let mut f = SafetyFilter::new(PoleTan::default()).unwrap();
    match f.filter(&[1.0], &[0.0], &mut u) {
        Err(FilterError::UnboundedEnclosure { responsible, .. }) => {
            assert_eq!(responsible, vec!["`a` in [1, 2]".to_string()]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bound_items_across_a_pole_are_never_inverted_and_contain_the_values() {
    let z = PoleAtan::default();
    type Pt = fn(&PoleAtan, &[f64], &[f64]) -> f64;
    type En =
        fn(&PoleAtan, &[f64], &[Interval], BoundForm) -> Result<Interval, rcbf::EnclosureError>;
    let cases: [(&str, Pt, En, Interval); 3] = [
        (
            "1/a + a",
            PoleAtan::q1,
            PoleAtan::q1_enclosure,
            Interval::new(-1.0, 1.0),
        ),
        (
            "tan(a) + a^2",
            PoleAtan::q2,
            PoleAtan::q2_enclosure,
            Interval::new(1.0, 2.0),
        ),
        (
            "atan(tan(a)) + a^2",
            PoleAtan::q3,
            PoleAtan::q3_enclosure,
            Interval::new(1.0, 2.0),
        ),
    ];
    for (name, pt, en, bx) in cases {
        for form in BoundForm::ALL {
            let e = en(&z, &[0.0], &[bx], form).unwrap();
            assert!(e.lo <= e.hi, "{name} {form:?}: inverted {e:?}");
            for k in 0..=10_000 {
                let a = bx.lo + (bx.hi - bx.lo) * k as f64 / 10_000.0;
                let v = pt(&z, &[0.0], &[a]);
                assert!(
                    !v.is_finite() || (e.lo <= v && v <= e.hi),
                    "{name} {form:?}: {e:?} misses {v} at a = {a}"
                );
            }
            let v = pt(&z, &[0.0], &[1.6]);
            if bx.contains(1.6) {
                assert!(
                    e.lo <= v && v <= e.hi,
                    "{name} {form:?}: {e:?} misses {v} at 1.6"
                );
            }
        }
    }
}
