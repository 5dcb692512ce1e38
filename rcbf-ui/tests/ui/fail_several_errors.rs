// Several mistakes in one model are all reported at once, each at its own tokens.
rcbf::rcbf_model! {
    pub model Many {
        state v, d;
        input u in [-1.0, 1.0];
        param c in [0.3, 0.1];
        param e in [0.0, 1.0];
        f = [-c*v^e, vl - v];
        g = [[1], [0, 1]];
        barrier ttc = d - foo(v), alpha(h) = 2.0, method = afine;
    }
}

fn main() {}
