// A model without states: the error is at the model's name.
rcbf::rcbf_model! {
    pub model NoState {
        input u in [-1.0, 1.0];
        f = [];
        g = [];
        barrier b = 1, alpha(h) = h;
    }
}

fn main() {}
