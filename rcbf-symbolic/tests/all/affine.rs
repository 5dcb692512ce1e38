//! Tests of the affine split of ḣ + α(h) (paper, Definition 6, (7)).

use crate::common;

use common::Rng;
use rcbf_symbolic::{
    affine_split, eval_f64, eval_f64_many, uncertain_vars_in, AffineSplit, Env, Func, Graph, Id,
    Node, NotAffine, NotAffineReason, Var, VarKind,
};

/// Values of all variable kinds at one point.
#[derive(Clone, Debug, Default)]
struct Point {
    x: Vec<f64>,
    u: Vec<f64>,
    theta: Vec<f64>,
    theta_dot: Vec<f64>,
    consts: Vec<f64>,
}

impl Point {
    fn env(&self) -> Env<'_, f64> {
        Env {
            x: &self.x,
            u: &self.u,
            theta: &self.theta,
            theta_dot: &self.theta_dot,
            consts: &self.consts,
        }
    }

    fn random(rng: &mut Rng, n: usize, m: usize, p: usize, c: usize) -> Point {
        let mut v = |k: usize| (0..k).map(|_| rng.range(-2.0, 2.0)).collect::<Vec<_>>();
        Point {
            x: v(n),
            u: v(m),
            theta: v(p),
            theta_dot: v(p),
            consts: v(c),
        }
    }
}

fn ev(g: &Graph, e: Id, pt: &Point) -> f64 {
    eval_f64(g, e, &pt.env())
}

/// $(\phi + \rho u)^\top\theta + \psi^\top\dot\theta + \sigma + \tau u$ evaluated from the evaluated pieces.
fn reconstruct(g: &Graph, s: &AffineSplit, pt: &Point) -> f64 {
    let (p, m) = (s.phi.len(), s.tau.len());
    let e = pt.env();
    let mut r = ev(g, s.sigma, pt);
    for i in 0..p {
        let mut c = eval_f64(g, s.phi[i], &e);
        for k in 0..m {
            c += eval_f64(g, s.rho[i * m + k], &e) * pt.u[k];
        }
        r += c * pt.theta[i] + eval_f64(g, s.psi[i], &e) * pt.theta_dot[i];
    }
    for k in 0..m {
        r += eval_f64(g, s.tau[k], &e) * pt.u[k];
    }
    r
}

fn all_coeffs(s: &AffineSplit) -> Vec<Id> {
    let mut v = s.phi.clone();
    v.extend(&s.rho);
    v.extend(&s.psi);
    v.push(s.sigma);
    v.extend(&s.tau);
    v
}

/// Every coefficient mentions only states and constants.
fn assert_coefficients_certain(g: &Graph, s: &AffineSplit) {
    for c in all_coeffs(s) {
        assert!(
            uncertain_vars_in(g, c).is_empty(),
            "coefficient {} mentions uncertain variables",
            g.display(c, &name)
        );
    }
}

fn is_zero(g: &Graph, c: Id) -> bool {
    g.num_value(c) == Some(0.0)
}

fn name(v: Var) -> String {
    let k = match v.kind {
        VarKind::State => "x",
        VarKind::Input => "u",
        VarKind::Param => "th",
        VarKind::Rate => "thd",
        VarKind::Const => "c",
    };
    format!("{k}{}", v.index)
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * scale.max(a.abs()).max(b.abs()).max(1.0)
}

// ---------------------------------------------------------------------------------------------------------
// 1. The known-mass adaptive cruise control.

/// Variables of the known-mass ACC.
struct Acc {
    v: Id,
    d: Id,
    u: Id,
    f0: Id,
    f1: Id,
    f2: Id,
    vl: Id,
    vl_dot: Id,
    m: Id,
    tc: Id,
    gamma: Id,
}

impl Acc {
    fn new(g: &mut Graph) -> Acc {
        Acc {
            v: g.var(Var::state(0)),
            d: g.var(Var::state(1)),
            u: g.var(Var::input(0)),
            f0: g.var(Var::param(0)),
            f1: g.var(Var::param(1)),
            f2: g.var(Var::param(2)),
            vl: g.var(Var::param(3)),
            vl_dot: g.var(Var::rate(3)),
            m: g.var(Var::constant(0)),
            tc: g.var(Var::constant(1)),
            gamma: g.var(Var::constant(2)),
        }
    }

    /// ḣ + α(h) = tc(f0 + f1 v + f2 v²)/m − (tc/m) u + vl − v + tc·vl_dot + γ(d − tc(v − vl)).
    fn hdot_alpha(&self, g: &mut Graph) -> Id {
        let f1v = g.mul(self.f1, self.v);
        let v2 = g.powi(self.v, 2);
        let f2v2 = g.mul(self.f2, v2);
        let s = g.add(self.f0, f1v);
        let fr = g.add(s, f2v2);
        let num = g.mul(self.tc, fr);
        let t1 = g.div(num, self.m);
        let tcm = g.div(self.tc, self.m);
        let t2 = g.mul(tcm, self.u);
        let mut e = g.sub(t1, t2);
        e = g.add(e, self.vl);
        e = g.sub(e, self.v);
        let r = g.mul(self.tc, self.vl_dot);
        e = g.add(e, r);
        let dv = g.sub(self.v, self.vl);
        let tdv = g.mul(self.tc, dv);
        let h = g.sub(self.d, tdv);
        let a = g.mul(self.gamma, h);
        g.add(e, a)
    }
}

fn acc_point(rng: &mut Rng) -> Point {
    Point {
        x: vec![rng.range(0.0, 40.0), rng.range(0.0, 150.0)],
        u: vec![rng.range(-5000.0, 5000.0)],
        theta: vec![
            rng.range(0.0, 0.5),
            rng.range(0.0, 10.0),
            rng.range(0.0, 1.0),
            rng.range(10.0, 30.0),
        ],
        theta_dot: vec![0.0, 0.0, 0.0, rng.range(-1.0, 1.0)],
        consts: vec![
            rng.range(500.0, 3000.0),
            rng.range(0.5, 3.0),
            rng.range(0.1, 5.0),
        ],
    }
}

#[test]
fn known_mass_acc_split_matches_hand_derivation() {
    let mut g = Graph::new();
    let acc = Acc::new(&mut g);
    let e = acc.hdot_alpha(&mut g);
    let s = affine_split(&mut g, e, 4, 1).expect("the known-mass ACC is affine");
    assert_eq!(
        (s.phi.len(), s.rho.len(), s.psi.len(), s.tau.len()),
        (4, 4, 4, 1)
    );
    assert_coefficients_certain(&g, &s);
    // ρ = 0 and ψ_0..2 = 0, structurally.
    for &r in &s.rho {
        assert!(is_zero(&g, r), "rho entry {}", g.display(r, &name));
    }
    for &c in &s.psi[..3] {
        assert!(is_zero(&g, c), "psi entry {}", g.display(c, &name));
    }
    assert!(!s.is_rate_free(&g));

    let mut rng = Rng::new(0xACC);
    for _ in 0..200 {
        let pt = acc_point(&mut rng);
        let (v, d) = (pt.x[0], pt.x[1]);
        let (m, tc, gamma) = (pt.consts[0], pt.consts[1], pt.consts[2]);
        let phi = [tc / m, tc * v / m, tc * v * v / m, 1.0 + gamma * tc];
        let psi = [0.0, 0.0, 0.0, tc];
        let sigma = -v + gamma * (d - tc * v);
        let tau = -tc / m;
        for i in 0..4 {
            let got = ev(&g, s.phi[i], &pt);
            assert!(
                close(got, phi[i], 0.0, 1e-12),
                "phi[{i}]: {got} vs {}",
                phi[i]
            );
            let got = ev(&g, s.psi[i], &pt);
            assert!(
                close(got, psi[i], 0.0, 1e-12),
                "psi[{i}]: {got} vs {}",
                psi[i]
            );
        }
        let got = ev(&g, s.sigma, &pt);
        assert!(close(got, sigma, 0.0, 1e-12), "sigma: {got} vs {sigma}");
        let got = ev(&g, s.tau[0], &pt);
        assert!(close(got, tau, 0.0, 1e-12), "tau: {got} vs {tau}");

        // The whole expression, at random θ, θ̇, u.
        let want = ev(&g, e, &pt);
        let got = reconstruct(&g, &s, &pt);
        assert!(
            close(got, want, 0.0, 1e-9),
            "reconstruction {got} vs {want}"
        );
    }

    // `to_expr` rebuilds an equivalent expression.
    let back = s.to_expr(&mut g);
    for _ in 0..50 {
        let pt = acc_point(&mut rng);
        let (a, b) = (ev(&g, back, &pt), ev(&g, e, &pt));
        assert!(close(a, b, 0.0, 1e-9), "to_expr {a} vs {b}");
    }
}

// ---------------------------------------------------------------------------------------------------------
// 2. Unknown mass: θ = (xi, a = f1/m, b = f2/m, vl, w = 1/m).

/// ḣ + γh for h = d − tc v, ḋ = vl − v, v̇ = −w·F0 − a v − b v² + w u.
fn unknown_mass(g: &mut Graph, friction: impl Fn(&mut Graph, Id) -> Id) -> Id {
    let v = g.var(Var::state(0));
    let d = g.var(Var::state(1));
    let u = g.var(Var::input(0));
    let xi = g.var(Var::param(0));
    let a = g.var(Var::param(1));
    let b = g.var(Var::param(2));
    let vl = g.var(Var::param(3));
    let w = g.var(Var::param(4));
    let tc = g.var(Var::constant(0));
    let gamma = g.var(Var::constant(1));
    let f0 = friction(g, xi);
    let wf = g.mul(w, f0);
    let av = g.mul(a, v);
    let v2 = g.powi(v, 2);
    let bv2 = g.mul(b, v2);
    let wu = g.mul(w, u);
    let nwf = g.neg(wf);
    let s1 = g.sub(nwf, av);
    let s2 = g.sub(s1, bv2);
    let vdot = g.add(s2, wu);
    let ddot = g.sub(vl, v);
    let tv = g.mul(tc, vdot);
    let hdot = g.sub(ddot, tv);
    let tcv = g.mul(tc, v);
    let h = g.sub(d, tcv);
    let al = g.mul(gamma, h);
    g.add(hdot, al)
}

#[test]
fn unknown_mass_constant_friction_is_affine_with_bilinear_term() {
    let mut g = Graph::new();
    let e = unknown_mass(&mut g, |g, _| g.var(Var::constant(2)));
    let s = affine_split(&mut g, e, 5, 1).expect("affine");
    assert_coefficients_certain(&g, &s);
    assert!(s.is_rate_free(&g));
    for (i, &r) in s.rho.iter().enumerate() {
        assert_eq!(is_zero(&g, r), i != 4, "rho[{i}] = {}", g.display(r, &name));
    }
    let mut rng = Rng::new(7);
    for _ in 0..100 {
        let pt = Point::random(&mut rng, 2, 1, 5, 3);
        let (v, d) = (pt.x[0], pt.x[1]);
        let (tc, gamma, f0) = (pt.consts[0], pt.consts[1], pt.consts[2]);
        let phi = [0.0, tc * v, tc * v * v, 1.0, tc * f0];
        for (i, (&c, &want)) in s.phi.iter().zip(&phi).enumerate() {
            let got = ev(&g, c, &pt);
            assert!(close(got, want, 0.0, 1e-12), "phi[{i}]: {got} vs {want}");
        }
        let got = ev(&g, s.rho[4], &pt);
        assert!(close(got, -tc, 0.0, 1e-12), "rho[w, u]: {got} vs {}", -tc);
        let sigma = -v + gamma * (d - tc * v);
        let got = ev(&g, s.sigma, &pt);
        assert!(close(got, sigma, 0.0, 1e-12), "sigma: {got} vs {sigma}");
        assert!(is_zero(&g, s.tau[0]));
        let (a, b) = (reconstruct(&g, &s, &pt), ev(&g, e, &pt));
        assert!(close(a, b, 0.0, 1e-9), "reconstruction {a} vs {b}");
    }
}

#[test]
fn unknown_mass_magic_formula_is_not_affine() {
    let mut g = Graph::new();
    // F0(xi) = sin(2 atan(10 xi) − (10 xi − atan(10 xi))).
    let e = unknown_mass(&mut g, |g, xi| {
        let ten = g.num(10.0);
        let tx = g.mul(ten, xi);
        let at = g.func(Func::Atan, tx);
        let two = g.num(2.0);
        let a2 = g.mul(two, at);
        let inner = g.sub(tx, at);
        let arg = g.sub(a2, inner);
        g.func(Func::Sin, arg)
    });
    let err = affine_split(&mut g, e, 5, 1).expect_err("w·F0(xi) is not affine in xi");
    match &err.reason {
        NotAffineReason::Nonlinear { var, func } => {
            assert_eq!(*var, Var::param(0), "names xi");
            assert!(func == "atan" || func == "sin", "func {func}");
            assert!(
                matches!(g.node(err.node), Node::Func(f, _) if f.name() == func),
                "node {}",
                g.display(err.node, &name)
            );
        }
        r => panic!("expected Nonlinear, got {r:?}"),
    }
    assert!(err.to_string().contains("theta[0]"), "{err}");
}

// ---------------------------------------------------------------------------------------------------------
// 3. Property: random affine expressions in scrambled forms.

const N: usize = 2; // states
const M: usize = 2; // inputs
const P: usize = 3; // parameters
const C: usize = 2; // constants

struct AffGen<'a> {
    g: &'a mut Graph,
    rng: &'a mut Rng,
}

impl AffGen<'_> {
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.rng.below(xs.len())]
    }

    /// A random expression of the states and constants.
    fn konst(&mut self, depth: u32) -> Id {
        if depth == 0 || self.rng.below(3) == 0 {
            return match self.rng.below(4) {
                0 => {
                    let c = self.pick(&[0.5, 2.0, 3.0, -1.5, 1.8, -0.7, 1.0, -1.0]);
                    self.g.num(c)
                }
                1 => {
                    let i = self.rng.below(C);
                    self.g.var(Var::constant(i))
                }
                _ => {
                    let i = self.rng.below(N);
                    self.g.var(Var::state(i))
                }
            };
        }
        let d = depth - 1;
        match self.rng.below(6) {
            0 => {
                let (a, b) = (self.konst(d), self.konst(d));
                self.g.add(a, b)
            }
            1 => {
                let (a, b) = (self.konst(d), self.konst(d));
                self.g.sub(a, b)
            }
            2 => {
                let (a, b) = (self.konst(d), self.konst(d));
                self.g.mul(a, b)
            }
            3 => {
                let a = self.konst(d);
                let f = self.pick(&[Func::Sin, Func::Cos, Func::Atan, Func::Tanh]);
                self.g.func(f, a)
            }
            4 => {
                let a = self.konst(d);
                self.g.powi(a, 2)
            }
            _ => {
                let (a, b) = (self.konst(d), self.positive(d));
                self.g.div(a, b)
            }
        }
    }

    /// A constant expression bounded away from zero.
    fn positive(&mut self, depth: u32) -> Id {
        let a = self.konst(depth);
        match self.rng.below(3) {
            0 => {
                let two = self.g.num(2.0);
                let s = self.g.func(Func::Sin, a);
                self.g.add(two, s)
            }
            1 => {
                let one = self.g.num(1.0);
                let a2 = self.g.powi(a, 2);
                self.g.add(one, a2)
            }
            _ => self.g.num(3.0),
        }
    }

    fn uncertain_leaf(&mut self) -> Id {
        match self.rng.below(3) {
            0 => {
                let i = self.rng.below(P);
                self.g.var(Var::param(i))
            }
            1 => {
                let i = self.rng.below(P);
                self.g.var(Var::rate(i))
            }
            _ => {
                let k = self.rng.below(M);
                self.g.var(Var::input(k))
            }
        }
    }

    /// An affine combination of one kind of variable (`Param` or `Input`) and constants.
    fn lin_in(&mut self, kind: VarKind, depth: u32) -> Id {
        let n = if kind == VarKind::Param { P } else { M };
        let v = self.g.var(Var {
            kind,
            index: self.rng.below(n) as u32,
        });
        if depth == 0 {
            return v;
        }
        let k = self.konst(1);
        match self.rng.below(5) {
            0 => self.g.add(v, k),
            1 => self.g.add(k, v),
            2 => {
                let kv = self.g.mul(k, v);
                let rest = self.lin_in(kind, depth - 1);
                self.g.sub(kv, rest)
            }
            3 => {
                let nv = self.g.neg(v);
                self.g.sub(k, nv)
            }
            _ => {
                let rest = self.lin_in(kind, depth - 1);
                let q = self.positive(0);
                let s = self.g.add(rest, v);
                self.g.div(s, q)
            }
        }
    }

    /// A random expression affine in the sense of (7).
    fn aff(&mut self, depth: u32) -> Id {
        if depth == 0 {
            return match self.rng.below(3) {
                0 => self.konst(2),
                _ => self.uncertain_leaf(),
            };
        }
        let d = depth - 1;
        match self.rng.below(12) {
            0 | 1 => {
                let (a, b) = (self.aff(d), self.aff(d));
                self.g.add(a, b)
            }
            2 => {
                let (a, b) = (self.aff(d), self.aff(d));
                self.g.sub(a, b)
            }
            3 => {
                let a = self.aff(d);
                let na = self.g.neg(a);
                self.g.neg(na)
            }
            4 => {
                let (a, k) = (self.aff(d), self.konst(2));
                if self.rng.below(2) == 0 {
                    self.g.mul(a, k)
                } else {
                    self.g.mul(k, a)
                }
            }
            5 => {
                // (a θ + b)/c with c constant.
                let (a, q) = (self.aff(d), self.positive(1));
                self.g.div(a, q)
            }
            6 | 7 => {
                // (θ + x)(2 + u) − x u style products of a θ-affine and a u-affine factor.
                let t = self.lin_in(VarKind::Param, 2);
                let u = self.lin_in(VarKind::Input, 2);
                let prod = if self.rng.below(2) == 0 {
                    self.g.mul(t, u)
                } else {
                    self.g.mul(u, t)
                };
                let (k, uu) = (self.konst(1), self.lin_in(VarKind::Input, 0));
                let ku = self.g.mul(k, uu);
                self.g.sub(prod, ku)
            }
            8 => {
                // k θ_i θ_j − k θ_j θ_i + rest: a quadratic part that cancels structurally.
                let (i, j) = (self.rng.below(P), self.rng.below(P));
                let ti = self.g.var(Var::param(i));
                let tj = self.g.var(Var::param(j));
                let k = self.konst(1);
                let ij = self.g.mul(ti, tj);
                let kij = self.g.mul(k, ij);
                let ji = self.g.mul(tj, ti);
                let kji = self.g.mul(k, ji);
                let z = self.g.sub(kij, kji);
                let rest = self.aff(d);
                self.g.add(z, rest)
            }
            9 => {
                // (θ + k)² − θ²: the squares cancel.
                let t = self.g.var(Var::param(self.rng.below(P)));
                let k = self.konst(1);
                let s = self.g.add(t, k);
                let s2 = self.g.powi(s, 2);
                let t2 = self.g.powi(t, 2);
                self.g.sub(s2, t2)
            }
            10 => {
                let a = self.aff(d);
                self.g.powi(a, 1)
            }
            _ => {
                // A constant that mentions θ but cancels: sin(x + θ − θ) is sin(x).
                let (x, t) = (self.konst(1), self.uncertain_leaf());
                let xt = self.g.add(x, t);
                let back = self.g.sub(xt, t);
                let s = self.g.func(Func::Sin, back);
                let a = self.aff(d);
                self.g.mul(s, a)
            }
        }
    }
}

#[test]
fn random_affine_expressions_reconstruct() {
    let mut rng = Rng::new(0x5EED_AFF1);
    let mut g = Graph::new();
    let (mut n_expr, mut n_rho, mut n_psi) = (0, 0, 0);
    while n_expr < 300 {
        let depth = 2 + rng.below(3) as u32;
        let e = AffGen {
            g: &mut g,
            rng: &mut rng,
        }
        .aff(depth);
        if uncertain_vars_in(&g, e).is_empty() {
            continue;
        }
        n_expr += 1;
        let s = match affine_split(&mut g, e, P, M) {
            Ok(s) => s,
            Err(err) => panic!("{err} in {}", g.display(e, &name)),
        };
        assert_coefficients_certain(&g, &s);
        n_rho += usize::from(s.rho.iter().any(|&r| !is_zero(&g, r)));
        n_psi += usize::from(!s.is_rate_free(&g));
        let nodes = g.reachable(&[e]);
        for _ in 0..5 {
            let pt = Point::random(&mut rng, N, M, P, C);
            let want = ev(&g, e, &pt);
            let got = reconstruct(&g, &s, &pt);
            let scale = eval_f64_many(&g, &nodes, &pt.env())
                .into_iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                close(got, want, scale, 1e-9),
                "{got} vs {want} for {}",
                g.display(e, &name)
            );
        }
    }
    // The generator exercises every part of the split.
    assert!(n_rho > 30 && n_psi > 30, "rho {n_rho}, psi {n_psi}");
}

// ---------------------------------------------------------------------------------------------------------
// 4. Structural cancellation and the errors.

struct Vars {
    x: Id,
    u: Id,
    u1: Id,
    t1: Id,
    t2: Id,
    t3: Id,
    r1: Id,
}

fn vars(g: &mut Graph) -> Vars {
    Vars {
        x: g.var(Var::state(0)),
        u: g.var(Var::input(0)),
        u1: g.var(Var::input(1)),
        t1: g.var(Var::param(1)),
        t2: g.var(Var::param(2)),
        t3: g.var(Var::param(0)),
        r1: g.var(Var::rate(1)),
    }
}

fn split(g: &mut Graph, e: Id) -> Result<AffineSplit, NotAffine> {
    affine_split(g, e, 3, 2)
}

fn assert_product(g: &mut Graph, e: Id, pair: (Var, Var), node: Id) {
    let err = split(g, e).expect_err("not affine");
    assert_eq!(
        err.reason,
        NotAffineReason::Product {
            a: pair.0,
            b: pair.1
        }
    );
    assert_eq!(err.node, node, "error node {}", g.display(err.node, &name));
}

fn assert_nonlinear(g: &mut Graph, e: Id, var: Var, func: &str, node: Id) {
    let err = split(g, e).expect_err("not affine");
    assert_eq!(
        err.reason,
        NotAffineReason::Nonlinear {
            var,
            func: func.into()
        }
    );
    assert_eq!(err.node, node, "error node {}", g.display(err.node, &name));
}

#[test]
fn commuted_products_cancel() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let a = g.mul(v.t1, v.t2);
    let b = g.mul(v.t2, v.t1);
    assert_ne!(a, b, "distinct nodes: the cancellation is the split's");
    let z = g.sub(a, b);
    let e = g.add(z, v.t1);
    let s = split(&mut g, e).expect("zero quadratic part");
    assert_eq!(g.num_value(s.phi[1]), Some(1.0));
    assert!(all_coeffs(&s)
        .iter()
        .enumerate()
        .all(|(i, &c)| i == 1 || is_zero(&g, c)));

    // With coefficients on either side: (x θ1)(2 θ2) − (2 θ2)(x θ1).
    let two = g.num(2.0);
    let xt1 = g.mul(v.x, v.t1);
    let tt2 = g.mul(two, v.t2);
    let p = g.mul(xt1, tt2);
    let q = g.mul(tt2, xt1);
    let e = g.sub(p, q);
    let s = split(&mut g, e).expect("zero quadratic part");
    assert!(all_coeffs(&s).iter().all(|&c| is_zero(&g, c)));

    // (θ1 + x)² − θ1² = 2xθ1 + x²: affine.
    let s1 = g.add(v.t1, v.x);
    let sq = g.powi(s1, 2);
    let t1sq = g.powi(v.t1, 2);
    let e = g.sub(sq, t1sq);
    let s = split(&mut g, e).expect("squares cancel");
    let pt = Point {
        x: vec![1.25],
        ..Point::default()
    };
    assert_eq!(ev(&g, s.phi[1], &pt), 2.5);
    assert_eq!(ev(&g, s.sigma, &pt), 1.5625);
}

#[test]
fn cancellation_is_structural_only() {
    // (x + 1)θ1θ2 − (1 + x)θ1θ2 is zero, but not structurally: reported at the first product.
    let mut g = Graph::new();
    let v = vars(&mut g);
    let one = g.num(1.0);
    let k1 = g.add(v.x, one);
    let k2 = g.add(one, v.x);
    let t12 = g.mul(v.t1, v.t2);
    let a = g.mul(k1, t12);
    let b = g.mul(k2, t12);
    let e = g.sub(a, b);
    assert_product(&mut g, e, (Var::param(1), Var::param(2)), t12);
}

#[test]
fn square_of_a_parameter_is_a_product() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let e = g.mul(v.t1, v.t1);
    assert_product(&mut g, e, (Var::param(1), Var::param(1)), e);
    // Also when the product is buried in a sum and scaled.
    let three = g.num(3.0);
    let s = g.mul(three, e);
    let e2 = g.add(v.x, s);
    assert_product(&mut g, e2, (Var::param(1), Var::param(1)), e);
    // As powi 2 the error is at the power.
    let sq = g.powi(v.t1, 2);
    assert_product(&mut g, sq, (Var::param(1), Var::param(1)), sq);
    // When two nodes create the monomial, the error is at the first one (lowest id), whatever the side.
    let e3 = g.add(sq, e);
    assert_product(&mut g, e3, (Var::param(1), Var::param(1)), e);
    // A monomial that cancels forgets where it came from: in θ1·θ1 − θ1² + θ1² + θ1² what survives comes
    // from the powers only.
    let e4 = g.sub(e, sq);
    let e4 = g.add(e4, sq);
    let e4 = g.add(sq, e4);
    assert_product(&mut g, e4, (Var::param(1), Var::param(1)), sq);
}

#[test]
fn rate_times_input_and_input_squared_are_products() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let e = g.mul(v.r1, v.u);
    assert_product(&mut g, e, (Var::input(0), Var::rate(1)), e);
    let e = g.mul(v.u, v.u);
    assert_product(&mut g, e, (Var::input(0), Var::input(0)), e);
    let e = g.mul(v.u, v.u1);
    assert_product(&mut g, e, (Var::input(0), Var::input(1)), e);
    let e = g.mul(v.t2, v.r1);
    assert_product(&mut g, e, (Var::param(2), Var::rate(1)), e);
}

#[test]
fn theta_times_input_is_rho() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let a = g.mul(v.u1, v.t2);
    let b = g.mul(v.x, a);
    let c = g.mul(v.t3, v.u);
    let e = g.sub(b, c);
    let s = split(&mut g, e).expect("affine");
    // rho[i * m + k]: θ2·u1 → 2*2 + 1 = 5, θ0·u0 → 0.
    assert_eq!(s.rho[5], v.x);
    assert_eq!(g.num_value(s.rho[0]), Some(-1.0));
    for (i, &r) in s.rho.iter().enumerate() {
        assert_eq!(is_zero(&g, r), i != 5 && i != 0, "rho[{i}]");
    }
}

#[test]
fn degree_three_is_an_error_at_once() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    // θ1 u0 is allowed, θ1 u0 θ2 is not: the disallowed pair is θ1 θ2.
    let a = g.mul(v.t1, v.u);
    let e = g.mul(a, v.t2);
    assert_product(&mut g, e, (Var::param(1), Var::param(2)), e);
    // u·(θ1 u) → u u.
    let e = g.mul(v.u, a);
    assert_product(&mut g, e, (Var::input(0), Var::input(0)), e);
}

#[test]
fn uncertain_denominator_is_nonlinear() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let one = g.num(1.0);
    let den = g.add(one, v.t2);
    let e = g.div(v.t1, den);
    assert_nonlinear(&mut g, e, Var::param(2), "/", e);
    // A constant denominator is fine.
    let den = g.add(one, v.x);
    let e = g.div(v.t1, den);
    let s = split(&mut g, e).expect("affine");
    let pt = Point {
        x: vec![3.0],
        ..Point::default()
    };
    assert_eq!(ev(&g, s.phi[1], &pt), 0.25);
}

#[test]
fn functions_of_states_are_coefficients() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let sx = g.func(Func::Sin, v.x);
    let e = g.mul(sx, v.t1);
    let s = split(&mut g, e).expect("affine");
    assert_eq!(s.phi[1], sx, "the coefficient is the node itself");
    assert!(is_zero(&g, s.sigma));

    // sin(x + θ1 − θ1) is a function of x only.
    let a = g.add(v.x, v.t1);
    let b = g.sub(a, v.t1);
    let f = g.func(Func::Sin, b);
    let e = g.mul(f, v.t2);
    let s = split(&mut g, e).expect("affine");
    assert_eq!(s.phi[2], sx);
}

#[test]
fn functions_of_uncertain_variables_are_nonlinear() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let e = g.func(Func::Sin, v.t1);
    assert_nonlinear(&mut g, e, Var::param(1), "sin", e);
    let e2 = g.mul(v.x, e);
    assert_nonlinear(&mut g, e2, Var::param(1), "sin", e);
    let e = g.min(v.t1, v.x);
    assert_nonlinear(&mut g, e, Var::param(1), "min", e);
    let e = g.max(v.x, v.u);
    assert_nonlinear(&mut g, e, Var::input(0), "max", e);
    let e = g.pow(v.x, v.r1);
    assert_nonlinear(&mut g, e, Var::rate(1), "pow", e);
    let e = g.powi(v.t2, 3);
    assert_nonlinear(&mut g, e, Var::param(2), "powi 3", e);
    let e = g.powi(v.t2, -1);
    assert_nonlinear(&mut g, e, Var::param(2), "powi -1", e);
    let e = g.func(Func::Abs, v.t3);
    assert_nonlinear(&mut g, e, Var::param(0), "abs", e);
}

#[test]
fn uncertain_vars_are_listed_in_order() {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let a = g.mul(v.r1, v.t2);
    let b = g.add(a, v.u);
    let c = g.add(b, v.x);
    let e = g.sub(c, v.t3);
    assert_eq!(
        uncertain_vars_in(&g, e),
        vec![Var::input(0), Var::param(0), Var::param(2), Var::rate(1)]
    );
    assert!(uncertain_vars_in(&g, v.x).is_empty());
}

// ---------------------------------------------------------------------------------------------------------
// 5. Determinism.

fn acc_strings() -> Vec<String> {
    let mut g = Graph::new();
    let acc = Acc::new(&mut g);
    let e = acc.hdot_alpha(&mut g);
    let s = affine_split(&mut g, e, 4, 1).expect("affine");
    let mut out: Vec<String> = s
        .phi
        .iter()
        .chain([&s.sigma])
        .chain(&s.tau)
        .chain(&s.psi)
        .map(|&c| g.display(c, &name).to_string())
        .collect();
    out.push(g.len().to_string());
    out
}

/// The displayed splits of the first expressions of the property-test generator (products of sums, where
/// several terms of one product land on the same monomial, so the summation order shows).
fn generated_strings() -> Vec<String> {
    let mut rng = Rng::new(0xD5);
    let mut g = Graph::new();
    let mut out = Vec::new();
    for _ in 0..40 {
        let e = AffGen {
            g: &mut g,
            rng: &mut rng,
        }
        .aff(3);
        let s = affine_split(&mut g, e, P, M).expect("affine");
        out.extend(
            all_coeffs(&s)
                .iter()
                .map(|&c| g.display(c, &name).to_string()),
        );
    }
    out.push(g.len().to_string());
    out
}

/// Cases where the order of the terms matters: a monomial produced twice by one product, and the variable
/// named by an error when several reach a function.
fn order_sensitive_strings() -> Vec<String> {
    let mut g = Graph::new();
    let v = vars(&mut g);
    let y = g.var(Var::state(1));
    let mut out = Vec::new();
    // (θ0 + x)(θ0 + y) − θ0² + (u0 + x)(θ1 + y)(… affine): φ0 = x + y in some order.
    let a = g.add(v.t3, v.x);
    let b = g.add(v.t3, y);
    let ab = g.mul(a, b);
    let sq = g.powi(v.t3, 2);
    let e = g.sub(ab, sq);
    let c = g.add(v.u, v.x);
    let d = g.add(v.t1, y);
    let cd = g.mul(c, d);
    let e = g.add(e, cd);
    let s = split(&mut g, e).expect("affine");
    out.extend(
        all_coeffs(&s)
            .iter()
            .map(|&c| g.display(c, &name).to_string()),
    );
    // sin(θ2 + u1 + θ̇1 + θ0).
    let arg = g.add(v.t2, v.u1);
    let arg = g.add(arg, v.r1);
    let arg = g.add(arg, v.t3);
    let e = g.func(Func::Sin, arg);
    out.push(format!("{:?}", split(&mut g, e)));
    // θ2 θ1 + u1 u0 + θ̇1 θ0: three disallowed products from one sum.
    let p1 = g.mul(v.t2, v.t1);
    let p2 = g.mul(v.u1, v.u);
    let p3 = g.mul(v.r1, v.t3);
    let e = g.add(p3, p2);
    let e = g.add(e, p1);
    out.push(format!("{:?}", split(&mut g, e)));
    out
}

#[test]
fn split_is_deterministic() {
    let a = acc_strings();
    let b = generated_strings();
    let c = order_sensitive_strings();
    for _ in 0..5 {
        assert_eq!(a, acc_strings());
        assert_eq!(b, generated_strings());
        assert_eq!(c, order_sensitive_strings());
    }
    assert_eq!(
        c[0], "x0 + x1",
        "phi_0 sums the products' terms left to right"
    );
    // Inputs come first in the order of `Var`.
    assert!(
        c[c.len() - 2].contains("Nonlinear { var: Var { kind: Input, index: 1 }"),
        "{}",
        c[c.len() - 2]
    );
    // The lowest-id offending product is reported, though it was added last.
    assert!(
        c[c.len() - 1].contains(
            "Product { a: Var { kind: Param, index: 1 }, b: Var { kind: Param, index: 2 } }"
        ),
        "{}",
        c[c.len() - 1]
    );
    // And idempotent on one graph: the same ids.
    let mut g = Graph::new();
    let acc = Acc::new(&mut g);
    let e = acc.hdot_alpha(&mut g);
    let s1 = affine_split(&mut g, e, 4, 1).expect("affine");
    let n = g.len();
    let s2 = affine_split(&mut g, e, 4, 1).expect("affine");
    assert_eq!(s1, s2);
    assert_eq!(g.len(), n, "a second split adds no nodes");
}

/// The messages of [`NotAffine`], word for word: the reason between the common prefix and the node.
#[test]
fn not_affine_messages() {
    let nonlinear = NotAffine {
        node: Id(7),
        reason: NotAffineReason::Nonlinear {
            var: Var::param(1),
            func: "sin".to_string(),
        },
    };
    assert_eq!(
        nonlinear.to_string(),
        "not affine in the uncertain variables: theta[1] reaches the non-affine function `sin` (node 7)"
    );
    let product = NotAffine {
        node: Id(3),
        reason: NotAffineReason::Product {
            a: Var::input(0),
            b: Var::rate(2),
        },
    };
    assert_eq!(
        product.to_string(),
        "not affine in the uncertain variables: product u[0]·theta_dot[2] (node 3)"
    );
}
