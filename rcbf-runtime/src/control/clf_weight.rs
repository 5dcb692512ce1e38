//! The default weight $p$ of $\delta^2$ in the controller's QP (17), scaled from the model at the first state.
//!
//! **Why a scale.** The relaxation $\delta$ and the input compete: meeting the CLF row costs the input it
//! takes, $\tfrac12 \Delta u^\top H \Delta u$, while not meeting it costs $p\,\delta^2$, where
//! $\delta = L_g V\,\Delta u$ is the decrease that input would have bought. With one input, the QP meets the
//! fraction $2 p a^2 / (c + 2 p a^2)$ of what the row asks, $a = |L_g V|\,s$ and $c = s^2 H$ in units where
//! the input's range $s$ is 1. A fixed $p = 1$ has no meaning: it is large or small only against $c / a^2$,
//! which depends on the units of the input and of $V$. With an input in newton metres on a pendulum
//! ($s = 200$, $H = I$) and $|L_g V| \approx 0.03$, $p = 1$ meets 0.2 % of the row: the relaxation absorbs it
//! and the controller does not stabilise.
//!
//! **The default.** $p = K\,c / (2 G^2)$ with $K$ = [`RELAXATION_PRICE`] = 100, computed at the first control
//! step (the first state $x_0$ the controller is given), where
//! * $c = \max_j (S H S)_{jj}$: the cost of the full input range, $S = \mathrm{diag}(s)$, $s_j =
//!   \max(|\underline u_j|, |\overline u_j|)$ of the input box in force (the scaling of the QP itself), and
//!   $H = H(x_0)$ the cost in force;
//! * $G = \max_j |(L_g V)_j(x_0, \theta_c)|\, s_j$: the largest change of $\dot V$ the full input range can
//!   make at $x_0$, at the centre $\theta_c$ of the parameter box.
//!
//! So at the first state relaxing the CLF row costs $K = 100$ times the input it replaces, and the QP meets
//! $K / (1 + K) \approx 99\,\%$ of what the row asks; at a later state where $|L_g V|\,s$ is the fraction $r$
//! of $G$, it meets $K r^2 / (1 + K r^2)$ (half at $r = 0.1$: the costs are equal where the input acts on $V$
//! at a tenth of its effect at the start). The weight does not change when the input or $V$ is rescaled
//! ($u \to k u$ or $V \to \lambda V$ leaves $p\,\delta^2$ against $\tfrac12 u^\top H u$ as it was).
//!
//! Why the first state and not the model alone: $L_g V$ depends on the state and vanishes at the target, and
//! a declaration says nothing of where the loop runs (a `region` is optional, and scaling from it would give
//! two controllers that differ only in where their cost was set different weights). The first state is where
//! the CLF row has work to do. Why $K = 100$ rather than equal costs ($K = 1$): meeting half of the row is no
//! decrease of $V$ where the drift $L_f V$ is positive (an unstable equilibrium). With a fixed $p$ no
//! controller of this form makes an unstable equilibrium asymptotically stable: near the target the
//! relaxation is the cheaper side again, and the loop settles in a ball around it whose size scales as
//! $1/p$; [`super::RobustController::set_clf_weight`] with a larger $p$ shrinks it.
//!
//! The scaling is tried at the first step only: a first state at which $L_g V$ is zero or not finite (the
//! target itself) keeps $p = 1$. Once scaled, or once set by hand, the weight stays: later changes of the
//! cost or the boxes do not recompute it. The scaling rebuilds the QP once, in the first step, which is
//! therefore the one step that allocates.

use crate::model::Model;
use rcbf_interval::Interval;

/// $K$: how many times the relaxation that replaces the whole input range costs more than that input at the
/// first state (see the [module documentation](self)).
pub(crate) const RELAXATION_PRICE: f64 = 100.0;

/// The weight before it is scaled, and when nothing scales it.
pub(crate) const UNSCALED: f64 = 1.0;

/// The default CLF weight at the state `x` with the input box `input_box`, the parameter box `param_box`
/// and the cost `h` ($m \times m$, row-major) in force, or `None` when $L_g V$ is zero or not finite there.
pub(crate) fn scaled_weight<M: Model>(
    model: &M,
    x: &[f64],
    input_box: &[Interval],
    param_box: &[Interval],
    h: &[f64],
) -> Option<f64> {
    let m = model.n_input();
    let s: Vec<f64> = input_box
        .iter()
        .map(|b| {
            let v = b.lo.abs().max(b.hi.abs());
            if v.is_finite() && v > 0.0 {
                v
            } else {
                1.0
            }
        })
        .collect();
    let theta: Vec<f64> = param_box.iter().map(|b| b.mid()).collect();
    let mut lg = vec![0.0; m];
    model.lyapunov_point(x, &theta, &mut lg)?;
    let mut g = 0.0f64;
    for (l, sj) in lg.iter().zip(&s) {
        let v = l.abs() * sj;
        if !v.is_finite() {
            return None;
        }
        g = g.max(v);
    }
    let c = (0..m).fold(0.0f64, |c, j| c.max(h[j * m + j] * s[j] * s[j]));
    let p = RELAXATION_PRICE * c / (2.0 * g * g);
    (g > 0.0 && p.is_finite() && p > 0.0).then_some(p)
}
