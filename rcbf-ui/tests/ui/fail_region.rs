// Mistakes in `region` items, each at its own tokens: an inverted interval, a name that is not a state, a
// state bounded twice, a point interval (at the interval), a state left out (at the keyword) and a second
// `region` (at its keyword).
rcbf::rcbf_model! {
    pub model Regions {
        state v, d, e;
        input u in [-1.0, 1.0];
        f = [-v, v, d];
        g = [[1], [0], [0]];
        barrier b = 1 - v, alpha(h) = h;
        region v in [35, 0], x in [0, 1], v in [0, 1], d in [2, 2.0];
        region v in [0, 1], d in [0, 1], e in [0, 1];
    }
}

fn main() {}
