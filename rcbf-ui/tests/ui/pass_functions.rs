// Every function of the language, numeric exponents of `^` (negative, decimal, an expression of numbers) and
// `pow` with a variable exponent; several models in one invocation; a `bound` item with its options.
rcbf::rcbf_model! {
    /// Uses every function.
    pub model Zoo {
        state x1, x2;
        input u1 in [-1.0, 1.0], u2;
        param a in [0.5, 1.5];
        param b in [1.0, 2.0], rate in [-0.1, 0.1];
        const k = 2.0;
        f = [sin(x1) + cos(x2) + tan(0.1*x1) + atan(x2) - x1^-2, exp(-x1) + ln(2 + x2^2) + sqrt(1 + x1^2)];
        g = [[1, abs(x2)], [tanh(x1), 2 + sign(x2)]];
        barrier b1 = 4 - x1^2 - x2^(1/2)^2, alpha(h) = k*h^3 + h;
        barrier b2 = min(x1, x2) + max(a*x1, b) - pow(x1^2 + 1, b) + x2^1.5, alpha(h) = k*h, rate = separate, bound = tightest;
        bound friction = pow(a, b) + 2^3^2*a, bound = natural;
    }

    pub(crate) model Scalar {
        state x;
        input u in [-2.0, 2.0];
        f = [-x];
        g = [[1]];
        barrier stay = 1 - x^2, alpha(h) = 3*h;
    }
}

fn main() {
    use rcbf::Model;
    let z = Zoo::default();
    assert_eq!(Zoo::N_BARRIER, 2);
    assert!((z.friction(&[0.0, 0.0], &[1.0, 2.0]) - 513.0).abs() < 1e-12);
    let s = Scalar::default();
    assert_eq!(s.barrier(0, &[0.5], &[]), 0.75);
    assert!(Scalar::DERIVATION.contains("barrier stay:"));
}
