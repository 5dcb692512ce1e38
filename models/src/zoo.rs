//! A zoo of functions for the enclosure forms: the report `examples/bound_tightness.rs` and the tightness
//! tests bound each of them over several boxes. Declared with `bound` items, so the code that is measured is
//! the code the macro generates.
//!
//! The model has no barrier; its states `v`, `u` are the known arguments of the ACC-style term, and its
//! dynamics are placeholders (no simulation uses them).
//!
//! [`ObstacleUnicycle`] and [`SharedGain`] are barriers whose q and L_g h share a parameter, the case of the
//! joint rCBF-MM row (`ControlCore::set_joint`, docs/method.md "The joint row"): its tests, the allocation
//! test and the benchmarks use them.

rcbf::rcbf_model! {
    /// Functions that stress each enclosure form: dependency, kinks, wide boxes, the magic-formula friction.
    pub model BoundZoo {
        state v, u;
        input w;
        param xi in [-0.1, 0.1];
        param t1 in [-1.0, 1.0];
        param t2 in [-1.0, 1.0];
        param t3 in [-1.0, 1.0];
        param im in [0.0005, 0.0007];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        const mu = 1.0;
        const cs = 2.0;
        const es = 1.0;
        const sf = 10.0;
        const grav = 9.81;

        f = [0, 0];
        g = [[0], [0]];

        // The paper's magic-formula friction (the paper's form, docs/method.md, "ACC with unknown mass").
        bound friction = mu*grav*sin(cs*atan(sf*xi) - es*(sf*xi - atan(sf*xi)));
        // θ1 θ2 − sin θ3.
        bound bilinear_sin = t1*t2 - sin(t3);
        // (1/m)(u − f1 v − f2 v²) with 1/m, f1, f2 uncertain.
        bound acc_accel = im*(u - f1*v - f2*v^2);
        // Dependency: t1 appears twice with opposite monotonicity.
        bound dependency = t1 - t1^2;
        // Dependency through a transcendental function.
        bound exp_minus = exp(t1) - 2*t1;
        // A wide box for a periodic function (t1 scaled to [−5, 5]).
        bound wide_sin = sin(5*t1) + t2;
        // Kinks: abs and max of uncertain arguments (Jacobian forms must not be used across them).
        bound kinks = abs(t1) - abs(t2) + max(t3, 0.5*t1);
        // A rational function.
        bound rational = t1/(2 + t2^2) + t3*t1;
    }
}

rcbf::rcbf_model! {
    /// A unicycle at constant speed steered by its turn rate towards an obstacle whose position is uncertain;
    /// the barrier keeps a look-ahead point out of the obstacle's disc, so L_g h (the effect of steering)
    /// straddles 0 when the robot heads at the obstacle's box, and q and L_g h share the obstacle's position.
    pub model ObstacleUnicycle {
        state px, py, psi;
        input w in [-2.0, 2.0];
        param ox in [1.8, 2.2];
        param oy in [-0.3, 0.1];
        const speed = 1.0;
        const l = 0.5;
        const r = 0.6;
        f = [speed*cos(psi), speed*sin(psi), 0];
        g = [[0], [0], [1]];
        barrier obstacle = (px + l*cos(psi) - ox)^2 + (py + l*sin(psi) - oy)^2 - r^2, alpha(h) = 2*h;
    }
}

rcbf::rcbf_model! {
    /// An uncertain input gain b that also scales the drift, with a drifting offset a: q and L_g h share b.
    pub model SharedGain {
        state x;
        input u in [-1.0, 1.0];
        param b in [0.5, 1.5];
        param a in [-0.2, 0.2], rate in [-0.1, 0.1];
        f = [-b*x + a + sin(b*x)];
        g = [[b*(1 + x^2/4)]];
        barrier wall = 1 - x^2 + a*x/4, alpha(h) = h;
    }
}
