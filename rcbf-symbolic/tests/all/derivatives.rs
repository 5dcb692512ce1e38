//! `Differentiator::diff` against central finite differences of `eval_f64`, on random expressions that use
//! every node kind, plus exact checks of individual rules.
//!
//! # Tolerance
//!
//! For a variable z the step is ε = 1e-5·max(1, |z|) and the finite difference
//! fd(ε) = (f(z + ε) − f(z − ε)) / (2ε). Its error has two parts:
//!
//! * truncation: fd(ε) − f'(z) = ε² f'''(ξ)/6, about 1.7e-11·|f'''| for |z| ≤ 1;
//! * rounding: each evaluation of f carries an error of a few u·M, with u = 2^-53 and M the largest magnitude
//!   of an intermediate value (≥ |f|), so the quotient carries about u·M/ε ≈ 1.1e-11·M.
//!
//! We accept |d − fd(ε/2)| ≤ 1e-5·(1 + |d| + |f|) + 64·u·M/ε. The first term exceeds the truncation error by
//! six orders of magnitude whenever |f'''| ≲ 1e5·(1 + |f'| + |f|), and the second covers rounding with a
//! factor 64 of error growth. A wrong derivative (a sign, a missing term, a factor) is off by O(|f'|) and fails.
//!
//! A point is skipped (and counted) when the comparison is not meaningful:
//! * a value is non-finite or huge (|f| > 1e8 or M > 1e8);
//! * a kink argument (of `abs`, `sign`, `min`, `max`) changes sign or is zero across z − ε, z, z + ε;
//! * the difference quotients with ε and ε/2 disagree beyond the tolerance (f is not smooth on the scale of
//!   the step, e.g. near a pole of `tan` or of a division): this only tests the finite differences, never the
//!   symbolic derivative, so it cannot hide a wrong `diff`.
//!
//! The test asserts that fewer than 20 % of the (point, variable) pairs are skipped.

use crate::common;

use common::*;
use rcbf_symbolic::{Differentiator, Func, Graph, Id, Node, Var};

const U: f64 = 1.0 / 9_007_199_254_740_992.0; // 2^-53

#[derive(Default, Debug)]
struct Stats {
    checked: usize,
    nonfinite: usize,
    kink: usize,
    rough: usize,
    /// Checked pairs with |f'| ≥ 0.01·(1 + |f|), where a 1 % error of the derivative exceeds the tolerance.
    significant: usize,
}

/// Compare `diff` with finite differences for one random expression; `scale` multiplies the symbolic
/// derivative (1 for the real test; ≠ 1 to show that the harness detects a wrong derivative). Returns the number
/// of mismatches; with `strict`, the first mismatch panics with a description instead.
fn check_expression(
    seed: u64,
    stats: &mut Stats,
    points: usize,
    used: &mut [usize; 20],
    scale: f64,
    strict: bool,
) -> usize {
    let mut rng = Rng::new(seed);
    let mut g = Graph::new();
    let gen = {
        let mut gen = Gen::new(&mut g, &mut rng);
        let r = gen.generate();
        for (u, k) in used.iter_mut().zip(gen.used) {
            *u += k;
        }
        r
    };
    let mut diff = Differentiator::new();
    let ds: Vec<Id> = VARS
        .iter()
        .map(|&v| diff.diff(&mut g, gen.root, v))
        .collect();
    let mut fx_roots = vec![gen.root];
    fx_roots.extend(&gen.kinks);
    let nk = gen.kinks.len();
    let mut prng = Rng::new(seed ^ 0x5EED);
    let mut mismatches = 0;
    for _ in 0..points {
        let z = point(&mut prng);
        let mut roots = fx_roots.clone();
        roots.extend(&ds);
        let at_z = eval_many_at(&g, &roots, &z);
        let f = at_z[0];
        let kinks_z = &at_z[1..1 + nk];
        let m = max_intermediate(&g, gen.root, &z);
        for j in 0..3 {
            let d = at_z[1 + nk + j] * scale;
            if !f.is_finite() || f.abs() > 1e8 || m.is_nan() || m > 1e8 {
                stats.nonfinite += 1;
                continue;
            }
            let eps = 1e-5 * z[j].abs().max(1.0);
            let shifted = |h: f64| {
                let (mut zp, mut zm) = (z, z);
                zp[j] += h;
                zm[j] -= h;
                let step = zp[j] - zm[j];
                (
                    eval_many_at(&g, &fx_roots, &zp),
                    eval_many_at(&g, &fx_roots, &zm),
                    step,
                )
            };
            let (p1, m1, s1) = shifted(eps);
            let (p2, m2, s2) = shifted(eps / 2.0);
            let all_finite = [p1[0], m1[0], p2[0], m2[0]]
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 1e8);
            if !all_finite {
                stats.nonfinite += 1;
                continue;
            }
            let crosses = (0..nk).any(|k| {
                let s = kinks_z[k].signum();
                kinks_z[k] == 0.0
                    || !kinks_z[k].is_finite()
                    || p1[1 + k].signum() != s
                    || m1[1 + k].signum() != s
                    || p1[1 + k] == 0.0
                    || m1[1 + k] == 0.0
            });
            if crosses {
                stats.kink += 1;
                continue;
            }
            let fd1 = (p1[0] - m1[0]) / s1;
            let fd2 = (p2[0] - m2[0]) / s2;
            let tol = |d: f64| 1e-5 * (1.0 + d.abs() + f.abs()) + 64.0 * U * m / (eps / 2.0);
            if (fd1 - fd2).abs() > tol(fd2) {
                stats.rough += 1;
                continue;
            }
            stats.checked += 1;
            if fd2.abs() >= 0.01 * (1.0 + f.abs()) {
                stats.significant += 1;
            }
            let ok = d.is_finite() && (d - fd2).abs() <= tol(d);
            if !ok {
                mismatches += 1;
            }
            assert!(
                ok || !strict,
                "seed {seed}: d/d{} of {} at {z:?}: diff gives {d}, finite difference {fd2} (fd with 2ε: {fd1}); \
                 derivative = {}",
                name(VARS[j]),
                g.display(gen.root, &name),
                g.display(ds[j], &name),
            );
        }
    }
    mismatches
}

#[test]
fn random_expressions_match_finite_differences() {
    let (expressions, points) = (80u64, 200);
    let mut stats = Stats::default();
    let mut used = [0usize; 20];
    for seed in 0..expressions {
        check_expression(1000 + seed, &mut stats, points, &mut used, 1.0, true);
    }
    let total = stats.checked + stats.nonfinite + stats.kink + stats.rough;
    assert_eq!(total, expressions as usize * points * 3);
    let skipped = total - stats.checked;
    eprintln!(
        "derivatives: {expressions} expressions x {points} points x 3 variables = {total} pairs; \
         checked {}, skipped {skipped} ({:.1} %: non-finite/huge {}, kink {}, not smooth at step scale {})",
        stats.checked,
        100.0 * skipped as f64 / total as f64,
        stats.nonfinite,
        stats.kink,
        stats.rough
    );
    eprintln!(
        "node kinds drawn: {:?}",
        KINDS.iter().zip(used).collect::<Vec<_>>()
    );
    assert!(
        (skipped as f64) < 0.2 * total as f64,
        "too many skipped points: {stats:?}"
    );
    // Every node kind must have been exercised, several times.
    for (k, &n) in KINDS.iter().zip(&used) {
        assert!(n >= 5, "node kind {k} drawn only {n} times");
    }
}

#[test]
fn the_harness_rejects_a_slightly_wrong_derivative() {
    // The same comparison with every derivative scaled by 1.01 must flag most of the checked pairs whose
    // derivative is not small: the tolerance is tight enough to see a 1 % error.
    let mut stats = Stats::default();
    let mut used = [0usize; 20];
    let mut wrong = 0;
    for seed in 0..20 {
        wrong += check_expression(1000 + seed, &mut stats, 50, &mut used, 1.01, false);
    }
    assert!(
        wrong * 10 >= stats.significant * 9 && stats.significant * 5 > stats.checked,
        "{wrong} mismatches among {} checked ({} significant)",
        stats.checked,
        stats.significant
    );
    eprintln!(
        "wrong derivatives: {wrong} mismatches among {} checked pairs ({} significant)",
        stats.checked, stats.significant
    );
}

fn env_eval(g: &Graph, e: Id, x: f64, y: f64, p: f64) -> f64 {
    eval_at(g, e, &[x, p, y])
}

#[test]
fn cube_gives_three_x_squared() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let e = g.powi(x, 3);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    assert_eq!(g.display(d, &name).to_string(), "3*x^2");
    for &v in &[-2.5, -1.0, 0.0, 0.3, 1.0, 7.0] {
        assert_eq!(env_eval(&g, d, v, 0.0, 0.0), 3.0 * (v * v));
    }
    // With respect to another variable: exactly zero.
    let dy = Differentiator::new().diff(&mut g, e, Var::state(1));
    assert_eq!(g.num_value(dy), Some(0.0));
}

#[test]
fn negative_integer_power() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let e = g.powi(x, -2);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    for &v in &[-2.0, -0.5, 0.25, 3.0] {
        let want = -2.0 / (v * v * v);
        let got = env_eval(&g, d, v, 0.0, 0.0);
        assert!((got - want).abs() <= 1e-15 * want.abs(), "{got} vs {want}");
    }
}

#[test]
fn sign_has_zero_derivative() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let x2 = g.powi(x, 2);
    let arg = g.sub(x2, x);
    let e = g.func(Func::Sign, arg);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    assert_eq!(g.num_value(d), Some(0.0));
}

#[test]
fn abs_derivative_is_sign() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let e = g.func(Func::Abs, x);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    let sign_x = g.func(Func::Sign, x);
    assert_eq!(d, sign_x, "{}", g.display(d, &name));
    assert_eq!(env_eval(&g, d, -3.0, 0.0, 0.0), -1.0);
    assert_eq!(env_eval(&g, d, 0.0, 0.0, 0.0), 0.0);
    assert_eq!(env_eval(&g, d, 2.0, 0.0, 0.0), 1.0);
    // Chain rule through abs: d|3x| = sign(3x)*3.
    let three = g.num(3.0);
    let tx = g.mul(three, x);
    let e = g.func(Func::Abs, tx);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    assert_eq!(env_eval(&g, d, -1.0, 0.0, 0.0), -3.0);
    assert_eq!(env_eval(&g, d, 1.0, 0.0, 0.0), 3.0);
}

#[test]
fn min_and_max_pick_the_active_branch() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let y = g.var(Var::state(1));
    let y2 = g.powi(y, 2);
    let mn = g.min(x, y2);
    let mx = g.max(x, y2);
    let mut dd = Differentiator::new();
    let (mn_x, mn_y) = (
        dd.diff(&mut g, mn, Var::state(0)),
        dd.diff(&mut g, mn, Var::state(1)),
    );
    let (mx_x, mx_y) = (
        dd.diff(&mut g, mx, Var::state(0)),
        dd.diff(&mut g, mx, Var::state(1)),
    );
    // x = 1 < y^2 = 4: min follows x, max follows y^2.
    let (xv, yv) = (1.0, 2.0);
    assert_eq!(env_eval(&g, mn_x, xv, yv, 0.0), 1.0);
    assert_eq!(env_eval(&g, mn_y, xv, yv, 0.0), 0.0);
    assert_eq!(env_eval(&g, mx_x, xv, yv, 0.0), 0.0);
    assert_eq!(env_eval(&g, mx_y, xv, yv, 0.0), 4.0);
    // x = 5 > y^2 = 4: the other way round.
    let xv = 5.0;
    assert_eq!(env_eval(&g, mn_x, xv, yv, 0.0), 0.0);
    assert_eq!(env_eval(&g, mn_y, xv, yv, 0.0), 4.0);
    assert_eq!(env_eval(&g, mx_x, xv, yv, 0.0), 1.0);
    assert_eq!(env_eval(&g, mx_y, xv, yv, 0.0), 0.0);
    // At the tie both give the average of the one-sided derivatives.
    assert_eq!(env_eval(&g, mn_x, 4.0, 2.0, 0.0), 0.5);
    assert_eq!(env_eval(&g, mx_y, 4.0, 2.0, 0.0), 2.0);
}

#[test]
fn min_max_derivative_keeps_the_active_slope_when_the_other_is_huge() {
    // Regression: the symmetric formula ((a' + b') + sign(b - a)(a' - b'))/2 rounded the active slope away when
    // the inactive one was much larger (min(x, 1e20 x) at x = 1 gave 0). The derivative now multiplies each
    // slope by a step that is exactly 0 or 1 away from a tie.
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let big = g.num(1e20);
    let bx = g.mul(big, x);
    let e = g.min(x, bx);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    assert_eq!(env_eval(&g, e, 1.0, 0.0, 0.0), 1.0); // min picks x
    let got = env_eval(&g, d, 1.0, 0.0, 0.0);
    assert_eq!(got, 1.0, "the active slope is lost");
    // With moderate slopes, both branches.
    let ten = g.num(10.0);
    let tx = g.mul(ten, x);
    let e = g.min(x, tx);
    let d = Differentiator::new().diff(&mut g, e, Var::state(0));
    assert_eq!(env_eval(&g, d, 1.0, 0.0, 0.0), 1.0);
    assert_eq!(env_eval(&g, d, -1.0, 0.0, 0.0), 10.0);
}

#[test]
fn tan_derivative_is_one_plus_tan_squared() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let t = g.func(Func::Tan, x);
    let d = Differentiator::new().diff(&mut g, t, Var::state(0));
    let one = g.num(1.0);
    let t2 = g.powi(t, 2);
    let want = g.add(one, t2);
    assert_eq!(d, want, "{}", g.display(d, &name));
    for &v in &[-1.2, -0.3, 0.0, 0.7, 1.4] {
        let got = env_eval(&g, d, v, 0.0, 0.0);
        let sec2 = 1.0 / (v.cos() * v.cos());
        assert!((got - sec2).abs() <= 1e-13 * sec2, "{got} vs {sec2}");
    }
}

#[test]
fn elementary_rules_against_closed_forms() {
    let mut g = Graph::new();
    let x = g.var(Var::state(0));
    let p = g.var(Var::param(0));
    let mut dd = Differentiator::new();
    type ClosedForm = fn(f64, f64) -> f64;
    let cases: Vec<(Id, ClosedForm)> = vec![
        (g.func(Func::Sin, x), |x, _| x.cos()),
        (g.func(Func::Cos, x), |x, _| -x.sin()),
        (g.func(Func::Atan, x), |x, _| 1.0 / (1.0 + x * x)),
        (g.func(Func::Exp, x), |x, _| x.exp()),
        (g.func(Func::Tanh, x), |x, _| 1.0 - x.tanh().powi(2)),
        (
            {
                let xp = g.mul(x, p);
                g.func(Func::Sin, xp)
            },
            |x, p| p * (x * p).cos(),
        ),
        (
            {
                let e = g.func(Func::Exp, x);
                g.pow(e, p) // e^(x p): d/dx = p e^(x p)
            },
            |x, p| p * (x * p).exp(),
        ),
        (
            {
                let a = g.func(Func::Exp, p);
                g.pow(a, x) // e^(p x): d/dx = p e^(p x)
            },
            |x, p| p * (p * x).exp(),
        ),
        (
            {
                let one = g.num(1.0);
                let x2 = g.powi(x, 2);
                let a = g.add(one, x2);
                g.func(Func::Ln, a)
            },
            |x, _| 2.0 * x / (1.0 + x * x),
        ),
        (
            {
                let two = g.num(2.0);
                let s = g.func(Func::Sin, x);
                let a = g.add(two, s);
                g.func(Func::Sqrt, a)
            },
            |x, _| x.cos() / (2.0 * (2.0 + x.sin()).sqrt()),
        ),
        (
            {
                let c = g.func(Func::Cos, x);
                let two = g.num(2.0);
                let den = g.add(two, c);
                g.div(p, den)
            },
            |x, p| p * x.sin() / (2.0 + x.cos()).powi(2),
        ),
    ];
    for (i, (e, want)) in cases.into_iter().enumerate() {
        let d = dd.diff(&mut g, e, Var::state(0));
        for &(xv, pv) in &[(-1.3, 0.4), (0.2, -2.0), (0.9, 1.5)] {
            let got = env_eval(&g, d, xv, 0.0, pv);
            let w = want(xv, pv);
            assert!(
                (got - w).abs() <= 1e-13 * (1.0 + w.abs()),
                "case {i}: d/dx {} = {} at x={xv}, p={pv}: {got} vs {w}",
                g.display(e, &name),
                g.display(d, &name)
            );
        }
    }
}

#[test]
fn derivative_with_respect_to_absent_variable_is_zero_node() {
    let mut rng = Rng::new(77);
    for _ in 0..50 {
        let mut g = Graph::new();
        let e = Gen::new(&mut g, &mut rng).generate().root;
        let d = Differentiator::new().diff(&mut g, e, Var::param(5));
        assert_eq!(g.num_value(d), Some(0.0));
        assert!(matches!(g.node(d), Node::Num(_)));
    }
}
