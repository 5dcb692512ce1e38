// Syntax mistakes whose message says the fix. A declaration stops at its first syntax error, so each mistake
// is in an invocation of its own (they are reported together).

// The `;` after `state z, vz` is missing: the error is at `vz`, the end of that line, not at `input`.
rcbf::rcbf_model! {
    pub model NoSemicolonAfterStates {
        state z, vz
        input u in [-1.0, 1.0];
        f = [vz, -z];
        g = [[0], [1]];
        barrier floor = z + 1, alpha(h) = h;
    }
}

// The same for an interval entry and for a barrier: at the `]` and at the last token of alpha.
rcbf::rcbf_model! {
    pub model NoSemicolonAfterParam {
        state z, vz;
        input u in [-1.0, 1.0];
        param k in [1.0, 2.0], rate in [-0.1, 0.1]
        f = [vz, -k*z];
        g = [[0], [1]];
        barrier floor = z + 1, alpha(h) = h;
    }
}

rcbf::rcbf_model! {
    pub model NoSemicolonAfterBarrier {
        state z, vz;
        input u in [-1.0, 1.0];
        f = [vz, -z];
        g = [[0], [1]];
        barrier floor = z + 1, alpha(h) = 2*h
        lyapunov energy = z^2 + vz^2, alpha(V) = V;
    }
}

// A power written `**`.
rcbf::rcbf_model! {
    pub model DoubleStar {
        state z, vz;
        input u in [-1.0, 1.0];
        f = [vz, -z**2];
        g = [[0], [1]];
        barrier floor = z + 1, alpha(h) = h;
    }
}

fn main() {}
