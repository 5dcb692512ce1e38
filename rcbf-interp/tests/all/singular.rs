//! Models declared here, compiled by the macro and interpreted from the same tokens: singular places of every
//! kind (poles whose divisor depends on the state, jumps, kinks, domain edges, tan), inexact literals, real
//! powers, a declared cost, declared boundings, several barriers and a Lyapunov function, compared as the
//! models of `models/src` are.

use crate::compare::compare;
use crate::models::interp;
use rcbf::Interval;

/// Declare a model with `rcbf_model!` and keep its tokens as source text under the given name.
macro_rules! declared {
    ($src:ident, { $($body:tt)* }) => {
        rcbf::rcbf_model! { $($body)* }
        const $src: &str = concat!("rcbf::rcbf_model! { ", stringify!($($body)*), " }");
    };
}

declared!(KINKY, {
    /// Singular places that depend on the state and on the parameters.
    pub model Kinky {
        state x, y;
        input u in [-2.0, 2.0];
        param a in [0.5, 1.5], rate in [-0.2, 0.2];
        param b in [-1.0, 1.0];
        const c = 0.3;

        f = [y*a - abs(x - b), -sin(x*a) + y/(a - x) + c*tanh(b)];
        g = [[1 + 0.1*b^2], [sqrt(a + x^2)]];
        cost = [[1 + x^2]];

        barrier one = 1 - x^2 - a*y^2 + 0.1*tan(b*x), alpha(h) = 2*h;
        barrier two = max(x, b) - sign(y - a)*min(y, 0.1*a) + ln(2 + a*x^2) + pow(a, b)*exp(-y),
            alpha(h) = h^3 + h, bound = tightest, rate = separate;
        barrier three = atan(x*b) + 1/(y - b) - (1 + x^2)^1.5 + c*a, alpha(h) = h, bound = mixed;
        lyapunov energy = x^2 + 2*y^2 + 0.1*x*y, alpha(V) = V;
    }
});

declared!(TWO_INPUTS, {
    /// Two inputs, a parameter-dependent g, an affine barrier next to an MM one, and an affine Lyapunov
    /// function.
    pub model TwoInputs {
        state p, q, r;
        input u1 in [-1.0, 1.0], u2;
        param k in [0.9, 1.1], rate in [-0.05, 0.05];
        param d in [-0.3, 0.3];
        const w = 2.5;

        f = [q, -k*p - d*q + w*r, -r*k];
        g = [[0, 0], [1 + d, 0.1], [0, k]];

        barrier lin = 4 - p - 0.5*q - r, alpha(h) = 3*h, method = affine;
        barrier ball = 9 - p^2 - q^2 - r^2*k, alpha(h) = h, bound = remainder;
        lyapunov v = p^2 + q^2 + r^2, alpha(V) = 0.5*V, method = affine;
    }
});

#[test]
fn kinky() {
    let sbox = vec![Interval::new(-2.0, 2.0); 2];
    let c = compare(&interp(KINKY, "Kinky"), &Kinky::default(), &sbox, 400, 21);
    println!("Kinky: {c:?}");
    assert!(c.tightened > 0);
}

#[test]
fn two_inputs() {
    let sbox = vec![Interval::new(-3.0, 3.0); 3];
    let c = compare(
        &interp(TWO_INPUTS, "TwoInputs"),
        &TwoInputs::default(),
        &sbox,
        300,
        22,
    );
    println!("TwoInputs: {c:?}");
}
