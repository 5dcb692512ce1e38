// An unknown enclosure form: the error is at the value.
rcbf::rcbf_model! {
    pub model Form {
        state v;
        input u in [-1.0, 1.0];
        param c in [0.1, 0.3];
        f = [-c*v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h, bound = tight;
    }
}

fn main() {}
