// The affine method needs a linear class-K function: alpha(h) = h^3 is rejected at the alpha expression.
rcbf::rcbf_model! {
    pub model AccCubicAlpha {
        state v, d;
        input u in [-4855.95, 4855.95];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        f = [-0.1/m, vl - v];
        g = [[1/m], [0]];
        barrier ttc = d - tc*(v - vl), alpha(h) = h^3, method = affine;
    }
}

fn main() {}
