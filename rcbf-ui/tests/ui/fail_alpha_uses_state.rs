// An alpha that uses a state: alpha is a function of the barrier's value only.
rcbf::rcbf_model! {
    pub model StateAlpha {
        state v;
        input u in [-1.0, 1.0];
        f = [-v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = v*h;
    }
}

fn main() {}
