// An alpha that does not use its argument: the error is at the alpha expression.
rcbf::rcbf_model! {
    pub model ConstAlpha {
        state v;
        input u in [-1.0, 1.0];
        const k = 2.0;
        f = [-v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = k*1.5;
    }
}

fn main() {}
