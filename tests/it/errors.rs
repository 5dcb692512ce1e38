//! Every run-time error of the filter and the controller is typed and names its cause: unbounded enclosures with
//! the parameter responsible, NaN and infinite data, bad boxes, polytopes, weights, indices and dimensions.

use rcbf::{
    Cost, DimensionError, FilterError, Interval, Model, Polytope, PolytopeError, RobustController,
    SafetyFilter, SimConfig, SimError,
};
use rcbf_models::AccKnownMass;

rcbf::rcbf_model! {
    /// 1/m over a box of m that contains 0: L_g h is unbounded; q stays finite.
    pub model DivByParam {
        state x;
        input u in [-1.0, 1.0];
        param m in [-1.0, 2.0];
        param c in [0.5, 1.0];
        f = [-c*x];
        g = [[1/m]];
        barrier b = 1 - x, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    /// ln(c - 1) is undefined for c ∈ [0.5, 1): q's enclosure is NaN, and collapsing c to 0.75 does not help.
    pub model LogOfParam {
        state x;
        input u in [-1.0, 1.0];
        param c in [0.5, 1.0];
        f = [-x + ln(c - 1)];
        g = [[1]];
        barrier b = 1 - x, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    /// sqrt(x) with a state below 0: undefined at this state whatever the parameters.
    pub model SqrtOfState {
        state x;
        input u in [-1.0, 1.0];
        param c in [0.5, 1.0];
        f = [-c*sqrt(x)];
        g = [[1]];
        barrier b = 1 - x, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    /// A Lyapunov function whose L_g V divides by a parameter interval containing 0.
    pub model ClfDiv {
        state x;
        input u in [-1.0, 1.0];
        param m in [-1.0, 2.0];
        f = [-x];
        g = [[1/m]];
        barrier b = 2 - x, alpha(h) = h, bound = natural;
        lyapunov v = x^2, alpha(V) = V;
    }
}

#[test]
fn unbounded_enclosure_names_the_quantity_and_the_parameter() {
    let mut f = SafetyFilter::new(DivByParam::default()).unwrap();
    let mut u = [0.0];
    let e = f.filter(&[0.5], &[0.0], &mut u).unwrap_err();
    match &e {
        FilterError::UnboundedEnclosure {
            barrier,
            quantity,
            responsible,
            ..
        } => {
            assert_eq!(*barrier, "b");
            assert_eq!(quantity, "L_g h[u]");
            assert_eq!(responsible, &vec!["`m` in [-1, 2]".to_string()]);
        }
        other => panic!("{other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("L_g h[u]") && msg.contains("`m` in [-1, 2]") && msg.contains("contains 0"),
        "{msg}"
    );
    // With m away from 0 the same filter works.
    f.set_param_box(&[Interval::new(0.5, 2.0), Interval::new(0.5, 1.0)])
        .unwrap();
    f.filter(&[0.5], &[0.0], &mut u).unwrap();
    // The controller's CLF row is checked the same way.
    let mut c = RobustController::new(ClfDiv::default()).unwrap();
    match c.control(&[0.5], &[0.0], &mut u) {
        Err(FilterError::UnboundedEnclosure {
            barrier,
            responsible,
            ..
        }) => {
            // The barrier row comes first and has the same L_g h.
            assert_eq!(barrier, "b");
            assert_eq!(responsible, vec!["`m` in [-1, 2]".to_string()]);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn undefined_enclosures_say_whether_a_parameter_is_to_blame() {
    let mut u = [0.0];
    let mut f = SafetyFilter::new(LogOfParam::default()).unwrap();
    match f.filter(&[0.0], &[0.0], &mut u).unwrap_err() {
        FilterError::UnboundedEnclosure {
            quantity,
            responsible,
            at_midpoint_finite,
            ..
        } => {
            assert_eq!(quantity, "L_f h + alpha(h) + dh/dtheta * rate");
            assert!(responsible.is_empty());
            assert!(!at_midpoint_finite);
        }
        other => panic!("{other:?}"),
    }
    let mut s = SafetyFilter::new(SqrtOfState::default()).unwrap();
    let e = s.filter(&[-1.0], &[0.0], &mut u).unwrap_err();
    assert!(e.to_string().contains("undefined at this state"), "{e}");
    // At a state in the domain it works.
    s.filter(&[0.25], &[0.0], &mut u).unwrap();
}

#[test]
fn bad_numbers_are_typed_errors() {
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    let mut u = [0.0];
    for x in [
        [f64::NAN, 10.0],
        [10.0, f64::INFINITY],
        [f64::NEG_INFINITY, 0.0],
    ] {
        assert!(matches!(
            f.filter(&x, &[0.0], &mut u),
            Err(FilterError::NonFinite { .. })
        ));
    }
    assert!(matches!(
        f.filter(&[10.0, 50.0], &[f64::NAN], &mut u),
        Err(FilterError::NonFinite { .. })
    ));
    assert!(matches!(
        f.filter(&[10.0, 50.0], &[0.0, 1.0], &mut u),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        f.filter(&[10.0, 50.0], &[0.0], &mut []),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    // Inverted, NaN, unbounded and mis-sized boxes.
    let good = AccKnownMass::default().default_param_box().to_vec();
    let mut inverted = good.clone();
    inverted[1] = Interval::new(6.0, 4.0);
    let mut nan = good.clone();
    nan[0] = Interval::new(f64::NAN, 1.0);
    let mut unbounded = good.clone();
    unbounded[3] = Interval::new(10.0, f64::INFINITY);
    for b in [&inverted, &nan, &unbounded, &good[..3].to_vec()] {
        assert!(
            matches!(f.set_param_box(b), Err(FilterError::InvalidBox { .. })),
            "{b:?}"
        );
        assert!(matches!(
            f.set_rate_box(b),
            Err(FilterError::InvalidBox { .. })
        ));
    }
    assert!(matches!(
        f.set_input_box(&[Interval::new(-1.0, f64::INFINITY)]),
        Err(FilterError::InvalidBox { .. })
    ));
    // A failed setter leaves the filter as it was.
    f.filter(&[10.0, 50.0], &[0.0], &mut u).unwrap();
    // Empty and unbounded polytopes are rejected where they are built, and a wrong dimension by the filter.
    assert!(matches!(
        Polytope::new(1, vec![1.0, -1.0], vec![0.0, -1.0]),
        Err(PolytopeError::Empty)
    ));
    assert!(matches!(
        Polytope::new(2, vec![1.0, 0.0], vec![1.0]),
        Err(PolytopeError::Unbounded { .. })
    ));
    let square = Polytope::from_box(&[Interval::new(0.0, 1.0); 2]).unwrap();
    assert!(matches!(
        f.set_param_polytope(square.clone()),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        f.set_input_polytope(square),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    // Indices and dimensions through the dynamic API.
    assert!(matches!(
        f.margin(3, &[0.0]),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        f.margin(0, &[0.0, 0.0]),
        Err(FilterError::Dimension(DimensionError { .. }))
    ));
    assert!(matches!(
        f.margin(0, &[f64::NAN]),
        Err(FilterError::NonFinite { .. })
    ));
    assert!(f.set_bounding(7, rcbf::Bounding::default()).is_err());
    // Weights and costs.
    let mut c = RobustController::new(AccKnownMass::default()).unwrap();
    for p in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(c.set_clf_weight(p).is_err(), "{p}");
    }
    assert!(matches!(
        c.set_cost(Cost::Constant(vec![f64::NAN])),
        Err(FilterError::NonFinite { .. })
    ));
    // Non-positive step sizes of the simulator.
    let acc = AccKnownMass::default();
    for (period, substeps, duration) in [
        (0.0, 1, 1.0),
        (-0.01, 1, 1.0),
        (0.01, 0, 1.0),
        (0.01, 1, f64::NAN),
    ] {
        let cfg = SimConfig {
            control_period: period,
            substeps,
            duration,
        };
        let r = rcbf::simulate(
            &acc,
            &[10.0, 50.0],
            |_t, th: &mut [f64]| th.copy_from_slice(&[0.1, 5.0, 0.25, 13.0]),
            |_t, _x: &[f64], u: &mut [f64]| {
                u[0] = 0.0;
                Ok::<(), String>(())
            },
            &[0.0],
            &cfg,
        );
        assert!(matches!(r, Err(SimError::InvalidConfig { .. })), "{cfg:?}");
    }
}

rcbf::rcbf_model! {
    /// 24 inputs: one more variable (with δ) than the dense solver takes, so the max-margin fallback, which
    /// needs it, can never run. h = x − 10 at x = 0 needs c + Σu ≥ 10 for c ≥ 0.5, and Σu ≤ 2.4: infeasible.
    pub model WideInput {
        state x;
        input u1 in [-0.1, 0.1];
        input u2 in [-0.1, 0.1];
        input u3 in [-0.1, 0.1];
        input u4 in [-0.1, 0.1];
        input u5 in [-0.1, 0.1];
        input u6 in [-0.1, 0.1];
        input u7 in [-0.1, 0.1];
        input u8 in [-0.1, 0.1];
        input u9 in [-0.1, 0.1];
        input u10 in [-0.1, 0.1];
        input u11 in [-0.1, 0.1];
        input u12 in [-0.1, 0.1];
        input u13 in [-0.1, 0.1];
        input u14 in [-0.1, 0.1];
        input u15 in [-0.1, 0.1];
        input u16 in [-0.1, 0.1];
        input u17 in [-0.1, 0.1];
        input u18 in [-0.1, 0.1];
        input u19 in [-0.1, 0.1];
        input u20 in [-0.1, 0.1];
        input u21 in [-0.1, 0.1];
        input u22 in [-0.1, 0.1];
        input u23 in [-0.1, 0.1];
        input u24 in [-0.1, 0.1];
        param c in [0.5, 1.0];
        f = [c];
        g = [[1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]];
        barrier b = x - 10, alpha(h) = h;
    }
}

#[test]
fn a_fallback_that_cannot_run_is_refused_when_the_filter_is_built() {
    use rcbf::Fallback;
    match SafetyFilter::new(WideInput::default()) {
        Err(e @ FilterError::FallbackUnavailable { .. }) => {
            assert!(e.to_string().contains("Fallback::Fail"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        RobustController::new(WideInput::default()),
        Err(FilterError::FallbackUnavailable { .. })
    ));
    let mut f = SafetyFilter::with_fallback(WideInput::default(), Fallback::Fail).unwrap();
    // Switching back is refused and leaves the fallback as it was.
    assert!(matches!(
        f.set_fallback(Fallback::MaxMargin),
        Err(FilterError::FallbackUnavailable { .. })
    ));
    assert_eq!(f.controller().fallback(), Fallback::Fail);
    let mut u = [0.0; 24];
    match f.filter(&[0.0], &[0.0; 24], &mut u) {
        Err(FilterError::Infeasible { conflict }) => {
            assert!(!conflict.is_empty());
            assert!(conflict.iter().any(|c| c.contains("`b`")), "{conflict:?}");
        }
        other => panic!("{other:?}"),
    }
    // A feasible state is solved as usual.
    f.filter(&[20.0], &[0.0; 24], &mut u).unwrap();
}

/// `source()` leads from an error to its cause: here from the filter's error, through the polytope's, to the
/// dimension error at the bottom, each message ending with its cause's.
#[test]
fn errors_chain_to_their_cause() {
    use std::error::Error;
    fn set_theta(
        f: &mut SafetyFilter<AccKnownMass>,
        a: Vec<f64>,
        b: Vec<f64>,
    ) -> Result<(), FilterError> {
        let set = Polytope::new(4, a, b)?;
        f.set_param_polytope(set)
    }
    let mut f = SafetyFilter::new(AccKnownMass::default()).unwrap();
    // Three rows of A for four entries of b.
    let e = set_theta(&mut f, vec![1.0; 12], vec![1.0; 4]).unwrap_err();
    let chain: Vec<String> = std::iter::successors(Some(&e as &dyn Error), |e| (*e).source())
        .map(|e| e.to_string())
        .collect();
    assert_eq!(chain.len(), 3, "{chain:?}");
    assert!(chain[0].starts_with("invalid parameter set: "), "{chain:?}");
    assert!(
        chain[0].ends_with(&chain[1]) && chain[1].ends_with(&chain[2]),
        "{chain:?}"
    );
    let polytope = e.source().unwrap().downcast_ref::<PolytopeError>().unwrap();
    assert!(matches!(polytope, PolytopeError::Dimension(_)));
    let dim = polytope.source().unwrap().downcast_ref::<DimensionError>();
    assert_eq!(
        dim,
        Some(&DimensionError {
            what: "a (rows * dim)",
            expected: 16,
            found: 12
        })
    );
    assert!(dim.unwrap().source().is_none());
    // An empty box written as rows (z0 <= 1 and z0 >= 2): the polytope's error has no cause of its own.
    let mut a = vec![0.0; 32];
    for j in 0..4 {
        a[j * 4 + j] = 1.0;
        a[(4 + j) * 4 + j] = -1.0;
    }
    let mut b = vec![1.0; 8];
    b[4] = -2.0;
    let e = set_theta(&mut f, a, b).unwrap_err();
    let cause = e.source().unwrap();
    assert_eq!(
        cause.downcast_ref::<PolytopeError>(),
        Some(&PolytopeError::Empty)
    );
    assert!(cause.source().is_none());
    // The filter is unchanged by the failed calls.
    f.filter(&[10.0, 50.0], &[0.0], &mut [0.0]).unwrap();
}
