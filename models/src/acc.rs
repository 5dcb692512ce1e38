//! Adaptive cruise control with a time-to-collision barrier and known mass (paper §4.1, "Known Mass").
//!
//! States: ego speed `v` (m/s) and distance to the lead vehicle `d` (m); input: wheel force `u` (N);
//! uncertain parameters θ = (f0, f1, f2, vl): the rolling-resistance coefficients of
//! F_r(v) = f0 + f1 v + f2 v² and the lead vehicle's speed, which may vary in time.
//!
//! Data from Ames et al. (CDC 2014), as reproduced in several public implementations (docs/method.md, "ACC with
//! known mass"):
//! m = 1650 kg, nominal f0 = 0.1 N, f1 = 5 N·s/m, f2 = 0.25 N·s²/m², desired speed v_d = 24 m/s, input bound
//! |u| ≤ 0.3·m·9.81 = 4855.95 N.
//!
//! Decisions the paper leaves open, made here:
//! - Θ: each friction coefficient in a box of ±50 % (f0), ±20 % (f1, f2) around its nominal value, wide enough
//!   that ignoring the uncertainty matters, narrow enough to stay physical. The lead speed vl ∈ [10, 16] m/s
//!   brackets the 13.89 m/s (50 km/h) of the original ACC example.
//! - Θ_d: the friction coefficients are constant (rate [0, 0]); the lead vehicle changes speed by at most
//!   0.5 m/s², a gentle drive: large enough that ignoring v̇_l breaks the adaptive baselines (paper Fig. 1 right).
//! - T_c = 1.8 s: the time headway of the original ACC example, reused as time to collision.
//! - α(h) = γ h with γ = 1 s⁻¹: linear (extended class-K, so α is defined for negative bounds of h too,
//!   docs/method.md, "Corrections to the paper", item 3); γ = 1 lets h decay with a one-second time constant.
//! - α_V(V) = 5 V, the CLF rate of the reproductions (α3 as a function of V, same section, item 8).
//!
//! Where the robust condition can be met. With h_rob = min over Θ of h = d − T_c (v − 10), the worst case is
//! v_l = 10, v̇_l = −0.5, least friction, and full braking must satisfy
//! −T_c(−u_max)/m ≥ v − 10 + 0.5 T_c − T_c F_r,min(v)/m − γ h_rob, that is
//! v − 10 ≤ T_c (u_max + F_r,min(v))/m − 0.5 T_c + γ h_rob ≈ 4.5 m/s + γ h_rob. So the TTC barrier is an
//! rCBF-MM (Definition 5) only on this part of the robust safe set; a start at h_rob ≈ 0 must have v ≲ 14.5 m/s.
//! The examples and tests start inside it (v0 ≤ 14 m/s).
//!
//! The declared region, v ∈ [0, 35] m/s and d ∈ [0, 100] m (the box a verifier works over unless given
//! another): speeds from standstill to 35 m/s (126 km/h), above both the desired 24 m/s and the fastest lead
//! (16 m/s), and distances from contact to 100 m. Negative speeds and distances are left out: the friction law
//! is that of forward motion, and d < 0 is a collision. The region contains every start of the examples, the
//! paper's scenarios and the campaign (v0 ≤ 17.5 m/s, d0 ≤ 16.5 m), and at every speed in it the whole band
//! 0 ≤ h(x, θ) ≤ ε for some θ ∈ Θ with d ≥ 0, for every ε ≤ 55 m: a state of that band has
//! T_c (v − 16) ≤ d ≤ T_c (v − 10) + ε ≤ 45 m + ε.

rcbf::rcbf_model! {
    /// Adaptive cruise control with a time-to-collision barrier and known mass.
    pub model AccKnownMass {
        state v, d;
        region v in [0, 35], d in [0, 100]; // see the module documentation
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V;
    }
}

/// The nominal ("legacy") controller k(x) that the safety filter wraps: it tracks the desired speed v_d with a
/// first-order response, compensating the nominal rolling resistance, and saturates at the input bound.
///
/// k(x) = m·(−k_v (v − v_d)) + F_r(v; θ̂) with θ̂ the nominal friction coefficients (0.1, 5, 0.25).
#[derive(Clone, Debug, PartialEq)]
pub struct CruiseController {
    /// Speed-error gain k_v (1/s).
    pub gain: f64,
    /// Nominal friction coefficients (f0, f1, f2).
    pub friction: [f64; 3],
    /// Input bound (N).
    pub u_max: f64,
}

impl Default for CruiseController {
    fn default() -> Self {
        CruiseController {
            gain: 1.0,
            friction: [0.1, 5.0, 0.25],
            u_max: 4855.95,
        }
    }
}

impl CruiseController {
    /// k(x) for the model's constants.
    pub fn control(&self, model: &AccKnownMass, x: &[f64]) -> f64 {
        self.control_with(model.m, model.vd, x)
    }

    /// k(x) for a mass `m` and desired speed `vd`.
    pub fn control_with(&self, m: f64, vd: f64, x: &[f64]) -> f64 {
        let v = x[0];
        let [f0, f1, f2] = self.friction;
        let fr = f0 + f1 * v + f2 * v * v;
        (m * (-self.gain * (v - vd)) + fr).clamp(-self.u_max, self.u_max)
    }
}

rcbf::rcbf_model! {
    /// The same adaptive cruise control model with the affine method: rCBF-L (paper (8)) for the
    /// time-to-collision barrier and rCLF-L (16) for the speed. The data and the choices are those of
    /// [`AccKnownMass`]; here ḣ + γh and V̇ + 5V are affine in θ = (f0, f1, f2, vl), so the robust condition is
    /// exact (necessary and sufficient) and Θ, Θ_d may be polytopes.
    pub model AccKnownMassAffine {
        state v, d;
        region v in [0, 35], d in [0, 100]; // see the module documentation
        input u in [-4855.95, 4855.95];
        param f0 in [0.05, 0.15];
        param f1 in [4.0, 6.0];
        param f2 in [0.2, 0.3];
        param vl in [10.0, 16.0], rate in [-0.5, 0.5];
        const m = 1650.0;
        const tc = 1.8;
        const vd = 24.0;
        const gamma = 1.0;

        f = [-(f0 + f1*v + f2*v^2)/m, vl - v];
        g = [[1/m], [0]];

        barrier ttc = d - tc*(v - vl), alpha(h) = gamma*h, method = affine;
        lyapunov speed = (v - vd)^2, alpha(V) = 5*V, method = affine;
    }
}
