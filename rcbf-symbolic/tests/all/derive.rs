//! `derive` on the adaptive-cruise-control model of the paper, built by hand, against hand-derived formulas.
//!
//! States x = (v, d); input u; parameters θ = (f0, f1, f2, vl); constants (m, tc, gamma), and the argument of
//! α as constant 3:
//!   f = [−(f0 + f1 v + f2 v²)/m, vl − v],  g = [[1/m], [0]],  h = d − tc (v − vl),  α(h) = gamma·h,
//!   V = (v − 24)², α_V(V) = 5 V.
//! Hand derivation: ∂h/∂v = −tc, ∂h/∂d = 1, so
//!   L_f h = tc (f0 + f1 v + f2 v²)/m + vl − v,  L_g h = −tc/m,  ∂h/∂θ = [0, 0, 0, tc],  rate term = tc·vl_dot;
//!   L_f V = −2 (v − 24)(f0 + f1 v + f2 v²)/m,  L_g V = 2 (v − 24)/m.

use crate::common;

use common::Rng;
use rcbf_symbolic::{
    derive, eval_f64, BarrierDecl, Env, Graph, Id, Limits, LyapunovDecl, SymModel, Var,
};

fn acc() -> SymModel {
    let mut g = Graph::new();
    let v = g.var(Var::state(0));
    let d = g.var(Var::state(1));
    let [f0, f1, f2, vl] = [0, 1, 2, 3].map(|i| g.var(Var::param(i)));
    let m = g.var(Var::constant(0));
    let tc = g.var(Var::constant(1));
    let gamma = g.var(Var::constant(2));
    let arg = Var::constant(3);
    let argv = g.var(arg);

    // f
    let f1v = g.mul(f1, v);
    let v2 = g.powi(v, 2);
    let f2v2 = g.mul(f2, v2);
    let s = g.add(f0, f1v);
    let s = g.add(s, f2v2);
    let ns = g.neg(s);
    let fv = g.div(ns, m);
    let fd = g.sub(vl, v);
    // g
    let one = g.num(1.0);
    let g0 = g.div(one, m);
    let g1 = g.num(0.0);
    // barrier
    let rel = g.sub(v, vl);
    let trel = g.mul(tc, rel);
    let h = g.sub(d, trel);
    let alpha = g.mul(gamma, argv);
    // Lyapunov
    let vd = g.num(24.0);
    let e = g.sub(v, vd);
    let lv = g.powi(e, 2);
    let five = g.num(5.0);
    let alpha_v = g.mul(five, argv);

    SymModel {
        graph: g,
        n_state: 2,
        n_input: 1,
        n_param: 4,
        n_const: 3,
        f: vec![fv, fd],
        g: vec![g0, g1],
        barriers: vec![BarrierDecl {
            name: "ttc".into(),
            h,
            alpha,
            arg,
        }],
        lyapunov: Some(LyapunovDecl {
            name: "speed".into(),
            v: lv,
            alpha: alpha_v,
            arg,
        }),
    }
}

struct Point {
    x: [f64; 2],
    th: [f64; 4],
    thd: [f64; 4],
    c: [f64; 4],
}

impl Point {
    fn eval(&self, g: &Graph, e: Id) -> f64 {
        eval_f64(
            g,
            e,
            &Env {
                x: &self.x,
                u: &[0.0],
                theta: &self.th,
                theta_dot: &self.thd,
                consts: &self.c,
            },
        )
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn acc_lie_derivatives_match_hand_derivation() {
    let mut model = acc();
    let orig = model.clone();
    let der = derive(&mut model, Limits::default());
    assert!(!der.any_limit_hit);
    assert_eq!(der.barriers.len(), 1);
    assert_eq!(der.f.len(), 2);
    assert_eq!(der.g.len(), 2);
    let b = &der.barriers[0];
    assert_eq!(b.lg_h.len(), 1);
    assert_eq!(b.dh_dtheta.len(), 4);
    let l = der.lyapunov.as_ref().expect("lyapunov");
    let g = &model.graph;

    // The structurally zero entries are exactly zero nodes.
    for i in 0..3 {
        assert_eq!(g.num_value(b.dh_dtheta[i]), Some(0.0), "dh/dθ{i}");
    }
    assert_eq!(g.num_value(der.g[1]), Some(0.0));

    let mut rng = Rng::new(2024);
    for _ in 0..500 {
        let p = Point {
            x: [rng.range(-5.0, 40.0), rng.range(-10.0, 200.0)],
            th: [
                rng.range(0.05, 0.15),
                rng.range(4.0, 6.0),
                rng.range(0.2, 0.3),
                rng.range(10.0, 16.0),
            ],
            thd: [
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-0.5, 0.5),
            ],
            // m, tc, gamma vary too, so that a formula that baked a default value in would fail; the fourth
            // slot (the α argument) gets garbage: derived quantities must not read it.
            c: [
                rng.range(1000.0, 2500.0),
                rng.range(0.5, 3.0),
                rng.range(0.1, 5.0),
                f64::NAN,
            ],
        };
        let ([v, d], [f0, f1, f2, vl], [m, tc, gamma, _]) = (p.x, p.th, p.c);
        let fr = f0 + f1 * v + f2 * v * v;
        let h = d - tc * (v - vl);
        let lf_h = tc * fr / m + vl - v;
        let checks = [
            ("f[v]", p.eval(g, der.f[0]), -fr / m),
            ("f[d]", p.eval(g, der.f[1]), vl - v),
            ("g[v]", p.eval(g, der.g[0]), 1.0 / m),
            ("g[d]", p.eval(g, der.g[1]), 0.0),
            ("h", p.eval(g, b.h), h),
            ("alpha(h)", p.eval(g, b.alpha_h), gamma * h),
            ("L_f h", p.eval(g, b.lf_h), lf_h),
            ("L_g h", p.eval(g, b.lg_h[0]), -tc / m),
            ("dh/dvl", p.eval(g, b.dh_dtheta[3]), tc),
            (
                "L_f h + alpha(h)",
                p.eval(g, b.lf_h_alpha),
                lf_h + gamma * h,
            ),
            ("rate term", p.eval(g, b.rate_term), tc * p.thd[3]),
            ("V", p.eval(g, l.v), (v - 24.0).powi(2)),
            ("alpha(V)", p.eval(g, l.alpha_v), 5.0 * (v - 24.0).powi(2)),
            ("L_f V", p.eval(g, l.lf_v), -2.0 * (v - 24.0) * fr / m),
            ("L_g V", p.eval(g, l.lg_v[0]), 2.0 * (v - 24.0) / m),
            (
                "L_f V + alpha(V)",
                p.eval(g, l.lf_v_alpha),
                -2.0 * (v - 24.0) * fr / m + 5.0 * (v - 24.0).powi(2),
            ),
        ];
        for (what, got, want) in checks {
            assert!(
                close(got, want),
                "{what}: derived {got}, hand-derived {want} at x={:?} θ={:?} c={:?}",
                p.x,
                p.th,
                p.c
            );
        }
        // The simplified f and g evaluate like the declared ones.
        for i in 0..2 {
            assert!(close(p.eval(&orig.graph, orig.f[i]), p.eval(g, der.f[i])));
            assert!(close(p.eval(&orig.graph, orig.g[i]), p.eval(g, der.g[i])));
        }
    }
    // derive writes the simplified f and g back into the model.
    assert_eq!(model.f, der.f);
    assert_eq!(model.g, der.g);
}

#[test]
fn derive_is_deterministic() {
    let show = |m: &SymModel, ids: &[Id]| -> Vec<String> {
        ids.iter()
            .map(|&i| m.graph.display(i, &|v: Var| format!("{v:?}")).to_string())
            .collect()
    };
    let run = || {
        let mut m = acc();
        let d = derive(&mut m, Limits::default());
        let b = &d.barriers[0];
        let mut ids = vec![b.h, b.alpha_h, b.lf_h, b.lf_h_alpha, b.rate_term];
        ids.extend(&b.lg_h);
        ids.extend(&b.dh_dtheta);
        show(&m, &ids)
    };
    let a = run();
    assert_eq!(a, run());
    // and the readable forms are what the hand derivation says, structurally.
    assert!(a[6..9].iter().all(|s| s == "0"), "{a:?}");
}

#[test]
fn barrier_without_input_action_has_zero_lg_h() {
    // h = d only: ḋ = vl − v has no input, so L_g h must be the zero node (codegen rejects such barriers).
    let mut model = acc();
    let d = model.graph.var(Var::state(1));
    model.barriers[0].h = d;
    let der = derive(&mut model, Limits::default());
    let b = &der.barriers[0];
    assert_eq!(model.graph.num_value(b.lg_h[0]), Some(0.0));
    assert_ne!(model.graph.num_value(b.lf_h), Some(0.0));
}
