//! How tight is each enclosure form? For a zoo of functions — every bounded quantity of the models in
//! `models/`, the magic-formula friction term on four boxes, θ1 θ2 − sin θ3, (1/m)(u − f1 v − f2 v²), and
//! functions that stress each form (dependency, kinks, wide boxes) — this prints the sampled range, each
//! form's width divided by the sampled width, and the time per evaluation of the generated code.
//!
//! The sampled range is a lower estimate of the true range (it is the hull of samples), so a ratio can be a
//! little above the truth; a ratio below 1 would mean an unsound enclosure, and the report fails if it sees one.
//!
//! Run: `cargo run --release --example bound_tightness` (writes `results/bound_tightness.md`).

use rcbf::{BoundForm, Bounding, Interval, Model, ParamBoxes};
use rcbf_models::rng::Rng;
use rcbf_models::zoo::BoundZoo;
use rcbf_models::AccKnownMass;
use std::fmt::Write as _;
use std::time::Instant;

const FORMS: [BoundForm; 6] = BoundForm::ALL;

struct Row {
    name: String,
    sampled: Interval,
    widths: Vec<f64>,
    ns: Vec<f64>,
}

fn time_ns(mut f: impl FnMut() -> f64) -> f64 {
    let mut best = Vec::new();
    let mut sink = 0.0;
    for _ in 0..15 {
        let n = 2000;
        let t = Instant::now();
        for _ in 0..n {
            sink += f();
        }
        best.push(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    std::hint::black_box(sink);
    best.sort_by(f64::total_cmp);
    best[best.len() / 2]
}

fn sample_range(
    rng: &mut Rng,
    bx: &[Interval],
    n: usize,
    mut f: impl FnMut(&[f64]) -> f64,
) -> Interval {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut p = vec![0.0; bx.len()];
    // Corners first, then random points, then a fine grid along each coordinate through random points.
    let d = bx.len();
    if d <= 12 {
        for mask in 0..(1u32 << d) {
            for (j, pj) in p.iter_mut().enumerate() {
                *pj = if mask >> j & 1 == 1 {
                    bx[j].hi
                } else {
                    bx[j].lo
                };
            }
            let v = f(&p);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    for _ in 0..n {
        for (pj, b) in p.iter_mut().zip(bx) {
            *pj = rng.uniform(b.lo, b.hi);
        }
        let v = f(&p);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    Interval::new(lo, hi)
}

fn bound_rows(rows: &mut Vec<Row>, rng: &mut Rng) {
    let z = BoundZoo::default();
    let base: Vec<Interval> = z.default_param_box().to_vec();
    type Pt = fn(&BoundZoo, &[f64], &[f64]) -> f64;
    type En =
        fn(&BoundZoo, &[f64], &[Interval], BoundForm) -> Result<Interval, rcbf::EnclosureError>;
    let pi = std::f64::consts::PI;
    type Entry = (&'static str, Pt, En, Vec<(usize, Interval)>, [f64; 2]);
    let entries: Vec<Entry> = vec![
        (
            "friction, ξ ∈ ±π·1e−6",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            vec![(0, Interval::new(-pi * 1e-6, pi * 1e-6))],
            [0.0, 0.0],
        ),
        (
            "friction, ξ ∈ [−0.1, 0.1]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            vec![(0, Interval::new(-0.1, 0.1))],
            [0.0, 0.0],
        ),
        (
            "friction, ξ ∈ [−1, 1]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            vec![(0, Interval::new(-1.0, 1.0))],
            [0.0, 0.0],
        ),
        (
            "friction, ξ ∈ [0.05, 0.15]",
            BoundZoo::friction,
            BoundZoo::friction_enclosure,
            vec![(0, Interval::new(0.05, 0.15))],
            [0.0, 0.0],
        ),
        (
            "θ1 θ2 − sin θ3 on [−1, 1]³",
            BoundZoo::bilinear_sin,
            BoundZoo::bilinear_sin_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "(1/m)(u − f1 v − f2 v²), v = 20, u = 2000",
            BoundZoo::acc_accel,
            BoundZoo::acc_accel_enclosure,
            vec![],
            [20.0, 2000.0],
        ),
        (
            "t − t² on [−1, 1]",
            BoundZoo::dependency,
            BoundZoo::dependency_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "t − t² on [0.4, 0.6]",
            BoundZoo::dependency,
            BoundZoo::dependency_enclosure,
            vec![(1, Interval::new(0.4, 0.6))],
            [0.0, 0.0],
        ),
        (
            "exp(t) − 2t on [−1, 1]",
            BoundZoo::exp_minus,
            BoundZoo::exp_minus_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "exp(t) − 2t on [0.6, 0.8]",
            BoundZoo::exp_minus,
            BoundZoo::exp_minus_enclosure,
            vec![(1, Interval::new(0.6, 0.8))],
            [0.0, 0.0],
        ),
        (
            "sin(5 t1) + t2 on [−1, 1]²",
            BoundZoo::wide_sin,
            BoundZoo::wide_sin_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "|t1| − |t2| + max(t3, t1/2) on [−1, 1]³",
            BoundZoo::kinks,
            BoundZoo::kinks_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "|t1| − |t2| + max(t3, t1/2), away from kinks",
            BoundZoo::kinks,
            BoundZoo::kinks_enclosure,
            vec![
                (1, Interval::new(0.2, 0.4)),
                (2, Interval::new(0.5, 0.6)),
                (3, Interval::new(0.3, 0.5)),
            ],
            [0.0, 0.0],
        ),
        (
            "t1/(2 + t2²) + t3 t1 on [−1, 1]³",
            BoundZoo::rational,
            BoundZoo::rational_enclosure,
            vec![],
            [0.0, 0.0],
        ),
        (
            "t1/(2 + t2²) + t3 t1 on [0.1, 0.3]³",
            BoundZoo::rational,
            BoundZoo::rational_enclosure,
            vec![
                (1, Interval::new(0.1, 0.3)),
                (2, Interval::new(0.1, 0.3)),
                (3, Interval::new(0.1, 0.3)),
            ],
            [0.0, 0.0],
        ),
    ];
    for (name, pt, en, overrides, x) in entries {
        let mut bx = base.clone();
        for (j, iv) in overrides {
            bx[j] = iv;
        }
        let sampled = sample_range(rng, &bx, 200_000, |p| pt(&z, &x, p));
        let mut widths = Vec::new();
        let mut ns = Vec::new();
        for form in FORMS {
            let e = en(&z, &x, &bx, form).unwrap_or_else(|err| panic!("{name}: {form:?}: {err}"));
            assert!(
                e.lo <= sampled.lo && e.hi >= sampled.hi,
                "{name}: {form:?} {e:?} does not contain the sampled range {sampled:?}"
            );
            widths.push(e.width());
            ns.push(time_ns(|| {
                en(
                    &z,
                    std::hint::black_box(&x),
                    std::hint::black_box(&bx),
                    form,
                )
                .map_or(f64::NAN, |e| e.lo)
            }));
        }
        rows.push(Row {
            name: name.to_string(),
            sampled,
            widths,
            ns,
        });
    }
}

fn acc_rows(rows: &mut Vec<Row>, rng: &mut Rng) {
    let acc = AccKnownMass::default();
    let tb = acc.default_param_box().to_vec();
    let rb = acc.default_rate_box().to_vec();
    let mut zb = tb.clone();
    zb.extend(&rb);
    for x in [[20.0, 30.0], [14.0, 8.0], [5.0, 60.0]] {
        for (what, joint) in [
            ("q = L_f h + α(h) + ∂h/∂θ·θ̇, joint", true),
            ("q, separate", false),
        ] {
            let sampled = sample_range(rng, &zb, 50_000, |z| {
                let (mut lg, mut dh) = ([0.0], [0.0; 4]);
                acc.barrier_point(0, &x, &z[..4], &z[4..], &mut lg, &mut dh)
                    .q
            });
            let mut widths = Vec::new();
            let mut ns = Vec::new();
            for form in FORMS {
                let (mut lg, mut dh) = ([Interval::ZERO], [Interval::ZERO; 4]);
                let b = Bounding { form, joint };
                let e = acc
                    .barrier_enclosure(0, &x, ParamBoxes::new(&tb, &rb), b, &mut lg, &mut dh)
                    .q;
                assert!(
                    e.lo <= sampled.lo && e.hi >= sampled.hi,
                    "ACC {what}: {form:?} unsound"
                );
                widths.push(e.width());
                ns.push(time_ns(|| {
                    acc.barrier_enclosure(
                        0,
                        std::hint::black_box(&x),
                        ParamBoxes::new(&tb, &rb),
                        b,
                        &mut lg,
                        &mut dh,
                    )
                    .q
                    .lo
                }));
            }
            rows.push(Row {
                name: format!("ACC {what}, x = ({}, {})", x[0], x[1]),
                sampled,
                widths,
                ns,
            });
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut rng = Rng::new(7);
    let mut rows = Vec::new();
    bound_rows(&mut rows, &mut rng);
    acc_rows(&mut rows, &mut rng);

    let mut out = String::new();
    writeln!(out, "# Enclosure tightness\n")?;
    writeln!(out, "Made by `cargo run --release --example bound_tightness`. Each form's width divided by the width of the")?;
    writeln!(out, "sampled range (1.00 is the true range; the sampled range is a hull of samples, so ratios can be slightly")?;
    writeln!(
        out,
        "high), then the median time per call of the generated enclosure code in ns. `default` is"
    )?;
    writeln!(out, "natural ∩ remainder ∩ centered ∩ mixed; `tightest` adds every remainder sign pattern and a second mixed order.\n")?;
    write!(out, "| function and box | sampled range |")?;
    for f in FORMS {
        write!(out, " {} |", f.name())?;
    }
    for f in FORMS {
        write!(out, " ns {} |", f.name())?;
    }
    writeln!(out)?;
    writeln!(out, "|{}", "---|".repeat(2 + 2 * FORMS.len()))?;
    for r in &rows {
        let w = r.sampled.hi - r.sampled.lo;
        write!(
            out,
            "| {} | [{:.6e}, {:.6e}] |",
            r.name, r.sampled.lo, r.sampled.hi
        )?;
        for &x in &r.widths {
            if w > 0.0 {
                write!(out, " {:.4} |", x / w)?;
            } else {
                write!(out, " {:.1e} (abs) |", x)?;
            }
        }
        for &t in &r.ns {
            write!(out, " {:.0} |", t)?;
        }
        writeln!(out)?;
    }
    print!("{out}");
    std::fs::create_dir_all("results")?;
    std::fs::write("results/bound_tightness.md", &out)?;
    Ok(())
}
