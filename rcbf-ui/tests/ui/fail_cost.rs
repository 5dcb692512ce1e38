// The cost is m x m and a function of the states and constants only: both errors, at their tokens.
rcbf::rcbf_model! {
    pub model BadCost {
        state v;
        input u in [-1.0, 1.0];
        param c in [1.0, 2.0];
        f = [-v];
        g = [[1]];
        cost = [[c + v^2, 1]];
        barrier b = 1 - v, alpha(h) = h;
    }
}

fn main() {}
