//! `impl Model for InterpretedModel`: each method the generated one's computation (see the crate docs). An
//! index past the declared barriers gives what the generated `match` arm `_` gives.

use crate::barrier::SplitOut;
use crate::program::{IntervalEnv, PointEnv, StateArg};
use crate::{workspace, InterpretedModel};
use rcbf_interval::Interval;
use rcbf_runtime::{
    BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding, LyapunovEnclosure, LyapunovPoint,
    Model, ParamBoxes,
};

impl InterpretedModel {
    fn interval_env<'a>(&'a self, x: StateArg<'a>, theta: &'a [Interval]) -> IntervalEnv<'a> {
        IntervalEnv {
            x,
            theta,
            theta_dot: &[],
            consts: &self.consts,
        }
    }
}

impl Model for InterpretedModel {
    fn name(&self) -> &'static str {
        self.name
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.state_names
    }
    fn input_names(&self) -> &'static [&'static str] {
        self.input_names
    }
    fn param_names(&self) -> &'static [&'static str] {
        self.param_names
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        self.barrier_names
    }
    fn has_lyapunov(&self) -> bool {
        self.lyapunov.is_some()
    }
    fn default_input_box(&self) -> &'static [Interval] {
        self.input_box
    }
    fn default_param_box(&self) -> &'static [Interval] {
        self.param_box
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        self.rate_box
    }

    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        let env = self.point_env(x, theta);
        let n = self.f.n_out();
        workspace::with(|w| self.f.run_point(&env, &mut w.point).write(0, n, out));
    }
    fn g(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        let env = self.point_env(x, theta);
        let n = self.g.n_out();
        workspace::with(|w| self.g.run_point(&env, &mut w.point).write(0, n, out));
    }
    fn cost(&self, x: &[f64], out: &mut [f64]) -> bool {
        let Some(cost) = &self.cost else {
            return false;
        };
        let env = self.point_env(x, &[]);
        let n = cost.n_out();
        workspace::with(|w| cost.run_point(&env, &mut w.point).write(0, n, out));
        true
    }

    fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64 {
        match self.barriers.get(i) {
            Some(b) => b.value(&self.point_env(x, theta)),
            None => f64::NAN,
        }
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
        let Some(b) = self.barriers.get(i) else {
            return BarrierPoint {
                h: f64::NAN,
                alpha_h: f64::NAN,
                lf_h: f64::NAN,
                lf_h_alpha: f64::NAN,
                rate_term: f64::NAN,
                q: f64::NAN,
            };
        };
        let env = PointEnv {
            x,
            theta,
            theta_dot,
            consts: &self.consts,
        };
        b.point(&env, lg_h, dh_dtheta)
    }
    fn barrier_method(&self, i: usize) -> BarrierMethod {
        self.barriers
            .get(i)
            .map(|b| b.method)
            .unwrap_or(BarrierMethod::MixedMonotone)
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
        let sp = self.barriers.get(i)?.affine.as_ref()?;
        let out = SplitOut {
            phi,
            rho,
            psi: Some(psi),
            tau,
        };
        Some(sp.point(x, &self.consts, out))
    }
    fn lyapunov_affine(
        &self,
        x: &[f64],
        phi: &mut [f64],
        rho: &mut [f64],
        tau: &mut [f64],
    ) -> Option<f64> {
        let sp = self.lyapunov_affine.as_ref()?;
        let out = SplitOut {
            phi,
            rho,
            psi: None,
            tau,
        };
        Some(sp.point(x, &self.consts, out))
    }
    fn barrier_bounding(&self, i: usize) -> Bounding {
        self.barriers.get(i).map(|b| b.bounding).unwrap_or_default()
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
        match self.barriers.get(i) {
            Some(b) => b.enclosure(x, boxes, bounding, &self.consts, (lg_h, dh_dtheta)),
            None => BarrierEnclosure {
                h: Interval::ENTIRE,
                alpha_h: Interval::ENTIRE,
                lf_h: Interval::ENTIRE,
                lf_h_alpha: Interval::ENTIRE,
                rate_term: Interval::ENTIRE,
                q: Interval::ENTIRE,
            },
        }
    }
    fn barrier_row(
        &self,
        i: usize,
        x: &[f64],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        match self.barriers.get(i) {
            Some(b) => b.row(StateArg::Point(x), boxes, bounding, &self.consts, lg_h),
            None => Interval::ENTIRE,
        }
    }

    fn has_state_box(&self) -> bool {
        true
    }
    fn default_region(&self) -> Option<&'static [Interval]> {
        self.region
    }
    fn f_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        let env = self.interval_env(StateArg::Box(x), theta);
        let n = self.f.n_out();
        workspace::with(|w| self.f.run_interval(&env, &mut w.natural).write(0, n, out));
    }
    fn g_box(&self, x: &[Interval], theta: &[Interval], out: &mut [Interval]) {
        let env = self.interval_env(StateArg::Box(x), theta);
        let n = self.g.n_out();
        workspace::with(|w| self.g.run_interval(&env, &mut w.natural).write(0, n, out));
    }
    fn barrier_box(&self, i: usize, x: &[Interval], theta: &[Interval]) -> Interval {
        match self.barriers.get(i) {
            Some(b) => b.value_box(&self.interval_env(StateArg::Box(x), theta)),
            None => Interval::ENTIRE,
        }
    }
    fn barrier_row_box(
        &self,
        i: usize,
        x: &[Interval],
        boxes: ParamBoxes<'_>,
        bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        match self.barriers.get(i) {
            Some(b) => b.row(StateArg::Box(x), boxes, bounding, &self.consts, lg_h),
            None => Interval::ENTIRE,
        }
    }
    fn barrier_affine_box(
        &self,
        i: usize,
        x: &[Interval],
        phi: &mut [Interval],
        rho: &mut [Interval],
        psi: &mut [Interval],
        tau: &mut [Interval],
    ) -> Option<Interval> {
        let sp = self.barriers.get(i)?.affine.as_ref()?;
        let out = SplitOut {
            phi,
            rho,
            psi: Some(psi),
            tau,
        };
        Some(sp.over_box(x, &self.consts, out))
    }

    fn lyapunov(&self, x: &[f64], theta: &[f64]) -> Option<f64> {
        let l = self.lyapunov.as_ref()?;
        let env = self.point_env(x, theta);
        Some(workspace::with(|w| {
            l.v.run_point(&env, &mut w.point).out(0)
        }))
    }
    fn lyapunov_point(&self, x: &[f64], theta: &[f64], lg_v: &mut [f64]) -> Option<LyapunovPoint> {
        let l = self.lyapunov.as_ref()?;
        let env = self.point_env(x, theta);
        Some(workspace::with(|w| {
            let v = l.all.run_point(&env, &mut w.point);
            v.write(4, l.m, lg_v);
            LyapunovPoint {
                v: v.out(0),
                alpha_v: v.out(1),
                lf_v: v.out(2),
                lf_v_alpha: v.out(3),
            }
        }))
    }
    fn lyapunov_enclosure(
        &self,
        x: &[f64],
        theta: &[Interval],
        lg_v: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        let l = self.lyapunov.as_ref()?;
        let env = self.interval_env(StateArg::Point(x), theta);
        Some(workspace::with(|w| {
            let v = l.all.run_interval(&env, &mut w.natural);
            v.write(4, l.m, lg_v);
            LyapunovEnclosure {
                v: v.out(0),
                alpha_v: v.out(1),
                lf_v: v.out(2),
                lf_v_alpha: v.out(3),
            }
        }))
    }
}
