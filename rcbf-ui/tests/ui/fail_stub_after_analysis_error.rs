// A model rejected after lowering (L_g h is identically zero) still defines its model for the code below,
// which reports nothing: a controller built from it and its trait methods.
rcbf::rcbf_model! {
    pub(crate) model Unactuated {
        state p, v;
        input a in [-1.0, 1.0];
        param c in [0.0, 0.1];
        f = [v, -c*v];
        g = [[0], [1]];
        barrier wall = 10 - p, alpha(h) = h;
    }
}

fn step(model: &dyn rcbf::Model) -> usize {
    model.n_state()
}

fn main() {
    let model = Unactuated::default();
    assert_eq!(step(&model), Unactuated::N_STATE);
    let _ = rcbf::RobustController::without_clf(model);
}
