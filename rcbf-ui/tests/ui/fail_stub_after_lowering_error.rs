// A rejected declaration still defines its model (a stub), so the code below that uses it reports nothing:
// the one error is the declaration's own, the unknown name `w`.
rcbf::rcbf_model! {
    pub model Stubbed {
        state v;
        input u in [-1.0, 1.0];
        param c in [1.0, 2.0];
        const k = 2.0;
        f = [-c*v + w];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = k*h;
        bound drag = c*v, bound = natural;
    }
}

fn main() {
    use rcbf::Model;
    let model = Stubbed { k: 3.0, ..Stubbed::default() };
    let theta = [rcbf::Interval::new(1.0, 2.0)];
    let _: f64 = model.drag(&[1.0], &[1.5]);
    let _: Result<rcbf::Interval, rcbf::EnclosureError> =
        model.drag_enclosure(&[1.0], &theta, Stubbed::DRAG_FORM);
    let _: &str = Stubbed::DERIVATION;
    let _: [f64; Stubbed::N_STATE] = [0.0];
    let _ = model.n_barrier();
    let filter = rcbf::SafetyFilter::new(model.clone());
    assert!(filter.is_ok());
}
