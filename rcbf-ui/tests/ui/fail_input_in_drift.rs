// The drift must not depend on an input: the error is at the entry.
rcbf::rcbf_model! {
    pub model InputInDrift {
        state v;
        input u in [-1.0, 1.0];
        f = [-v + u];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
