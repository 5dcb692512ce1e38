//! The derivation reports: the `DERIVATION` text kept on every generated model, and the full report of
//! `rcbf derive` (readable text or LaTeX), with the affine splits and the Jacobians the enclosure forms use.

use crate::ast::ModelDecl;
use crate::lower::Lowered;
use proc_macro2::Literal;
use rcbf_symbolic::{Derived, Graph, Id, Limits, Var, VarKind};

/// The largest expression tree (in nodes, a shared subexpression counted per use) that the derivation texts
/// print. A DAG's tree can be quadratically or exponentially larger than the DAG (the derivative of a product of
/// n factors prints in O(n²)); larger expressions are summarised by their size.
pub const MAX_PRINTED_TREE: u64 = 20_000;

/// `print(id)`, or a one-line summary when the expression's tree exceeds [`MAX_PRINTED_TREE`] nodes.
fn printable(g: &Graph, id: Id, print: impl FnOnce(Id) -> String) -> String {
    let size = g.tree_size(id);
    if size > MAX_PRINTED_TREE {
        format!(
            "(not printed: an expression tree of {size} nodes, {} distinct)",
            g.dag_size(id)
        )
    } else {
        print(id)
    }
}

/// The declared region as the box the generated `default_region` returns (the outward-rounded `f64` bounds,
/// in state order), for the `rcbf derive` report: `region v in [0, 35], d in [0, 100]`, or in LaTeX the comment
/// `% region v \in [0, 35], ...`. `None` without a region. `name` writes a state's name.
fn region_line(decl: &ModelDecl, name: impl Fn(usize) -> String, latex: bool) -> Option<String> {
    let r = decl.regions.first()?;
    let entries: Vec<String> = decl
        .states
        .iter()
        .enumerate()
        .filter_map(|(j, s)| {
            let e = r.entries.iter().find(|e| e.name == *s)?;
            let (lo, hi) = e.bounds.outer();
            let op = if latex { "\\in" } else { "in" };
            Some(format!("{} {op} [{lo}, {hi}]", name(j)))
        })
        .collect();
    let prefix = if latex { "% " } else { "" };
    Some(format!("{prefix}region {}", entries.join(", ")))
}

/// A human-readable account of what was derived, kept on the generated type as `DERIVATION`.
pub fn derivation_text(l: &Lowered, d: &Derived) -> String {
    let decl = &l.decl;
    let g = &l.sym.graph;
    let names = |v: Var| -> String {
        let i = v.index as usize;
        match v.kind {
            VarKind::State => decl.states[i].to_string(),
            VarKind::Input => decl.inputs[i].name.to_string(),
            VarKind::Param => decl.params[i].name.to_string(),
            VarKind::Rate => format!("d{}/dt", decl.params[i].name),
            VarKind::Const => decl.consts[i].name.to_string(),
        }
    };
    let show = |id: Id| printable(g, id, |id| g.display(id, &names).to_string());
    let mut s = String::new();
    use std::fmt::Write;
    // The region is declared, not derived: the `rcbf derive` report shows it, `DERIVATION` does not (so that
    // two declarations that differ only in their region have the same `DERIVATION`).
    let _ = writeln!(s, "model {}", decl.name);
    for (j, &e) in d.f.iter().enumerate() {
        let _ = writeln!(s, "f[{}] = {}", decl.states[j], show(e));
    }
    let m = decl.inputs.len();
    for (k, &e) in d.g.iter().enumerate() {
        let _ = writeln!(
            s,
            "g[{}, {}] = {}",
            decl.states[k / m],
            decl.inputs[k % m].name,
            show(e)
        );
    }
    for (b, bd) in decl.barriers.iter().zip(&d.barriers) {
        let n = &b.name;
        let _ = writeln!(s, "barrier {n}:");
        let _ = writeln!(s, "  h = {}", show(bd.h));
        let _ = writeln!(s, "  alpha(h) = {}", show(bd.alpha_h));
        let _ = writeln!(s, "  L_f h = {}", show(bd.lf_h));
        for (k, &e) in bd.lg_h.iter().enumerate() {
            let _ = writeln!(s, "  L_g h[{}] = {}", decl.inputs[k].name, show(e));
        }
        for (i, &e) in bd.dh_dtheta.iter().enumerate() {
            let _ = writeln!(s, "  dh/d{} = {}", decl.params[i].name, show(e));
        }
        let _ = writeln!(s, "  L_f h + alpha(h) = {}", show(bd.lf_h_alpha));
    }
    if let (Some(ld), Some(l)) = (&d.lyapunov, decl.lyapunov.first()) {
        let _ = writeln!(s, "lyapunov {}:", l.name);
        let _ = writeln!(s, "  V = {}", show(ld.v));
        let _ = writeln!(s, "  alpha(V) = {}", show(ld.alpha_v));
        let _ = writeln!(s, "  L_f V = {}", show(ld.lf_v));
        for (k, &e) in ld.lg_v.iter().enumerate() {
            let _ = writeln!(s, "  L_g V[{}] = {}", decl.inputs[k].name, show(e));
        }
    }
    s
}

/// `s` as a raw string literal (`r"..."`, `r#"..."#`, ... with enough `#` that no `"` of `s` closes it), so that
/// the pretty-printed expansion shows a multi-line text such as `DERIVATION` on its own lines instead of one
/// escaped line. The literal's value is `s`, byte for byte. A text with a carriage return, which a raw string
/// cannot hold verbatim, is emitted as an ordinary escaped literal.
pub(crate) fn multiline_str_lit(s: &str) -> Literal {
    if s.contains('\r') {
        return Literal::string(s);
    }
    let mut hashes = String::new();
    while s.contains(&format!("\"{hashes}")) {
        hashes.push('#');
    }
    format!("r{hashes}\"{s}\"{hashes}")
        .parse()
        .expect("a raw string literal without a carriage return always lexes")
}

/// The literal's value is the text, and it is raw (multi-line when printed) unless the text has a `\r`.
#[cfg(test)]
#[test]
fn multiline_str_lit_keeps_the_value_and_picks_enough_hashes() {
    use quote::ToTokens;
    let value = |lit: Literal| {
        syn::parse2::<syn::LitStr>(lit.into_token_stream())
            .unwrap()
            .value()
    };
    for s in [
        "",
        "a\nb\n",
        "say \"hi\"\n",
        "\"#\n\"##",
        "tab\tand \\ back\\slash\n",
        "cr\r\n",
    ] {
        let lit = multiline_str_lit(s);
        assert_eq!(value(lit.clone()), s, "{lit}");
        assert_eq!(lit.to_string().starts_with('r'), !s.contains('\r'), "{lit}");
    }
    assert_eq!(multiline_str_lit("\"#x").to_string(), "r##\"\"#x\"##");
    assert_eq!(multiline_str_lit("a\nb").to_string(), "r\"a\nb\"");
}

/// How [`derivation_report`] writes names and expressions.
struct ReportStyle<'a> {
    g: &'a Graph,
    decl: &'a ModelDecl,
    latex: bool,
}

impl ReportStyle<'_> {
    /// A declared name: as declared in text; in LaTeX, one letter as is and longer names in `\mathit{}`.
    fn name(&self, s: &str) -> String {
        if !self.latex || s.chars().count() == 1 {
            s.to_string()
        } else {
            format!("\\mathit{{{s}}}")
        }
    }

    fn var(&self, v: Var) -> String {
        let i = v.index as usize;
        let decl = self.decl;
        match v.kind {
            VarKind::State => self.name(&decl.states[i].to_string()),
            VarKind::Input => self.name(&decl.inputs[i].name.to_string()),
            VarKind::Param => self.name(&decl.params[i].name.to_string()),
            VarKind::Const => self.name(&decl.consts[i].name.to_string()),
            VarKind::Rate if self.latex => {
                format!("\\dot{{{}}}", self.name(&decl.params[i].name.to_string()))
            }
            VarKind::Rate => format!("d{}/dt", decl.params[i].name),
        }
    }

    fn expr(&self, id: Id) -> String {
        let names = |v: Var| self.var(v);
        printable(self.g, id, |id| {
            if self.latex {
                self.g.latex(id, &names).to_string()
            } else {
                self.g.display(id, &names).to_string()
            }
        })
    }

    /// `label = expr` (text, indented) or `label &= expr \\` (a line of an `align*`).
    fn line(&self, s: &mut String, indent: &str, label: &str, id: Id) {
        use std::fmt::Write;
        if self.latex {
            let _ = writeln!(s, "{label} &= {} \\\\", self.expr(id));
        } else {
            let _ = writeln!(s, "{indent}{label} = {}", self.expr(id));
        }
    }

    /// A heading: `barrier ttc:` (text) or a LaTeX comment.
    fn heading(&self, s: &mut String, text: &str) {
        use std::fmt::Write;
        if self.latex {
            let _ = writeln!(s, "% {text}");
        } else {
            let _ = writeln!(s, "{text}:");
        }
    }

    fn param(&self, i: usize) -> String {
        self.name(&self.decl.params[i].name.to_string())
    }

    fn input(&self, k: usize) -> String {
        self.name(&self.decl.inputs[k].name.to_string())
    }

    /// The lines of an affine split: φ, ρ, ψ (if `with_psi`), σ, τ.
    fn split(&self, s: &mut String, sp: &rcbf_symbolic::AffineSplit, with_psi: bool, eq: &str) {
        let (p, m) = (sp.phi.len(), sp.tau.len());
        if self.latex {
            self.heading(s, &format!("affine split {eq}"));
        } else {
            self.heading(s, &format!("  affine split {eq}"));
        }
        let ind = "    ";
        for i in 0..p {
            let lab = if self.latex {
                format!("\\phi_{{{}}}", self.param(i))
            } else {
                format!("phi[{}]", self.param(i))
            };
            self.line(s, ind, &lab, sp.phi[i]);
        }
        for i in 0..p {
            for k in 0..m {
                let lab = if self.latex {
                    format!("\\rho_{{{}, {}}}", self.param(i), self.input(k))
                } else {
                    format!("rho[{}, {}]", self.param(i), self.input(k))
                };
                self.line(s, ind, &lab, sp.rho[i * m + k]);
            }
        }
        if with_psi {
            for i in 0..p {
                let lab = if self.latex {
                    format!("\\psi_{{{}}}", self.param(i))
                } else {
                    format!("psi[{}]", self.param(i))
                };
                self.line(s, ind, &lab, sp.psi[i]);
            }
        }
        let lab = if self.latex { "\\sigma" } else { "sigma" };
        self.line(s, ind, lab, sp.sigma);
        for k in 0..m {
            let lab = if self.latex {
                format!("\\tau_{{{}}}", self.input(k))
            } else {
                format!("tau[{}]", self.input(k))
            };
            self.line(s, ind, &lab, sp.tau[k]);
        }
    }
}

/// The full account of what the macro derives for one model (the `rcbf derive` command): f and g; per barrier
/// h, α(h), L_f h, L_g h, ∂h/∂θ, L_f h + α(h), q = L_f h + α(h) + ∂h/∂θ·θ̇ with its Jacobian with respect to θ
/// and θ̇ (what the remainder, centered and mixed forms use), and for `method = affine` the split (7)
/// φ, ρ, ψ, σ, τ; the same for the Lyapunov function (L_f V, L_g V, ∂V/∂θ, L_f V + α_V(V) and its Jacobian
/// with respect to θ, the split (15)). In readable text, or with `latex` as the lines of a LaTeX `align*`
/// environment. The generated `DERIVATION` constant is the shorter readable part of this.
///
/// # Errors
///
/// The macro's error if `method = affine` is declared for a quantity that is not affine.
pub fn derivation_report(l: &mut Lowered, d: &Derived, latex: bool) -> Result<String, syn::Error> {
    use std::fmt::Write;
    let p = l.decl.params.len();
    let zvars: Vec<Var> = (0..p)
        .map(Var::param)
        .chain((0..p).map(Var::rate))
        .collect();
    let params: Vec<Var> = (0..p).map(Var::param).collect();
    // Every node the report shows is built first (the graph is then only read).
    let mut affine = Vec::new();
    let mut qs = Vec::new();
    for (i, bd) in d.barriers.iter().enumerate() {
        affine.push(if l.barrier_opts[i].affine {
            Some(crate::analyse::barrier_affine_split(l, i, bd)?)
        } else {
            None
        });
        let g = &mut l.sym.graph;
        let q = g.add(bd.lf_h_alpha, bd.rate_term);
        let q = rcbf_symbolic::simplify(g, q, Limits::default()).0;
        let jac = rcbf_symbolic::jacobian(g, &[q], &zvars, Limits::default());
        qs.push((q, jac));
    }
    let mut lyap = None;
    if let Some(ld) = &d.lyapunov {
        let split = match l.lyapunov_opts {
            Some(o) if o.affine => Some(crate::analyse::lyapunov_affine_split(l, ld)?),
            _ => None,
        };
        let g = &mut l.sym.graph;
        let dv = rcbf_symbolic::jacobian(g, &[ld.v], &params, Limits::default());
        let jac = rcbf_symbolic::jacobian(g, &[ld.lf_v_alpha], &params, Limits::default());
        lyap = Some((split, dv, jac));
    }
    let st = ReportStyle {
        g: &l.sym.graph,
        decl: &l.decl,
        latex,
    };
    let decl = &l.decl;
    let (n, m) = (decl.states.len(), decl.inputs.len());
    let state = |j: usize| st.name(&decl.states[j].to_string());
    let mut s = String::new();
    if latex {
        let _ = writeln!(s, "% model {}", decl.name);
        let _ = writeln!(s, "\\begin{{align*}}");
    } else {
        let _ = writeln!(s, "model {}", decl.name);
    }
    if let Some(r) = region_line(decl, state, latex) {
        let _ = writeln!(s, "{r}");
    }
    for (j, &e) in d.f.iter().enumerate() {
        let lab = if latex {
            format!("f_{{{}}}", state(j))
        } else {
            format!("f[{}]", state(j))
        };
        st.line(&mut s, "", &lab, e);
    }
    for (k, &e) in d.g.iter().enumerate().take(n * m) {
        let lab = if latex {
            format!("g_{{{}, {}}}", state(k / m), st.input(k % m))
        } else {
            format!("g[{}, {}]", state(k / m), st.input(k % m))
        };
        st.line(&mut s, "", &lab, e);
    }
    let ind = "  ";
    for (i, (b, bd)) in decl.barriers.iter().zip(&d.barriers).enumerate() {
        let bn = b.name.to_string();
        st.heading(&mut s, &format!("barrier {bn}"));
        // In LaTeX, h carries the barrier's name as a subscript: h_{\mathrm{ttc}}.
        let h = if latex {
            format!("h_{{\\mathrm{{{}}}}}", bn.replace('_', "\\_"))
        } else {
            "h".to_string()
        };
        let lab = |text: &str, tex: String| if latex { tex } else { text.to_string() };
        st.line(&mut s, ind, &h, bd.h);
        st.line(
            &mut s,
            ind,
            &lab("alpha(h)", format!("\\alpha({h})")),
            bd.alpha_h,
        );
        st.line(&mut s, ind, &lab("L_f h", format!("L_f {h}")), bd.lf_h);
        for (k, &e) in bd.lg_h.iter().enumerate() {
            let t = format!("L_g h[{}]", st.input(k));
            st.line(
                &mut s,
                ind,
                &lab(&t, format!("L_{{g_{{{}}}}} {h}", st.input(k))),
                e,
            );
        }
        for (j, &e) in bd.dh_dtheta.iter().enumerate() {
            let t = format!("dh/d{}", st.param(j));
            let tex = format!("\\frac{{\\partial {h}}}{{\\partial {}}}", st.param(j));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        st.line(
            &mut s,
            ind,
            &lab("L_f h + alpha(h)", format!("L_f {h} + \\alpha({h})")),
            bd.lf_h_alpha,
        );
        let (q, jac) = &qs[i];
        st.line(
            &mut s,
            ind,
            &lab(
                "q = L_f h + alpha(h) + dh/dtheta . dtheta/dt",
                format!(
                    "q_{{\\mathrm{{{}}}}} = L_f {h} + \\alpha({h}) + \\frac{{\\partial {h}}}{{\\partial \\theta}} \\dot\\theta",
                    bn.replace('_', "\\_")
                ),
            ),
            *q,
        );
        let qn = if latex {
            format!("q_{{\\mathrm{{{}}}}}", bn.replace('_', "\\_"))
        } else {
            "q".to_string()
        };
        for (z, &e) in zvars.iter().zip(jac) {
            let t = format!(
                "dq/d{}",
                if z.kind == VarKind::Rate {
                    format!("({})", st.var(*z))
                } else {
                    st.var(*z)
                }
            );
            let tex = format!("\\frac{{\\partial {qn}}}{{\\partial {}}}", st.var(*z));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        if let Some(sp) = &affine[i] {
            st.split(
                &mut s,
                sp,
                true,
                "(7) of hdot + alpha(h) = phi.theta + (rho u).theta + psi.thetadot + sigma + tau.u",
            );
        }
    }
    if let (Some(ld), Some(lv), Some((split, dv, jac))) =
        (&d.lyapunov, decl.lyapunov.first(), &lyap)
    {
        st.heading(&mut s, &format!("lyapunov {}", lv.name));
        let v = if latex {
            format!(
                "V_{{\\mathrm{{{}}}}}",
                lv.name.to_string().replace('_', "\\_")
            )
        } else {
            "V".to_string()
        };
        let lab = |text: &str, tex: String| if latex { tex } else { text.to_string() };
        st.line(&mut s, ind, &v, ld.v);
        st.line(
            &mut s,
            ind,
            &lab("alpha(V)", format!("\\alpha({v})")),
            ld.alpha_v,
        );
        st.line(&mut s, ind, &lab("L_f V", format!("L_f {v}")), ld.lf_v);
        for (k, &e) in ld.lg_v.iter().enumerate() {
            let t = format!("L_g V[{}]", st.input(k));
            st.line(
                &mut s,
                ind,
                &lab(&t, format!("L_{{g_{{{}}}}} {v}", st.input(k))),
                e,
            );
        }
        for (j, &e) in dv.iter().enumerate() {
            let t = format!("dV/d{}", st.param(j));
            let tex = format!("\\frac{{\\partial {v}}}{{\\partial {}}}", st.param(j));
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        st.line(
            &mut s,
            ind,
            &lab("L_f V + alpha(V)", format!("L_f {v} + \\alpha({v})")),
            ld.lf_v_alpha,
        );
        for (j, &e) in jac.iter().enumerate() {
            let t = format!("d(L_f V + alpha(V))/d{}", st.param(j));
            let tex = format!(
                "\\frac{{\\partial (L_f {v} + \\alpha({v}))}}{{\\partial {}}}",
                st.param(j)
            );
            st.line(&mut s, ind, &lab(&t, tex), e);
        }
        if let Some(sp) = split {
            st.split(
                &mut s,
                sp,
                false,
                "(15) of Vdot + alpha(V) = phi.theta + (rho u).theta + sigma + tau.u",
            );
        }
    }
    if latex {
        // No line break after the last line of the environment.
        if let Some(t) = s.strip_suffix(" \\\\\n") {
            s = format!("{t}\n");
        }
        let _ = writeln!(s, "\\end{{align*}}");
    }
    Ok(s)
}
