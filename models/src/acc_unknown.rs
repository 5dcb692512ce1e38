//! Adaptive cruise control with unknown mass and a time-varying lead vehicle (paper §4.1, "Unknown Mass and
//! Time-Varying Lead Vehicle Velocity"; docs/method.md, "ACC with unknown mass").
//!
//! States: ego speed `v` (m/s) and distance `d` (m); input: wheel force `u` (N), |u| ≤ 4855.95 N as in
//! [`crate::acc`] (0.3·1650·9.81: the force bound does not scale with the unknown mass). With the mass unknown
//! the parameters are the paper's θ = (ξ, f1/m, f2/m, v_l, 1/m) (`xi, f1m, f2m, vl, minv`) and
//!
//! v̇ = −f0/m − θ2 v − θ3 v² + θ5 u,  ḋ = v_l − v,  f0/m = μ_s g_grav MF(ξ),
//!
//! with μ_s = 1, g_grav = 9.81 m/s², C_s = 2, E_s = 1, S_f = 10, |ξ| ≤ π·1e−6 and the paper's magic formula
//! MF(ξ) = sin(C_s atan(S_f ξ) − E_s (S_f ξ − atan(S_f ξ))). The barrier, its α and the Lyapunov function are
//! those of [`crate::acc`]: h = d − T_c (v − v_l), T_c = 1.8 s, α(h) = γh with γ = 1 s⁻¹; V = (v − v_d)²,
//! v_d = 24 m/s, α_V = 5V. Here g = [θ5; 0] depends on θ: L_g h = −T_c θ5, so the rCBF-MM row uses the u⁺/u⁻
//! split with both ends of the box of θ5 (the heaviest car for braking, the lightest for accelerating).
//!
//! The magic formula. The standard Pacejka form (Pacejka, Tire and Vehicle Dynamics, eq. (1.6), recalled, not
//! re-read) is D sin(C atan(Bx − E(Bx − atan(Bx)))): the E-term is inside the atan and multiplied by C. The
//! paper's form puts it outside the atan (docs/method.md, "Corrections to the paper", item 16). [`AccUnknownMass`]
//! implements the paper's
//! form; [`AccUnknownMassPacejka`] is the same model with the standard form. Both are C_s S_f ξ + O(ξ³) and
//! differ by about 1e−13 m/s² on |ξ| ≤ π·1e−6, where f0/m itself is at most 9.81·sin(2π·1e−5) ≈ 6.16e−4 m/s²
//! (f0 ≈ 1.02 N at 1650 kg): the choice does not matter numerically, and the friction of ξ is negligible beside
//! f1 v/m (about 0.04 m/s² at 14 m/s).
//!
//! Decisions the paper leaves open, made here:
//! - Mass m ∈ [1400, 1900] kg around the 1650 kg of [`crate::acc`] (−15 %, +15 %: passengers and load). Hence
//!   1/m ∈ [1/1900, 1/1400] = [5.2632e−4, 7.1429e−4], declared outward as [5.263e−4, 7.143e−4].
//! - f1/m, f2/m: the boxes of [`crate::acc`] (f1 ∈ [4, 6], f2 ∈ [0.2, 0.3]) divided by the mass interval, rounded
//!   outward so that every pair (f_i, m) lies inside: f1/m ∈ [4/1900, 6/1400] = [2.105e−3, 4.286e−3] → declared
//!   [2.1e−3, 4.3e−3]; f2/m ∈ [0.2/1900, 0.3/1400] = [1.053e−4, 2.143e−4] → [1.05e−4, 2.15e−4]. The boxes
//!   forget that f1/m, f2/m and 1/m share m (a box is the hull of the true, correlated set: sound, conservative).
//! - v_l ∈ [10, 16] m/s with rate [−0.5, 0.5] m/s², as in [`crate::acc`]. The other parameters are constant
//!   (rate [0, 0]); ξ could vary quickly in reality, but ∂h/∂ξ = 0 and V does not use rates, so a rate bound
//!   for ξ (or for any parameter but v_l) would enter no row.
//! - [`AccUnknownMassAffine`] (rCBF-L/rCLF-L): the paper replaces the magic formula by "|f0| ≤ 1". With the mass
//!   unknown, f0 enters v̇ as f0·(1/m), bilinear in (f0, 1/m), so the affine split (7) exists only if the
//!   parameter is f0/m itself (docs/method.md, "Corrections to the paper", item 17): θ = (f0m, f1m, f2m, vl, minv).
//!   |f0| ≤ 1 N for
//!   every m ≥ 1400 kg gives |f0/m| ≤ 1/1400 = 7.1429e−4 m/s², declared outward as [−7.15e−4, 7.15e−4]. This box
//!   contains the magic formula's range ±6.16e−4 (for every ξ in its box), so the affine model is robust to
//!   everything the MM model is. f1m, f2m, vl, minv as above.
//!
//! Where the robust condition can be met. With h_rob = min over Θ of h = d − T_c (v − 10), the worst case of q
//! is v_l = 10, v̇_l = −0.5 and least friction (f0/m = −6.16e−4, f1/m = 2.1e−3, f2/m = 1.05e−4), and of the input
//! term under full braking u = −u_max the least 1/m (the heaviest car: deceleration u_max/1900 = 2.556 m/s²
//! against 2.943 m/s² at 1650 kg). The row (for both methods: each parameter occurs once in q and in L_g h) can
//! be met only if
//! v − 10 ≤ T_c (u_max θ5,min + f0m_min + f1m_min v + f2m_min v²) − 0.5 T_c + γ h_rob ≈ 3.70 + 0.09 + γ h_rob
//! (at v ≈ 14 m/s). So a start at h_rob ≈ 0 must have v ≲ 13.79 m/s (13.787 for both models; known mass: 14.51);
//! the unknown mass costs 0.72 m/s of admissible closing speed. Examples should start at v0 ≤ 13.5 m/s when
//! close to the boundary. [`crate::acc::CruiseController::control_with`] with the nominal m = 1650 serves as the
//! nominal controller (it does not know the mass; the filter does not need it to).
//!
//! The declared region is that of [`crate::acc`], v ∈ [0, 35] m/s and d ∈ [0, 100] m, for the same reasons: the
//! barrier and the lead's box are the same, so it contains the same band, and the mass does not change where
//! the car can be.

rcbf::rcbf_model! {
    /// Adaptive cruise control with a time-to-collision barrier, unknown mass and magic-formula friction
    /// (the paper's form), rCBF-MM.
    pub model AccUnknownMass {
        state v, d;
        region v in [0, 35], d in [0, 100]; // that of `crate::acc`, see the module documentation
        input u in [-4855.95, 4855.95];
        param xi in [-3.1416e-6, 3.1416e-6];
        param f1m in [0.0021, 0.0043];
        param f2m in [0.000105, 0.000215];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param minv in [0.0005263, 0.0007143];
        const mus = 1.0;
        const grav = 9.81;
        const cs = 2.0;
        const es = 1.0;
        const sf = 10.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [
            -mus*grav*sin(cs*atan(sf*xi) - es*(sf*xi - atan(sf*xi))) - f1m*v - f2m*v^2,
            vl - v,
        ];
        g = [[minv], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V;
    }
}

rcbf::rcbf_model! {
    /// [`AccUnknownMass`] with the standard Pacejka magic formula, sin(C atan(Bx − E(Bx − atan(Bx)))), in place
    /// of the paper's form; everything else is the same.
    pub model AccUnknownMassPacejka {
        state v, d;
        region v in [0, 35], d in [0, 100]; // that of `crate::acc`, see the module documentation
        input u in [-4855.95, 4855.95];
        param xi in [-3.1416e-6, 3.1416e-6];
        param f1m in [0.0021, 0.0043];
        param f2m in [0.000105, 0.000215];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param minv in [0.0005263, 0.0007143];
        const mus = 1.0;
        const grav = 9.81;
        const cs = 2.0;
        const es = 1.0;
        const sf = 10.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [
            -mus*grav*sin(cs*atan(sf*xi - es*(sf*xi - atan(sf*xi)))) - f1m*v - f2m*v^2,
            vl - v,
        ];
        g = [[minv], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V;
    }
}

rcbf::rcbf_model! {
    /// Adaptive cruise control with unknown mass for the affine method (rCBF-L (8), rCLF-L (16)): the friction
    /// offset is the bounded parameter f0/m (|f0| ≤ 1 N for m ≥ 1400 kg), so that ḣ + γh and V̇ + 5V are affine
    /// in θ = (f0m, f1m, f2m, vl, minv). The other data are those of [`AccUnknownMass`].
    pub model AccUnknownMassAffine {
        state v, d;
        region v in [0, 35], d in [0, 100]; // that of `crate::acc`, see the module documentation
        input u in [-4855.95, 4855.95];
        param f0m in [-0.000715, 0.000715];
        param f1m in [0.0021, 0.0043];
        param f2m in [0.000105, 0.000215];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        param minv in [0.0005263, 0.0007143];
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [-f0m - f1m*v - f2m*v^2, vl - v];
        g = [[minv], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h, method = affine;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V, method = affine;
    }
}

#[cfg(test)]
mod tests {
    //! The claims of the module documentation, checked on the generated code alone (the Model trait; the
    //! robust minima are computed here, independently of the runtime's filter).
    use super::*;
    use rcbf::{Bounding, Interval, Model, ParamBoxes};

    const UMAX: f64 = 4855.95;

    /// rCBF-MM: the rigorous lower bound of min over Θ × Θ_d of ḣ + γh at the input `u`.
    fn mm_margin(m: &dyn Model, x: &[f64], u: f64) -> f64 {
        let mut lg = [Interval::ZERO];
        let q = m.barrier_row(
            0,
            x,
            ParamBoxes::new(m.default_param_box(), m.default_rate_box()),
            Bounding::default(),
            &mut lg,
        );
        q.lo + (lg[0].lo * u).min(lg[0].hi * u)
    }

    /// rCBF-L: the exact minimum of the affine split (7) over the vertices of Θ × Θ_d at the input `u`.
    fn l_margin(m: &dyn Model, x: &[f64], u: f64) -> f64 {
        let (mut phi, mut rho, mut psi, mut tau) = ([0.0; 5], [0.0; 5], [0.0; 5], [0.0]);
        let sigma = m
            .barrier_affine(0, x, &mut phi, &mut rho, &mut psi, &mut tau)
            .expect("declared affine");
        let (tb, rb) = (m.default_param_box(), m.default_rate_box());
        let mut best = f64::INFINITY;
        for a in 0..32 {
            for b in 0..32 {
                let mut s = sigma + tau[0] * u;
                for j in 0..5 {
                    let th = if a >> j & 1 == 0 { tb[j].lo } else { tb[j].hi };
                    let thd = if b >> j & 1 == 0 { rb[j].lo } else { rb[j].hi };
                    s += (phi[j] + rho[j] * u) * th + psi[j] * thd;
                }
                best = best.min(s);
            }
        }
        best
    }

    #[test]
    fn the_row_can_be_met_on_the_boundary_only_below_13_79() {
        // On the robust boundary h_rob = d − T_c (v − 10) = 0, with full braking (the best input: L_g h < 0).
        for (v, feasible) in [
            (5.0, true),
            (12.0, true),
            (13.78, true),
            (13.8, false),
            (14.0, false),
            (14.5, false),
        ] {
            let x = [v, 1.8 * (v - 10.0)];
            let mm = mm_margin(&AccUnknownMass::default(), &x, -UMAX);
            let pj = mm_margin(&AccUnknownMassPacejka::default(), &x, -UMAX);
            let l = l_margin(&AccUnknownMassAffine::default(), &x, -UMAX);
            assert_eq!(mm >= 0.0, feasible, "v = {v}: MM margin {mm}");
            assert_eq!(pj >= 0.0, feasible, "v = {v}: Pacejka margin {pj}");
            assert_eq!(l >= 0.0, feasible, "v = {v}: L margin {l}");
            // Each parameter occurs once in q and in L_g h: MM is exact up to rounding and the friction boxes
            // (magic formula ±6.16e−4 against ±7.15e−4 for f0/m: a difference of T_c·1e−4 at most).
            assert!(
                (mm - l).abs() < 2e-4 && (mm - pj).abs() < 1e-9,
                "{mm} {l} {pj}"
            );
        }
        // The known-mass bound is 0.72 m/s higher: the heaviest car brakes least.
        let known = crate::AccKnownMass::default();
        let x = [14.4, 1.8 * 4.4];
        let mut lg = [Interval::ZERO];
        let q = known.barrier_row(
            0,
            &x,
            ParamBoxes::new(known.default_param_box(), known.default_rate_box()),
            Bounding::default(),
            &mut lg,
        );
        assert!(q.lo + lg[0].lo.min(lg[0].hi) * -UMAX >= 0.0);
    }

    #[test]
    fn lg_h_depends_on_the_mass() {
        let m = AccUnknownMass::default();
        let (mut lg, mut dh) = ([0.0], [0.0; 5]);
        for minv in [1.0 / 1400.0, 1.0 / 1650.0, 1.0 / 1900.0] {
            let th = [0.0, 0.003, 0.00015, 13.0, minv];
            m.barrier_point(0, &[20.0, 30.0], &th, &[0.0; 5], &mut lg, &mut dh);
            assert_eq!(lg[0], -(1.8 * minv));
            assert_eq!(dh, [0.0, 0.0, 0.0, 1.8, 0.0]);
        }
    }

    #[test]
    fn the_boxes_contain_every_mass_and_friction_pair() {
        let b = AccUnknownMass::default().default_param_box();
        let a = AccUnknownMassAffine::default().default_param_box();
        for m in [1400.0, 1650.0, 1900.0] {
            for f1 in [4.0, 6.0] {
                assert!(
                    b[1].contains(f1 / m) && a[1].contains(f1 / m),
                    "f1/m = {}",
                    f1 / m
                );
            }
            for f2 in [0.2, 0.3] {
                assert!(
                    b[2].contains(f2 / m) && a[2].contains(f2 / m),
                    "f2/m = {}",
                    f2 / m
                );
            }
            assert!(b[4].contains(1.0 / m) && a[4].contains(1.0 / m));
            // |f0| ≤ 1 N.
            assert!(a[0].contains(1.0 / m) && a[0].contains(-1.0 / m));
        }
        let xi = std::f64::consts::PI * 1e-6;
        assert!(b[0].contains(xi) && b[0].contains(-xi));
    }

    #[test]
    fn the_two_magic_formulas_agree_and_lie_in_the_f0_over_m_box() {
        let (seed, pacejka) = (AccUnknownMass::default(), AccUnknownMassPacejka::default());
        let box_f0m = AccUnknownMassAffine::default().default_param_box()[0];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for xi in [-3.1416e-6, -1e-6, 0.0, 1e-6, 3.1416e-6] {
            let th = [xi, 0.0, 0.0, 13.0, 1.0 / 1650.0];
            // f[0] = −f0/m at v = 0.
            seed.f(&[0.0, 10.0], &th, &mut a);
            pacejka.f(&[0.0, 10.0], &th, &mut b);
            assert!((a[0] - b[0]).abs() < 1e-12, "{} vs {}", a[0], b[0]);
            assert!(a[0].abs() <= 6.17e-4 && box_f0m.contains(-a[0]), "{}", a[0]);
        }
    }
}
