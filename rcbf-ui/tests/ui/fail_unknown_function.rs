// An unknown function: the error is at its name.
rcbf::rcbf_model! {
    pub model Typo {
        state v;
        input u in [-1.0, 1.0];
        f = [-sinh(v)];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
