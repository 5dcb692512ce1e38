// A model that uses every function of the declaration language, two inputs, three parameters (two of them
// time-varying) and two barriers, so that the tests exercise more than the ACC model does. Included both as
// code (`include!`) and as text (`include_str!`, for the differential test against the IR evaluator). V depends
// on x only (the macro rejects a V of the parameters); its Lie derivatives still depend on θ through f and g.
rcbf::rcbf_model! {
    /// Test model: every function, two inputs, two barriers.
    pub model Zoo {
        state x1, x2, x3;
        input u1 in [-2.0, 2.0], u2 in [-1.0, 3.0];
        param a in [0.5, 1.5];
        param b in [-0.3, 0.4], rate in [-0.1, 0.2];
        param c in [1.0, 2.0], rate in [-1.0, 1.0];
        const k = 0.7;

        f = [sin(a*x2) + exp(-x1^2)*b, atan(x1 - c) + tanh(b*x3), sqrt(1 + x2^2)*ln(c + x1^2) - k*x3];
        g = [[1 + 0.5*cos(x2), 0], [b, c/(1 + x1^2)], [0, 1/a]];

        barrier one = 1 - x1^2 - (x2 - b)^2/c + a*tan(0.3*x3), alpha(h) = k*h + h^3;
        barrier two = min(x1, c) - abs(x2)*a + pow(c, 0.5)*x3 + max(x3, b), alpha(h) = 2*h;
        lyapunov en = x1^2 + k*x2^2 + x3^4 - sign(x1)*k, alpha(V) = V;
    }
}
