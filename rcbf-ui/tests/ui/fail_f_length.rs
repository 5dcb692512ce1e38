// `f` with one entry for two states: the error is at `f`.
rcbf::rcbf_model! {
    pub model ShortDrift {
        state v, d;
        input u in [-1.0, 1.0];
        f = [-v];
        g = [[1], [0]];
        barrier b = d - v, alpha(h) = h;
    }
}

fn main() {}
