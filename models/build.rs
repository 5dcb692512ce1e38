//! Writes the synthetic benchmark family (`src/synthetic.rs` includes it): one `rcbf_model!` declaration per
//! number of uncertain parameters p in P_FAMILY, each with the same structure, so that the benchmark of the
//! control step against p (`benches/control.rs`) measures the cost of p alone.
//!
//! Model `SyntheticP<p>`: states x1, x2; input u ∈ [-10, 10]; parameters t0..t{p-1} ∈ [0.9, 1.1] with rates
//! in [-0.1, 0.1];
//!   ẋ1 = x2,
//!   ẋ2 = -(1/p) Σ_i t_i sin(x1 + t_i/2 + i/p) - x2/2 + (1 + (1/(10 p)) Σ_i t_i) u,
//!   h = 2 - x1 - x2/2 - (1/(5 p)) Σ_i t_i  (depends on θ: the rate term is non-zero),
//!   V = x1² + x2², α(h) = h, α_V(V) = V.
//! Every uncertain quantity (q = L_f h + α(h) + ∂h/∂θ·θ̇, L_g h, L_f V + α_V(V), L_g V) is a sum of p terms, one
//! per parameter, with no products of such sums: each Jacobian column has constant size, so the natural
//! enclosure, the Jacobian and the forms of the default bounding can all be computed in time linear in p.
//! Each t_i occurs twice in its drift term, so the drift is not in single-use form and the Jacobian-based
//! forms do work (an affine model would be bounded exactly by its single-use rewrite).

use std::fmt::Write as _;

const P_FAMILY: [usize; 4] = [1, 4, 16, 64];

fn sum(p: usize, term: impl Fn(usize) -> String) -> String {
    (0..p).map(term).collect::<Vec<_>>().join(" + ")
}

fn main() {
    let mut out = String::new();
    for p in P_FAMILY {
        let params: String = (0..p)
            .map(|i| format!("        param t{i} in [0.9, 1.1], rate in [-0.1, 0.1];\n"))
            .collect();
        let drift = sum(p, |i| format!("t{i}*sin(x1 + t{i}/2 + {i}/{p})"));
        let ts = sum(p, |i| format!("t{i}"));
        writeln!(
            out,
            "rcbf::rcbf_model! {{\n    /// The synthetic benchmark model with p = {p} uncertain parameters (see `build.rs`).\n    \
             pub model SyntheticP{p} {{\n        state x1, x2;\n        input u in [-10.0, 10.0];\n{params}        \
             f = [x2, -({drift})/{p} - x2/2];\n        g = [[0], [1 + ({ts})/(10*{p})]];\n        \
             barrier safe = 2 - x1 - x2/2 - ({ts})/(5*{p}), alpha(h) = h;\n        \
             lyapunov energy = x1^2 + x2^2, alpha(V) = V;\n    }}\n}}\n"
        )
        .unwrap();
    }
    let dir = std::env::var("OUT_DIR").expect("cargo sets OUT_DIR");
    std::fs::write(format!("{dir}/synthetic.rs"), out).expect("write synthetic.rs");
    println!("cargo::rerun-if-changed=build.rs");
}
