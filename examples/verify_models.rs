//! The verifier (`rcbf::verify`) applied to every model of `models/` with a barrier, to the tutorial's model
//! and to the two-wall funnel: a table of results (docs/verify.md) and, with the feature `plot`, a picture of a
//! 2-D slice of each result in `docs/verify/`.
//!
//! ```text
//! cargo run --release --example verify_models                      # the table
//! cargo run --release --example verify_models --features plot      # and the pictures
//! cargo run --release --example verify_models -- AccKnownMass      # only the models whose name contains this
//! ```
//!
//! Every model is verified on its band with the default ε (1 % of the spread of h over the region), over its
//! declared region (the synthetic family declares none: [-3, 3]² here), with the depth and cell budget listed
//! below. The budgets keep the whole table within a few minutes on two cores.

use std::time::Instant;

use rcbf::verify::{verify, Config, Report};
use rcbf::{Interval, Model};
use rcbf_models::synthetic::{SyntheticP1, SyntheticP16, SyntheticP4, SyntheticP64};
use rcbf_models::{
    AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine, AccUnknownMassPacejka,
    Funnel, Shoulder, ShoulderAffine,
};

// The tutorial's model (examples/tutorial.rs), declared again here: an example cannot import another.
rcbf::rcbf_model! {
    /// A point robot in the plane avoiding a disc whose centre is uncertain and drifting.
    pub model Tutorial {
        state px, py;
        region px in [-5, 5], py in [-3, 3];
        input vx in [-1.0, 1.0], vy in [-1.0, 1.0];
        param ox in [-0.3, 0.3], rate in [-0.06, 0.06];
        param oy in [-0.3, 0.3], rate in [-0.06, 0.06];
        const r = 1.0;
        const gamma = 1.0;

        f = [0, 0];
        g = [[1, 0], [0, 1]];

        barrier clearance = (px - ox)^2 + (py - oy)^2 - r^2, alpha(h) = gamma*h;
    }
}

/// One row of the table: a model, its region, the budget and the slice to draw.
struct Case {
    model: Box<dyn Model + Sync>,
    /// The region (None: the model's declared one).
    region: Option<Vec<Interval>>,
    depth: u32,
    cells: u64,
    /// The band thickness (None: the default, 1 % of the spread of h).
    band: Option<f64>,
    /// The two coordinates of the picture, and the values of the others (None: the region's centre).
    dims: (usize, usize),
    at: Option<Vec<f64>>,
    /// A second, zoomed picture of this window of the slice.
    zoom: Option<((f64, f64), (f64, f64))>,
    /// Colour by this barrier's class alone (None: the overall class).
    barrier: Option<usize>,
}

fn iv(lo: f64, hi: f64) -> Interval {
    Interval::new(lo, hi)
}

fn cases() -> Vec<Case> {
    // `None`: the model's declared region.
    let case = |model: Box<dyn Model + Sync>, region: Option<Vec<Interval>>, depth: u32| Case {
        model,
        region,
        depth,
        cells: 2_000_000,
        band: None,
        dims: (0, 1),
        at: None,
        zoom: None,
        barrier: None,
    };
    // The shoulder: each joint's barrier depends on (phi_i, w_i) only; the slice shows joint 1 with the other
    // joints at rest at 0.
    let shoulder = |model: Box<dyn Model + Sync>| Case {
        model,
        region: None,
        depth: 36,
        cells: 4_000_000,
        band: None,
        dims: (0, 3),
        at: Some(vec![0.0; 6]),
        // Where joint 1's row fails: next to φ_max = 1 at small positive w.
        zoom: Some(((0.9, 1.1), (-0.1, 0.4))),
        // Joint 1's own class: at w2 = w3 = 0 the slice runs along the jumps of sign(w2), sign(w3), where the
        // bands of joints 2 and 3 meet every cell and the joint property stays open.
        barrier: Some(0),
    };
    // The synthetic family declares no region.
    let synthetic = || Some(vec![iv(-3.0, 3.0), iv(-3.0, 3.0)]);
    vec![
        case(Box::<AccKnownMass>::default(), None, 20),
        case(Box::<AccKnownMassAffine>::default(), None, 20),
        case(Box::<AccUnknownMass>::default(), None, 20),
        case(Box::<AccUnknownMassPacejka>::default(), None, 20),
        case(Box::<AccUnknownMassAffine>::default(), None, 20),
        shoulder(Box::<Shoulder>::default()),
        shoulder(Box::<ShoulderAffine>::default()),
        case(Box::<SyntheticP1>::default(), synthetic(), 20),
        case(Box::<SyntheticP4>::default(), synthetic(), 20),
        case(Box::<SyntheticP16>::default(), synthetic(), 20),
        case(Box::<SyntheticP64>::default(), synthetic(), 18),
        case(Box::<Tutorial>::default(), None, 20),
        // A thicker band than the default for the funnel, so that its bands meet beyond y = 0.3 too, where one
        // input serves both walls: the picture then shows both sides of the joint condition.
        Case {
            band: Some(0.3),
            ..case(Box::<Funnel>::default(), None, 20)
        },
    ]
}

fn pct(v: f64) -> String {
    format!("{:.2}", 100.0 * v)
}

/// The table rows of one report: one per barrier, and one for the joint property.
fn rows(report: &Report, depth: u32) -> Vec<String> {
    let mut out = Vec::new();
    let worst = |w: &[rcbf::verify::Counterexample]| match w.first() {
        Some(c) => format!(
            "{:.3e} at ({})",
            c.margin,
            c.x.iter()
                .map(|v| format!("{v:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        None => "–".to_string(),
    };
    for b in &report.barriers {
        let f = &b.fractions;
        out.push(format!(
            "| {} | {} ({}) | {:.4} | {} | {} | {} | {} | {} | {} |",
            report.model,
            b.name,
            match b.method {
                rcbf::BarrierMethod::MixedMonotone => "mm",
                rcbf::BarrierMethod::Affine => "affine",
            },
            b.eps,
            pct(f.band_volume),
            pct(f.proven),
            pct(f.refuted),
            pct(f.undecided),
            b.counterexamples,
            worst(&b.worst),
        ));
    }
    if let Some(j) = &report.joint {
        let f = &j.fractions;
        out.push(format!(
            "| {} | joint | | {} | {} | {} | {} | {} | {} |",
            report.model,
            pct(f.band_volume),
            pct(f.proven),
            pct(f.refuted),
            pct(f.undecided),
            j.counterexamples,
            worst(&j.worst),
        ));
    }
    let _ = depth;
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let filter = std::env::args().nth(1);
    let mut table = vec![
        "| model | barrier | ε | band (% of region) | proven % | refuted % | undecided % | counterexamples | worst margin at |".to_string(),
        "|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut cost = vec![
        "| model | depth | cells evaluated | leaves | time (s) | cells/s | exit |".to_string(),
        "|---|---|---|---|---|---|---|".to_string(),
    ];
    let started = Instant::now();
    for case in cases() {
        let model = case.model.as_ref();
        if filter.as_deref().is_some_and(|f| !model.name().contains(f)) {
            continue;
        }
        let mut config = Config::new().max_depth(case.depth).max_cells(case.cells);
        if let Some(region) = &case.region {
            config = config.region(region);
        }
        if let Some(eps) = case.band {
            config = config.band(eps);
        }
        let report = verify(model, &config)?;
        println!("{report}\n");
        table.extend(rows(&report, case.depth));
        cost.push(format!(
            "| {} | {} | {} | {} | {:.2} | {:.0} | {} |",
            report.model,
            case.depth,
            report.cells_evaluated,
            report.leaves.len(),
            report.elapsed.as_secs_f64(),
            report.cells_per_second(),
            report.exit_code()
        ));
        #[cfg(feature = "plot")]
        {
            let dir = std::path::Path::new("docs/verify");
            std::fs::create_dir_all(dir)?;
            let path = dir.join(format!("{}.png", report.model));
            let options = rcbf::verify::SliceOptions {
                at: case.at.clone(),
                barrier: case.barrier,
                ..Default::default()
            };
            report.plot_slice(model, &path, case.dims, &options)?;
            println!("wrote {}", path.display());
            if let Some(window) = case.zoom {
                let path = dir.join(format!("{}-zoom.png", report.model));
                let options = rcbf::verify::SliceOptions {
                    window: Some(window),
                    ..options
                };
                report.plot_slice(model, &path, case.dims, &options)?;
                println!("wrote {}", path.display());
            }
        }
        #[cfg(not(feature = "plot"))]
        let _ = (&case.dims, &case.at, &case.zoom, &case.barrier);
    }
    println!("{}\n", table.join("\n"));
    println!("{}\n", cost.join("\n"));
    println!("total {:.1} s", started.elapsed().as_secs_f64());
    Ok(())
}
