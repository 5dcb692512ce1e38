//! Shared by the verifier's tests: a hand-written linear model with its state-box methods, and the
//! independent re-checks of a report (soundness of proven cells, counterexamples below 0, JSON syntax).
#![allow(dead_code, unreachable_pub)]
// The linear model's matrices are indexed by row, column and parameter together: index loops read more
// clearly than zips there.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Mul};

use rcbf_interval::Interval;
use rcbf_runtime::{
    l_margin, AffineRow, BarrierEnclosure, BarrierMethod, BarrierPoint, Bounding,
    LyapunovEnclosure, LyapunovPoint, Model, ParamBoxes, Polytope,
};
use rcbf_verify::{JointStatus, Report, Status};

mod json;
#[allow(unused_imports)]
pub use json::json_ok;

// ----------------------------------------------------------------------------------------------------------
// A linear model: ẋ = A x + E θ + c0 + (B0 + Σ_j θ_j B_j) u, barriers h = c·x + d·θ + e0 with α(h) = γ h.

/// What both `f64` and `Interval` do, so that every quantity is written once and evaluated both ways with the
/// same operations (the interval value then contains the point value exactly).
pub trait Num: Copy + Add<Output = Self> + Mul<Output = Self> {
    fn c(v: f64) -> Self;
}
impl Num for f64 {
    fn c(v: f64) -> f64 {
        v
    }
}
impl Num for Interval {
    fn c(v: f64) -> Interval {
        Interval::point(v)
    }
}

#[derive(Clone, Debug)]
pub struct Barrier {
    pub name: &'static str,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
    pub e0: f64,
    pub gamma: f64,
    pub method: BarrierMethod,
}

#[derive(Clone, Debug)]
pub struct Linear {
    pub name: &'static str,
    pub states: &'static [&'static str],
    pub inputs: &'static [&'static str],
    pub params: &'static [&'static str],
    pub barrier_names: &'static [&'static str],
    pub n: usize,
    pub m: usize,
    pub p: usize,
    /// n x n, row-major.
    pub a: Vec<f64>,
    /// n x p.
    pub e: Vec<f64>,
    pub c0: Vec<f64>,
    /// n x m.
    pub b0: Vec<f64>,
    /// p matrices n x m.
    pub bj: Vec<Vec<f64>>,
    pub barriers: Vec<Barrier>,
    pub u: &'static [Interval],
    pub theta: &'static [Interval],
    pub theta_dot: &'static [Interval],
    pub region: Option<&'static [Interval]>,
    pub state_box: bool,
}

fn leak(v: Vec<Interval>) -> &'static [Interval] {
    Box::leak(v.into_boxed_slice())
}

impl Linear {
    fn fr<T: Num>(&self, r: usize, x: &[T], th: &[T]) -> T {
        let mut s = T::c(self.c0[r]);
        for k in 0..self.n {
            s = s + T::c(self.a[r * self.n + k]) * x[k];
        }
        for j in 0..self.p {
            s = s + T::c(self.e[r * self.p + j]) * th[j];
        }
        s
    }
    fn grk<T: Num>(&self, r: usize, k: usize, th: &[T]) -> T {
        let mut s = T::c(self.b0[r * self.m + k]);
        for j in 0..self.p {
            s = s + th[j] * T::c(self.bj[j][r * self.m + k]);
        }
        s
    }
    fn h<T: Num>(&self, i: usize, x: &[T], th: &[T]) -> T {
        let b = &self.barriers[i];
        let mut s = T::c(b.e0);
        for k in 0..self.n {
            s = s + T::c(b.c[k]) * x[k];
        }
        for j in 0..self.p {
            s = s + T::c(b.d[j]) * th[j];
        }
        s
    }
    fn lf<T: Num>(&self, i: usize, x: &[T], th: &[T]) -> T {
        let b = &self.barriers[i];
        let mut s = T::c(0.0);
        for r in 0..self.n {
            s = s + T::c(b.c[r]) * self.fr(r, x, th);
        }
        s
    }
    fn lg<T: Num>(&self, i: usize, k: usize, th: &[T]) -> T {
        let b = &self.barriers[i];
        let mut s = T::c(0.0);
        for r in 0..self.n {
            s = s + T::c(b.c[r]) * self.grk(r, k, th);
        }
        s
    }
    fn rate<T: Num>(&self, i: usize, thd: &[T]) -> T {
        let b = &self.barriers[i];
        let mut s = T::c(0.0);
        for j in 0..self.p {
            s = s + T::c(b.d[j]) * thd[j];
        }
        s
    }
    fn q<T: Num>(&self, i: usize, x: &[T], th: &[T], thd: &[T]) -> T {
        let g = self.barriers[i].gamma;
        self.lf(i, x, th) + T::c(g) * self.h(i, x, th) + self.rate(i, thd)
    }
    /// σ of the affine split: Σ_r c_r (A x + c0)_r + γ (c·x + e0).
    fn sigma<T: Num>(&self, i: usize, x: &[T]) -> T {
        let b = &self.barriers[i];
        let mut s = T::c(0.0);
        for r in 0..self.n {
            let mut fr = T::c(self.c0[r]);
            for k in 0..self.n {
                fr = fr + T::c(self.a[r * self.n + k]) * x[k];
            }
            s = s + T::c(b.c[r]) * fr;
        }
        let mut h = T::c(b.e0);
        for k in 0..self.n {
            h = h + T::c(b.c[k]) * x[k];
        }
        s + T::c(b.gamma) * h
    }
    fn split_consts(
        &self,
        i: usize,
        phi: &mut [f64],
        rho: &mut [f64],
        psi: &mut [f64],
        tau: &mut [f64],
    ) {
        let b = &self.barriers[i];
        for j in 0..self.p {
            phi[j] = (0..self.n)
                .map(|r| b.c[r] * self.e[r * self.p + j])
                .sum::<f64>()
                + b.gamma * b.d[j];
            psi[j] = b.d[j];
            for k in 0..self.m {
                rho[j * self.m + k] = (0..self.n)
                    .map(|r| b.c[r] * self.bj[j][r * self.m + k])
                    .sum();
            }
        }
        for k in 0..self.m {
            tau[k] = (0..self.n).map(|r| b.c[r] * self.b0[r * self.m + k]).sum();
        }
    }
}

/// The brake: a double integrator p̈ = a + w with a wall at p = 1 + o. States (p, v), input a ∈ [−amax, amax],
/// parameters w ∈ [−0.1, 0.1] (a disturbance acceleration) and o ∈ [−0.1, 0.1] (the wall's offset, drifting at
/// up to 0.2). Barrier h = 1 + o − p − v (relative degree one), α(h) = γ h.
///
/// ḣ + γh = −v − w − a + γ h + ȯ, L_g h = −1, so the MM row (exact here) is
/// −v − 0.1 − 0.2 + γ h_min + amax ≥ 0 with h_min = 0.9 − p − v: it fails where v > amax − 0.3 + γ h_min.
pub fn brake(amax: f64, gamma: f64, method: BarrierMethod) -> Linear {
    let iv = Interval::new;
    Linear {
        name: "Brake",
        states: &["p", "v"],
        inputs: &["a"],
        params: &["w", "o"],
        barrier_names: &["wall"],
        n: 2,
        m: 1,
        p: 2,
        a: vec![0.0, 1.0, 0.0, 0.0],
        e: vec![0.0, 0.0, 1.0, 0.0],
        c0: vec![0.0, 0.0],
        b0: vec![0.0, 1.0],
        bj: vec![vec![0.0, 0.0], vec![0.0, 0.0]],
        barriers: vec![Barrier {
            name: "wall",
            c: vec![-1.0, -1.0],
            d: vec![0.0, 1.0],
            e0: 1.0,
            gamma,
            method,
        }],
        u: leak(vec![iv(-amax, amax)]),
        theta: leak(vec![iv(-0.1, 0.1), iv(-0.1, 0.1)]),
        theta_dot: leak(vec![iv(0.0, 0.0), iv(-0.2, 0.2)]),
        region: Some(leak(vec![iv(-2.0, 2.0), iv(-2.0, 2.0)])),
        state_box: true,
    }
}

/// The brake's condition in closed form, as an interval (rigorous): amax − 0.3 − v + γ (0.9 − p − v).
pub fn brake_condition(amax: f64, gamma: f64, p: Interval, v: Interval) -> Interval {
    let c = Interval::point;
    c(amax) - c(0.3) - v + c(gamma) * (c(0.9) - p - v)
}

/// The brake with an uncertain input gain: p̈ = (1 + k) a + w, k ∈ [−0.5, 0.5] (ρ ≠ 0 in the affine split).
pub fn brake_gain(amax: f64, method: BarrierMethod) -> Linear {
    let mut m = brake(amax, 1.0, method);
    m.name = "BrakeGain";
    m.params = &["w", "o", "k"];
    m.p = 3;
    m.e = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0];
    m.bj = vec![vec![0.0, 0.0], vec![0.0, 0.0], vec![0.0, 1.0]];
    m.barriers[0].d = vec![0.0, 1.0, 0.0];
    let iv = Interval::new;
    m.theta = leak(vec![iv(-0.1, 0.1), iv(-0.1, 0.1), iv(-0.5, 0.5)]);
    m.theta_dot = leak(vec![iv(0.0, 0.0), iv(-0.2, 0.2), iv(0.0, 0.0)]);
    m
}

/// The funnel: a point in the plane, ẋ = u_x, ẏ = u_y − c with an uncertain current c ∈ [1.1, 1.3] against
/// inputs |u| ≤ 1, inside the wedge |x| ≤ s y: barriers h1 = s y − x, h2 = s y + x. Each alone is a robust CBF
/// (move away from that wall: 1 + s u_y − s c ≥ 1 − 1.3 s > 0), together they are not near the apex: the sum
/// of the rows needs u_y ≥ c − γ y, impossible for y < (1.3 − 1)/γ.
pub fn funnel(s: f64, method: BarrierMethod) -> Linear {
    let iv = Interval::new;
    let b = |name, sx: f64| Barrier {
        name,
        c: vec![sx, s],
        d: vec![0.0],
        e0: 0.0,
        gamma: 1.0,
        method,
    };
    Linear {
        name: "Funnel",
        states: &["x", "y"],
        inputs: &["ux", "uy"],
        params: &["c"],
        barrier_names: &["left", "right"],
        n: 2,
        m: 2,
        p: 1,
        a: vec![0.0; 4],
        e: vec![0.0, -1.0],
        c0: vec![0.0, 0.0],
        b0: vec![1.0, 0.0, 0.0, 1.0],
        bj: vec![vec![0.0; 4]],
        barriers: vec![b("left", -1.0), b("right", 1.0)],
        u: leak(vec![iv(-1.0, 1.0), iv(-1.0, 1.0)]),
        theta: leak(vec![iv(1.1, 1.3)]),
        theta_dot: leak(vec![iv(0.0, 0.0)]),
        region: Some(leak(vec![iv(-2.0, 2.0), iv(0.0, 4.0)])),
        state_box: true,
    }
}

fn pt(v: &[f64]) -> Vec<Interval> {
    v.iter().map(|&x| Interval::point(x)).collect()
}

impl Model for Linear {
    fn name(&self) -> &'static str {
        self.name
    }
    fn state_names(&self) -> &'static [&'static str] {
        self.states
    }
    fn input_names(&self) -> &'static [&'static str] {
        self.inputs
    }
    fn param_names(&self) -> &'static [&'static str] {
        self.params
    }
    fn barrier_names(&self) -> &'static [&'static str] {
        &self.barrier_names[..self.barriers.len()]
    }
    fn has_lyapunov(&self) -> bool {
        false
    }
    fn default_input_box(&self) -> &'static [Interval] {
        self.u
    }
    fn default_param_box(&self) -> &'static [Interval] {
        self.theta
    }
    fn default_rate_box(&self) -> &'static [Interval] {
        self.theta_dot
    }
    fn f(&self, x: &[f64], theta: &[f64], out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate() {
            *o = self.fr(r, x, theta);
        }
    }
    fn g(&self, _x: &[f64], theta: &[f64], out: &mut [f64]) {
        for r in 0..self.n {
            for k in 0..self.m {
                out[r * self.m + k] = self.grk(r, k, theta);
            }
        }
    }
    fn barrier(&self, i: usize, x: &[f64], theta: &[f64]) -> f64 {
        self.h(i, x, theta)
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
        for (k, g) in lg_h.iter_mut().enumerate() {
            *g = self.lg(i, k, theta);
        }
        dh_dtheta.copy_from_slice(&self.barriers[i].d);
        let h = self.h(i, x, theta);
        let lf_h = self.lf(i, x, theta);
        let alpha_h = self.barriers[i].gamma * h;
        BarrierPoint {
            h,
            alpha_h,
            lf_h,
            lf_h_alpha: lf_h + alpha_h,
            rate_term: self.rate(i, theta_dot),
            q: self.q(i, x, theta, theta_dot),
        }
    }
    fn barrier_method(&self, i: usize) -> BarrierMethod {
        self.barriers[i].method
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
        if self.barriers[i].method != BarrierMethod::Affine {
            return None;
        }
        self.split_consts(i, phi, rho, psi, tau);
        Some(self.sigma(i, x))
    }
    fn lyapunov_affine(
        &self,
        _: &[f64],
        _: &mut [f64],
        _: &mut [f64],
        _: &mut [f64],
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
        _bounding: Bounding,
        lg_h: &mut [Interval],
        dh_dtheta: &mut [Interval],
    ) -> BarrierEnclosure {
        let xi = pt(x);
        for (k, g) in lg_h.iter_mut().enumerate() {
            *g = self.lg(i, k, boxes.theta);
        }
        for (d, &v) in dh_dtheta.iter_mut().zip(&self.barriers[i].d) {
            *d = Interval::point(v);
        }
        let h = self.h(i, &xi, boxes.theta);
        let lf_h = self.lf(i, &xi, boxes.theta);
        let alpha_h = Interval::point(self.barriers[i].gamma) * h;
        BarrierEnclosure {
            h,
            alpha_h,
            lf_h,
            lf_h_alpha: lf_h + alpha_h,
            rate_term: self.rate(i, boxes.theta_dot),
            q: self.q(i, &xi, boxes.theta, boxes.theta_dot),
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
        self.barrier_row_box(i, &pt(x), boxes, bounding, lg_h)
    }
    fn has_state_box(&self) -> bool {
        self.state_box
    }
    fn default_region(&self) -> Option<&'static [Interval]> {
        self.region
    }
    fn barrier_box(&self, i: usize, x: &[Interval], theta: &[Interval]) -> Interval {
        if !self.state_box {
            return Interval::ENTIRE;
        }
        self.h(i, x, theta)
    }
    fn barrier_row_box(
        &self,
        i: usize,
        x: &[Interval],
        boxes: ParamBoxes<'_>,
        _bounding: Bounding,
        lg_h: &mut [Interval],
    ) -> Interval {
        for (k, g) in lg_h.iter_mut().enumerate() {
            *g = self.lg(i, k, boxes.theta);
        }
        self.q(i, x, boxes.theta, boxes.theta_dot)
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
        if self.barriers[i].method != BarrierMethod::Affine {
            return None;
        }
        let (mut a, mut b, mut c, mut d) = (
            vec![0.0; self.p],
            vec![0.0; self.p * self.m],
            vec![0.0; self.p],
            vec![0.0; self.m],
        );
        self.split_consts(i, &mut a, &mut b, &mut c, &mut d);
        for (o, v) in [(phi, a), (rho, b), (psi, c), (tau, d)] {
            for (o, v) in o.iter_mut().zip(v) {
                *o = Interval::point(v);
            }
        }
        Some(self.sigma(i, x))
    }
    fn lyapunov(&self, _: &[f64], _: &[f64]) -> Option<f64> {
        None
    }
    fn lyapunov_point(&self, _: &[f64], _: &[f64], _: &mut [f64]) -> Option<LyapunovPoint> {
        None
    }
    fn lyapunov_enclosure(
        &self,
        _: &[f64],
        _: &[Interval],
        _: &mut [Interval],
    ) -> Option<LyapunovEnclosure> {
        None
    }
}

// ----------------------------------------------------------------------------------------------------------
// Independent re-checks of a report, for any model.

/// A small deterministic generator.
pub struct Rng(pub u64);
impl Rng {
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn in_iv(&mut self, iv: Interval) -> f64 {
        (iv.lo + self.unit() * (iv.hi - iv.lo)).clamp(iv.lo, iv.hi)
    }
    pub fn in_box(&mut self, b: &[Interval]) -> Vec<f64> {
        b.iter().map(|&iv| self.in_iv(iv)).collect()
    }
}

/// An upper bound, rounded up, of the filter's robust margin at `x` for barrier `i` over the report's boxes:
/// MM, max over u ∈ U of q.lo + min_G G u (the ends of U_k and 0); L, the value at every candidate input of the
/// exact vertex minimum ([`l_margin`]), maximised over the ends of U and the breakpoints (one input) or a grid of
/// U (two or three inputs), and the `extra` inputs.
/// Independent of the verifier's code.
pub fn point_margin(
    model: &dyn Model,
    report: &Report,
    i: usize,
    x: &[f64],
    extra: &[Vec<f64>],
) -> f64 {
    let m = model.n_input();
    match model.barrier_method(i) {
        BarrierMethod::MixedMonotone => {
            let mut lg = vec![Interval::ZERO; m];
            let boxes = ParamBoxes::new(&report.theta, &report.theta_dot);
            let q = model.barrier_row(i, x, boxes, model.barrier_bounding(i), &mut lg);
            let mut acc = Interval::point(q.lo);
            for (g, u) in lg.iter().zip(&report.input) {
                let mut best = f64::NEG_INFINITY;
                let mut cands = vec![u.lo, u.hi];
                if u.contains(0.0) {
                    cands.push(0.0);
                }
                for c in cands {
                    let up = (Interval::point(g.lo) * Interval::point(c))
                        .hi
                        .min((Interval::point(g.hi) * Interval::point(c)).hi);
                    best = best.max(up);
                }
                acc = acc + Interval::point(best);
            }
            acc.hi
        }
        BarrierMethod::Affine => {
            let p = model.n_param();
            let mut r = AffineRow {
                phi: vec![0.0; p],
                rho: vec![0.0; p * m],
                psi: vec![0.0; p],
                sigma: 0.0,
                tau: vec![0.0; m],
            };
            r.sigma = model
                .barrier_affine(i, x, &mut r.phi, &mut r.rho, &mut r.psi, &mut r.tau)
                .unwrap();
            let th = Polytope::from_box(&report.theta).unwrap();
            let thd = Polytope::from_box(&report.theta_dot).unwrap();
            let mut cands: Vec<Vec<f64>> = extra.to_vec();
            if m > 1 && m <= 3 {
                // A grid of 21 points per input (independent of the verifier's LP).
                let steps = 20usize;
                for idx in 0..(steps + 1).pow(m as u32) {
                    let mut k = idx;
                    let u: Vec<f64> = report
                        .input
                        .iter()
                        .map(|iv| {
                            let t = (k % (steps + 1)) as f64 / steps as f64;
                            k /= steps + 1;
                            iv.lo + t * (iv.hi - iv.lo)
                        })
                        .collect();
                    cands.push(u);
                }
            }
            if m == 1 {
                let u = report.input[0];
                cands.push(vec![u.lo]);
                cands.push(vec![u.hi]);
                for j in 0..p {
                    if r.rho[j] != 0.0 && u.contains(-r.phi[j] / r.rho[j]) {
                        cands.push(vec![-r.phi[j] / r.rho[j]]);
                    }
                }
            }
            cands
                .iter()
                .map(|u| l_margin(&th, &thd, &r, u))
                .fold(f64::NEG_INFINITY, f64::max)
        }
    }
}

/// The true point value of q + L_g h u at (x, θ, θ̇) as a rigorous interval (the enclosure over the single
/// parameter point), for the certificate `u`.
pub fn true_value(
    model: &dyn Model,
    i: usize,
    x: &[f64],
    th: &[f64],
    thd: &[f64],
    u: &[f64],
) -> Interval {
    let (m, p) = (model.n_input(), model.n_param());
    let (t, r) = (pt(th), pt(thd));
    let mut lg = vec![Interval::ZERO; m];
    let mut dh = vec![Interval::ZERO; p];
    let e = model.barrier_enclosure(
        i,
        x,
        ParamBoxes::new(&t, &r),
        model.barrier_bounding(i),
        &mut lg,
        &mut dh,
    );
    let mut acc = e.q;
    for (g, &uk) in lg.iter().zip(u) {
        acc = acc + *g * Interval::point(uk);
    }
    acc
}

/// The soundness check: `samples` random states in the proven leaves (each proven leaf chosen with probability
/// proportional to its volume), with random θ ∈ Θ, θ̇ ∈ Θ_d:
/// - the leaf's certificate meets the true row there: (q + L_g h u).hi ≥ 0, rigorous;
/// - the filter's robust margin at the state is not provably negative ([`point_margin`] ≥ 0);
/// - for a proven joint property, its certificate meets every band's true row.
///
/// Returns the number of (state, barrier) checks made.
pub fn check_proven(model: &dyn Model, report: &Report, samples: usize, seed: u64) -> usize {
    let mut rng = Rng(seed);
    let nb = model.n_barrier();
    let proven: Vec<(usize, usize)> = report
        .leaves
        .iter()
        .enumerate()
        .flat_map(|(l, leaf)| {
            (0..nb)
                .filter(move |&i| leaf.status[i] == Status::Proven)
                .map(move |i| (l, i))
        })
        .collect();
    if proven.is_empty() {
        return 0;
    }
    // Cumulative volumes for the draw.
    let mut cum = Vec::with_capacity(proven.len());
    let mut total = 0.0;
    for &(l, _) in &proven {
        total += report.leaves[l].volume();
        cum.push(total);
    }
    let mut checks = 0;
    for _ in 0..samples {
        let r = rng.unit() * total;
        let k = cum.partition_point(|&c| c <= r).min(proven.len() - 1);
        let (l, i) = proven[k];
        let leaf = &report.leaves[l];
        let x = rng.in_box(&leaf.cell);
        let th = rng.in_box(&report.theta);
        let thd = rng.in_box(&report.theta_dot);
        let u = leaf.certificate[i]
            .as_ref()
            .expect("a proven barrier has a certificate");
        assert!(
            report.input.iter().zip(u).all(|(iv, &v)| iv.contains(v)),
            "certificate {u:?} outside U"
        );
        let v = true_value(model, i, &x, &th, &thd, u);
        assert!(
            v.hi >= 0.0,
            "{}: barrier {i} proven on {:?} with u = {u:?}, but at x = {x:?}, θ = {th:?}, θ̇ = {thd:?} \
             the true value is {v}",
            model.name(),
            leaf.cell
        );
        // The margin is at least the row's value at the certificate; only when that is below 0 in f64 (a
        // margin of exactly 0, rounded) is the largest value searched.
        let mut pm = point_margin_at(model, report, i, &x, u);
        if pm < 0.0 {
            pm = point_margin(model, report, i, &x, std::slice::from_ref(u));
        }
        assert!(
            pm >= 0.0,
            "{}: barrier {i} proven on {:?}, but the filter's margin at {x:?} is {pm}",
            model.name(),
            leaf.cell
        );
        if leaf.joint == JointStatus::Proven {
            let ju = leaf.joint_certificate.as_ref().expect("joint certificate");
            for j in 0..nb {
                if leaf.status[j] != Status::Excluded {
                    let v = true_value(model, j, &x, &th, &thd, ju);
                    assert!(
                        v.hi >= 0.0,
                        "joint certificate fails barrier {j} at {x:?}: {v}"
                    );
                }
            }
        }
        checks += 1;
    }
    checks
}

/// Every reported counterexample re-checked: in the band at a sampled θ (h ∈ [0, ε], or on both sides of it), and
/// the filter's margin at its state below 0 (one barrier), or no input of a fine grid of U meeting every row
/// and the reported input failing one (joint). Returns how many were checked.
pub fn check_counterexamples(model: &dyn Model, report: &Report) -> usize {
    let mut n = 0;
    for (i, b) in report.barriers.iter().enumerate() {
        for c in &b.worst {
            assert_eq!(c.barriers, vec![i]);
            assert!(c.margin < 0.0, "{c:?}");
            let pm = point_margin(model, report, i, &c.x, std::slice::from_ref(&c.u));
            assert!(
                pm < 0.0,
                "{}: counterexample {c:?} re-checked: margin {pm}",
                model.name()
            );
            for (k, iv) in c.x.iter().zip(&report.region) {
                assert!(iv.contains(*k), "counterexample outside the region: {c:?}");
            }
            n += 1;
        }
    }
    if let Some(j) = &report.joint {
        for c in &j.worst {
            assert!(c.barriers.len() >= 2 && c.margin < 0.0, "{c:?}");
            // The reported input fails a row.
            let worst = c
                .barriers
                .iter()
                .map(|&i| point_margin_at(model, report, i, &c.x, &c.u))
                .fold(f64::INFINITY, f64::min);
            assert!(
                worst < 0.0,
                "joint counterexample {c:?}: its input meets every row ({worst})"
            );
            // No input of a grid of U meets every row at once, while each row alone can be met.
            let m = model.n_input();
            assert!(m <= 3, "the grid re-check is for at most three inputs");
            let steps: usize = if m == 3 { 20 } else { 100 };
            let grid: Vec<Vec<f64>> = (0..(steps + 1).pow(m as u32))
                .map(|idx| {
                    let mut k = idx;
                    report
                        .input
                        .iter()
                        .map(|iv| {
                            let t = (k % (steps + 1)) as f64 / steps as f64;
                            k /= steps + 1;
                            iv.lo + t * (iv.hi - iv.lo)
                        })
                        .collect()
                })
                .collect();
            for u in &grid {
                let all = c
                    .barriers
                    .iter()
                    .all(|&i| point_margin_at(model, report, i, &c.x, u) >= 0.0);
                assert!(
                    !all,
                    "joint counterexample {c:?}: u = {u:?} meets every row"
                );
            }
            for &i in &c.barriers {
                assert!(
                    point_margin(model, report, i, &c.x, &[]) >= 0.0,
                    "a joint counterexample whose barrier {i} fails alone: {c:?}"
                );
            }
            n += 1;
        }
    }
    n
}

/// The filter's row of barrier `i` at `x` evaluated at one input `u` (MM: q.lo + min_G G u; L: vertex minimum).
pub fn point_margin_at(model: &dyn Model, report: &Report, i: usize, x: &[f64], u: &[f64]) -> f64 {
    let m = model.n_input();
    match model.barrier_method(i) {
        BarrierMethod::MixedMonotone => {
            let mut lg = vec![Interval::ZERO; m];
            let boxes = ParamBoxes::new(&report.theta, &report.theta_dot);
            let q = model.barrier_row(i, x, boxes, model.barrier_bounding(i), &mut lg);
            q.lo + lg
                .iter()
                .zip(u)
                .map(|(g, &u)| (g.lo * u).min(g.hi * u))
                .sum::<f64>()
        }
        BarrierMethod::Affine => {
            let p = model.n_param();
            let mut r = AffineRow {
                phi: vec![0.0; p],
                rho: vec![0.0; p * m],
                psi: vec![0.0; p],
                sigma: 0.0,
                tau: vec![0.0; m],
            };
            r.sigma = model
                .barrier_affine(i, x, &mut r.phi, &mut r.rho, &mut r.psi, &mut r.tau)
                .unwrap();
            let th = Polytope::from_box(&report.theta).unwrap();
            let thd = Polytope::from_box(&report.theta_dot).unwrap();
            l_margin(&th, &thd, &r, u)
        }
    }
}
