// `2v` is one Rust literal with suffix `v`: the error suggests the product.
rcbf::rcbf_model! {
    pub model Suffix {
        state v;
        input u in [-1.0, 1.0];
        f = [-2v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
