//! Parsing of the declaration language (a Pratt parser for expressions, since `^` in `syn::Expr` is XOR and
//! binds looser than `+`).

use crate::ast::*;
use syn::buffer::Cursor;
use syn::parse::{Parse, ParseStream};
use syn::{bracketed, parenthesized, Attribute, Ident, LitFloat, LitInt, Token, Visibility};

mod kw {
    syn::custom_keyword!(model);
    syn::custom_keyword!(state);
    syn::custom_keyword!(input);
    syn::custom_keyword!(param);
    syn::custom_keyword!(rate);
    syn::custom_keyword!(barrier);
    syn::custom_keyword!(lyapunov);
    syn::custom_keyword!(alpha);
    syn::custom_keyword!(f);
    syn::custom_keyword!(g);
    syn::custom_keyword!(bound);
    syn::custom_keyword!(cost);
    syn::custom_keyword!(region);
}

/// All models of one macro invocation.
pub struct Models(pub Vec<ModelDecl>);

impl Parse for Models {
    fn parse(input: ParseStream<'_>) -> syn::Result<Self> {
        let mut models = Vec::new();
        while !input.is_empty() {
            models.push(input.parse()?);
        }
        if models.is_empty() {
            return Err(input.error("expected a model declaration: `model Name { ... }`"));
        }
        Ok(Models(models))
    }
}

fn span_of(input: ParseStream<'_>) -> SpanRange {
    SpanRange::single(input.span())
}

/// A signed number: `1.5`, `-3`, `2e-3`, read from its decimal text (see [`Number`]).
fn parse_signed(input: ParseStream<'_>) -> syn::Result<(Number, SpanRange)> {
    let start = span_of(input);
    let neg = if input.peek(Token![-]) {
        input.parse::<Token![-]>()?;
        true
    } else {
        false
    };
    let end = span_of(input);
    let (digits, suffix, span, text) = if input.peek(LitFloat) {
        let l = input.parse::<LitFloat>()?;
        (
            l.base10_digits().to_string(),
            l.suffix().to_string(),
            l.span(),
            l.to_string(),
        )
    } else if input.peek(LitInt) {
        let l = input.parse::<LitInt>()?;
        (
            l.base10_digits().to_string(),
            l.suffix().to_string(),
            l.span(),
            l.to_string(),
        )
    } else {
        return Err(input.error("expected a number"));
    };
    // Rust reads `2v` as the literal `2` with suffix `v`: in a model that is a missing `*`.
    if !suffix.is_empty() && suffix != "f64" {
        let digits = &text[..text.len() - suffix.len()];
        return Err(syn::Error::new(
            span,
            format!("`{text}` is not a number: write `{digits}*{suffix}` for a product"),
        ));
    }
    let value = rcbf_interval::decimal::round_decimal(&digits)
        .map_err(|e| syn::Error::new(span, format!("`{text}` is not a decimal number: {e}")))?;
    if !value.nearest.is_finite() {
        return Err(syn::Error::new(
            span,
            format!("`{text}` is too large for an f64: numbers must be finite"),
        ));
    }
    let number = if neg {
        Number {
            text: format!("-{digits}"),
            value: Rounded {
                nearest: -value.nearest,
                down: -value.up,
                up: -value.down,
            },
        }
    } else {
        Number {
            text: digits,
            value,
        }
    };
    Ok((number, start.to(end)))
}

fn parse_bounds(input: ParseStream<'_>) -> syn::Result<Bounds> {
    parse_interval(input).map(|(b, _)| b)
}

/// `[lo, hi]`, and whether lo and hi are the same decimal.
fn parse_interval(input: ParseStream<'_>) -> syn::Result<(Bounds, bool)> {
    let content;
    let br = bracketed!(content in input);
    let (lo, _) = parse_signed(&content)?;
    content.parse::<Token![,]>()?;
    let (hi, _) = parse_signed(&content)?;
    if !content.is_empty() {
        return Err(content.error("expected `]`: an interval is `[lo, hi]`"));
    }
    let s = br.span.join();
    // Bounds whose nearest f64s coincide may still be inverted (`[0.10000000000000001, 0.1]`); lowering
    // compares the f64s, this compares the decimals.
    let order = if lo.value.nearest == hi.value.nearest {
        rcbf_interval::decimal::compare(&lo.text, &hi.text).ok()
    } else {
        None
    };
    if order == Some(std::cmp::Ordering::Greater) {
        return Err(syn::Error::new(
            s,
            format!(
                "expected an interval `[lo, hi]` with lo <= hi, found `[{}, {}]`",
                lo.text, hi.text
            ),
        ));
    }
    let bounds = Bounds {
        lo: lo.value,
        hi: hi.value,
        span: SpanRange::single(s),
    };
    Ok((bounds, order == Some(std::cmp::Ordering::Equal)))
}

impl Parse for ModelDecl {
    fn parse(input: ParseStream<'_>) -> syn::Result<Self> {
        let attrs = input.call(Attribute::parse_outer)?;
        let vis: Visibility = input.parse()?;
        input
            .parse::<kw::model>()
            .map_err(|e| syn::Error::new(e.span(), "expected `model Name { ... }`"))?;
        let name: Ident = input.parse()?;
        let body;
        syn::braced!(body in input);
        let mut m = ModelDecl {
            attrs,
            vis,
            name,
            states: vec![],
            inputs: vec![],
            params: vec![],
            consts: vec![],
            f: None,
            g: None,
            barriers: vec![],
            lyapunov: vec![],
            cost: None,
            bounds: vec![],
            regions: vec![],
        };
        while !body.is_empty() {
            parse_item(&body, &mut m)?;
        }
        Ok(m)
    }
}

/// `[[a, b], [c, d], ...]`: the span of the outer brackets and the rows; `row_error` when an entry is not a row.
fn parse_rows(input: ParseStream<'_>, row_error: &str) -> syn::Result<(SpanRange, Vec<Row>)> {
    let content;
    let outer = bracketed!(content in input);
    let mut rows = Vec::new();
    while !content.is_empty() {
        if !content.peek(syn::token::Bracket) {
            return Err(content.error(row_error));
        }
        let row;
        let br = bracketed!(row in content);
        let items = row.parse_terminated(parse_expr_top, Token![,])?;
        rows.push((
            SpanRange::single(br.span.join()),
            items.into_iter().collect(),
        ));
        if content.is_empty() {
            break;
        }
        content.parse::<Token![,]>()?;
    }
    Ok((SpanRange::single(outer.span.join()), rows))
}

/// The last token between two cursors of one buffer (of a group, its closing delimiter), as the place where a
/// missing separator goes, with its text when it is a name or a number.
fn last_token(from: Cursor<'_>, to: Cursor<'_>) -> Option<(proc_macro2::Span, Option<String>)> {
    use proc_macro2::TokenTree;
    let mut cursor = from;
    let mut last = None;
    while cursor < to {
        let Some((tt, next)) = cursor.token_tree() else {
            break;
        };
        last = Some(match &tt {
            TokenTree::Group(g) => (g.span_close(), None),
            TokenTree::Ident(_) | TokenTree::Literal(_) => (tt.span(), Some(tt.to_string())),
            TokenTree::Punct(_) => (tt.span(), None),
        });
        cursor = next;
    }
    last
}

/// The error of a separator missing after what was parsed since `from`: at its last token (the end of the
/// previous line when the next item starts on a new one), not at the token that follows, which is usually the
/// next item's keyword and not the mistake.
fn missing_separator(
    input: ParseStream<'_>,
    from: Cursor<'_>,
    expected: &str,
    item: &str,
) -> syn::Error {
    match last_token(from, input.cursor()) {
        Some((span, text)) => syn::Error::new(
            span,
            format!(
                "expected {expected} after {}: {item} ends with `;`",
                text.map_or("this".to_string(), |t| format!("`{t}`"))
            ),
        ),
        None => input.error(format!("expected {expected}")),
    }
}

/// After an entry of a list item (`state a, b;`): `,` is consumed and another entry follows (`true`); `;` ends
/// the list (`false`, left for [`parse_item`]); anything else, or the end of the model, is "expected `,` or
/// `;`" at the entry's last token.
fn list_continues(input: ParseStream<'_>, entry: Cursor<'_>, keyword: &str) -> syn::Result<bool> {
    if input.peek(Token![;]) {
        return Ok(false);
    }
    if input.peek(Token![,]) {
        input.parse::<Token![,]>()?;
        return Ok(true);
    }
    Err(missing_separator(
        input,
        entry,
        "`,` or `;`",
        &format!("a `{keyword}` item"),
    ))
}

fn parse_item(input: ParseStream<'_>, m: &mut ModelDecl) -> syn::Result<()> {
    let item = input.cursor();
    // Whether the item may go on with `, option = value` (so that a missing `;` says "`,` or `;`").
    let mut takes_options = false;
    let la = input.lookahead1();
    if la.peek(kw::state) {
        input.parse::<kw::state>()?;
        loop {
            let entry = input.cursor();
            m.states.push(input.parse()?);
            if !list_continues(input, entry, "state")? {
                break;
            }
        }
    } else if la.peek(kw::input) {
        input.parse::<kw::input>()?;
        loop {
            let entry = input.cursor();
            let name: Ident = input.parse()?;
            let bounds = if input.peek(Token![in]) {
                input.parse::<Token![in]>()?;
                Some(parse_bounds(input)?)
            } else {
                None
            };
            m.inputs.push(InputDecl { name, bounds });
            if !list_continues(input, entry, "input")? {
                break;
            }
        }
    } else if la.peek(kw::param) {
        input.parse::<kw::param>()?;
        loop {
            let entry = input.cursor();
            let name: Ident = input.parse()?;
            input.parse::<Token![in]>().map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "expected `in [lo, hi]`: every parameter needs its interval",
                )
            })?;
            let bounds = parse_bounds(input)?;
            let mut rate = None;
            if input.peek(Token![,]) && input.peek2(kw::rate) && input.peek3(Token![in]) {
                input.parse::<Token![,]>()?;
                input.parse::<kw::rate>()?;
                input.parse::<Token![in]>()?;
                rate = Some(parse_bounds(input)?);
            }
            m.params.push(ParamDecl { name, bounds, rate });
            if !list_continues(input, entry, "param")? {
                break;
            }
        }
    } else if la.peek(kw::region) {
        let keyword = span_of(input);
        input.parse::<kw::region>()?;
        let mut entries = Vec::new();
        loop {
            let entry = input.cursor();
            let name: Ident = input.parse()?;
            input.parse::<Token![in]>().map_err(|e| {
                syn::Error::new(
                    e.span(),
                    "expected `in [lo, hi]`: a region gives every state its interval",
                )
            })?;
            let (bounds, degenerate) = parse_interval(input)?;
            entries.push(RegionEntry {
                name,
                bounds,
                degenerate,
            });
            if !list_continues(input, entry, "region")? {
                break;
            }
        }
        m.regions.push(RegionDecl { keyword, entries });
    } else if la.peek(Token![const]) {
        input.parse::<Token![const]>()?;
        loop {
            let entry = input.cursor();
            let name: Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            let (value, span) = parse_signed(input)?;
            m.consts.push(ConstDecl {
                name,
                value: value.value.nearest,
                span,
            });
            if !list_continues(input, entry, "const")? {
                break;
            }
        }
    } else if la.peek(kw::f) && input.peek2(Token![=]) {
        let kw_span = span_of(input);
        input.parse::<kw::f>()?;
        input.parse::<Token![=]>()?;
        let content;
        let br = bracketed!(content in input);
        let items = content.parse_terminated(parse_expr_top, Token![,])?;
        if m.f.is_some() {
            return Err(kw_span.error("`f` is declared twice"));
        }
        m.f = Some((
            SpanRange::single(br.span.join()),
            items.into_iter().collect(),
        ));
    } else if la.peek(kw::g) && input.peek2(Token![=]) {
        let kw_span = span_of(input);
        input.parse::<kw::g>()?;
        input.parse::<Token![=]>()?;
        let rows = parse_rows(
            input,
            "expected a row `[g_i1, ..., g_im]`: `g` is written as rows, `g = [[...], [...]]`, one row per state",
        )?;
        if m.g.is_some() {
            return Err(kw_span.error("`g` is declared twice"));
        }
        m.g = Some(rows);
    } else if la.peek(kw::cost) && input.peek2(Token![=]) {
        let kw_span = span_of(input);
        input.parse::<kw::cost>()?;
        input.parse::<Token![=]>()?;
        let rows = parse_rows(
            input,
            "expected a row `[H_i1, ..., H_im]`: `cost` is written as rows, `cost = [[...], [...]]`, one row per input",
        )?;
        if m.cost.is_some() {
            return Err(kw_span.error("`cost` is declared twice"));
        }
        m.cost = Some(rows);
    } else if la.peek(kw::barrier) {
        input.parse::<kw::barrier>()?;
        m.barriers.push(parse_fn_decl(input, "h")?);
        takes_options = true;
    } else if la.peek(kw::lyapunov) {
        input.parse::<kw::lyapunov>()?;
        m.lyapunov.push(parse_fn_decl(input, "V")?);
        takes_options = true;
    } else if la.peek(kw::bound) {
        input.parse::<kw::bound>()?;
        let name: Ident = input.parse()?;
        input.parse::<Token![=]>()?;
        let expr = parse_expr_top(input)?;
        let options = parse_options(input)?;
        m.bounds.push(BoundDecl {
            name,
            expr,
            options,
        });
        takes_options = true;
    } else {
        return Err(la.error());
    }
    if !input.peek(Token![;]) {
        let expected = if takes_options { "`,` or `;`" } else { "`;`" };
        return Err(missing_separator(input, item, expected, "every item"));
    }
    input.parse::<Token![;]>()?;
    Ok(())
}

fn parse_fn_decl(input: ParseStream<'_>, arg_hint: &str) -> syn::Result<FnDecl> {
    let name: Ident = input.parse()?;
    input.parse::<Token![=]>()?;
    let expr = parse_expr_top(input)?;
    if !input.peek(Token![,]) {
        return Err(input.error(format!(
            "expected `, alpha({0}) = ...` after `{1}`: give the class-K function, e.g. `alpha({0}) = 1.0*{0}`",
            arg_hint, name
        )));
    }
    input.parse::<Token![,]>()?;
    input.parse::<kw::alpha>()?;
    let arg_content;
    parenthesized!(arg_content in input);
    let alpha_arg: Ident = arg_content.parse()?;
    input.parse::<Token![=]>()?;
    let alpha = parse_expr_top(input)?;
    let options = parse_options(input)?;
    Ok(FnDecl {
        name,
        expr,
        alpha_arg,
        alpha,
        options,
    })
}

/// `, key = value` pairs up to the `;`.
fn parse_options(input: ParseStream<'_>) -> syn::Result<Vec<OptionDecl>> {
    let mut options = Vec::new();
    while input.peek(Token![,]) {
        input.parse::<Token![,]>()?;
        let key: Ident = input.call(syn::ext::IdentExt::parse_any)?;
        input.parse::<Token![=]>()?;
        let value: Ident = input.call(syn::ext::IdentExt::parse_any)?;
        options.push(OptionDecl { key, value });
    }
    Ok(options)
}

/// The deepest nesting the parser accepts: of parentheses, brackets and braces in an invocation (checked by
/// [`check_nesting`] before `syn` sees the tokens, since `syn` recurses on group nesting), and of the
/// expression parser's own recursion (parentheses, function calls, unary minus, the exponent of `^`, an operand
/// of higher precedence: `- - - x` is three levels, `2^2^2` two).
///
/// The parser recurses once per level, and a user crate runs the macro unoptimised on rustc's main thread
/// (8 MiB of stack, part of it used by rustc itself). The measured stack use is in the repository's
/// `docs/compile_time.md` ("Large declarations"); the limit keeps the deepest accepted declaration far
/// from an overflow. Chains of left-associative operators (`x + x + ... + x`) are not nesting: they are parsed
/// in a loop and every later stage walks them without recursion, so their length is not limited.
pub const MAX_NESTING: usize = 256;

fn nesting_error(span: proc_macro2::Span, depth: usize) -> syn::Error {
    syn::Error::new(
        span,
        format!(
            "expression nested {depth} levels deep; the limit is {MAX_NESTING}: write it with less nesting \
             (long sums and products are not nesting and have no limit)"
        ),
    )
}

/// Reject an invocation whose groups (`(...)`, `[...]`, `{...}`) nest deeper than [`MAX_NESTING`], at the
/// first group past the limit, before anything recursive sees the tokens. Iterative.
pub fn check_nesting(input: &proc_macro2::TokenStream) -> syn::Result<()> {
    use proc_macro2::TokenTree;
    let mut stack = vec![input.clone().into_iter()];
    let mut first_too_deep: Option<proc_macro2::Span> = None;
    let mut deepest = 0usize;
    while let Some(top) = stack.last_mut() {
        match top.next() {
            Some(TokenTree::Group(g)) => {
                let depth = stack.len();
                deepest = deepest.max(depth);
                if depth > MAX_NESTING && first_too_deep.is_none() {
                    first_too_deep = Some(g.span_open());
                }
                stack.push(g.stream().into_iter());
            }
            Some(_) => {}
            None => {
                stack.pop();
            }
        }
    }
    match first_too_deep {
        Some(span) => Err(nesting_error(span, deepest)),
        None => Ok(()),
    }
}

/// Parse one expression (stops before `,`, `;` or the end).
pub fn parse_expr_top(input: ParseStream<'_>) -> syn::Result<Expr> {
    parse_expr(input, 0, 0)
}

fn peek_op(input: ParseStream<'_>) -> Option<BinOp> {
    if input.peek(Token![+]) {
        Some(BinOp::Add)
    } else if input.peek(Token![-]) {
        Some(BinOp::Sub)
    } else if input.peek(Token![*]) {
        Some(BinOp::Mul)
    } else if input.peek(Token![/]) {
        Some(BinOp::Div)
    } else if input.peek(Token![^]) {
        Some(BinOp::Pow)
    } else {
        None
    }
}

/// Binding powers: `+ -` (1, 2), `* /` (3, 4), unary `-` 5, `^` (8, 7) right associative, so that `-v^2` is
/// `-(v^2)` and `a^b^c` is `a^(b^c)`.
///
/// The parser accepts any expression as the exponent of `^`; lowering then requires it to be a number (a
/// literal such as `2`, `-1`, `1.5`, or an expression of literals alone such as `(1/2)` or `3^2`) and reports
/// any other exponent at its tokens, pointing to `pow(a, b)` for a real power with a variable exponent
/// (`crate::lower::exponent_is_a_number`).
fn binding(op: BinOp) -> (u8, u8) {
    match op {
        BinOp::Add | BinOp::Sub => (1, 2),
        BinOp::Mul | BinOp::Div => (3, 4),
        BinOp::Pow => (8, 7),
    }
}

const UNARY_BP: u8 = 5;

/// `depth`: how many levels of the parser's recursion are active (see [`MAX_NESTING`]).
fn parse_expr(input: ParseStream<'_>, min_bp: u8, depth: usize) -> syn::Result<Expr> {
    if depth > MAX_NESTING {
        return Err(nesting_error(input.span(), depth));
    }
    let start = input.cursor();
    let mut lhs = parse_prefix(input, depth)?;
    while let Some(op) = peek_op(input) {
        let before = input.cursor();
        let (l_bp, r_bp) = binding(op);
        if l_bp < min_bp {
            break;
        }
        match op {
            BinOp::Add => drop(input.parse::<Token![+]>()?),
            BinOp::Sub => drop(input.parse::<Token![-]>()?),
            BinOp::Mul => {
                let star = input.parse::<Token![*]>()?;
                if input.peek(Token![*]) {
                    return Err(double_star(input, start, before, star.span));
                }
            }
            BinOp::Div => drop(input.parse::<Token![/]>()?),
            BinOp::Pow => drop(input.parse::<Token![^]>()?),
        }
        let rhs = parse_expr(input, r_bp, depth + 1)?;
        let span = lhs.span.to(rhs.span);
        lhs = Expr {
            kind: ExprKind::Bin(op, Box::new(lhs), Box::new(rhs)),
            span,
        };
    }
    Ok(lhs)
}

/// `a ** b`, as Python and Fortran write a power: the error at both stars, with the power written `^`. The
/// hint shows the operands when each is a single name or number (the token just before the stars, which is
/// the base since `**` binds tighter than anything before it: `c*v**2` is `c*v^2`, and the one just after),
/// else `a^b` (a parenthesised base, `(v + 1)**2`).
fn double_star(
    input: ParseStream<'_>,
    start: Cursor<'_>,
    before: Cursor<'_>,
    first: proc_macro2::Span,
) -> syn::Error {
    let second = input.span();
    let base = last_token(start, before).and_then(|(_, text)| text);
    let fork = input.fork();
    let _ = fork.parse::<Token![*]>();
    let exponent = if fork.peek(Ident) || fork.peek(LitInt) || fork.peek(LitFloat) {
        fork.parse::<proc_macro2::TokenTree>()
            .ok()
            .map(|t| t.to_string())
    } else {
        None
    };
    let (base, exponent) = match (base, exponent) {
        (Some(b), Some(e)) => (b, e),
        _ => ("a".to_string(), "b".to_string()),
    };
    SpanRange {
        start: first,
        end: second,
    }
    .error(format!(
        "`**` is not an operator here: powers are written `^`, as in `{base}^{exponent}`"
    ))
}

fn parse_prefix(input: ParseStream<'_>, depth: usize) -> syn::Result<Expr> {
    let start = span_of(input);
    if input.peek(Token![-]) {
        input.parse::<Token![-]>()?;
        let inner = parse_expr(input, UNARY_BP, depth + 1)?;
        let span = start.to(inner.span);
        return Ok(Expr {
            kind: ExprKind::Neg(Box::new(inner)),
            span,
        });
    }
    if input.peek(syn::token::Paren) {
        let content;
        let p = parenthesized!(content in input);
        let mut e = parse_expr(&content, 0, depth + 1)?;
        if !content.is_empty() {
            return Err(content.error("expected an operator or `)`"));
        }
        e.span = SpanRange::single(p.span.join());
        return Ok(e);
    }
    if input.peek(LitFloat) || input.peek(LitInt) {
        let (v, span) = parse_signed(input)?;
        return Ok(Expr {
            kind: ExprKind::Num(v),
            span,
        });
    }
    if input.peek(Ident) {
        let name: Ident = input.parse()?;
        if input.peek(syn::token::Paren) {
            let content;
            let p = parenthesized!(content in input);
            // As `parse_terminated` (comma-separated, optional trailing comma), carrying the depth.
            let mut args = Vec::new();
            while !content.is_empty() {
                args.push(parse_expr(&content, 0, depth + 1)?);
                if content.is_empty() {
                    break;
                }
                content.parse::<Token![,]>()?;
            }
            return Ok(Expr {
                kind: ExprKind::Call(name.clone(), args),
                span: SpanRange::single(name.span()).to(SpanRange::single(p.span.close())),
            });
        }
        return Ok(Expr {
            span: SpanRange::single(name.span()),
            kind: ExprKind::Name(name),
        });
    }
    Err(input.error("expected an expression: a number, a name, a function call or `(...)`"))
}
