// A function called with the wrong number of arguments: the error covers the call.
rcbf::rcbf_model! {
    pub model Arity {
        state v, d;
        input u in [-1.0, 1.0];
        f = [-v, min(v)];
        g = [[1], [0]];
        barrier b = d - v, alpha(h) = h;
    }
}

fn main() {}
