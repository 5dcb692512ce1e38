//! Every generated derivative against a central finite difference of the generated functions.
//!
//! For each model and barrier, at ≥ 200 random points: ∂h/∂x by central differences of the generated `h`,
//! then L_f h = ∂h/∂x·f and L_g h = ∂h/∂x·g with the generated f and g, and ∂h/∂θ by central differences in θ;
//! likewise L_f V and L_g V. Tolerance: with step ε = 1e-6·max(1, |z|), the truncation error of a central
//! difference is ε²|h'''|/6 ≲ 1e-12·|h'''| and the rounding error is about 2^-53·|h|/ε ≈ 1e-10·|h|, both far below
//! the accepted 1e-6·(1 + |d| + |h|). A wrong derivative (a sign, a missing term, a factor) is off by O(1).
//! Points within 1e-4 of a kink of `abs`, `min`, `max` or `sign` are skipped (the derivative does not exist
//! there); the test checks that few are skipped.

use crate::common::*;
use crate::zoo::Zoo;
use rcbf::{Interval, Model};
use rcbf_models::rng::Rng;
use rcbf_models::{
    AccKnownMass, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka, Shoulder,
    ShoulderAffine,
};

/// States at which the models are sampled: those of `common::state_box`, and the shoulder and unknown-mass
/// ACC models (the ACC box of the known-mass model; joint angles ±1.5 rad, speeds ±5 rad/s).
fn state_box(model: &dyn Model) -> Vec<Interval> {
    match model.name() {
        "Shoulder" | "ShoulderAffine" => [
            vec![Interval::new(-1.5, 1.5); 3],
            vec![Interval::new(-5.0, 5.0); 3],
        ]
        .concat(),
        "AccKnownMassAffine"
        | "AccUnknownMass"
        | "AccUnknownMassPacejka"
        | "AccUnknownMassAffine" => crate::common::state_box(&AccKnownMass::default()),
        _ => crate::common::state_box(model),
    }
}

fn fd(f: &mut dyn FnMut(&[f64]) -> f64, z: &[f64], j: usize) -> f64 {
    let eps = 1e-6 * z[j].abs().max(1.0);
    let mut zp = z.to_vec();
    let mut zm = z.to_vec();
    zp[j] += eps;
    zm[j] -= eps;
    (f(&zp) - f(&zm)) / (zp[j] - zm[j])
}

fn close(d: f64, fdv: f64, scale: f64) -> bool {
    (d - fdv).abs() <= 1e-6 * (1.0 + d.abs() + scale)
}

fn near_kink(model: &dyn Model, x: &[f64], theta: &[f64]) -> bool {
    if model.name().starts_with("Shoulder") {
        // sign(w_i) in h_i jumps at w_i = 0.
        return x[3..6].iter().any(|w| w.abs() < 1e-4);
    }
    if model.name() != "Zoo" {
        return false;
    }
    // Kinks of Zoo: min(x1, c), abs(x2), max(x3, b), sign(x1).
    let (x1, x2, x3) = (x[0], x[1], x[2]);
    let (b, c) = (theta[1], theta[2]);
    (x1 - c).abs() < 1e-4 || x2.abs() < 1e-4 || (x3 - b).abs() < 1e-4 || x1.abs() < 1e-4
}

fn check_model(model: &dyn Model, seed: u64) {
    let (n, m, p) = (model.n_state(), model.n_input(), model.n_param());
    let sbox = state_box(model);
    let mut rng = Rng::new(seed);
    let mut x = vec![0.0; n];
    let mut th = vec![0.0; p];
    let mut thd = vec![0.0; p];
    let (mut fv, mut gv) = (vec![0.0; n], vec![0.0; n * m]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let (mut checked, mut skipped) = (0usize, 0usize);
    let points = 400;
    for _ in 0..points {
        draw(&mut rng, &sbox, &mut x);
        draw(&mut rng, model.default_param_box(), &mut th);
        draw(&mut rng, model.default_rate_box(), &mut thd);
        if near_kink(model, &x, &th) {
            skipped += 1;
            continue;
        }
        checked += 1;
        model.f(&x, &th, &mut fv);
        model.g(&x, &th, &mut gv);
        for i in 0..model.n_barrier() {
            let pt = model.barrier_point(i, &x, &th, &thd, &mut lg, &mut dh);
            assert_eq!(pt.h.to_bits(), model.barrier(i, &x, &th).to_bits());
            let grad: Vec<f64> = (0..n)
                .map(|j| fd(&mut |z| model.barrier(i, z, &th), &x, j))
                .collect();
            let lf: f64 = grad.iter().zip(&fv).map(|(a, b)| a * b).sum();
            let scale = pt.h.abs()
                + grad.iter().map(|g| g.abs()).sum::<f64>()
                    * fv.iter().map(|f| f.abs()).sum::<f64>();
            assert!(
                close(pt.lf_h, lf, scale),
                "{} L_f h at x={x:?} θ={th:?}: {} vs fd {lf}",
                model.barrier_names()[i],
                pt.lf_h
            );
            for k in 0..m {
                let lgk: f64 = (0..n).map(|j| grad[j] * gv[j * m + k]).sum();
                assert!(
                    close(lg[k], lgk, scale),
                    "L_g h[{k}] at x={x:?}: {} vs fd {lgk}",
                    lg[k]
                );
            }
            let mut rate = 0.0;
            for q in 0..p {
                let d = fd(&mut |z| model.barrier(i, &x, z), &th, q);
                assert!(
                    close(dh[q], d, pt.h.abs()),
                    "dh/dθ{q} at x={x:?} θ={th:?}: {} vs fd {d}",
                    dh[q]
                );
                rate += dh[q] * thd[q];
            }
            assert!((pt.rate_term - rate).abs() <= 1e-12 * (1.0 + rate.abs()));
            assert!(
                (pt.lf_h_alpha - (pt.lf_h + pt.alpha_h)).abs()
                    <= 1e-9 * (1.0 + pt.lf_h.abs() + pt.alpha_h.abs())
            );
        }
        if model.has_lyapunov() {
            let mut lgv = vec![0.0; m];
            let lp = model.lyapunov_point(&x, &th, &mut lgv).expect("declared");
            let grad: Vec<f64> = (0..n)
                .map(|j| fd(&mut |z| model.lyapunov(z, &th).expect("declared"), &x, j))
                .collect();
            let lf: f64 = grad.iter().zip(&fv).map(|(a, b)| a * b).sum();
            let scale = lp.v.abs()
                + grad.iter().map(|g| g.abs()).sum::<f64>()
                    * fv.iter().map(|f| f.abs()).sum::<f64>();
            assert!(
                close(lp.lf_v, lf, scale),
                "L_f V at x={x:?}: {} vs fd {lf}",
                lp.lf_v
            );
            for k in 0..m {
                let lgk: f64 = (0..n).map(|j| grad[j] * gv[j * m + k]).sum();
                assert!(
                    close(lgv[k], lgk, scale),
                    "L_g V[{k}] at x={x:?}: {} vs fd {lgk}",
                    lgv[k]
                );
            }
        }
    }
    assert!(
        checked >= 200,
        "only {checked} points checked ({skipped} near kinks)"
    );
    assert!(
        skipped * 10 < points,
        "{skipped} of {points} points were near a kink"
    );
}

#[test]
fn acc_derivatives_match_finite_differences() {
    check_model(&AccKnownMass::default(), 1);
}

#[test]
fn acc_unknown_mass_derivatives_match_finite_differences() {
    check_model(&AccUnknownMass::default(), 3);
    check_model(&AccUnknownMassPacejka::default(), 4);
    check_model(&AccUnknownMassAffine::default(), 5);
}

#[test]
fn shoulder_derivatives_match_finite_differences() {
    check_model(&Shoulder::default(), 6);
    check_model(&ShoulderAffine::default(), 7);
}

#[test]
fn zoo_derivatives_match_finite_differences() {
    check_model(&Zoo::default(), 2);
}

#[test]
fn constants_are_runtime_fields() {
    // A constant is a field, not a folded literal: changing it changes the derivatives.
    let mut acc = AccKnownMass::default();
    let x = [20.0, 30.0];
    let th = [0.1, 5.0, 0.25, 13.0];
    let (mut lg, mut dh) = ([0.0], [0.0; 4]);
    acc.barrier_point(0, &x, &th, &[0.0; 4], &mut lg, &mut dh);
    assert_eq!(lg[0], -1.8 / 1650.0);
    acc.m = 2000.0;
    acc.tc = 2.5;
    acc.barrier_point(0, &x, &th, &[0.0; 4], &mut lg, &mut dh);
    assert_eq!(lg[0], -2.5 / 2000.0);
    assert_eq!(dh[3], 2.5);
}
