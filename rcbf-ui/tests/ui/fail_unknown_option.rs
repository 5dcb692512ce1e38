// An unknown option after a barrier: the error is at its key.
rcbf::rcbf_model! {
    pub model Options {
        state v;
        input u in [-1.0, 1.0];
        f = [-v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h, bounds = tightest;
    }
}

fn main() {}
