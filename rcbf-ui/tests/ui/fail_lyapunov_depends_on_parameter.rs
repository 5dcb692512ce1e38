// A Lyapunov function of the parameters would need a rate term in the CLF rows: the error is at V.
rcbf::rcbf_model! {
    pub model ParamLyapunov {
        state v;
        input u in [-1.0, 1.0];
        param vd in [1.0, 2.0];
        f = [-v];
        g = [[1]];
        barrier b = 1 - v, alpha(h) = h;
        lyapunov track = (v - vd)^2, alpha(V) = V;
    }
}

fn main() {}
