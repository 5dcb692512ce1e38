// A name declared twice: the error is at the second declaration.
rcbf::rcbf_model! {
    pub model Twice {
        state v, d;
        input u in [-1.0, 1.0];
        param vl in [10.0, 16.0];
        const d = 2.0;
        f = [0, vl - v];
        g = [[1], [0]];
        barrier ttc = d - (v - vl), alpha(h) = h;
    }
}

fn main() {}
