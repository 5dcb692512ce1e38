// The exponent of `^` must be a number: `v^c` with a parameter c is an error at `c`.
rcbf::rcbf_model! {
    pub model Power {
        state v;
        input u in [-1.0, 1.0];
        param c in [1.0, 2.0];
        f = [-v^c];
        g = [[1]];
        barrier b = 1 - pow(v, c), alpha(h) = h;
    }
}

fn main() {}
