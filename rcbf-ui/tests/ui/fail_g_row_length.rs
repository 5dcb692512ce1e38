// A row of `g` with two entries for one input: the error is at that row.
rcbf::rcbf_model! {
    pub model WideRow {
        state v, d;
        input u in [-1.0, 1.0];
        f = [-v, v];
        g = [[1], [0, 1]];
        barrier b = d - v, alpha(h) = h;
    }
}

fn main() {}
