//! Literals and declared boxes are rounded from their decimal text: an inexact literal is never folded as
//! its `f64` (`3.0000000000000001*a` is not `3*a`, `0.99999999999999999*a` is not `a`, `1e-400*a` is not `0`),
//! the generated interval code encloses it, and a declared parameter box contains the declared decimal
//! interval (checked against the exact rationals with integer-exact FMA residuals).

use rcbf_interval::Interval;
use rcbf_symbolic::{eval_f64, eval_interval, Env};

const MODEL: &str = "
    pub model Lits {
        state a, b;
        input u in [-0.3, 0.3];
        param f0 in [0.05, 0.15], rate in [-0.1, 0.1];
        f = [3.0000000000000001*a + f0, 0.99999999999999999*b];
        g = [[1], [1e-400*a + 1]];
        barrier h = 1 - a^2 - b^2, alpha(h) = h;
    }
";

#[test]
fn the_three_literals_do_not_fold() {
    let ts: proc_macro2::TokenStream = MODEL.parse().unwrap();
    let models = rcbf_codegen::analyse(ts).unwrap();
    let (l, d) = &models[0];
    let g = &l.sym.graph;
    let x = [Interval::ONE, Interval::ONE];
    let theta = [Interval::ZERO];
    let env = Env {
        x: &x,
        u: &[],
        theta: &theta,
        theta_dot: &[],
        consts: &[],
    };
    let f0 = eval_interval(g, d.f[0], &env);
    assert!(
        f0.lo <= 3.0 && f0.hi >= 3.0f64.next_up(),
        "3.0000000000000001*a + f0 = {f0}"
    );
    let f1 = eval_interval(g, d.f[1], &env);
    assert!(
        f1.lo <= 1.0f64.next_down() && f1.hi >= 1.0,
        "0.99999999999999999*b = {f1}"
    );
    let g1 = eval_interval(g, d.g[1], &env);
    assert!(g1.lo <= 1.0 && g1.hi > 1.0, "1e-400*a + 1 = {g1}");
    // Point evaluation uses the nearest f64s.
    let xp = [1.0, 1.0];
    let tp = [0.0];
    let envp = Env {
        x: &xp,
        u: &[],
        theta: &tp,
        theta_dot: &[],
        consts: &[],
    };
    assert_eq!(eval_f64(g, d.f[0], &envp), 3.0);
    assert_eq!(eval_f64(g, d.f[1], &envp), 1.0);
    assert_eq!(eval_f64(g, d.g[1], &envp), 1.0);
    // The derivation keeps the literals as written.
    let text = rcbf_codegen::derivations(MODEL).unwrap().join("\n");
    for t in ["3.0000000000000001", "0.99999999999999999", "1e-400"] {
        assert!(text.contains(t), "{t} missing from the derivation:\n{text}");
    }
}

#[test]
fn generated_code_encloses_the_literals() {
    let code = rcbf_codegen::expand_to_string(MODEL).unwrap();
    let all = intervals(&code);
    for pair in [
        (3.0, 3.0f64.next_up()),
        (1.0f64.next_down(), 1.0),
        (0.0, f64::from_bits(1)),
    ] {
        assert!(
            all.contains(&pair),
            "Interval::new{pair:?} missing from the generated code"
        );
    }
}

/// The `f64` pairs of every `Interval::new(lo, hi)` with literal endpoints in `code`.
fn intervals(code: &str) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(i) = code[at..].find("Interval::new(") {
        at += i + "Interval::new(".len();
        if let Some(p) = pair_at(&code[at..]) {
            out.push(p);
        }
    }
    out
}

/// The two `f64` literals before the `)` that closes an `Interval::new(` ending just before `rest`.
fn pair_at(rest: &str) -> Option<(f64, f64)> {
    let mut depth = 1;
    let mut end = None;
    for (i, c) in rest.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            _ => {}
        }
        if depth == 0 {
            end = Some(i);
            break;
        }
    }
    let parts: Vec<f64> = rest[..end?]
        .split(',')
        .filter(|p| !p.trim().is_empty())
        .map(|p| {
            let p: String = p
                .chars()
                .filter(|c| !"() ".contains(*c) && !c.is_whitespace())
                .collect();
            p.trim_end_matches("f64").parse().ok()
        })
        .collect::<Option<Vec<f64>>>()?;
    (parts.len() == 2).then(|| (parts[0], parts[1]))
}

/// The `Interval::new(lo, hi)` of the generated `fn name` (the first one after it).
fn box_of(code: &str, name: &str) -> (f64, f64) {
    let at = code
        .find(&format!("fn {name}"))
        .unwrap_or_else(|| panic!("no fn {name}"));
    let rest = &code[at..];
    let start = rest.find("Interval::new(").unwrap() + "Interval::new(".len();
    pair_at(&rest[start..]).unwrap_or_else(|| panic!("no literal box in fn {name}"))
}

#[test]
fn declared_boxes_contain_the_decimal_interval() {
    let code = rcbf_codegen::expand_to_string(MODEL).unwrap();
    // param f0 in [0.05, 0.15]: lo <= 1/20 and hi >= 3/20 exactly. `20 * v - k` is computed by one FMA; its
    // exact value is a nonzero integer multiple of a power of two, so the rounded result has its sign.
    let (lo, hi) = box_of(&code, "default_param_box");
    assert!(
        20.0f64.mul_add(lo, -1.0) < 0.0,
        "param box lo {lo:e} above 0.05"
    );
    assert!(
        20.0f64.mul_add(hi, -3.0) > 0.0,
        "param box hi {hi:e} below 0.15"
    );
    // Tightest: one ulp around the decimal.
    // 0.05f64 is above 1/20 and 0.15f64 below 3/20, so the box is one ulp wider than the nearest f64s.
    assert_eq!((lo.next_up(), hi.next_down()), (0.05, 0.15));
    // rate in [-0.1, 0.1]: outward.
    let (lo, hi) = box_of(&code, "default_rate_box");
    assert!(10.0f64.mul_add(lo, 1.0) < 0.0 && 10.0f64.mul_add(hi, -1.0) > 0.0);
    // input u in [-0.3, 0.3]: inward, a limit the controller must respect.
    let (lo, hi) = box_of(&code, "default_input_box");
    assert!(10.0f64.mul_add(lo, 3.0) > 0.0 && 10.0f64.mul_add(hi, -3.0) < 0.0);
    // 0.3f64 is below 3/10: the nearest f64s are already inside.
    assert_eq!((lo, hi), (-0.3, 0.3));
}

#[test]
fn an_input_box_without_an_f64_is_an_error() {
    let src = MODEL.replace("input u in [-0.3, 0.3]", "input u in [0.1, 0.1]");
    let err = rcbf_codegen::expand_to_string(&src).unwrap_err();
    assert!(err.contains("contains no f64"), "{err}");
    // An exact degenerate box is fine.
    let src = MODEL.replace("input u in [-0.3, 0.3]", "input u in [0.5, 0.5]");
    assert!(rcbf_codegen::expand_to_string(&src).is_ok());
}

#[test]
fn a_literal_beyond_f64_is_an_error() {
    let src = MODEL.replace("1e-400*a", "1e400*a");
    let err = rcbf_codegen::expand_to_string(&src).unwrap_err();
    assert!(err.contains("too large for an f64"), "{err}");
}

#[test]
fn bounds_inverted_below_f64_resolution_are_an_error() {
    let src = MODEL.replace("[0.05, 0.15]", "[0.10000000000000001, 0.1]");
    let err = rcbf_codegen::expand_to_string(&src).unwrap_err();
    assert!(err.contains("with lo <= hi"), "{err}");
    // The other order is a valid (narrow) box, enclosed outward.
    let src = MODEL.replace("[0.05, 0.15]", "[0.1, 0.10000000000000001]");
    let code = rcbf_codegen::expand_to_string(&src).unwrap();
    let (lo, hi) = box_of(&code, "default_param_box");
    assert!(10.0f64.mul_add(lo, -1.0) < 0.0 && hi >= 0.1);
}
