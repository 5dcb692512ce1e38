//! The regions the models declare hold what their documentation says they hold: the ACC band for every
//! ε ≤ 55 m and every campaign start, the shoulder's whole safe set over the joint range, X0 and every campaign
//! start. The bound zoo declares none.

use rcbf::{Interval, Model, SafetyFilter};
use rcbf_models::campaign::{acc_start, rows_met, shoulder_start};
use rcbf_models::rng::Rng;
use rcbf_models::zoo::BoundZoo;
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Shoulder, ShoulderAffine,
};

fn region(m: &impl Model) -> &'static [Interval] {
    m.default_region()
        .unwrap_or_else(|| panic!("{} declares a region", m.name()))
}

fn inside(r: &[Interval], x: &[f64]) -> bool {
    r.len() == x.len() && r.iter().zip(x).all(|(i, &v)| i.lo <= v && v <= i.hi)
}

#[test]
fn every_acc_model_declares_the_same_region() {
    let acc = region(&AccKnownMass::default());
    assert_eq!(acc.len(), 2);
    assert_eq!((acc[0].lo, acc[0].hi), (0.0, 35.0));
    assert_eq!((acc[1].lo, acc[1].hi), (0.0, 100.0));
    for r in [
        region(&AccKnownMassAffine::default()),
        region(&AccUnknownMass::default()),
        region(&AccUnknownMassPacejka::default()),
        region(&AccUnknownMassAffine::default()),
    ] {
        assert_eq!(r, acc);
    }
}

#[test]
fn the_acc_region_holds_the_band_and_the_campaign_starts() {
    let model = AccKnownMass::default();
    let r = region(&model);
    let mut rng = Rng::new(15);
    // A state of the band: 0 ≤ h(x, θ) ≤ ε for some θ, that is d = T_c (v − v_l) + h with h ∈ [0, ε], for
    // every speed of the region; the part with d ≥ 0 must lie in the region.
    let theta = |vl: f64| [0.1, 5.0, 0.25, vl];
    for _ in 0..100_000 {
        let v = rng.uniform(r[0].lo, r[0].hi);
        let vl = rng.uniform(10.0, 16.0);
        let h = rng.uniform(0.0, 55.0);
        let d = model.tc * (v - vl) + h;
        let x = [v, d];
        let hx = model.barrier(0, &x, &theta(vl));
        assert!(
            (hx - h).abs() <= 1e-9 * (1.0 + h),
            "h({x:?}) = {hx}, not {h}"
        );
        if d >= 0.0 {
            assert!(
                inside(r, &x),
                "{x:?} (h = {h}, vl = {vl}) is outside the region"
            );
        }
    }
    // The campaign's starts, drawn as it draws them (full braking meets every robust row).
    let mut fm = SafetyFilter::new(model.clone()).expect("valid boxes");
    let mut fl = SafetyFilter::new(AccKnownMassAffine::default()).expect("valid boxes");
    let brake = [-4855.95];
    for _ in 0..200 {
        let (x0, _) = acc_start(&mut rng, model.tc, |x| {
            rows_met(&mut fm, x, &brake) && rows_met(&mut fl, x, &brake)
        });
        assert!(inside(r, &x0), "{x0:?}");
    }
}

#[test]
fn the_shoulder_region_holds_its_safe_set_over_the_joint_range() {
    let model = Shoulder::default();
    let r = region(&model);
    assert_eq!(r, region(&ShoulderAffine::default()));
    assert!(inside(r, &rcbf_models::shoulder::X0));
    let theta = [3.0; 3];
    let mut rng = Rng::new(22);
    let mut safe = 0;
    for _ in 0..100_000 {
        // Far beyond the region in w; the joint range in φ.
        let mut x = [0.0; 6];
        for j in 0..3 {
            x[j] = rng.uniform(-1.1, 1.1);
            x[3 + j] = rng.uniform(-10.0, 10.0);
        }
        if (0..3).all(|i| model.barrier(i, &x, &theta) >= 0.0) {
            safe += 1;
            assert!(inside(r, &x), "{x:?} is safe and outside the region");
        }
    }
    assert!(safe > 1000, "only {safe} safe samples");
    let mut f = SafetyFilter::new(model.clone()).expect("valid boxes");
    for _ in 0..200 {
        let (x0, _) = shoulder_start(&mut rng, &model, model.phimax, |x| {
            rows_met(&mut f, x, &[20.0; 3])
        });
        assert!(inside(r, &x0), "{x0:?}");
    }
}

#[test]
fn the_bound_zoo_declares_no_region() {
    assert!(BoundZoo::default().default_region().is_none());
}
