// A barrier on the position of a double integrator: L_g h is identically zero.
rcbf::rcbf_model! {
    pub model DoubleIntegrator {
        state p, v;
        input a in [-1.0, 1.0];
        param c in [0.0, 0.1];
        f = [v, -c*v];
        g = [[0], [1]];
        barrier wall = 10 - p, alpha(h) = h;
    }
}

fn main() {}
