//! A boat in a V-shaped inlet, pushed towards the apex by a current it cannot beat: two barriers (the walls)
//! that are each a robust CBF alone and jointly infeasible near the apex. The model of issue 15 for the joint
//! property of the verifier (`rcbf::verify`).
//!
//! States: position `x` across the inlet and `y` along it (m), the apex at the origin; inputs: velocity
//! commands `ux`, `uy` in [−1, 1] m/s; uncertain parameter: the current `c` ∈ [1.1, 1.3] m/s, pushing in −y,
//! constant. ẋ = u_x, ẏ = u_y − c. The walls are |x| = s y with s = 0.5; the safe set is the inlet
//! |x| ≤ s y, one barrier per wall: h_left = s y − x, h_right = s y + x, α(h) = γ h with γ = 1 s⁻¹.
//!
//! Where the rows can be met (each parameter occurs once; the MM rows are exact):
//! - one wall alone: L_g h_left = (−1, s), q_left ≥ −s c_max + γ h, and u = (−1, 1) gives
//!   ḣ + γh ≥ 1 + s − s c_max + γ h = 1 − 0.15 + γ h > 0 on the band: each wall is a robust CBF (move away from
//!   it, across the current);
//! - both walls: the sum of the two rows reads 2 s (u_y − c) + γ (h_left + h_right) ≥ 0, that is
//!   u_y ≥ c − γ y, which no |u_y| ≤ 1 meets when y < (c_max − 1)/γ = 0.3 m. Near the apex the current pushes
//!   the boat into one wall or the other whatever it does: the joint property fails there, and the verifier's
//!   joint counterexamples lie at y < 0.3 where both bands meet.
//!
//! The inlet's walls meet the bands of both barriers only near the apex (h_left + h_right = 2 s y), so with a
//! band of thickness ε the joint property is at stake for y ≤ ε/s.

rcbf::rcbf_model! {
    /// A boat in a V-shaped inlet against an uncertain current: two walls, each a robust CBF alone, jointly
    /// infeasible near the apex.
    pub model Funnel {
        state x, y;
        // The inlet 2 m to each side and 4 m along it: both walls from the apex up, the apex where they conflict.
        region x in [-2, 2], y in [0, 4];
        input ux in [-1.0, 1.0], uy in [-1.0, 1.0];
        param c in [1.1, 1.3];
        const s = 0.5;
        const gamma = 1.0;

        f = [0, -c];
        g = [[1, 0], [0, 1]];

        barrier left = s*y - x, alpha(h) = gamma*h;
        barrier right = s*y + x, alpha(h) = gamma*h;
    }
}
