// A bound that does not fit in an f64: the error is at the literal.
rcbf::rcbf_model! {
    pub model Huge {
        state v;
        input u in [-1.0, 1e400];
        f = [-v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
