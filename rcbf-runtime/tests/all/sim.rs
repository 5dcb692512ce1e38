//! Tests of the closed-loop simulator with hand-written models.

use rcbf_runtime::{
    simulate, BarrierEnclosure, BarrierPoint, DimensionError, Interval, LyapunovEnclosure,
    LyapunovPoint, Model, SimConfig, SimError, StepStatus,
};

/// ẋ = θ0 − a x + b u with barrier h = 1 − x (a, b fixed per instance).
struct Scalar {
    a: f64,
    b: f64,
}

const BOX: [Interval; 1] = [Interval::new(-1.0, 1.0)];

impl Model for Scalar {
    fn name(&self) -> &'static str {
        "scalar"
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["x"]
    }
    fn input_names(&self) -> &'static [&'static str] {
        &["u"]
    }
    fn param_names(&self) -> &'static [&'static str] {
        &["theta0"]
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        &["upper"]
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        &BOX
    }
    fn default_param_box(&self) -> &'static [Interval] {
        &BOX
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        &BOX
    }
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        out[0] = theta[0] - self.a * x[0];
    }
    fn g(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = self.b;
    }
    fn barrier(&self, _i: usize, x: &[f64], _theta: &[f64]) -> f64 {
        1.0 - x[0]
    }
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        _theta_dot: &[f64],
        lg_h: &mut [f64],
        _dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        lg_h[0] = -self.b;
        BarrierPoint {
            h: self.barrier(i, x, theta),
            ..Default::default()
        }
    }
    fn barrier_method(&self, _i: usize) -> rcbf_runtime::BarrierMethod {
        rcbf_runtime::BarrierMethod::MixedMonotone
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
    fn barrier_bounding(&self, _i: usize) -> rcbf_runtime::Bounding {
        rcbf_runtime::Bounding::default()
    }
    fn barrier_enclosure(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
        _dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        let z = Interval::point(0.0);
        BarrierEnclosure {
            h: z,
            alpha_h: z,
            lf_h: z,
            lf_h_alpha: z,
            rate_term: z,
            q: z,
        }
    }
    fn barrier_row(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
    ) -> Interval {
        Interval::point(0.0)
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

/// A harmonic oscillator (x1' = x2, x2' = −x1 + u) with barrier h = 1 − x1: tests n = 2 and row-major g.
struct Oscillator;

impl Model for Oscillator {
    fn name(&self) -> &'static str {
        "osc"
    }
    fn state_names(&self) -> &'static [&'static str] {
        &["p", "v"]
    }
    fn input_names(&self) -> &'static [&'static str] {
        &["force"]
    }
    fn param_names(&self) -> &'static [&'static str] {
        &[]
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        &["wall", "floor"]
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        &BOX
    }
    fn default_param_box(&self) -> &'static [Interval] {
        &[]
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        &[]
    }
    fn f(&self, x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = x[1];
        out[1] = -x[0];
    }
    fn g(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
        out[0] = 0.0;
        out[1] = 1.0;
    }
    fn barrier(&self, i: usize, x: &[f64], _theta: &[f64]) -> f64 {
        if i == 0 {
            1.0 - x[0]
        } else {
            x[0] + 1.0
        }
    }
    fn barrier_point(
        &self,
        i: usize,
        x: &[f64],
        theta: &[f64],
        _theta_dot: &[f64],
        _lg_h: &mut [f64],
        _dh_dtheta: &mut [f64],
    ) -> BarrierPoint {
        BarrierPoint {
            h: self.barrier(i, x, theta),
            ..Default::default()
        }
    }
    fn barrier_method(&self, _i: usize) -> rcbf_runtime::BarrierMethod {
        rcbf_runtime::BarrierMethod::MixedMonotone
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
    fn barrier_bounding(&self, _i: usize) -> rcbf_runtime::Bounding {
        rcbf_runtime::Bounding::default()
    }
    fn barrier_enclosure(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
        _dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        let z = Interval::point(0.0);
        BarrierEnclosure {
            h: z,
            alpha_h: z,
            lf_h: z,
            lf_h_alpha: z,
            rate_term: z,
            q: z,
        }
    }
    fn barrier_row(
        &self,
        _i: usize,
        _x: &[f64],
        _boxes: rcbf_runtime::ParamBoxes<'_>,
        _bounding: rcbf_runtime::Bounding,
        _lg_h: &mut [Interval],
    ) -> Interval {
        Interval::point(0.0)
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

fn cfg(control_period: f64, substeps: usize, duration: f64) -> SimConfig {
    SimConfig {
        control_period,
        substeps,
        duration,
    }
}

fn constant(u: f64) -> impl FnMut(f64, &[f64], &mut [f64]) -> Result<(), String> {
    move |_t, _x, out| {
        out[0] = u;
        Ok(())
    }
}

#[test]
fn rk4_matches_exact_linear_solution() {
    // ẋ = −a x + u with u held constant per period: x(t_k+T) = e^{−aT} x + (1 − e^{−aT}) u / a.
    let (a, x0) = (0.7, 0.3);
    let model = Scalar { a, b: 1.0 };
    let period = 0.1;
    let traj = simulate(
        &model,
        &[x0],
        |_t, th| th[0] = 0.0,
        |t: f64, _x: &[f64], u: &mut [f64]| -> Result<(), String> {
            u[0] = (3.0 * t).cos();
            Ok(())
        },
        &[0.0],
        &cfg(period, 20, 2.0),
    )
    .unwrap();
    assert_eq!(traj.records.len(), 20);
    let mut x = x0;
    for (k, r) in traj.records.iter().enumerate() {
        assert_eq!(r.t, k as f64 * period);
        assert!((r.x[0] - x).abs() < 1e-10, "k={k}: {} vs {x}", r.x[0]);
        let u = (3.0 * r.t).cos();
        assert_eq!(r.u, vec![u]);
        assert_eq!(r.status, StepStatus::Ok);
        let e = (-a * period).exp();
        x = e * x + (1.0 - e) * u / a;
    }
    assert_eq!(traj.failures(), 0);
}

#[test]
fn time_varying_parameter_is_evaluated_at_stage_times() {
    // ẋ = sin t with u = 0: x(t) = 1 − cos t. Only one sub-step per period: a θ* held per step would be off
    // by O(T).
    let model = Scalar { a: 0.0, b: 1.0 };
    let period = 0.05;
    let traj = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = t.sin(),
        constant(0.0),
        &[0.0],
        &cfg(period, 1, 5.0),
    )
    .unwrap();
    assert_eq!(traj.records.len(), 100);
    for r in &traj.records {
        assert!(
            (r.x[0] - (1.0 - r.t.cos())).abs() < 1e-8,
            "t={}: {}",
            r.t,
            r.x[0]
        );
        assert_eq!(r.theta, vec![r.t.sin()]);
    }
}

#[test]
fn failing_controller_uses_fallback_and_is_counted() {
    let model = Scalar { a: 0.0, b: 1.0 };
    let traj = simulate(
        &model,
        &[0.0],
        |_t, th| th[0] = 0.0,
        |t: f64, _x: &[f64], u: &mut [f64]| -> Result<(), String> {
            if (t / 0.1).round() as i64 % 3 == 0 {
                Err(format!("qp failed at {t}"))
            } else {
                u[0] = 1.0;
                Ok(())
            }
        },
        &[-2.0],
        &cfg(0.1, 4, 1.0),
    )
    .unwrap();
    assert_eq!(traj.records.len(), 10);
    assert_eq!(traj.failures(), 4); // k = 0, 3, 6, 9
    for (k, r) in traj.records.iter().enumerate() {
        if k % 3 == 0 {
            assert_eq!(r.u, vec![-2.0]);
            assert!(matches!(&r.status, StepStatus::Failed(m) if m.starts_with("qp failed")));
        } else {
            assert_eq!(r.u, vec![1.0]);
            assert_eq!(r.status, StepStatus::Ok);
        }
    }
    // x(1) = 0.1 * (6 * 1 + 4 * (−2)) = −0.2; the last record is at t = 0.9, before the last interval.
    let last = traj.records.last().unwrap();
    assert!(
        (last.x[0] - 0.1 * (6.0 - 6.0)).abs() < 1e-12,
        "{}",
        last.x[0]
    );
    // A controller that writes a non-finite input is a failure too.
    let traj = simulate(
        &model,
        &[0.0],
        |_t, th| th[0] = 0.0,
        constant(f64::NAN),
        &[0.5],
        &cfg(0.1, 1, 0.25),
    )
    .unwrap();
    assert_eq!(traj.failures(), 3);
    assert_eq!(traj.records[1].u, vec![0.5]);
}

#[test]
fn min_h_catches_dips_between_control_instants() {
    // Oscillator from x = (0, 1): p(t) = sin t reaches 1 (h_wall = 0) at t = π/2, between the control
    // instants 0 and 2 (period 2, 16 sub-steps).
    let traj = simulate(
        &Oscillator,
        &[0.0, 1.0],
        |_t, _th| {},
        constant(0.0),
        &[0.0],
        &cfg(2.0, 16, 3.0),
    )
    .unwrap();
    assert_eq!(traj.records.len(), 2);
    let rec_min = traj
        .records
        .iter()
        .map(|r| r.h[0])
        .fold(f64::INFINITY, f64::min);
    assert!(rec_min > 0.09, "{rec_min}"); // h at t = 0 and t = 2: 1 and 1 − sin 2 ≈ 0.09
                                          // The sub-step point closest to π/2 is t = 1.625: h = 1 − sin 1.625 ≈ 0.00147.
    assert!(
        (traj.min_h(0) - (1.0 - 1.625f64.sin())).abs() < 1e-5,
        "{}",
        traj.min_h(0)
    );
    // The floor barrier x1 + 1 is lowest at the last sub-step t = 4 (p = sin 4 ≈ −0.757).
    assert!(
        (traj.min_h(1) - (1.0 + 4f64.sin())).abs() < 1e-4,
        "{}",
        traj.min_h(1)
    );
    assert_eq!(traj.min_h, vec![traj.min_h(0), traj.min_h(1)]);
}

#[test]
fn csv_header_and_rows() {
    let model = Scalar { a: 0.0, b: 1.0 };
    let traj = simulate(
        &model,
        &[0.25],
        |t, th| th[0] = t,
        |t: f64, _x: &[f64], u: &mut [f64]| -> Result<(), String> {
            if t > 0.0 {
                Err("say \"no\", twice".to_string())
            } else {
                u[0] = 1e-7;
                Ok(())
            }
        },
        &[-1.0],
        &cfg(0.5, 2, 1.0),
    )
    .unwrap();
    let mut out = Vec::new();
    traj.write_csv(&mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[0], "t,x,u,theta0,h_upper,status");
    assert_eq!(lines[1], "0,0.25,1e-7,0,0.75,\"ok\"");
    let fields: Vec<&str> = lines[2].splitn(5, ',').collect();
    assert_eq!(fields[0], "0.5");
    assert_eq!(fields[2], "-1");
    assert_eq!(fields[3], "0.5");
    assert_eq!(fields[4].rsplit_once(",\"failed").map(|_| ()), Some(()));
    assert!(
        lines[2].ends_with(",\"failed: say \"\"no\"\", twice\""),
        "{}",
        lines[2]
    );
    // Numbers parse back exactly.
    let x: f64 = fields[1].parse().unwrap();
    assert_eq!(x, traj.records[1].x[0]);
    // save_csv writes the same text.
    let path = std::env::temp_dir().join(format!("rcbf-sim-test-{}.csv", std::process::id()));
    traj.save_csv(&path).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn control_instants_use_multiplication() {
    // 0.1 * k < 0.3 holds for k = 0, 1, 2 (0.1 * 3 = 0.30000000000000004 >= 0.3).
    let model = Scalar { a: 0.0, b: 1.0 };
    let traj = simulate(
        &model,
        &[0.0],
        |_t, th| th[0] = 0.0,
        constant(0.0),
        &[0.0],
        &cfg(0.1, 1, 0.3),
    )
    .unwrap();
    let ts: Vec<f64> = traj.records.iter().map(|r| r.t).collect();
    assert_eq!(ts, vec![0.0, 0.1, 0.2]);
    let traj = simulate(
        &model,
        &[0.0],
        |_t, th| th[0] = 0.0,
        constant(0.0),
        &[0.0],
        &cfg(0.1, 1, 0.31),
    )
    .unwrap();
    assert_eq!(traj.records.len(), 4);
}

#[test]
fn errors() {
    let model = Scalar { a: 0.0, b: 1.0 };
    let th = |_t: f64, th: &mut [f64]| th[0] = 0.0;
    let run =
        |x0: &[f64], fb: &[f64], c: SimConfig| simulate(&model, x0, th, constant(0.0), fb, &c);
    assert!(matches!(
        run(&[0.0, 1.0], &[0.0], cfg(0.1, 1, 1.0)),
        Err(SimError::Dimension(DimensionError {
            what: "x0",
            expected: 1,
            found: 2
        }))
    ));
    assert!(matches!(
        run(&[0.0], &[], cfg(0.1, 1, 1.0)),
        Err(SimError::Dimension(DimensionError {
            what: "fallback",
            expected: 1,
            found: 0
        }))
    ));
    assert!(matches!(
        run(&[f64::NAN], &[0.0], cfg(0.1, 1, 1.0)),
        Err(SimError::NonFinite { ref what, t }) if what == "x0[0]" && t == 0.0
    ));
    for bad in [
        cfg(0.0, 1, 1.0),
        cfg(-0.1, 1, 1.0),
        cfg(f64::NAN, 1, 1.0),
        cfg(0.1, 0, 1.0),
        cfg(0.1, 1, 0.0),
        cfg(0.1, 1, f64::INFINITY),
    ] {
        let e = run(&[0.0], &[0.0], bad).unwrap_err();
        assert!(
            matches!(e, SimError::InvalidConfig { .. }),
            "{bad:?}: {e:?}"
        );
        assert!(
            e.to_string().starts_with("invalid simulation config"),
            "{e}"
        );
    }
    // Blow-up: ẋ = x⁴ from x(0) = 1e100 overflows in the first step (x⁴ = inf), detected at its end t = 1.
    struct Blow;
    impl Model for Blow {
        fn name(&self) -> &'static str {
            "blow"
        }
        fn state_names(&self) -> &'static [&'static str] {
            &["x"]
        }
        fn input_names(&self) -> &'static [&'static str] {
            &["u"]
        }
        fn param_names(&self) -> &'static [&'static str] {
            &[]
        }
        fn barrier_names(&self) -> &'static [&'static str] {
            &[]
        }
        fn has_lyapunov(&self) -> bool {
            false
        }
        fn default_input_box(&self) -> &'static [Interval] {
            &BOX
        }
        fn default_param_box(&self) -> &'static [Interval] {
            &[]
        }
        fn default_rate_box(&self) -> &'static [Interval] {
            &[]
        }
        fn f(&self, x: &[f64], _theta: &[f64], out: &mut [f64]) {
            out[0] = x[0] * x[0] * x[0] * x[0];
        }
        fn g(&self, _x: &[f64], _theta: &[f64], out: &mut [f64]) {
            out[0] = 0.0;
        }
        fn barrier(&self, _i: usize, _x: &[f64], _theta: &[f64]) -> f64 {
            0.0
        }
        fn barrier_point(
            &self,
            _i: usize,
            _x: &[f64],
            _theta: &[f64],
            _theta_dot: &[f64],
            _lg_h: &mut [f64],
            _dh_dtheta: &mut [f64],
        ) -> BarrierPoint {
            BarrierPoint::default()
        }
        fn barrier_method(&self, _i: usize) -> rcbf_runtime::BarrierMethod {
            rcbf_runtime::BarrierMethod::MixedMonotone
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
        fn barrier_bounding(&self, _i: usize) -> rcbf_runtime::Bounding {
            rcbf_runtime::Bounding::default()
        }
        fn barrier_enclosure(
            &self,
            _i: usize,
            _x: &[f64],
            _boxes: rcbf_runtime::ParamBoxes<'_>,
            _bounding: rcbf_runtime::Bounding,
            _lg_h: &mut [Interval],
            _dh_dtheta: &mut [Interval],
        ) -> BarrierEnclosure {
            let z = Interval::point(0.0);
            BarrierEnclosure {
                h: z,
                alpha_h: z,
                lf_h: z,
                lf_h_alpha: z,
                rate_term: z,
                q: z,
            }
        }
        fn barrier_row(
            &self,
            _i: usize,
            _x: &[f64],
            _boxes: rcbf_runtime::ParamBoxes<'_>,
            _bounding: rcbf_runtime::Bounding,
            _lg_h: &mut [Interval],
        ) -> Interval {
            Interval::point(0.0)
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
    let e = simulate(
        &Blow,
        &[1e100],
        |_t, _th| {},
        constant(0.0),
        &[0.0],
        &cfg(1.0, 1, 10.0),
    )
    .unwrap_err();
    match &e {
        SimError::NonFinite { what, t } => {
            assert_eq!(what, "x[0]");
            assert_eq!(*t, 1.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(e.to_string(), "non-finite x[0] at t = 1");
    // A non-finite θ* is reported with its time.
    let e = simulate(
        &model,
        &[0.0],
        |t, th| th[0] = if t > 0.5 { f64::NAN } else { 0.0 },
        constant(0.0),
        &[0.0],
        &cfg(0.5, 2, 2.0),
    )
    .unwrap_err();
    assert!(
        matches!(e, SimError::NonFinite { ref what, t } if what == "theta[0]" && t == 0.625),
        "{e:?}"
    );
}
