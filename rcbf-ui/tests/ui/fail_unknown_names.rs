// Every unknown name is reported, each at its own token.
rcbf::rcbf_model! {
    pub model Typos {
        state v, d;
        input u in [-1.0, 1.0];
        param vl in [10.0, 16.0];
        f = [-vv, vl - v];
        g = [[1], [0]];
        barrier ttc = d - tc*(v - vl), alpha(h) = h;
    }
}

fn main() {}
