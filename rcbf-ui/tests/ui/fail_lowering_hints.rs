// Mistakes found once the declaration is read, each reported once with the fix: a name near a declared one
// ("did you mean"), a function name near a known one, and an alpha that uses a state in place of its
// argument (one message, at the state, not two). The second model is valid but declares a parameter that it
// never uses: a warning at its name (not for `_kept`, nor for the rate of `k`, which is used).
rcbf::rcbf_model! {
    pub model Typos {
        state z, vz;
        input u in [-1.0, 1.0];
        const gamma = 2.0;
        f = [zv, -sine(z)];
        g = [[0], [1]];
        barrier floor = z + 1, alpha(h) = gamma*z;
    }
}

rcbf::rcbf_model! {
    pub model Unused {
        state z, vz;
        input u in [-1.0, 1.0];
        param theta in [0.0, 1.0], rate in [-0.1, 0.1];
        param k in [1.0, 2.0], rate in [-0.5, 0.5];
        param _kept in [0.0, 1.0];
        f = [vz, -k*z];
        g = [[0], [1]];
        barrier floor = z + vz + 1, alpha(h) = h;
    }
}

fn main() {
    let _ = Unused::default();
}
