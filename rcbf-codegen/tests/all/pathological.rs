//! A declaration built to blow up the e-graph still expands, deterministically and within the time budget.
//!
//! The drift and the barrier contain a sum of 48 products c·x_i·x_j·(x_k + c) of four states and a parameter:
//! adjacent terms share factors, so factoring together with the commutativity rules keeps finding new
//! groupings, and the derivatives multiply that by the number of states and parameters. (A product of sums
//! with no shared factors saturates quickly: it is not pathological for this rule set.) The simplification
//! limits (12 iterations, 4000 e-nodes per run, no time limit: `rcbf_symbolic::simplify`) stop
//! every saturation; the extraction never returns a larger term than its input, so the fallback is the
//! unsimplified (structurally differentiated, hash-consed) form. The checks:
//! - at least one simplification stopped at a limit (the case is really pathological);
//! - the expansion succeeds and is identical on a second run (determinism does not depend on the limits being
//!   reached at the same wall-clock time: there is no time limit);
//! - it takes less than 60 s (a hang guard in the dev profile, not a benchmark; the measured time is printed;
//!   the proc macro runs the same code).

use std::time::Instant;

fn pathological_model() -> String {
    // 48 terms c * x_i * x_j * (x_k + c): every adjacent pair shares factors, so `factor` with the commutativity
    // rules keeps finding new groupings.
    let terms: Vec<String> = (0..48)
        .map(|t| {
            let (i, j, k) = (t % 4 + 1, (t / 4) % 4 + 1, (t / 16) % 4 + 1);
            format!("c*x{i}*x{j}*(x{k} + c)")
        })
        .collect();
    let sums = [terms.join(" + ")];
    let prod = sums[0].clone();
    format!(
        "pub model Pathological {{
            state x1, x2, x3, x4;
            input u in [-1.0, 1.0];
            param c in [0.5, 1.5], rate in [-0.1, 0.1];
            f = [x2, x3, x4, -x1 + 1e-6 * ({prod})];
            g = [[0], [0], [0], [1 + c*x1^2]];
            barrier b = 4 - x1^2 - x2^2 - x3^2 - x4^2 + c*({}), alpha(h) = h;
            lyapunov v = x1^2 + x2^2 + x3^2 + x4^2, alpha(V) = V;
        }}",
        sums[0]
    )
}

#[test]
fn pathological_declaration_expands_deterministically_within_budget() {
    let src = pathological_model();
    let t0 = Instant::now();
    let a = rcbf_codegen::expand_to_string(&src).expect("expands");
    let first = t0.elapsed();
    let b = rcbf_codegen::expand_to_string(&src).expect("expands again");
    assert_eq!(a, b, "two expansions differ");
    let ts: proc_macro2::TokenStream = src.parse().unwrap();
    let analysed = rcbf_codegen::analyse(ts).expect("analyses");
    assert!(
        analysed.iter().any(|(_, d)| d.any_limit_hit),
        "no simplification reached a limit: the test model is not pathological"
    );
    eprintln!(
        "pathological model: {} bytes of generated code, first expansion {:.2} s",
        a.len(),
        first.as_secs_f64()
    );
    assert!(
        first.as_secs() < 60,
        "expansion took {first:?} (hang guard)"
    );
}
