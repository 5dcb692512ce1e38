// A state named like a function.
rcbf::rcbf_model! {
    pub model Clash {
        state v, sin;
        input u in [-1.0, 1.0];
        f = [0, v];
        g = [[1], [0]];
        barrier b = v, alpha(h) = h;
    }
}

fn main() {}
