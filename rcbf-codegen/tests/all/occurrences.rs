//! Does an occurrence-minimising extraction narrow anything? For every quantity the generated code bounds
//! (the derived pieces of every barrier and Lyapunov function, and every `bound` item) of every model in
//! `models/` and of the integration tests' `Zoo`, compare the number of occurrences of the uncertain variables after the default (smallest-term)
//! simplification with the number after `simplify_occurrences`. The issue asks for the tightness-aware cost
//! only where it measurably narrows enclosures; this test records that, with the present rule set, it never
//! reduces an occurrence count, so code generation keeps the smallest-term extraction (and relies on the
//! affine single-use rewrite, `single_use_form`, for tightness). If a rule change makes the two differ, the
//! test fails and the decision must be revisited.

use rcbf_symbolic::{occurrences, simplify_occurrences, Limits, Var, VarKind};

#[test]
fn occurrence_cost_never_beats_smallest_term_on_the_models() {
    let uncertain = |v: Var| matches!(v.kind, VarKind::Param | VarKind::Rate);
    let mut compared = 0;
    let mut better = Vec::new();
    for src in [
        include_str!("../../../models/src/acc.rs"),
        include_str!("../../../models/src/zoo.rs"),
        include_str!("../../../tests/it/zoo_model.rs"),
    ] {
        for body in rcbf_codegen::find_invocations(src).expect("parse") {
            for (mut l, d) in rcbf_codegen::analyse(body).expect("analyse") {
                let mut qs = Vec::new();
                for b in &d.barriers {
                    qs.extend([b.h, b.lf_h, b.lf_h_alpha, b.rate_term]);
                    qs.extend(&b.lg_h);
                    qs.extend(&b.dh_dtheta);
                }
                if let Some(v) = &d.lyapunov {
                    qs.extend([v.v, v.lf_v, v.lf_v_alpha]);
                    qs.extend(&v.lg_v);
                }
                for &(e, _) in &l.bounds {
                    qs.push(rcbf_symbolic::simplify(&mut l.sym.graph, e, Limits::default()).0);
                }
                for q in qs {
                    let g = &mut l.sym.graph;
                    let before: u64 = occurrences(g, q, &uncertain).values().sum();
                    let alt = simplify_occurrences(g, q, Limits::default());
                    let after: u64 = occurrences(g, alt, &uncertain).values().sum();
                    assert!(after <= before);
                    compared += 1;
                    if after < before {
                        better.push(format!("{before} -> {after}"));
                    }
                }
            }
        }
    }
    eprintln!(
        "compared {compared} quantities; fewer occurrences in {}",
        better.len()
    );
    assert!(compared >= 40, "only {compared} quantities compared");
    assert!(
        better.is_empty(),
        "the occurrence cost now helps: {better:?}"
    );
}
