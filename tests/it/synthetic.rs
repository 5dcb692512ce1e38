//! Soundness of every form on the synthetic family (p = 1, 4, 16, 64 parameters; with their rates the enclosure
//! forms work over 2, 8, 32 and 128 coordinates, beyond the 64 that fit a corner bit mask): every sampled point
//! value of q = L_f h + α(h) + ∂h/∂θ·θ̇ and of L_g h lies inside the enclosure, with no tolerance, and the
//! Jacobian-based forms are tighter than the natural extension (they are in use).

use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};

const FORMS: [BoundForm; 6] = [
    BoundForm::Natural,
    BoundForm::Remainder,
    BoundForm::Centered,
    BoundForm::Mixed,
    BoundForm::Default,
    BoundForm::Tightest,
];

fn check<M: Model>(model: &M, seed: u64) -> (usize, f64) {
    let mut rng = Rng::new(seed);
    let (p, m) = (model.n_param(), model.n_input());
    let (tb, rb) = (model.default_param_box(), model.default_rate_box());
    let mut samples = 0;
    let mut narrowing = f64::INFINITY;
    let (mut th, mut thd) = (vec![0.0; p], vec![0.0; p]);
    let (mut lg, mut dh) = (vec![0.0; m], vec![0.0; p]);
    let mut lg_enc = vec![Interval::ZERO; m];
    for _ in 0..20 {
        let x = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)];
        // Sub-boxes of Θ × Θ_d, including the full boxes.
        let shrink = rng.uniform(0.0, 0.9);
        let sub = |b: &[Interval], rng: &mut Rng| -> Vec<Interval> {
            b.iter()
                .map(|iv| {
                    let w = (iv.hi - iv.lo) * (1.0 - shrink);
                    let lo = rng.uniform(iv.lo, iv.hi - w);
                    Interval::new(lo, lo + w)
                })
                .collect()
        };
        let (sb, sr) = (sub(tb, &mut rng), sub(rb, &mut rng));
        let mut widths = [0.0; FORMS.len()];
        let encs: Vec<(Interval, Vec<Interval>)> = FORMS
            .iter()
            .enumerate()
            .map(|(f, &form)| {
                let q = model.barrier_row(
                    0,
                    &x,
                    ParamBoxes::new(&sb, &sr),
                    Bounding { form, joint: true },
                    &mut lg_enc,
                );
                assert!(q.lo.is_finite() && q.hi.is_finite(), "{form:?}: {q:?}");
                widths[f] = q.hi - q.lo;
                (q, lg_enc.clone())
            })
            .collect();
        narrowing = narrowing.min(widths[0] / widths[4]);
        for _ in 0..50 {
            for i in 0..p {
                th[i] = rng.uniform(sb[i].lo, sb[i].hi);
                thd[i] = rng.uniform(sr[i].lo, sr[i].hi);
            }
            let pt = model.barrier_point(0, &x, &th, &thd, &mut lg, &mut dh);
            for (f, (q, lge)) in encs.iter().enumerate() {
                assert!(
                    q.contains(pt.q),
                    "p = {p}, {:?}: q = {} outside {q:?} at x = {x:?}",
                    FORMS[f],
                    pt.q
                );
                for k in 0..m {
                    assert!(lge[k].contains(lg[k]), "p = {p}, {:?}: L_g h", FORMS[f]);
                }
            }
            samples += 1;
        }
    }
    (samples, narrowing)
}

#[test]
fn every_form_is_sound_on_the_synthetic_family() {
    let runs = [
        check(&SyntheticP1::default(), 1),
        check(&SyntheticP4::default(), 4),
        check(&SyntheticP16::default(), 16),
        check(&SyntheticP64::default(), 64),
    ];
    for (p, (samples, narrowing)) in [1, 4, 16, 64].iter().zip(runs) {
        assert_eq!(samples, 1000);
        // Natural width / default width on the least favourable box: the forms are in use for every p.
        assert!(
            narrowing > 1.0,
            "p = {p}: default no tighter than natural ({narrowing})"
        );
        eprintln!("synthetic p = {p}: {samples} samples x 6 forms inside; natural/default width >= {narrowing:.3}");
    }
}
