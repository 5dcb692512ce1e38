// A barrier without its class-K function: the error is after the barrier.
rcbf::rcbf_model! {
    pub model NoAlpha {
        state v;
        input u in [-1.0, 1.0];
        f = [-v];
        g = [[1]];
        barrier b = 1 - v;
    }
}

fn main() {}
