//! The derivatives against central finite differences of the generated functions, and the point values the
//! model computes twice against each other.
//!
//! # Step and tolerance
//!
//! Along coordinate z_j (a state or a parameter) the step is ε = 10⁻⁶·max(|z_j|, s_j), with s_j = min(1, w_j)
//! for a coordinate of width w_j > 0 in the sampled box and s_j = 1 for a fixed one: relative to the
//! coordinate's magnitude, and to the box's width when the box is narrower than 1. The derivative is the central
//! difference D(ε) = (φ(z + ε) − φ(z − ε)) / 2ε. Its truncation error is ε²|φ'''|/6 ≈ 10⁻¹³|φ'''| for
//! coordinates of order 1, its rounding error about 2⁻⁵³|φ|/ε ≈ 10⁻¹⁰|φ|: both far below the tolerance
//! 10⁻⁶·(1 + |d| + scale) on the generated derivative d, with scale = |h| for ∂h/∂θ, |h| + Σ|∂h/∂x|·Σ|f|
//! for L_f h, and for L_g h the same with the smaller of Σ|f| and the sum of the magnitudes of g's column (the
//! error of the difference in L_g h scales with the column; the smaller scale keeps the tolerance of the
//! project's own tests where f is the smaller one). A wrong derivative (a sign, a missing term, a factor) is off by
//! O(1) of its terms, and fails.
//!
//! # Kinks, jumps and poles
//!
//! A finite difference is only meaningful where φ is smooth on the stencil [z − 2ε, z + 2ε]. The kit
//! evaluates φ at z, z ± ε, z ± 2ε and requires the two differences that a smooth φ makes agree to agree:
//! the odd part D(ε) against D(2ε) (they differ by ε²|φ'''|/2 for a smooth φ) and the even part
//! (φ(z+ε) − 2φ(z) + φ(z−ε))/ε against (φ(z+2ε) − 2φ(z) + φ(z−2ε))/4ε (they differ by O(ε³|φ''''|)).
//! A kink, jump or pole within 2ε of z breaks one of them by a fraction of the jump in slope or value, so a
//! point where either differs by more than 10⁻⁸·(1 + |D| + |φ|) is skipped and counted ("not smooth within
//! 2ε"), as is a point where a value of the stencil is not finite. The skip distance is thus 2ε along each
//! coordinate, about 2·10⁻⁶ of the coordinate's scale. A smooth φ is skipped only where its third or fourth
//! derivative is about 10⁴ times its value or more.
//!
//! # Consistency
//!
//! `barrier(i, x, θ)` and the h of `barrier_point` must be the same number (bit for bit: the same code).
//! The rate term must be Σ ∂h/∂θ_j θ̇_j within 10⁻¹²·(1 + Σ|∂h/∂θ_j θ̇_j|) (the generated code may sum in
//! another order: a few ulps of the terms' magnitude), L_f h + α(h) must be L_f h + α(h) within
//! 10⁻⁹·(1 + |L_f h| + |α(h)|) and q must be L_f h + α(h) + the rate term within 10⁻⁹·(1 + |L_f h + α(h)| +
//! |rate term|) (the combined expressions are simplified separately, so their rounding differs by more than a
//! few ulps where terms cancel); likewise L_f V + α_V(V).

use crate::compare::Sink;
use crate::config::Setup;
use crate::report::{Check, Failure, Line};
use crate::rng::Rng;
use crate::sound::draw;
use rcbf_runtime::{Interval, Model};

/// The relative tolerance of a derivative.
pub(crate) const DERIVATIVE_TOL: f64 = 1e-6;
/// The smoothness test's threshold, relative to 1 + |D| + |φ|.
const SMOOTH_TOL: f64 = 1e-8;

/// Why a finite difference was not formed.
#[derive(Clone, Copy, Debug)]
enum Unusable {
    NotFinite,
    NotSmooth,
}

impl Unusable {
    fn reason(self) -> &'static str {
        match self {
            Unusable::NotFinite => "a value within 2ε not finite",
            Unusable::NotSmooth => "not smooth within 2ε: kink, jump or pole",
        }
    }
}

/// The central difference of `phi` along coordinate `j` of `z` (a box of widths `widths`), after the
/// smoothness test.
fn central(
    phi: &mut dyn FnMut(&[f64]) -> f64,
    z: &[f64],
    j: usize,
    width: f64,
) -> Result<f64, Unusable> {
    let s = if width > 0.0 { width.min(1.0) } else { 1.0 };
    let eps = 1e-6 * z[j].abs().max(s);
    let mut w = z.to_vec();
    let mut at = |t: f64| {
        w[j] = z[j] + t;
        let arg = w[j];
        (phi(&w), arg)
    };
    let (f0, _) = at(0.0);
    let (fp1, ap1) = at(eps);
    let (fm1, am1) = at(-eps);
    let (fp2, ap2) = at(2.0 * eps);
    let (fm2, am2) = at(-2.0 * eps);
    if ![f0, fp1, fm1, fp2, fm2].iter().all(|v| v.is_finite()) {
        return Err(Unusable::NotFinite);
    }
    let d1 = (fp1 - fm1) / (ap1 - am1);
    let d2 = (fp2 - fm2) / (ap2 - am2);
    let e1 = (fp1 - 2.0 * f0 + fm1) / eps;
    let e2 = (fp2 - 2.0 * f0 + fm2) / (4.0 * eps);
    let tol = SMOOTH_TOL * (1.0 + d1.abs() + f0.abs());
    if (d1 - d2).abs() > tol || (e1 - e2).abs() > tol {
        return Err(Unusable::NotSmooth);
    }
    Ok(d1)
}

/// The gradient of `phi` in all coordinates of `z`, or why not.
fn gradient(
    phi: &mut dyn FnMut(&[f64]) -> f64,
    z: &[f64],
    b: &[Interval],
) -> Result<Vec<f64>, Unusable> {
    (0..z.len())
        .map(|j| central(phi, z, j, b[j].width()))
        .collect()
}

/// One derivative line being filled.
struct Deriv {
    line: Line,
}

impl Deriv {
    fn new(q: String) -> Deriv {
        Deriv {
            line: Line::new(q, Check::Derivative),
        }
    }

    /// Compares the generated `d` with the finite difference `fd`, tolerance 10⁻⁶·(1 + |d| + scale).
    fn compare(
        &mut self,
        sink: &mut Sink,
        d: f64,
        fd: f64,
        scale: f64,
        at: (&[f64], &[f64], &[f64]),
    ) {
        self.line.points += 1;
        let tol = DERIVATIVE_TOL * (1.0 + d.abs() + scale);
        let ratio = (d - fd).abs() / tol;
        if ratio.is_nan() || ratio > 1.0 {
            let quantity = self.line.quantity.clone();
            sink.fail(&mut self.line, || Failure {
                quantity,
                check: Check::Derivative,
                form: None,
                state: at.0.to_vec(),
                theta: at.1.to_vec(),
                theta_dot: at.2.to_vec(),
                value: d,
                enclosure: None,
                expected: Some(fd),
                detail: format!(
                    "differs from the central difference by more than the tolerance {tol:e}"
                ),
            });
        } else {
            self.line
                .record_worst(ratio, || format!("x = {:?}, θ = {:?}", at.0, at.1));
        }
    }
}

/// A consistency comparison: |a − b| ≤ tol (or both the same number, NaN included, when `tol` is 0).
fn consistent(
    line: &mut Line,
    sink: &mut Sink,
    (a, b): (f64, f64),
    tol: f64,
    at: (&[f64], &[f64], &[f64]),
) {
    line.points += 1;
    let same = a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    let ok = if tol == 0.0 {
        same
    } else {
        same || (a - b).abs() <= tol
    };
    if ok {
        if tol > 0.0 {
            let ratio = (a - b).abs() / tol;
            if ratio.is_finite() {
                line.record_worst(ratio, || format!("x = {:?}, θ = {:?}", at.0, at.1));
            }
        }
        return;
    }
    let quantity = line.quantity.clone();
    sink.fail(line, || Failure {
        quantity,
        check: Check::Consistency,
        form: None,
        state: at.0.to_vec(),
        theta: at.1.to_vec(),
        theta_dot: at.2.to_vec(),
        value: a,
        enclosure: None,
        expected: Some(b),
        detail: if tol == 0.0 {
            "differs from the other evaluation (they must be the same number)".to_string()
        } else {
            format!("differs from its parts by more than {tol:e}")
        },
    });
}

/// Barrier `i`'s derivatives and consistency at `points` random points.
pub(crate) fn barrier<M: Model + ?Sized>(
    model: &M,
    i: usize,
    setup: &Setup,
    points: usize,
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let b = model.barrier_names()[i];
    let mut lf = Deriv::new(format!("{b}: L_f h"));
    let mut lgs: Vec<Deriv> = model
        .input_names()
        .iter()
        .map(|u| Deriv::new(format!("{b}: L_g h[{u}]")))
        .collect();
    let mut dhs: Vec<Deriv> = model
        .param_names()
        .iter()
        .map(|t| Deriv::new(format!("{b}: dh/d{t}")))
        .collect();
    let mut cons: Vec<Line> = ["h", "dh/dtheta * rate", "L_f h + alpha(h)", "q"]
        .iter()
        .map(|w| Line::new(format!("{b}: {w}"), Check::Consistency))
        .collect();
    let (mut fv, mut gv) = (vec![0.0; n], vec![0.0; n * m]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    for _ in 0..points {
        let x = draw(rng, &setup.states);
        let th = draw(rng, &setup.theta);
        let thd = draw(rng, &setup.theta_dot);
        let at = (&x[..], &th[..], &thd[..]);
        let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
        consistent(
            &mut cons[0],
            sink,
            (pt.h, model.barrier(i, &x, &th)),
            0.0,
            at,
        );
        let rate: f64 = dh.iter().zip(&thd).map(|(a, b)| a * b).sum();
        let rate_scale: f64 = dh.iter().zip(&thd).map(|(a, b)| (a * b).abs()).sum();
        consistent(
            &mut cons[1],
            sink,
            (pt.rate_term, rate),
            1e-12 * (1.0 + rate_scale),
            at,
        );
        let sum = pt.lf_h + pt.alpha_h;
        let tol = 1e-9 * (1.0 + pt.lf_h.abs() + pt.alpha_h.abs());
        consistent(&mut cons[2], sink, (pt.lf_h_alpha, sum), tol, at);
        let qs = pt.lf_h_alpha + pt.rate_term;
        let tol = 1e-9 * (1.0 + pt.lf_h_alpha.abs() + pt.rate_term.abs());
        consistent(&mut cons[3], sink, (pt.q, qs), tol, at);

        model.f(&x, &th, &mut fv);
        model.g(&x, &th, &mut gv);
        match gradient(&mut |z| model.barrier(i, z, &th), &x, &setup.states) {
            Err(why) => {
                lf.line.skip(why.reason());
                lgs.iter_mut().for_each(|d| d.line.skip(why.reason()));
            }
            Ok(grad) => {
                let gsum: f64 = grad.iter().map(|g| g.abs()).sum();
                let fd_lf: f64 = grad.iter().zip(&fv).map(|(a, b)| a * b).sum();
                let scale = pt.h.abs() + gsum * fv.iter().map(|f| f.abs()).sum::<f64>();
                lf.compare(sink, pt.lf_h, fd_lf, scale, at);
                for (k, d) in lgs.iter_mut().enumerate() {
                    let fd_lg: f64 = (0..n).map(|j| grad[j] * gv[j * m + k]).sum();
                    let gcol: f64 = (0..n).map(|j| gv[j * m + k].abs()).sum();
                    let fsum: f64 = fv.iter().map(|f| f.abs()).sum();
                    d.compare(sink, lg[k], fd_lg, pt.h.abs() + gsum * gcol.min(fsum), at);
                }
            }
        }
        for (q, d) in dhs.iter_mut().enumerate() {
            match central(
                &mut |z| model.barrier(i, &x, z),
                &th,
                q,
                setup.theta[q].width(),
            ) {
                Err(why) => d.line.skip(why.reason()),
                Ok(fd) => d.compare(sink, dh[q], fd, pt.h.abs(), at),
            }
        }
    }
    let mut lines = vec![lf.line];
    lines.extend(lgs.into_iter().map(|d| d.line));
    lines.extend(dhs.into_iter().map(|d| d.line));
    lines.extend(cons);
    lines
}

/// The Lyapunov function's derivatives (L_f V, L_g V) and consistency at `points` random points.
pub(crate) fn lyapunov<M: Model + ?Sized>(
    model: &M,
    setup: &Setup,
    points: usize,
    rng: &mut Rng,
    sink: &mut Sink,
) -> Vec<Line> {
    let (n, m) = (model.n_state(), model.n_input());
    let mut lf = Deriv::new("V: L_f V".to_string());
    let mut lgs: Vec<Deriv> = model
        .input_names()
        .iter()
        .map(|u| Deriv::new(format!("V: L_g V[{u}]")))
        .collect();
    let mut cons = vec![
        Line::new("V: V".to_string(), Check::Consistency),
        Line::new("V: L_f V + alpha(V)".to_string(), Check::Consistency),
    ];
    let (mut fv, mut gv, mut lg) = (vec![0.0; n], vec![0.0; n * m], vec![0.0; m]);
    for _ in 0..points {
        let x = draw(rng, &setup.states);
        let th = draw(rng, &setup.theta);
        let at = (&x[..], &th[..], &[][..]);
        let Some(pt) = model.lyapunov_point(&x, &th, &mut lg) else {
            return Vec::new();
        };
        let v = model.lyapunov(&x, &th).unwrap_or(f64::NAN);
        consistent(&mut cons[0], sink, (pt.v, v), 0.0, at);
        let tol = 1e-9 * (1.0 + pt.lf_v.abs() + pt.alpha_v.abs());
        consistent(
            &mut cons[1],
            sink,
            (pt.lf_v_alpha, pt.lf_v + pt.alpha_v),
            tol,
            at,
        );
        model.f(&x, &th, &mut fv);
        model.g(&x, &th, &mut gv);
        let mut phi = |z: &[f64]| model.lyapunov(z, &th).unwrap_or(f64::NAN);
        match gradient(&mut phi, &x, &setup.states) {
            Err(why) => {
                lf.line.skip(why.reason());
                lgs.iter_mut().for_each(|d| d.line.skip(why.reason()));
            }
            Ok(grad) => {
                let gsum: f64 = grad.iter().map(|g| g.abs()).sum();
                let fd_lf: f64 = grad.iter().zip(&fv).map(|(a, b)| a * b).sum();
                let scale = pt.v.abs() + gsum * fv.iter().map(|f| f.abs()).sum::<f64>();
                lf.compare(sink, pt.lf_v, fd_lf, scale, at);
                for (k, d) in lgs.iter_mut().enumerate() {
                    let fd_lg: f64 = (0..n).map(|j| grad[j] * gv[j * m + k]).sum();
                    let gcol: f64 = (0..n).map(|j| gv[j * m + k].abs()).sum();
                    let fsum: f64 = fv.iter().map(|f| f.abs()).sum();
                    d.compare(sink, lg[k], fd_lg, pt.v.abs() + gsum * gcol.min(fsum), at);
                }
            }
        }
    }
    let mut lines = vec![lf.line];
    lines.extend(lgs.into_iter().map(|d| d.line));
    lines.extend(cons);
    lines
}
