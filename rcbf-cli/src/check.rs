//! `rcbf check`: the model read from the file and interpreted, the test kit (`rcbf::testing`) run on it, the
//! report on stdout.
//!
//! The interpreter evaluates every quantity with the same operations as the code `rcbf_model!` generates, to
//! the bit, so the report is the one `rcbf::testing::check` gives on the compiled model for the same box,
//! number of samples and seed.

use crate::args::CheckArgs;
use crate::verify::EXIT_CANNOT_RUN;
use rcbf_interp::InterpretedModel;
use rcbf_testing::{Config, Report};
use std::process::ExitCode;

/// Runs `rcbf check`: exit status 0 when every check passed, 1 when one failed, 3 when it could not run.
pub(crate) fn run(a: &CheckArgs) -> ExitCode {
    match check(a) {
        Ok(report) => {
            let text = report.to_string();
            print!("{text}");
            if !text.ends_with('\n') {
                println!();
            }
            ExitCode::from(exit_status(&report))
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_CANNOT_RUN)
        }
    }
}

/// The status of a check that ran: 0 when every check passed, 1 when one failed. (A generated or interpreted
/// model fails only through a bug of the generator or of the interpreter, so the command's tests reach 1
/// through the unit test below, on a model that is wrong on purpose.)
fn exit_status(report: &Report) -> u8 {
    u8::from(!report.passed())
}

fn check(a: &CheckArgs) -> Result<Report, String> {
    let file = a.file.display();
    let src = std::fs::read_to_string(&a.file).map_err(|e| format!("cannot read {file}: {e}"))?;
    let model =
        InterpretedModel::from_source(&src, &a.model).map_err(|e| format!("{file}: {e}"))?;
    let states: Vec<(f64, f64)> = crate::verify::region(&model, &a.states, "--states")?
        .iter()
        .map(|i| (i.lo, i.hi))
        .collect();
    let mut config = Config::default().states(&states);
    if let Some(n) = a.samples {
        config = config.samples(n);
    }
    if let Some(seed) = a.seed {
        config = config.seed(seed);
    }
    let report = rcbf_testing::check(&model, &config);
    // A check that could not start (for example a box the model cannot be sampled on) is not a failed check.
    if let Some(e) = report.setup_error() {
        return Err(format!("{file}: {e}"));
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rcbf_runtime::{
        BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, Interval, LyapunovEnclosure,
        LyapunovPoint, Model, ParamBoxes,
    };

    const SCALAR: &str = "rcbf::rcbf_model! {
        pub model Scalar {
            state x;
            region x in [-2, 2];
            input u in [-1, 1];
            param a in [0.1, 0.3], rate in [-0.1, 0.1];
            f = [a*x - x^3];
            g = [[1 + 0.5*x^2]];
            barrier wall = 1 - x^2 + a*x, alpha(h) = 2*h;
        }
    }";

    /// The interpreted model with L_f h 10 % too large in `barrier_point`: a wrong derivative, as a generator
    /// bug would make it.
    struct WrongLfh(InterpretedModel);

    impl Model for WrongLfh {
        fn name(&self) -> &'static str {
            self.0.name()
        }
        fn state_names(&self) -> &'static [&'static str] {
            self.0.state_names()
        }
        fn input_names(&self) -> &'static [&'static str] {
            self.0.input_names()
        }
        fn param_names(&self) -> &'static [&'static str] {
            self.0.param_names()
        }
        fn barrier_names(&self) -> &'static [&'static str] {
            self.0.barrier_names()
        }
        fn has_lyapunov(&self) -> bool {
            self.0.has_lyapunov()
        }
        fn default_input_box(&self) -> &'static [Interval] {
            self.0.default_input_box()
        }
        fn default_param_box(&self) -> &'static [Interval] {
            self.0.default_param_box()
        }
        fn default_rate_box(&self) -> &'static [Interval] {
            self.0.default_rate_box()
        }
        fn default_region(&self) -> Option<&'static [Interval]> {
            self.0.default_region()
        }
        fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
            self.0.f(x, theta, out)
        }
        fn g(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
            self.0.g(x, theta, out)
        }
        fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64 {
            self.0.barrier(i, x, theta)
        }
        fn barrier_point(
            &self,
            i: usize,
            x: &[f64],
            theta: &[f64],
            theta_dot: &[f64],
            lg_h: &mut [f64],
            dh_dtheta: &mut [f64],
        ) -> BarrierPoint {
            let p = self
                .0
                .barrier_point(i, x, theta, theta_dot, lg_h, dh_dtheta);
            BarrierPoint {
                lf_h: 1.1 * p.lf_h,
                ..p
            }
        }
        fn barrier_method(&self, i: usize) -> BarrierMethod {
            self.0.barrier_method(i)
        }
        fn barrier_affine(
            &self,
            i: usize,
            x: &[f64],
            phi: &mut [f64],
            rho: &mut [f64],
            psi: &mut [f64],
            tau: &mut [f64],
        ) -> Option<f64> {
            self.0.barrier_affine(i, x, phi, rho, psi, tau)
        }
        fn lyapunov_affine(
            &self,
            x: &[f64],
            phi: &mut [f64],
            rho: &mut [f64],
            tau: &mut [f64],
        ) -> Option<f64> {
            self.0.lyapunov_affine(x, phi, rho, tau)
        }
        fn barrier_bounding(&self, i: usize) -> Bounding {
            self.0.barrier_bounding(i)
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
            self.0
                .barrier_enclosure(i, x, boxes, bounding, lg_h, dh_dtheta)
        }
        fn barrier_row(
            &self,
            i: usize,
            x: &[f64],
            boxes: ParamBoxes<'_>,
            bounding: Bounding,
            lg_h: &mut [Interval],
        ) -> Interval {
            self.0.barrier_row(i, x, boxes, bounding, lg_h)
        }
        fn lyapunov(&self, x: &[f64], theta: &[f64]) -> Option<f64> {
            self.0.lyapunov(x, theta)
        }
        fn lyapunov_point(
            &self,
            x: &[f64],
            theta: &[f64],
            lg_v: &mut [f64],
        ) -> Option<LyapunovPoint> {
            self.0.lyapunov_point(x, theta, lg_v)
        }
        fn lyapunov_enclosure(
            &self,
            x: &[f64],
            theta: &[Interval],
            lg_v: &mut [Interval],
        ) -> Option<LyapunovEnclosure> {
            self.0.lyapunov_enclosure(x, theta, lg_v)
        }
    }

    #[test]
    fn the_status_is_0_when_every_check_passes_and_1_when_one_fails() {
        let model = InterpretedModel::from_source(SCALAR, "Scalar").expect("a valid declaration");
        let config = Config::default().samples(400).seed(3);
        let good = rcbf_testing::check(&model, &config);
        assert!(good.setup_error().is_none(), "{good}");
        assert_eq!(exit_status(&good), 0, "{good}");
        let bad = rcbf_testing::check(&WrongLfh(model), &config);
        assert!(bad.setup_error().is_none(), "{bad}");
        assert_eq!(exit_status(&bad), 1, "{bad}");
        assert!(bad.to_string().contains("L_f h"), "{bad}");
    }
}
