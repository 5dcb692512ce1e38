//! Safe assistive shoulder exoskeleton (paper §4.2), three joints with diagonal damping.
//!
//! States: joint angles `phi1..phi3` (rad) and angular velocities `w1..w3` = φ̇ (rad/s); inputs: the robot's
//! damping `br1..br3` (N·m·s/rad), |br_i| ≤ u_max = 20 (‖b_r‖∞ ≤ u_max, a box); uncertain parameters: the
//! human shoulder damping `bh1..bh3` (true value 3). The impedance model (20), I φ̈ + (B_h + B_r) φ̇ +
//! K (φ − φ_e) = τ_e, in the state-space form (21) with Φ = diag(φ̇):
//!
//! φ̇_i = w_i,  ẇ_i = −(K/I)(φ_i − φ_e) + τ_e/I − (w_i/I)(bh_i + br_i),
//!
//! with the paper's data I = 0.5, K = 50, φ_e = 1, τ_e = 0.11, φ_max = 1, φ̈_max = 10, u_max = 20. The constant
//! term is E = I⁻¹(K φ_e + τ_e): the paper writes θ_e, a typo for φ_e (docs/method.md, "Corrections to the paper",
//! item 13).
//!
//! Barriers (22), one per joint, with the stopping-distance term divided by the acceleration limit φ̈_max, not
//! by φ_max as printed (dimensionally φ̇²/(2 φ̈_max) is the stopping distance; same section, item 11):
//! h_i = (φ_max − sign(w_i) φ_i) − w_i²/(2 φ̈_max). Lyapunov function (23): V = Σ(φ_i − φ_e)² + Σ w_i².
//! Here ∂h_i/∂θ = 0 and L_g h_i = w_i²/(I φ̈_max) does not depend on θ; ḣ_i + γh_i and V̇ + cV are affine in θ
//! (bh_i enters L_f h_i only through w_i² bh_i/(I φ̈_max)), so [`ShoulderAffine`] declares the same system with
//! rCBF-L/rCLF-L, and each bh_i occurs once in q_i, so the natural enclosure of the MM row is already exact.
//!
//! Decisions the paper leaves open, made here:
//! - Θ: bh_i ∈ [2, 4] N·m·s/rad, ±1/3 around the true 3: human joint damping changes with muscle co-contraction
//!   and fatigue by tens of percent; wide enough that the worst case (bh = 2, least natural damping) differs
//!   visibly from the nominal one, and positive, so the human never injects energy.
//! - Θ_d: bh_i may drift at up to 1 N·m·s/rad per second (rate [−1, 1]): the whole box in two seconds, the time
//!   scale of a change of co-contraction. Because neither h_i nor V depends on θ, ∂h/∂θ·θ̇ ≡ 0 and Θ_d enters no
//!   robust row; it only bounds the true θ*(t) that simulations may use (e.g. bang-bang at the rate bound). The
//!   method allows the drift at no cost here.
//! - α(h) = γh with γ = 10 s⁻¹, the natural frequency √(K/I) = 10 rad/s of the joint. From rest at φ = 0 the
//!   spring accelerates the joint towards φ_e = φ_max at about 100 rad/s², ten times the φ̈_max that the
//!   stopping term assumes; with γ ≲ 7 the robust row (worst bh = 2, br = 20) is already infeasible within 12 ms
//!   of the start (w ≈ 1 rad/s, single-joint computation with nominal br = 0 and br = 20 when infeasible);
//!   γ ≥ 7.5 gets through the approach, and larger γ only makes the failure near φ_max (below) come earlier
//!   (γ = 10: t ≈ 0.91 s; γ = 20: t ≈ 0.54 s).
//! - α_V(V) = c V with c = 1 s⁻¹ (constant `cv`): well below the decay rate B/I = 6 s⁻¹ of the nominally damped
//!   joint's energy, so a relaxed CLF row (17b) asks for a rate the damping can deliver while moving. V is not a
//!   true rCLF for this system: L_g V = −2 w_i²/I vanishes at w = 0, where V̇ = 0 > −cV whenever φ ≠ φ_e, so the
//!   CLF row needs its relaxation δ at rest.
//! - Initial state of the examples: [`X0`], all joints at rest at φ = 0 (h_i = φ_max = 1, V = 3).
//! - Region (the box a verifier works over unless given another): φ_i ∈ [−1.1, 1.1] rad, w_i ∈ [−6.5, 6.5]
//!   rad/s. The joint range |φ_i| ≤ φ_max = 1 with 0.1 rad to spare, so that the rest points 0.9978
//!   (τ_e = −0.11) and 1.0022 (the literal data) and the states just past φ_max where the filter fails are
//!   inside; the speeds are the largest the safe set allows there: with |φ_i| ≤ 1.1, h_i ≥ 0 gives
//!   w_i² ≤ 2 φ̈_max (φ_max + 1.1) = 42, |w_i| ≤ 6.49, so the region holds the whole safe set of the joint range
//!   (the safe set itself is unbounded: for w_i > 0 it contains every φ_i ≤ φ_max − w_i²/(2 φ̈_max)). It holds
//!   [`X0`], every campaign start (|φ_i| ≤ 1, |w_i| ≤ 3) and the paper's filtered runs: they keep
//!   h_i ≥ −0.0022 (docs/paper_table.md), and φ_i grows only while w_i > 0, where that gives φ_i ≤ 1.0022 (and
//!   symmetrically φ_i ≥ −1.0022), hence |w_i| ≤ 6.33.
//!
//! Known caveats (docs/method.md, "Corrections to the paper", items 11 and 12), kept as the paper states the model:
//! - sign(w_i) makes h_i discontinuous at w_i = 0 (unless φ_i = 0): the limits are φ_max − φ_i from w_i > 0 and
//!   φ_max + φ_i from w_i < 0, while h_i(w_i = 0) = φ_max (sign(0) = 0). h is not C¹ as Theorems 1–3 require;
//!   the generated ∂sign/∂w = 0 is the derivative away from the jump only.
//! - L_g h_i = w_i²/(I φ̈_max) = 2 w_i²/10 vanishes at w_i = 0: the relative-degree-one condition fails on the part
//!   of ∂S with w_i = 0. Exactly at w_i = 0 the row still holds for any u, because L_f h_i = −|w_i| + … = 0 and
//!   ḣ_i + γh_i = γ φ_max = 10 > 0, but that is the artefact of sign(0) = 0.
//! - The acceleration limit |φ̈_i| ≤ φ̈_max is not encoded by (22) (nor by anything else here): at [`X0`] the
//!   joint accelerates at 100.22 rad/s², and a damping input can do nothing about it at w = 0.
//!
//! Where the robust condition can fail. With bh_i = 2 (the worst case, since q_i grows with bh_i) and br_i = 20
//! (the best input, L_g h_i ≥ 0), the largest achievable ḣ_i + γh_i is
//! −|w| + (w/φ̈_max)((K/I)(φ − φ_e) − τ_e/I) + 22 w²/(I φ̈_max) + γh. Near φ = φ_max = φ_e with small w > 0 this is
//! about −1.022 w + 4.4 w² + γh: on the boundary h = 0 it is negative for 0 < w < 0.24 rad/s, and inside, the row
//! is infeasible where h < (1.022 w − 4.4 w²)/γ (h ≲ 0.006 for γ = 10). More fundamentally, the static
//! equilibrium φ* = φ_e + τ_e/K = 1.0022 lies outside the safe set φ ≤ φ_max = 1, and damping cannot move an
//! equilibrium (it exerts no torque at w = 0): every trajectory that settles ends at h_i = −0.0022, so no
//! controller with |br| ≤ 20 keeps h_i ≥ 0 forever from [`X0`]. Under the filter with nominal br = 0 the robust
//! row first becomes infeasible at t ≈ 0.91 s, φ ≈ 0.9992, w ≈ 0.0085 rad/s (γ = 10; from there on the filter's
//! infeasibility handling decides the input), and φ then settles at 1.0022 (the unit tests check all of this).
//! The paper's Fig. 3 shows φ₁ staying below φ_max, which these data do not allow.

/// The initial state of the examples: every joint at rest at φ = 0 (φ1, φ2, φ3, w1, w2, w3).
pub const X0: [f64; 6] = [0.0; 6];

rcbf::rcbf_model! {
    /// Three-joint assistive shoulder exoskeleton with robot damping inputs, uncertain human damping and one
    /// stopping-distance barrier per joint (rCBF-MM).
    pub model Shoulder {
        state phi1, phi2, phi3, w1, w2, w3;
        // The joint range with a margin and the speeds its safe set allows (see the module documentation).
        region phi1 in [-1.1, 1.1], phi2 in [-1.1, 1.1], phi3 in [-1.1, 1.1],
            w1 in [-6.5, 6.5], w2 in [-6.5, 6.5], w3 in [-6.5, 6.5];
        input br1 in [-20.0, 20.0], br2 in [-20.0, 20.0], br3 in [-20.0, 20.0];
        param bh1 in [2.0, 4.0], rate in [-1.0, 1.0];
        param bh2 in [2.0, 4.0], rate in [-1.0, 1.0];
        param bh3 in [2.0, 4.0], rate in [-1.0, 1.0];
        const inertia = 0.5;
        const k = 50.0;
        const phie = 1.0;
        const taue = 0.11;
        const phimax = 1.0;
        const accmax = 10.0;
        const gamma = 10.0;
        const cv = 1.0;

        f = [
            w1,
            w2,
            w3,
            -(k/inertia)*(phi1 - phie) + taue/inertia - w1*bh1/inertia,
            -(k/inertia)*(phi2 - phie) + taue/inertia - w2*bh2/inertia,
            -(k/inertia)*(phi3 - phie) + taue/inertia - w3*bh3/inertia,
        ];
        g = [
            [0, 0, 0],
            [0, 0, 0],
            [0, 0, 0],
            [-w1/inertia, 0, 0],
            [0, -w2/inertia, 0],
            [0, 0, -w3/inertia],
        ];

        barrier joint1 = (phimax - sign(w1)*phi1) - w1^2/(2*accmax), alpha(h) = gamma*h;
        barrier joint2 = (phimax - sign(w2)*phi2) - w2^2/(2*accmax), alpha(h) = gamma*h;
        barrier joint3 = (phimax - sign(w3)*phi3) - w3^2/(2*accmax), alpha(h) = gamma*h;
        lyapunov tracking = (phi1 - phie)^2 + (phi2 - phie)^2 + (phi3 - phie)^2 + w1^2 + w2^2 + w3^2,
            alpha(V) = cv*V;
    }
}

rcbf::rcbf_model! {
    /// The same shoulder exoskeleton with the affine method: rCBF-L (paper (8)) for each joint barrier and
    /// rCLF-L (16) for the tracking function. The data and choices are those of [`Shoulder`]; ḣ_i + γh_i and
    /// V̇ + cV are affine in θ = (bh1, bh2, bh3), and g does not depend on θ.
    pub model ShoulderAffine {
        state phi1, phi2, phi3, w1, w2, w3;
        // The joint range with a margin and the speeds its safe set allows (see the module documentation).
        region phi1 in [-1.1, 1.1], phi2 in [-1.1, 1.1], phi3 in [-1.1, 1.1],
            w1 in [-6.5, 6.5], w2 in [-6.5, 6.5], w3 in [-6.5, 6.5];
        input br1 in [-20.0, 20.0], br2 in [-20.0, 20.0], br3 in [-20.0, 20.0];
        param bh1 in [2.0, 4.0], rate in [-1.0, 1.0];
        param bh2 in [2.0, 4.0], rate in [-1.0, 1.0];
        param bh3 in [2.0, 4.0], rate in [-1.0, 1.0];
        const inertia = 0.5;
        const k = 50.0;
        const phie = 1.0;
        const taue = 0.11;
        const phimax = 1.0;
        const accmax = 10.0;
        const gamma = 10.0;
        const cv = 1.0;

        f = [
            w1,
            w2,
            w3,
            -(k/inertia)*(phi1 - phie) + taue/inertia - w1*bh1/inertia,
            -(k/inertia)*(phi2 - phie) + taue/inertia - w2*bh2/inertia,
            -(k/inertia)*(phi3 - phie) + taue/inertia - w3*bh3/inertia,
        ];
        g = [
            [0, 0, 0],
            [0, 0, 0],
            [0, 0, 0],
            [-w1/inertia, 0, 0],
            [0, -w2/inertia, 0],
            [0, 0, -w3/inertia],
        ];

        barrier joint1 = (phimax - sign(w1)*phi1) - w1^2/(2*accmax), alpha(h) = gamma*h, method = affine;
        barrier joint2 = (phimax - sign(w2)*phi2) - w2^2/(2*accmax), alpha(h) = gamma*h, method = affine;
        barrier joint3 = (phimax - sign(w3)*phi3) - w3^2/(2*accmax), alpha(h) = gamma*h, method = affine;
        lyapunov tracking = (phi1 - phie)^2 + (phi2 - phie)^2 + (phi3 - phie)^2 + w1^2 + w2^2 + w3^2,
            alpha(V) = cv*V, method = affine;
    }
}

#[cfg(test)]
mod tests {
    //! The claims of the module documentation, checked on the generated code alone (the Model trait; the
    //! robust minima are computed here, independently of the runtime's filter).
    use super::*;
    use rcbf::{Bounding, Interval, Model, ParamBoxes};

    const BH: [f64; 3] = [3.0; 3];

    /// A state with joint 1 at (φ, w) and joints 2, 3 at rest at φ = 0.
    fn joint1(phi: f64, w: f64) -> [f64; 6] {
        [phi, 0.0, 0.0, w, 0.0, 0.0]
    }

    /// rCBF-MM: the rigorous lower bound of min over Θ × Θ_d of ḣ_i + γh_i at the input `u`.
    fn mm_margin(m: &dyn Model, i: usize, x: &[f64], u: &[f64]) -> f64 {
        let mut lg = [Interval::ZERO; 3];
        let q = m.barrier_row(
            i,
            x,
            ParamBoxes::new(m.default_param_box(), m.default_rate_box()),
            Bounding::default(),
            &mut lg,
        );
        q.lo + lg
            .iter()
            .zip(u)
            .map(|(g, &uk)| (g.lo * uk).min(g.hi * uk))
            .sum::<f64>()
    }

    /// rCBF-L: the exact minimum of the affine split (7) over the vertices of Θ × Θ_d at the input `u`.
    fn l_margin(m: &dyn Model, i: usize, x: &[f64], u: &[f64]) -> f64 {
        let (mut phi, mut rho, mut psi, mut tau) = ([0.0; 3], [0.0; 9], [0.0; 3], [0.0; 3]);
        let sigma = m
            .barrier_affine(i, x, &mut phi, &mut rho, &mut psi, &mut tau)
            .expect("declared affine");
        let (tb, rb) = (m.default_param_box(), m.default_rate_box());
        let mut best = f64::INFINITY;
        for a in 0..8 {
            for b in 0..8 {
                let mut s = sigma + tau.iter().zip(u).map(|(t, v)| t * v).sum::<f64>();
                for j in 0..3 {
                    let th = if a >> j & 1 == 0 { tb[j].lo } else { tb[j].hi };
                    let thd = if b >> j & 1 == 0 { rb[j].lo } else { rb[j].hi };
                    let c: f64 = phi[j] + (0..3).map(|k| rho[j * 3 + k] * u[k]).sum::<f64>();
                    s += c * th + psi[j] * thd;
                }
                best = best.min(s);
            }
        }
        best
    }

    /// Both margins of joint 1 with full damping br = 20 (the best input: L_g h ≥ 0).
    fn margins(x: &[f64; 6]) -> (f64, f64) {
        let u = [20.0; 3];
        (
            mm_margin(&Shoulder::default(), 0, x, &u),
            l_margin(&ShoulderAffine::default(), 0, x, &u),
        )
    }

    #[test]
    fn at_rest_the_row_holds_through_sign_zero() {
        let m = Shoulder::default();
        for i in 0..3 {
            assert_eq!(m.barrier(i, &X0, &BH), 1.0);
        }
        // L_g h = 0 at w = 0, and ḣ + γh = γ φ_max = 10 for every input.
        for u in [[20.0; 3], [-20.0; 3]] {
            let (mm, l) = (
                mm_margin(&m, 0, &X0, &u),
                l_margin(&ShoulderAffine::default(), 0, &X0, &u),
            );
            assert!(
                (mm - 10.0).abs() < 1e-9 && (l - 10.0).abs() < 1e-9,
                "{mm} {l}"
            );
        }
        // h jumps at w1 = 0 where φ1 ≠ 0: φ_max − φ1 from w1 > 0, φ_max at w1 = 0, φ_max + φ1 from w1 < 0.
        let (a, b, c) = (
            m.barrier(0, &joint1(0.5, 1e-300), &BH),
            m.barrier(0, &joint1(0.5, 0.0), &BH),
            m.barrier(0, &joint1(0.5, -1e-300), &BH),
        );
        assert_eq!((a, b, c), (0.5, 1.0, 1.5));
    }

    #[test]
    fn the_row_fails_near_phi_max_at_small_speed() {
        // On the boundary h = 0 (φ = 1 − w²/20): infeasible for 0 < w < 0.24, feasible beyond.
        for (w, feasible) in [
            (0.01, false),
            (0.1, false),
            (0.23, false),
            (0.25, true),
            (1.0, true),
            (5.0, true),
        ] {
            let (mm, l) = margins(&joint1(1.0 - w * w / 20.0, w));
            assert_eq!(mm >= 0.0, feasible, "w = {w}: MM margin {mm}");
            assert_eq!(l >= 0.0, feasible, "w = {w}: L margin {l}");
            // Each bh_i occurs once in q_i: the MM row is exact, like the L row.
            assert!((mm - l).abs() <= 1e-9 * (1.0 + l.abs()), "{mm} vs {l}");
        }
        // Inside: infeasible where h < (1.022 w − 4.4 w²)/γ, e.g. at the documented failure point.
        assert!(margins(&joint1(0.9992, 0.0085)).0 < 0.0);
        assert!(margins(&joint1(0.99, 0.0085)).0 > 0.0);
    }

    #[test]
    fn the_equilibrium_is_outside_the_safe_set() {
        let m = Shoulder::default();
        let phi_star = m.phie + m.taue / m.k;
        let x = [phi_star, phi_star, phi_star, 0.0, 0.0, 0.0];
        let mut fv = [0.0; 6];
        m.f(&x, &BH, &mut fv);
        assert!(fv.iter().all(|v| v.abs() < 1e-12), "{fv:?}");
        assert!(m.barrier(0, &joint1(phi_star, 1e-12), &BH) < -0.0021);
    }

    /// The closed loop from X0 under the rCBF-MM filter with nominal br = 0. Each row involves only its own
    /// joint's input and the cost ½‖br − 0‖² is separable, so the QP (10) is solved joint by joint in closed
    /// form; where a row is infeasible, br = 20 (its best input). RK4, 1 ms, input held; true bh = 3.
    /// Returns (time and state of the first infeasible step, final state).
    fn closed_loop(gamma: f64, duration: f64) -> (Option<(f64, [f64; 6])>, [f64; 6]) {
        let m = Shoulder {
            gamma,
            ..Shoulder::default()
        };
        let dt = 1e-3;
        let mut x = X0;
        let mut first = None;
        let rhs = |x: &[f64; 6], u: &[f64; 3]| {
            let (mut f, mut g) = ([0.0; 6], [0.0; 18]);
            m.f(x, &BH, &mut f);
            m.g(x, &BH, &mut g);
            let mut out = [0.0; 6];
            for i in 0..6 {
                out[i] = f[i] + (0..3).map(|k| g[i * 3 + k] * u[k]).sum::<f64>();
            }
            out
        };
        for step in 0..(duration / dt) as usize {
            let mut u = [0.0; 3];
            for i in 0..3 {
                let mut lg = [Interval::ZERO; 3];
                let q = m.barrier_row(
                    i,
                    &x,
                    ParamBoxes::new(m.default_param_box(), m.default_rate_box()),
                    Bounding::default(),
                    &mut lg,
                );
                // Row: L_g h_i · br_i ≥ −q.lo with L_g h_i ≥ 0 (an exact point interval here).
                assert!(lg[i].lo >= 0.0);
                if q.lo < 0.0 {
                    let need = if lg[i].lo > 0.0 {
                        -q.lo / lg[i].lo
                    } else {
                        f64::INFINITY
                    };
                    if need > 20.0 && first.is_none() {
                        first = Some((step as f64 * dt, x));
                    }
                    u[i] = need.min(20.0);
                }
            }
            let add = |a: &[f64; 6], k: &[f64; 6], s: f64| std::array::from_fn(|j| a[j] + s * k[j]);
            let k1 = rhs(&x, &u);
            let k2 = rhs(&add(&x, &k1, dt / 2.0), &u);
            let k3 = rhs(&add(&x, &k2, dt / 2.0), &u);
            let k4 = rhs(&add(&x, &k3, dt), &u);
            x = std::array::from_fn(|j| {
                x[j] + dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            });
        }
        (first, x)
    }

    #[test]
    fn closed_loop_from_rest_fails_near_phi_max() {
        // γ = 10: the row holds through the approach and fails at t ≈ 0.91 s near φ_max; the joint then settles
        // at the equilibrium φ* = 1.0022 outside the safe set.
        let (first, end) = closed_loop(10.0, 3.0);
        let (t, x) = first.expect("the row fails somewhere");
        assert!((0.88..0.94).contains(&t), "first failure at {t}, x = {x:?}");
        assert!(
            (0.999..1.0).contains(&x[0]) && (0.005..0.012).contains(&x[3]),
            "{x:?}"
        );
        assert!(end[0] > 1.0021 && end[0] < 1.0023, "{end:?}");
        // γ = 7 is too small for the approach: the row fails within 15 ms of the start; γ = 20 fails earlier
        // near φ_max than γ = 10.
        let (t7, _) = closed_loop(7.0, 0.1).0.expect("fails");
        assert!(t7 < 0.015, "{t7}");
        let (t20, _) = closed_loop(20.0, 1.0).0.expect("fails");
        assert!((0.5..0.58).contains(&t20), "{t20}");
    }
}
