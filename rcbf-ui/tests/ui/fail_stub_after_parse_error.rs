// A declaration that does not parse (no alpha after the barrier) still defines its model, read from the
// tokens: its constant, its dimensions and its `bound` item, so the code below reports nothing.
rcbf::rcbf_model! {
    pub model Unparsed {
        state v, d;
        input u in [-1.0, 1.0];
        param c in [1.0, 2.0], rate in [-0.1, 0.1];
        const k = 2.0;
        f = [-c*v, v];
        g = [[1], [0]];
        bound gap = d - k*v;
        barrier b = d - v;
    }
}

fn main() {
    let model = Unparsed { k: 1.0, ..Default::default() };
    let _: f64 = model.gap(&[1.0, 2.0], &[1.5]);
    let _: [f64; Unparsed::N_PARAM] = [1.5];
    let _: [f64; Unparsed::N_STATE] = [1.0, 2.0];
    println!("{}", Unparsed::DERIVATION);
    let _ = rcbf::SafetyFilter::new(model);
}
