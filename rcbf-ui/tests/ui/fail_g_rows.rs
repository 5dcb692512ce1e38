// `g` with one row for two states: the error is at `g`.
rcbf::rcbf_model! {
    pub model ShortInput {
        state v, d;
        input u in [-1.0, 1.0];
        f = [-v, v];
        g = [[1]];
        barrier b = d - v, alpha(h) = h;
    }
}

fn main() {}
