//! Benchmarks of the generated enclosures, the ACC safety-filter step and single interval operations.
//!
//! Run: `cargo bench --bench bounds` (filter with e.g. `cargo bench --bench bounds -- acc_`). Results and their
//! reading are in `BENCHMARKS.md`.
//!
//! Each benchmark has a fixed `sample_size` (iterations per timed sample: 10 000 for one interval operation, 1000
//! for an enclosure, 100 for a filter step), so that every sample lasts well over the timer's precision: divan's
//! automatic tuning stops at one iteration per sample when the first sample happens to be slow (a cold first
//! call, or a preemption by another process), which makes sub-100 ns results meaningless.
//!
//! Every input is passed through `black_box`, and so is the model (its constants are fields, which must not be
//! folded into the generated code), and the output slices (so that the writes to them are not dropped). The
//! boxes are those of `examples/bound_tightness.rs`.
//!
//! `barrier_enclosure` computes every piece of ḣ + α(h) (h, α(h), L_f h, L_f h + α(h), L_g h, ∂h/∂θ, the rate
//! term, q); `barrier_row` only what the robust row needs (q and L_g h), which is what the filter calls.

use divan::{black_box, Bencher};
use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes, SafetyFilter};
use rcbf_models::zoo::BoundZoo;
use rcbf_models::AccKnownMass;
use std::fmt;

fn main() {
    divan::main();
}

// ---------------------------------------------------------------------------------------------------------------
// 1. The ACC barrier's enclosures at one state.

/// The state of the enclosure benchmarks (v = 20 m/s, d = 30 m), as in the tightness report.
const ACC_X: [f64; 2] = [20.0, 30.0];

/// Everything the filter needs from the ACC barrier at one state: h, α(h), L_f h, L_f h + α(h), L_g h, ∂h/∂θ,
/// the rate term and q, with the default bounding (form `default`, rate bounded jointly).
#[divan::bench(sample_size = 1000)]
fn acc_barrier_enclosure_default(bencher: Bencher) {
    let acc = AccKnownMass::default();
    let (tb, rb) = (acc.default_param_box(), acc.default_rate_box());
    let mut lg = [Interval::ZERO];
    let mut dh = [Interval::ZERO; 4];
    bencher.bench_local(|| {
        black_box(&acc).barrier_enclosure(
            0,
            black_box(&ACC_X),
            ParamBoxes::new(black_box(tb), black_box(rb)),
            black_box(Bounding::default()),
            black_box(&mut lg[..]),
            black_box(&mut dh[..]),
        )
    });
}

/// A bounding with a short name for the benchmark tree.
#[derive(Clone, Copy)]
struct Bnd(Bounding);

impl fmt::Display for Bnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let rate = if self.0.joint { "joint" } else { "separate" };
        write!(f, "{}_{rate}", self.0.form.name())
    }
}

const ACC_BOUNDINGS: [Bnd; 6] = {
    const fn b(form: BoundForm, joint: bool) -> Bnd {
        Bnd(Bounding { form, joint })
    }
    [
        b(BoundForm::Natural, true),
        b(BoundForm::Natural, false),
        b(BoundForm::Default, true),
        b(BoundForm::Default, false),
        b(BoundForm::Tightest, true),
        b(BoundForm::Tightest, false),
    ]
};

/// The same call as [`acc_barrier_enclosure_default`] with the forms natural, default and tightest, the rate
/// term bounded jointly with L_f h + α(h) or separately (`default_joint` repeats the default call).
#[divan::bench(args = ACC_BOUNDINGS, sample_size = 1000)]
fn acc_barrier_enclosure(bencher: Bencher, b: Bnd) {
    let acc = AccKnownMass::default();
    let (tb, rb) = (acc.default_param_box(), acc.default_rate_box());
    let mut lg = [Interval::ZERO];
    let mut dh = [Interval::ZERO; 4];
    bencher.bench_local(|| {
        black_box(&acc).barrier_enclosure(
            0,
            black_box(&ACC_X),
            ParamBoxes::new(black_box(tb), black_box(rb)),
            black_box(b.0),
            black_box(&mut lg[..]),
            black_box(&mut dh[..]),
        )
    });
}

/// Only what the filter's row needs at one state (q and L_g h), with the default bounding.
#[divan::bench(sample_size = 1000)]
fn acc_barrier_row_default(bencher: Bencher) {
    let acc = AccKnownMass::default();
    let (tb, rb) = (acc.default_param_box(), acc.default_rate_box());
    let mut lg = [Interval::ZERO];
    bencher.bench_local(|| {
        black_box(&acc).barrier_row(
            0,
            black_box(&ACC_X),
            ParamBoxes::new(black_box(tb), black_box(rb)),
            black_box(Bounding::default()),
            black_box(&mut lg[..]),
        )
    });
}

/// [`acc_barrier_row_default`] with the other boundings of [`acc_barrier_enclosure`].
#[divan::bench(args = ACC_BOUNDINGS, sample_size = 1000)]
fn acc_barrier_row(bencher: Bencher, b: Bnd) {
    let acc = AccKnownMass::default();
    let (tb, rb) = (acc.default_param_box(), acc.default_rate_box());
    let mut lg = [Interval::ZERO];
    bencher.bench_local(|| {
        black_box(&acc).barrier_row(
            0,
            black_box(&ACC_X),
            ParamBoxes::new(black_box(tb), black_box(rb)),
            black_box(b.0),
            black_box(&mut lg[..]),
        )
    });
}

// ---------------------------------------------------------------------------------------------------------------
// 2. One step of the ACC safety filter: check the inputs, the enclosures, the QP data, the Clarabel solve and
//    the check of the returned input.

fn filter_step(bencher: Bencher, x: [f64; 2], u_nominal: f64, active: bool) {
    let mut filter = SafetyFilter::new(AccKnownMass::default()).expect("the ACC filter builds");
    // Outside the timing: the state is where it should be for this benchmark.
    let mut u = [0.0];
    filter
        .filter(&x, &[u_nominal], &mut u)
        .expect("the ACC filter solves");
    if active {
        assert!(
            u[0] < u_nominal - 1.0,
            "the barrier should be active at {x:?}: u = {}",
            u[0]
        );
    } else {
        assert!(
            (u[0] - u_nominal).abs() <= 1e-3 * u_nominal.abs().max(1.0),
            "the barrier should be inactive at {x:?}: u = {}",
            u[0]
        );
    }
    bencher.bench_local(|| {
        let r = filter.filter(
            black_box(&x),
            black_box(&[u_nominal]),
            black_box(&mut u[..]),
        );
        (r, u[0])
    });
}

/// x = (14 m/s, 8 m), nominal 3000 N: too close, the filter brakes (the robust row is active).
#[divan::bench(sample_size = 100)]
fn acc_filter_step_active(bencher: Bencher) {
    filter_step(bencher, [14.0, 8.0], 3000.0, true);
}

/// x = (10 m/s, 60 m), nominal 3000 N: far behind, the nominal input is returned (the row is inactive).
#[divan::bench(sample_size = 100)]
fn acc_filter_step_inactive(bencher: Bencher) {
    filter_step(bencher, [10.0, 60.0], 3000.0, false);
}

// ---------------------------------------------------------------------------------------------------------------
// 3. The zoo of `bound` quantities, every form, on the boxes of the tightness report.

/// A form named as in declarations (`natural`, ..., `tightest`).
#[derive(Clone, Copy)]
struct Form(BoundForm);

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name())
    }
}

const FORMS: [Form; 6] = {
    let a = BoundForm::ALL;
    [
        Form(a[0]),
        Form(a[1]),
        Form(a[2]),
        Form(a[3]),
        Form(a[4]),
        Form(a[5]),
    ]
};

/// Bench `enc` over the zoo's declared box with some coordinates replaced, at x = (0, 0).
fn zoo(
    bencher: Bencher,
    form: Form,
    overrides: &[(usize, Interval)],
    enc: impl Fn(&BoundZoo, &[f64], &[Interval], BoundForm) -> Result<Interval, rcbf::EnclosureError>,
) {
    let z = BoundZoo::default();
    let mut bx = z.default_param_box().to_vec();
    for &(j, iv) in overrides {
        bx[j] = iv;
    }
    let x = [0.0, 0.0];
    bencher.bench_local(|| {
        enc(
            black_box(&z),
            black_box(&x),
            black_box(&bx),
            black_box(form.0),
        )
    });
}

/// Magic-formula friction, ξ ∈ [−0.1, 0.1].
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_friction_pm_0_1(bencher: Bencher, form: Form) {
    let b = Interval::new(-0.1, 0.1);
    zoo(bencher, form, &[(0, b)], BoundZoo::friction_enclosure);
}

/// Magic-formula friction, ξ ∈ ±π·1e−6.
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_friction_pm_pi_1e_6(bencher: Bencher, form: Form) {
    let pi = std::f64::consts::PI;
    let b = Interval::new(-pi * 1e-6, pi * 1e-6);
    zoo(bencher, form, &[(0, b)], BoundZoo::friction_enclosure);
}

/// t − t² on [−1, 1].
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_dependency_m1_1(bencher: Bencher, form: Form) {
    zoo(bencher, form, &[], BoundZoo::dependency_enclosure);
}

/// t − t² on [0.4, 0.6].
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_dependency_0_4_0_6(bencher: Bencher, form: Form) {
    let b = Interval::new(0.4, 0.6);
    zoo(bencher, form, &[(1, b)], BoundZoo::dependency_enclosure);
}

/// exp(t) − 2t on [−1, 1].
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_exp_minus_m1_1(bencher: Bencher, form: Form) {
    zoo(bencher, form, &[], BoundZoo::exp_minus_enclosure);
}

/// exp(t) − 2t on [0.6, 0.8].
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_exp_minus_0_6_0_8(bencher: Bencher, form: Form) {
    let b = Interval::new(0.6, 0.8);
    zoo(bencher, form, &[(1, b)], BoundZoo::exp_minus_enclosure);
}

/// θ1 θ2 − sin θ3 on [−1, 1]³.
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_bilinear_sin_m1_1(bencher: Bencher, form: Form) {
    zoo(bencher, form, &[], BoundZoo::bilinear_sin_enclosure);
}

/// t1/(2 + t2²) + t3 t1 on [−1, 1]³.
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_rational_m1_1(bencher: Bencher, form: Form) {
    zoo(bencher, form, &[], BoundZoo::rational_enclosure);
}

/// t1/(2 + t2²) + t3 t1 on [0.1, 0.3]³.
#[divan::bench(args = FORMS, sample_size = 1000)]
fn zoo_rational_0_1_0_3(bencher: Bencher, form: Form) {
    let b = Interval::new(0.1, 0.3);
    zoo(
        bencher,
        form,
        &[(1, b), (2, b), (3, b)],
        BoundZoo::rational_enclosure,
    );
}

// ---------------------------------------------------------------------------------------------------------------
// 4. One interval operation, for reference.

const A: Interval = Interval::new(1.5, 2.5);
const B: Interval = Interval::new(-0.75, 3.25);

/// Only the `black_box` of an interval: the floor under the operations below.
#[divan::bench(sample_size = 10_000)]
fn interval_baseline() -> Interval {
    black_box(A)
}

/// [1.5, 2.5] + [−0.75, 3.25].
#[divan::bench(sample_size = 10_000)]
fn interval_add() -> Interval {
    black_box(A) + black_box(B)
}

/// [1.5, 2.5] · [−0.75, 3.25] (four endpoint products, each widened by an ulp).
#[divan::bench(sample_size = 10_000)]
fn interval_mul_general() -> Interval {
    black_box(A) * black_box(B)
}

/// [1.5, 1.5] · [2.1, 2.1] (the exactly rounded product of two points, through the FMA residual).
#[divan::bench(sample_size = 10_000)]
fn interval_mul_point() -> Interval {
    black_box(Interval::point(1.5)) * black_box(Interval::point(2.1))
}

/// [1.5, 2.5] / [0.5, 4] (directed-rounded endpoint quotients).
#[divan::bench(sample_size = 10_000)]
fn interval_div() -> Interval {
    black_box(A) / black_box(Interval::new(0.5, 4.0))
}

/// sin [0.3, 1.2].
#[divan::bench(sample_size = 10_000)]
fn interval_sin() -> Interval {
    black_box(Interval::new(0.3, 1.2)).sin()
}

/// exp [−0.5, 1.5].
#[divan::bench(sample_size = 10_000)]
fn interval_exp() -> Interval {
    black_box(Interval::new(-0.5, 1.5)).exp()
}

/// Magic-formula friction, ξ ∈ [0.05, 0.15] (issue 17): the tightest form on the whole box (3.36 of the true
/// width), and the subdivisions of `rcbf::joint` that bring it within 1.10: the remainder form on 3 equal cells
/// along ξ (`subdivide_uniform`, 1.06) and the default form on 8 cells chosen by `subdivide` (1.03; its probes
/// of every coordinate and the widest-cell-first bisection included).
#[divan::bench(args = ["tightest_whole", "remainder_3_uniform", "default_8_auto"], sample_size = 1000)]
fn zoo_friction_0_05_0_15(bencher: Bencher, how: &str) {
    let z = BoundZoo::default();
    let mut bx = z.default_param_box().to_vec();
    bx[0] = Interval::new(0.05, 0.15);
    let x = [0.0, 0.0];
    let enc = |form: BoundForm| {
        let (z, x) = (&z, &x);
        move |b: &[Interval]| z.friction_enclosure(x, b, form).unwrap_or(Interval::NAN)
    };
    bencher.bench_local(|| match how {
        "tightest_whole" => enc(BoundForm::Tightest)(black_box(&bx)),
        "remainder_3_uniform" => {
            rcbf::joint::subdivide_uniform(black_box(&bx), 0, 3, enc(BoundForm::Remainder))
        }
        _ => rcbf::joint::subdivide(black_box(&bx), 8, enc(BoundForm::Default)),
    });
}
