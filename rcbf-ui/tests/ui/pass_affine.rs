// The known-mass ACC with both methods in one model compiles, and the affine split is generated.
rcbf::rcbf_model! {
    pub model AccBoth {
        state v, d;
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];
        barrier mm = d - tc*(v - vl), alpha(h) = h;
        barrier lin = d - tc*(v - vl), alpha(h) = h, method = affine;
        lyapunov speed = (v - 24)^2, alpha(V) = 5*V, method = affine;
    }
}

fn main() {
    use rcbf::Model;
    let m = AccBoth::default();
    let (mut phi, mut rho, mut psi, mut tau) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0]);
    assert!(m.barrier_affine(0, &[20.0, 30.0], &mut phi, &mut rho, &mut psi, &mut tau).is_none());
    assert!(m.barrier_affine(1, &[20.0, 30.0], &mut phi, &mut rho, &mut psi, &mut tau).is_some());
}
