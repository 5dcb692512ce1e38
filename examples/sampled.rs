//! The cost of the sampled-data tightening ([`rcbf::ControlCore::set_sample_period`], docs/sampled.md): the
//! adaptive cruise control with known and with unknown mass, the QP (17) with rCBF-MM + rCLF-MM and with
//! rCBF-L + rCLF-L, and the oracle CBF (known mass), at T = 10 ms and T = 100 ms, each with the rows at the
//! sampled state (continuous-time rows, the default) and with the rows over the whole period, on the runs of
//! `rcbf_models::sampled` (1000 adversarial θ*(t) per row of the table, the same starts and θ*(t) for both
//! kinds of rows).
//!
//! Per row: the closest approach to the boundary (the smallest min over t of h(x(t), θ*(t)) over the runs,
//! every RK4 sub-step, and its mean over the runs), the mean gap h and the tracking error mean |v − v_d| over
//! the control instants (the CLF's target), the fallback steps (rows that could not be met: the max-margin
//! input), and the runs that dip below h = 0. Writes `results/sampled.md` (the table, also printed) and
//! `results/sampled_h.{png,svg}` (h near 0 at T = 100 ms for both kinds of rows: the robust MM controller on
//! the run that comes closest to the boundary after the first second, and the oracle on the run where it dips
//! deepest).
//!
//! Run from the repository root: `cargo run --release --example sampled` (`-- --runs N` for fewer runs); the
//! test profile (`cargo run --example sampled`) gives the same numbers, more slowly.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use rcbf::{simulate, Model, SimConfig, Trajectory};
use rcbf_models::sampled::{setup, trajectory, Family, Method, Outcome, Setup, Timing, U_MAX};
use rcbf_models::{AccKnownMass, AccKnownMassAffine, AccUnknownMass, AccUnknownMassAffine};
use rcbf_runtime::plot::{self, Chart, Color, HLine, Series};

const DURATION: f64 = 10.0;
const TIMINGS: [Timing; 2] = [
    Timing {
        period: 0.01,
        substeps: 4,
        duration: DURATION,
    },
    Timing {
        period: 0.1,
        substeps: 20,
        duration: DURATION,
    },
];
/// The figure's runs are replayed with this step, so that h is drawn between the samples.
const REPLAY_STEP: f64 = 0.005;

/// One row of the table.
struct Row {
    family: Family,
    method: Method,
    period: f64,
    tightened: bool,
    outcomes: Vec<Outcome>,
}

impl Row {
    fn worst(&self) -> f64 {
        self.outcomes
            .iter()
            .map(|o| o.min_h)
            .fold(f64::INFINITY, f64::min)
    }

    fn mean(&self, f: impl Fn(&Outcome) -> f64) -> f64 {
        self.outcomes.iter().map(f).sum::<f64>() / self.outcomes.len() as f64
    }

    fn line(&self) -> String {
        let dips: Vec<f64> = self
            .outcomes
            .iter()
            .map(|o| o.min_h)
            .filter(|&h| h < 0.0)
            .collect();
        let fallback_runs = self.outcomes.iter().filter(|o| o.fallbacks > 0).count();
        let fallbacks: usize = self.outcomes.iter().map(|o| o.fallbacks).sum();
        let failures: usize = self.outcomes.iter().map(|o| o.failures).sum();
        format!(
            "| {} | {} | {} | {} | {} | {:.4} | {:.4} | {:.3} | {:.4} | {} ({}) | {} | {} |",
            self.family.name(),
            self.method.name(),
            self.period * 1e3,
            if self.tightened {
                "over the period"
            } else {
                "at the samples"
            },
            self.outcomes.len(),
            self.worst(),
            self.mean(|o| o.settled_min_h),
            self.mean(|o| o.mean_h),
            self.mean(|o| o.tracking),
            fallbacks,
            fallback_runs,
            failures,
            if dips.is_empty() {
                "0".to_string()
            } else {
                format!(
                    "{} (worst {:.4})",
                    dips.len(),
                    dips.iter().copied().fold(f64::INFINITY, f64::min)
                )
            },
        )
    }
}

fn row(family: Family, method: Method, timing: &Timing, tightened: bool, runs: u64) -> Row {
    let outcomes = (0..runs)
        .into_par_iter()
        .map(|seed| {
            let s = setup(family, seed, timing.duration, Some(timing.period));
            Outcome::of(&trajectory(family, method, &s, timing, tightened))
        })
        .collect();
    Row {
        family,
        method,
        period: timing.period,
        tightened,
        outcomes,
    }
}

/// The run replayed with its recorded inputs at the step [`REPLAY_STEP`]: the same piecewise-constant input,
/// integrated on the same RK4 grid, with h recorded at every step.
fn replay(
    family: Family,
    method: Method,
    s: &Setup,
    timing: &Timing,
    tr: &Trajectory,
) -> Vec<(f64, f64)> {
    let per = (timing.period / REPLAY_STEP).round() as usize;
    let cfg = SimConfig {
        control_period: REPLAY_STEP,
        substeps: ((REPLAY_STEP * timing.substeps as f64 / timing.period).round() as usize).max(1),
        duration: timing.duration,
    };
    fn go<M: Model>(
        model: &M,
        s: &Setup,
        path_l: bool,
        cfg: &SimConfig,
        per: usize,
        tr: &Trajectory,
    ) -> Vec<(f64, f64)> {
        let path = if path_l { &s.path_l } else { &s.path_mm };
        let mut k = 0;
        let replayed = simulate(
            model,
            &s.x0,
            |t, th: &mut [f64]| path.theta(t, th),
            |_t, _x: &[f64], u: &mut [f64]| {
                u[0] = tr.records[(k / per).min(tr.records.len() - 1)].u[0];
                k += 1;
                Ok::<(), String>(())
            },
            &[-U_MAX],
            cfg,
        )
        .expect("the replay runs");
        replayed.records.iter().map(|r| (r.t, r.h[0])).collect()
    }
    match (family, method) {
        (Family::Known, Method::Mm | Method::Oracle) => {
            go(&AccKnownMass::default(), s, false, &cfg, per, tr)
        }
        (Family::Known, Method::L) => go(&AccKnownMassAffine::default(), s, true, &cfg, per, tr),
        (Family::Unknown, Method::Mm | Method::Oracle) => {
            go(&AccUnknownMass::default(), s, false, &cfg, per, tr)
        }
        (Family::Unknown, Method::L) => {
            go(&AccUnknownMassAffine::default(), s, true, &cfg, per, tr)
        }
    }
}

/// The seed of the continuous-time run at `period` of `method` (known mass) that minimises `key`.
fn argmin(rows: &[Row], method: Method, period: f64, key: impl Fn(&Outcome) -> f64) -> u64 {
    let r = rows
        .iter()
        .find(|r| {
            r.family == Family::Known && r.method == method && r.period == period && !r.tightened
        })
        .expect("the row is in the table");
    let (mut best, mut seed) = (f64::INFINITY, 0);
    for (k, o) in r.outcomes.iter().enumerate() {
        if key(o) < best {
            (best, seed) = (key(o), k as u64);
        }
    }
    seed
}

fn figure(rows: &[Row], dir: &Path) -> Result<String, Box<dyn std::error::Error>> {
    let timing = TIMINGS[1];
    let mut charts_data = Vec::new();
    let mut caption = String::new();
    for (method, seed) in [
        (
            Method::Mm,
            argmin(rows, Method::Mm, timing.period, |o| o.settled_min_h),
        ),
        (
            Method::Oracle,
            argmin(rows, Method::Oracle, timing.period, |o| o.min_h),
        ),
    ] {
        let s = setup(Family::Known, seed, timing.duration, Some(timing.period));
        let mut series = Vec::new();
        for (tightened, color, dashed, label) in [
            (false, Color::C1, false, "rows at the samples"),
            (true, Color::C0, true, "rows over the period"),
        ] {
            let tr = trajectory(Family::Known, method, &s, &timing, tightened);
            series.push(Series {
                label: format!("{label} (min h {:.4} m)", tr.min_h(0)),
                points: replay(Family::Known, method, &s, &timing, &tr),
                color,
                dashed,
            });
        }
        let _ = writeln!(
            caption,
            "- {}: seed {seed} ({:?}), x0 = ({:.3} m/s, {:.3} m)",
            match method {
                Method::Mm => "QP (17) rCBF-MM, the run closest to the boundary after 1 s",
                _ => "oracle CBF, the run of its deepest dip",
            },
            s.path_mm.kind,
            s.x0[0],
            s.x0[1]
        );
        charts_data.push((method, seed, series));
    }
    let titles: Vec<String> = charts_data
        .iter()
        .map(|(m, seed, _)| {
            format!(
                "known mass, T = 100 ms, {} (run {seed}): h(x(t), θ*(t))",
                match m {
                    Method::Mm => "QP (17) rCBF-MM",
                    _ => "oracle CBF",
                }
            )
        })
        .collect();
    let hlines = vec![HLine {
        y: 0.0,
        label: "h = 0".into(),
    }];
    let charts: Vec<Chart<'_>> = charts_data
        .iter()
        .zip(&titles)
        .map(|((_, _, series), title)| Chart {
            title,
            x_label: "t [s]",
            y_label: "h [m]",
            series,
            hlines: &hlines,
            y_range: Some((-0.25, 1.5)),
        })
        .collect();
    plot::stacked(&dir.join("sampled_h"), &charts, 360)?;
    Ok(caption)
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs = match args.as_slice() {
        [] => 1000,
        [flag, n] if flag == "--runs" => n.parse()?,
        _ => return Err("usage: sampled [--runs N]".into()),
    };
    let dir = Path::new("results");
    std::fs::create_dir_all(dir)?;
    let start = Instant::now();
    let mut rows = Vec::new();
    for family in [Family::Known, Family::Unknown] {
        let methods: &[Method] = match family {
            Family::Known => &[Method::Mm, Method::L, Method::Oracle],
            Family::Unknown => &[Method::Mm, Method::L],
        };
        for &method in methods {
            for timing in &TIMINGS {
                for tightened in [false, true] {
                    let r = row(family, method, timing, tightened, runs);
                    println!("{}", r.line());
                    rows.push(r);
                }
            }
        }
    }
    let caption = figure(&rows, dir)?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "`{}`: {runs} runs per row, {DURATION} s simulated, RK4 with 4 (10 ms) or 20 (100 ms) steps per period; \
         {} threads, {:.1} s wall; CPU: {}.\n",
        if cfg!(debug_assertions) {
            "cargo run --example sampled"
        } else {
            "cargo run --release --example sampled"
        },
        rayon::current_num_threads(),
        start.elapsed().as_secs_f64(),
        cpu_model()
    );
    md.push_str(
        "| ACC | method | T [ms] | rows | runs | min h [m] | mean min h after 1 s [m] | mean h [m] | mean \\|v − v_d\\| \
         [m/s] | fallback steps (runs) | failed steps | runs with min h < 0 |\n",
    );
    md.push_str("|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|\n");
    for r in &rows {
        md.push_str(&r.line());
        md.push('\n');
    }
    let _ = write!(md, "\nFigure `sampled_h` (T = 100 ms):\n{caption}");
    std::fs::write(dir.join("sampled.md"), &md)?;
    println!("\n{md}");
    Ok(())
}
