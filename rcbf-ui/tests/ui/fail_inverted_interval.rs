// An interval with lo > hi: the error is at the interval.
rcbf::rcbf_model! {
    pub model Inverted {
        state v;
        input u in [-1.0, 1.0];
        param c in [0.3, 0.1];
        f = [-c*v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
