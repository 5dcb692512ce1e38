// A barrier that asks for the affine method (rCBF-L) although the magic-formula friction makes ḣ nonlinear
// in the wheel slip `xi`: the error points at the `atan(...)` that breaks affinity.
rcbf::rcbf_model! {
    pub model AccMagic {
        state v, d;
        input u in [-4855.95, 4855.95];
        param xi in [-0.0000031, 0.0000031];
        param a in [0.002, 0.004];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param w in [0.0005, 0.0007];
        const tc = 1.8;
        f = [-9.81*sin(2*atan(10*xi) - (10*xi - atan(10*xi))) - a*v, vl - v];
        g = [[w], [0]];
        barrier ttc = d - tc*(v - vl), alpha(h) = h, method = affine;
    }
}

fn main() {}
