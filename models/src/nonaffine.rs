//! Five models whose robust row is not affine in θ and whose q = L_f h + α(h) + ∂h/∂θ·θ̇ and L_g h share
//! parameters, so that bounding q and L_g h separately over Θ × Θ_d (the rCBF-MM row (5)) loses the
//! correlation between them. They are the test bed of the evaluation in [`crate::joint_eval`] (issue 17: how
//! much of the true robust input set the row admits), declared here with the same language as the paper's
//! models.
//!
//! | model | states | input | θ | where θ meets u |
//! |---|---|---|---|---|
//! | [`UnicycleObstacle`] | px, py, th | turn rate w | heading bias b, obstacle offset oy | L_g h = k (p − o) × e(th + b): **straddles 0** when heading at the obstacle |
//! | [`InvertedPendulum`] | phi, w | torque u | length l, mass ms | 1/(ms l²) in L_g h, g/l and 1/(ms l²) in q |
//! | [`GradeBraking`] | v, d | brake/traction u | grade beta, friction mu, drag cr | μ g cos β in L_g h, g sin β in q |
//! | [`Altitude`] | z, w | throttle u | thrust kt, mass ms, drag cd | kt/(kt − ms g) in L_g h and in h itself |
//! | [`CompassBoat`] | px, py | velocity ux, uy | compass bias beta, current cur, rock offset ox | R(β) rotates both the command and the current |
//!
//! Every model has α(h) = γ h (extended class K, so α is defined below 0 too), a declared region (the box the
//! checks and the evaluation sample states from), a finite input box and a rate box for every parameter. The
//! decisions, with their reasons, are in each model's documentation below. `rcbf check` (or
//! `rcbf::testing::check`) passes on each: models/tests/all/joint_eval.rs runs it.
//!
//! # [`UnicycleObstacle`]
//! A unicycle at constant speed v = 1 m/s steered by its turn rate w ∈ [−1, 1] rad/s must stay clear of an
//! obstacle at (0, oy). Its true heading is th + b: the heading sensor (a magnetometer near motors) has a bias
//! b ∈ [−0.2, 0.2] rad (about ±11°) that drifts with the motor currents at up to 0.05 rad/s; the obstacle's
//! lateral position is known to ±0.3 m (a map error, constant). The barrier is the usual one for a unicycle
//! with a turn-rate input, distance squared plus a look-ahead term that gives it relative degree one in w:
//!
//! h = px² + (py − oy)² − r² + k (px cos(th + b) + (py − oy) sin(th + b)),  r = 1 m, k = 0.5 m,
//!
//! so L_g h = k (−px sin(th + b) + (py − oy) cos(th + b)) = ∂h/∂b, the rate term is L_g h · ḃ, and
//! q = 2 v (p − o)·e + k v + ∂h/∂b ḃ + γ h with e = (cos(th + b), sin(th + b)). Heading at the obstacle the
//! cross product (p − o) × e is about 0 and its sign depends on b and oy: the enclosure of L_g h straddles 0,
//! and the MM row charges either turn with the worst sign. What {h ≥ 0} means physically: d² + k d ≥ d² +
//! k (p − o)·e ≥ r² with d = |p − o|, so d ≥ (√(k² + 4 r²) − k)/2 = 0.78 m; the obstacle plus the robot's own
//! radius may be up to 0.78 m. γ = 1 s⁻¹. The region px ∈ [−4, 4], py ∈ [−3, 3], th ∈ [−3.3, 3.3] (a turn and a
//! bit: no angle wrapping is needed in a run that turns less than half a circle each way).
//!
//! # [`InvertedPendulum`]
//! A pendulum balanced upright (a segway body, a standing human's ankle strategy): φ̈ = (g/l) sin φ −
//! c w/(ms l²) + u/(ms l²) with a pivot damping c = 0.1 N·m·s, a torque u ∈ [−6, 6] N·m, the length
//! l ∈ [0.8, 1.2] m and the mass ms ∈ [0.8, 1.2] kg uncertain (±20 %: a load of unknown size and height), both
//! constant. The barrier keeps the predicted angle φ + k w (k = 0.3 s) inside ±φ_max, φ_max = 0.3 rad:
//! h = φ_max² − (φ + k w)², so L_g h = −2 k (φ + k w)/(ms l²) and q = −2 (φ + k w)(w + k ((g/l) sin φ −
//! c w/(ms l²))) + γ h: l appears in q through g/l and 1/(ms l²) and in L_g h through 1/(ms l²). The torque
//! can hold the worst case: ms g l sin φ_max ≤ 1.2 · 9.81 · 1.2 · sin 0.3 = 4.17 N·m < 6. γ = 2 s⁻¹. Region
//! φ ∈ [−0.6, 0.6] rad, w ∈ [−3, 3] rad/s, which holds the safe set's |φ + k w| ≤ 0.3 for |φ| ≤ 0.6.
//!
//! # [`GradeBraking`]
//! A car approaching a stop point at distance d on a road of unknown grade: v̇ = −g sin β − cr v² − μ g cos β u,
//! ḋ = −v, with the input u ∈ [−0.3, 1] the fraction of the tyre's peak friction used (positive brakes,
//! negative drives: traction is limited by the same friction), the grade β ∈ [−0.08, 0.08] rad (±8 %) changing
//! at up to 0.02 rad/s along the road, the peak friction μ ∈ [0.5, 0.9] (wet to dry asphalt, constant) and the
//! aerodynamic drag per mass cr ∈ [2e−4, 5e−4] 1/m (constant). The normal force, hence the friction, scales
//! with cos β, the grade's pull with sin β: q and L_g h share β. The barrier is the stopping distance at a
//! design deceleration a_d = 3 m/s² with a margin d_min = 2 m: h = d − d_min − v²/(2 a_d), so
//! L_g h = (v/a_d) μ g cos β and q = −v + (v/a_d)(g sin β + cr v²) + γ h (h does not depend on θ: no rate
//! term). Full braking decelerates at least μ g cos β − g sin β ≥ 4.9 · 0.997 − 0.78 = 4.1 m/s² > a_d.
//! γ = 1 s⁻¹. Region v ∈ [0, 25] m/s, d ∈ [0, 120] m.
//!
//! # [`Altitude`]
//! A quadrotor-like vehicle's vertical motion, ż = w, ẇ = −g − (cd/ms) w|w| + (kt/ms) u, with the throttle
//! u ∈ [0, 1], the full thrust kt ∈ [18, 24] N sagging and recovering with the battery at up to 0.1 N/s, the
//! mass ms ∈ [0.9, 1.4] kg (an unknown payload, constant) and the drag coefficient cd ∈ [0.05, 0.2] N·s²/m²
//! (constant). The floor barrier is the stopping distance with the vehicle's own deceleration authority
//! a(θ) = kt/ms − g (at least 18/1.4 − 9.81 = 3.05 m/s²), used at half of it:
//! h = z − z_min + w|w|/a(θ) with z_min = 0.5 m. So θ enters h itself, L_g h = 2|w| kt/(kt − ms g) and the
//! rate term −(w|w| / a²)(k̇t/ms). The quotient kt/(kt − ms g) and q's (cd/ms), a(θ), ∂h/∂kt share kt and ms.
//! L_g h vanishes at w = 0, where q = γ h (as the shoulder's at w = 0). γ = 1 s⁻¹. Region z ∈ [0, 12] m,
//! w ∈ [−6, 6] m/s.
//!
//! # [`CompassBoat`]
//! A small boat steered by a velocity command (ux, uy) ∈ [−1, 1]² m/s in its compass frame must stay clear of a
//! rock of radius r = 1 m at (ox, 0) whose charted position is off by up to ±0.3 m along x (constant). Its
//! Doppler log measures the current in the same compass frame as (cur, 0), cur ∈ [0.2, 0.5] m/s (changing at up
//! to 0.02 m/s², which enters no row: h does not depend on cur), and the compass has a bias
//! β ∈ [−0.25, 0.25] rad drifting at up to 0.05 rad/s. The world velocity is R(β)(u + (cur, 0)): the unknown
//! rotation multiplies both the command and the current, so q = 2 cur (p − o)·R(β)e_x + γh and
//! L_g h = 2 (p − o)ᵀ R(β) share β (and ox), through cos and sin. h = (px − ox)² + py² − r²; its rate term is 0
//! (ox is constant). γ = 1 s⁻¹. Region px ∈ [−4, 4], py ∈ [−3, 3].

rcbf::rcbf_model! {
    /// A constant-speed unicycle with a biased heading sensor avoiding an obstacle of uncertain position; the
    /// enclosure of L_g h straddles 0 when it heads at the obstacle (see the module documentation).
    pub model UnicycleObstacle {
        state px, py, th;
        region px in [-4, 4], py in [-3, 3], th in [-3.3, 3.3];
        input w in [-1.0, 1.0];
        param b in [-0.2, 0.2], rate in [-0.05, 0.05];
        param oy in [-0.3, 0.3];
        const v = 1.0;
        const r = 1.0;
        const k = 0.5;
        const gamma = 1.0;

        f = [v*cos(th + b), v*sin(th + b), 0];
        g = [[0], [0], [1]];

        barrier clearance = px^2 + (py - oy)^2 - r^2 + k*(px*cos(th + b) + (py - oy)*sin(th + b)),
            alpha(h) = gamma*h;
    }
}

rcbf::rcbf_model! {
    /// An inverted pendulum with uncertain length and mass, kept within ±0.3 rad by a torque (see the module
    /// documentation).
    pub model InvertedPendulum {
        state phi, w;
        region phi in [-0.6, 0.6], w in [-3, 3];
        input u in [-6.0, 6.0];
        param l in [0.8, 1.2];
        param ms in [0.8, 1.2];
        const grav = 9.81;
        const c = 0.1;
        const k = 0.3;
        const phimax = 0.3;
        const gamma = 2.0;

        f = [w, (grav/l)*sin(phi) - c*w/(ms*l^2)];
        g = [[0], [1/(ms*l^2)]];

        barrier angle = phimax^2 - (phi + k*w)^2, alpha(h) = gamma*h;
    }
}

rcbf::rcbf_model! {
    /// A car braking for a stop point on a road of uncertain grade and friction (see the module documentation).
    pub model GradeBraking {
        state v, d;
        region v in [0, 25], d in [0, 120];
        input u in [-0.3, 1.0];
        param beta in [-0.08, 0.08], rate in [-0.02, 0.02];
        param mu in [0.5, 0.9];
        param cr in [0.0002, 0.0005];
        const grav = 9.81;
        const adec = 3.0;
        const dmin = 2.0;
        const gamma = 1.0;

        f = [-grav*sin(beta) - cr*v^2, -v];
        g = [[-mu*grav*cos(beta)], [0]];

        barrier stop = d - dmin - v^2/(2*adec), alpha(h) = gamma*h;
    }
}

rcbf::rcbf_model! {
    /// Vertical motion of a quadrotor-like vehicle with uncertain thrust, mass and drag, kept above the floor by
    /// a stopping-distance barrier that uses its own uncertain authority (see the module documentation).
    pub model Altitude {
        state z, w;
        region z in [0, 12], w in [-6, 6];
        input u in [0.0, 1.0];
        param kt in [18.0, 24.0], rate in [-0.1, 0.1];
        param ms in [0.9, 1.4];
        param cd in [0.05, 0.2];
        const grav = 9.81;
        const zmin = 0.5;
        const gamma = 1.0;

        f = [w, -grav - (cd/ms)*w*abs(w)];
        g = [[0], [kt/ms]];

        barrier floor = z - zmin + w*abs(w)/(kt/ms - grav), alpha(h) = gamma*h;
    }
}

rcbf::rcbf_model! {
    /// A boat with a biased compass and a current measured in its compass frame, avoiding a rock of uncertain
    /// position (see the module documentation).
    pub model CompassBoat {
        state px, py;
        region px in [-4, 4], py in [-3, 3];
        input ux in [-1.0, 1.0], uy in [-1.0, 1.0];
        param beta in [-0.25, 0.25], rate in [-0.05, 0.05];
        param cur in [0.2, 0.5], rate in [-0.02, 0.02];
        param ox in [-0.3, 0.3];
        const r = 1.0;
        const gamma = 1.0;

        f = [cur*cos(beta), cur*sin(beta)];
        g = [[cos(beta), -sin(beta)], [sin(beta), cos(beta)]];

        barrier rock = (px - ox)^2 + py^2 - r^2, alpha(h) = gamma*h;
    }
}
