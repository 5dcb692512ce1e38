//! After an error, `expand` emits a stub of the rejected model next to the `compile_error!`s: the struct, its
//! `Default`, the inherent items and an `impl Model`, as far as the declaration could be read, so that user
//! code naming the model reports only the declaration's error. (The ui cases in `rcbf-ui` compile such code.)
//! `try_expand` and `expand_to_string` still return the error alone.

use proc_macro2::TokenStream;
use quote::ToTokens;

const ACC: &str = include_str!("acc_decl.in");

fn acc_with(from: &str, to: &str) -> String {
    assert_eq!(ACC.matches(from).count(), 1, "`{from}` must occur once");
    ACC.replacen(from, to, 1)
}

/// What `expand` emits for `src`, as items.
fn expanded(src: &str) -> Vec<syn::Item> {
    let ts: TokenStream = src.parse().expect("tokenizes");
    let out = rcbf_codegen::expand(ts);
    syn::parse2::<syn::File>(out.clone())
        .unwrap_or_else(|e| panic!("the expansion is not a list of items ({e}):\n{out}"))
        .items
}

fn compile_errors(items: &[syn::Item]) -> usize {
    items
        .iter()
        .filter(|i| matches!(i, syn::Item::Macro(m) if m.mac.path.segments.last().is_some_and(|s| s.ident == "compile_error")))
        .count()
}

fn structs(items: &[syn::Item]) -> Vec<&syn::ItemStruct> {
    items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Struct(s) => Some(s),
            _ => None,
        })
        .collect()
}

fn field_names(s: &syn::ItemStruct) -> Vec<String> {
    s.fields
        .iter()
        .map(|f| f.ident.as_ref().expect("named").to_string())
        .collect()
}

/// The names of the items of the inherent impls of `name` (constants and functions).
fn inherent_items(items: &[syn::Item], name: &str) -> Vec<String> {
    let mut out = Vec::new();
    for i in items {
        if let syn::Item::Impl(im) = i {
            if im.trait_.is_none() && im.self_ty.to_token_stream().to_string() == name {
                for it in &im.items {
                    match it {
                        syn::ImplItem::Const(c) => out.push(c.ident.to_string()),
                        syn::ImplItem::Fn(f) => out.push(f.sig.ident.to_string()),
                        _ => {}
                    }
                }
            }
        }
    }
    out
}

/// The traits implemented for `name` (last path segment).
fn traits(items: &[syn::Item], name: &str) -> Vec<String> {
    items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Impl(im) if im.self_ty.to_token_stream().to_string() == name => {
                let (_, path, _) = im.trait_.as_ref()?;
                Some(path.segments.last()?.ident.to_string())
            }
            _ => None,
        })
        .collect()
}

/// The methods of `impl Model for name`.
fn model_methods(items: &[syn::Item], name: &str) -> Vec<String> {
    items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Impl(im)
                if im.self_ty.to_token_stream().to_string() == name
                    && im.trait_.as_ref().is_some_and(|(_, p, _)| {
                        p.segments.last().is_some_and(|s| s.ident == "Model")
                    }) =>
            {
                Some(im)
            }
            _ => None,
        })
        .flat_map(|im| {
            im.items.iter().filter_map(|it| match it {
                syn::ImplItem::Fn(f) => Some(f.sig.ident.to_string()),
                _ => None,
            })
        })
        .collect()
}

const DIMS: [&str; 5] = ["N_STATE", "N_INPUT", "N_PARAM", "N_BARRIER", "DERIVATION"];

#[test]
fn a_lowering_error_gets_a_stub_with_the_declared_items() {
    let src = acc_with("vl - v]", "vl - w]").replace(
        "lyapunov speed",
        "bound drag = f0 + f1*v, bound = natural;\n    lyapunov speed",
    );
    let items = expanded(&src);
    assert_eq!(compile_errors(&items), 1);
    let s = structs(&items);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].ident, "AccKnownMass");
    assert!(matches!(s[0].vis, syn::Visibility::Public(_)));
    assert_eq!(field_names(s[0]), ["m", "tc", "vd", "gamma"]);
    let derive = s[0].attrs[0].to_token_stream().to_string();
    assert!(
        derive.contains("Clone") && derive.contains("Debug") && derive.contains("PartialEq"),
        "{derive}"
    );
    let mut expected: Vec<String> = DIMS.map(String::from).into();
    expected.extend(["DRAG_FORM", "drag", "drag_enclosure"].map(String::from));
    assert_eq!(inherent_items(&items, "AccKnownMass"), expected);
    assert_eq!(traits(&items, "AccKnownMass"), ["Default", "Model"]);
    // Every required method of the trait, and every one of them only panics.
    assert_eq!(model_methods(&items, "AccKnownMass").len(), 22);
    let text = items
        .iter()
        .map(|i| i.to_token_stream().to_string())
        .collect::<String>();
    assert!(text.contains("BoundForm :: Natural"), "the declared form");
    assert!(text.contains("N_STATE : usize = 2"), "{text}");
    assert!(text.contains("N_PARAM : usize = 4"), "{text}");
    assert!(text.contains("rcbf_model! rejected the declaration of `AccKnownMass`"));
    assert!(
        !text.contains("__rcbf"),
        "no generated code in a stub: {text}"
    );
}

#[test]
fn an_analysis_error_gets_a_stub() {
    // L_g h ≡ 0 is found after lowering, by the analysis.
    let items = expanded(&acc_with(
        "barrier ttc = d - tc*(v - vl)",
        "barrier ttc = d - 5",
    ));
    assert_eq!(compile_errors(&items), 1);
    assert_eq!(structs(&items)[0].ident, "AccKnownMass");
    assert_eq!(model_methods(&items, "AccKnownMass").len(), 22);
}

#[test]
fn a_parse_error_gets_a_stub_read_from_the_tokens() {
    // A parse error (no alpha) after a `bound` item; the items after the error are read too.
    let src = acc_with(
        "    barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;\n",
        "    bound gap = d - tc*v, bound = tightest;\n    barrier ttc = d - tc*(v - vl);\n    const late = -2;\n    bound after = v;\n",
    );
    let items = expanded(&src);
    assert_eq!(compile_errors(&items), 1);
    let s = structs(&items);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].ident, "AccKnownMass");
    assert!(matches!(s[0].vis, syn::Visibility::Public(_)));
    assert_eq!(field_names(s[0]), ["m", "tc", "vd", "gamma", "late"]);
    let mut expected: Vec<String> = DIMS.map(String::from).into();
    expected.extend(
        [
            "GAP_FORM",
            "gap",
            "gap_enclosure",
            "AFTER_FORM",
            "after",
            "after_enclosure",
        ]
        .map(String::from),
    );
    assert_eq!(inherent_items(&items, "AccKnownMass"), expected);
    let text = items
        .iter()
        .map(|i| i.to_token_stream().to_string())
        .collect::<String>();
    // Two states, one input, four parameters (the `rate in` of `vl` is not one), one barrier.
    for (k, n) in [
        ("N_STATE", 2),
        ("N_INPUT", 1),
        ("N_PARAM", 4),
        ("N_BARRIER", 1),
    ] {
        assert!(text.contains(&format!("{k} : usize = {n}")), "{k}: {text}");
    }
    assert!(text.contains("BoundForm :: Tightest"));
    assert!(text.contains("late : (- 2f64)"), "{text}");
    assert_eq!(traits(&items, "AccKnownMass"), ["Default", "Model"]);
}

#[test]
fn attributes_and_visibility_are_kept() {
    let src = ACC
        .replace("pub model", "/// Docs.\n#[cfg(all())]\npub(crate) model")
        .replace("vl - v]", "vl - w]");
    let s0 = expanded(&src);
    let s = structs(&s0);
    assert!(matches!(s[0].vis, syn::Visibility::Restricted(_)));
    let attrs: Vec<String> = s[0]
        .attrs
        .iter()
        .map(|a| a.to_token_stream().to_string())
        .collect();
    assert!(attrs[0].contains("Docs"), "{attrs:?}");
    assert!(attrs[1].contains("cfg"), "{attrs:?}");
    // After a parse error too.
    let src = src.replace("alpha(h) = gamma*h", "alpha(h) = ");
    let s0 = expanded(&src);
    let s = structs(&s0);
    assert!(matches!(s[0].vis, syn::Visibility::Restricted(_)));
    assert_eq!(s[0].attrs.len(), 3, "the doc, the cfg and the derive");
}

#[test]
fn without_a_name_there_is_no_stub() {
    for src in [
        ACC.replace("AccKnownMass", ""),
        ACC.replace("AccKnownMass", "3"),
        ACC.replace("AccKnownMass", "struct"),
    ] {
        let items = expanded(&src);
        assert_eq!(compile_errors(&items), 1, "{src}");
        assert_eq!(items.len(), 1, "only the error for:\n{src}");
    }
}

#[test]
fn names_that_would_collide_are_emitted_once() {
    // A constant declared twice (a lowering error), a `bound` declared twice and one whose generated names
    // clash with another's; a raw-identifier `bound` cannot form its generated names and is left out.
    let src = acc_with("const vd = 24.0;", "const vd = 24.0;\n    const vd = 25.0;").replace(
        "lyapunov speed",
        "bound q = v; bound q = d; bound q_enclosure = v; bound r#raw = v;\n    lyapunov speed",
    );
    let items = expanded(&src);
    assert!(compile_errors(&items) >= 1);
    assert_eq!(field_names(structs(&items)[0]), ["m", "tc", "vd", "gamma"]);
    let mut expected: Vec<String> = DIMS.map(String::from).into();
    expected.extend(["Q_FORM", "q", "q_enclosure"].map(String::from));
    assert_eq!(inherent_items(&items, "AccKnownMass"), expected);
    // The same through the token scan, after a parse error.
    let items = expanded(&src.replace("alpha(h) = gamma*h", "alpha(h) = "));
    assert_eq!(field_names(structs(&items)[0]), ["m", "tc", "vd", "gamma"]);
    assert_eq!(inherent_items(&items, "AccKnownMass"), expected);
}

#[test]
fn the_other_models_of_the_invocation_still_expand() {
    let bad = acc_with("AccKnownMass", "Other").replace("g = [[1/m], [0]];", "g = [[1/m]];");
    let items = expanded(&format!("{ACC}\n{bad}"));
    assert_eq!(compile_errors(&items), 1);
    let names: Vec<String> = structs(&items)
        .iter()
        .map(|s| s.ident.to_string())
        .collect();
    assert_eq!(names, ["AccKnownMass", "Other"]);
    // The good model is the real expansion; the bad one a stub.
    let real = rcbf_codegen::try_expand(ACC.parse().unwrap()).unwrap();
    let all: TokenStream = items.iter().map(|i| i.to_token_stream()).collect();
    let real = syn::parse2::<syn::File>(real).unwrap();
    for item in &real.items {
        let t = item.to_token_stream().to_string();
        assert!(all.to_string().contains(&t), "missing: {t}");
    }
    assert_eq!(model_methods(&items, "Other").len(), 22);
}

#[test]
fn try_expand_still_returns_the_error_alone_and_stubs_are_deterministic() {
    let src = acc_with("vl - v]", "vl - w]");
    assert!(rcbf_codegen::try_expand(src.parse().unwrap()).is_err());
    assert!(rcbf_codegen::expand_to_string(&src).is_err());
    let a = rcbf_codegen::expand(src.parse().unwrap()).to_string();
    let b = rcbf_codegen::expand(src.parse().unwrap()).to_string();
    assert_eq!(a, b);
}
