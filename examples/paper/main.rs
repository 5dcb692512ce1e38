//! Reproduces the paper's simulation section (§4, Figs. 1–3): every scenario × method of
//! `rcbf_models::paper`, the figures `results/fig*.{png,svg}`, the table `results/table.md` (also printed) and
//! one CSV per run (`results/<scenario>_<method>.csv`: t, states, inputs, θ*, h(x, θ*), status).
//!
//! The scenarios, methods and every choice the paper leaves open are documented in `models/src/paper.rs`.
//!
//! The figures are drawn by the runtime's charts (`rcbf_runtime::plot`, the code behind `Trajectory::plot`):
//! legends right of the data, an input panel, and Greek symbols.
//!
//! Run from the repository root: `cargo run --release --example paper`

use std::fmt::Write as _;
use std::path::Path;

use rcbf_models::paper::{self, Method, PaperScenario, Plant, RunResult};
use rcbf_runtime::plot::{self, Chart, Color, HLine, Series};

/// Height of one panel of a figure (px).
const PANEL_HEIGHT: u32 = 360;

/// A scenario's title with the symbols of the paper (the names in `rcbf_models::paper` are ASCII).
fn title(s: &PaperScenario) -> String {
    s.title
        .replace("tau_e", "τₑ")
        .replace("b_h", "bₕ")
        .replace("= -", "= −")
}

fn color(m: Method) -> (Color, bool) {
    match m {
        Method::RcbfMm => (Color::C0, false),
        Method::RcbfL => (Color::C1, true),
        Method::Acbf => (Color::C2, false),
        Method::Racbf => (Color::C3, false),
        Method::NominalCbf => (Color::C5, false),
        Method::OracleCbf => (Color::Black, true),
        Method::ClfOnly => (Color::C5, false),
        Method::KnownBh => (Color::C2, true),
    }
}

/// One series per run of `value(record)` against t.
fn series(runs: &[RunResult], value: impl Fn(&rcbf::Record) -> f64) -> Vec<Series> {
    runs.iter()
        .map(|r| {
            let (color, dashed) = color(r.method);
            Series {
                label: r.method.label().to_string(),
                points: r
                    .trajectory
                    .records
                    .iter()
                    .map(|rec| (rec.t, value(rec)))
                    .collect(),
                color,
                dashed,
            }
        })
        .collect()
}

fn h0() -> Vec<HLine> {
    vec![HLine {
        y: 0.0,
        label: "h = 0".into(),
    }]
}

fn acc_figure(
    dir: &Path,
    s: &PaperScenario,
    runs: &[RunResult],
) -> Result<(), Box<dyn std::error::Error>> {
    let mut speed = series(runs, |r| r.x[0]);
    // The true lead speed v_l*(t) (index 3 in both ACC parameter orders).
    speed.push(Series {
        label: "lead speed vₗ*".into(),
        points: runs[0]
            .trajectory
            .records
            .iter()
            .map(|r| (r.t, r.theta[3]))
            .collect(),
        color: Color::Grey,
        dashed: true,
    });
    let h = series(runs, |r| r.h[0]);
    let force = series(runs, |r| r.u[0]);
    let (hl, no) = (h0(), Vec::new());
    let title = title(s);
    let charts = [
        Chart {
            title: &title,
            x_label: "t [s]",
            y_label: "v [m/s]",
            series: &speed,
            hlines: &no,
            y_range: None,
        },
        Chart {
            title: "true TTC barrier h(x, θ*) = D − T_c (v − vₗ*)",
            x_label: "t [s]",
            y_label: "h [m]",
            series: &h,
            hlines: &hl,
            y_range: Some((-9.0, 12.0)),
        },
        Chart {
            title: "h(x, θ*) near 0",
            x_label: "t [s]",
            y_label: "h [m]",
            series: &h,
            hlines: &hl,
            y_range: Some((-0.3, 1.5)),
        },
        Chart {
            title: "input: wheel force u",
            x_label: "t [s]",
            y_label: "u [N]",
            series: &force,
            hlines: &no,
            y_range: None,
        },
    ];
    Ok(plot::stacked(&dir.join(s.name), &charts, PANEL_HEIGHT)?)
}

fn shoulder_figure(
    dir: &Path,
    s: &PaperScenario,
    runs: &[RunResult],
) -> Result<(), Box<dyn std::error::Error>> {
    let phi = series(runs, |r| r.x[0]);
    let h = series(runs, |r| r.h[0]);
    let damping = series(runs, |r| r.u[0]);
    let lines = vec![HLine {
        y: 1.0,
        label: "φ_max = φₑ = 1".into(),
    }];
    let (hl, no) = (h0(), Vec::new());
    let title = title(s);
    let charts = [
        Chart {
            title: &title,
            x_label: "t [s]",
            y_label: "φ₁ [rad]",
            series: &phi,
            hlines: &lines,
            y_range: None,
        },
        Chart {
            title: "φ₁ near φ_max",
            x_label: "t [s]",
            y_label: "φ₁ [rad]",
            series: &phi,
            hlines: &lines,
            y_range: Some((0.98, 1.03)),
        },
        Chart {
            title: "true barrier h₁(x) (jumps at w₁ = 0: sign(w₁))",
            x_label: "t [s]",
            y_label: "h₁",
            series: &h,
            hlines: &hl,
            y_range: Some((-0.03, 0.1)),
        },
        Chart {
            title: "input: robot damping of joint 1",
            x_label: "t [s]",
            y_label: "b_r₁ [N·m·s/rad]",
            series: &damping,
            hlines: &no,
            y_range: None,
        },
    ];
    Ok(plot::stacked(&dir.join(s.name), &charts, PANEL_HEIGHT)?)
}

fn table(s: &PaperScenario, runs: &[RunResult]) -> String {
    let tracking = match s.plant {
        Plant::Shoulder { .. } => "RMS φ₁ − φₑ [rad]",
        _ => "RMS v − v_d [m/s]",
    };
    let mut t = String::new();
    let _ = writeln!(t, "### {} (`{}`)\n", title(s), s.name);
    let _ = writeln!(
        t,
        "| method | min_t h(x, θ*) | steps h < 0 | {tracking} | mean µs/step | median µs/step | p99 µs/step | QP failures | fallbacks |"
    );
    let _ = writeln!(t, "|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in runs {
        let _ = writeln!(
            t,
            "| {} | {:.4} | {} | {:.3} | {:.1} | {:.1} | {:.1} | {} | {} |",
            r.method.label(),
            r.min_h,
            r.violation_steps,
            r.tracking_rms,
            r.mean_step_us,
            r.median_step_us,
            r.p99_step_us,
            r.failures,
            r.fallbacks
        );
    }
    t
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new("results");
    std::fs::create_dir_all(dir)?;
    let mut md = String::from(
        "# Reproduction of the paper's §4 (`cargo run --release --example paper`)\n\n\
         min_t h over every RK4 point; steps h < 0 counted at the control instants (T = 10 ms; for the shoulder, \
         any of the three joints); µs per controller call (wall time, this machine: the mean, the median and the 99th \
         percentile, nearest rank; the maximum is left out because on a shared machine it shows OS preemptions of \
         milliseconds, not the controller); QP failures: the controller \
         returned an error and the simulator applied its fallback (ACC: full braking; shoulder: full damping); \
         fallbacks: the robust rows were infeasible and the controller applied its max-margin input. Scenarios and \
         choices: `models/src/paper.rs`.\n\n",
    );
    for s in paper::scenarios() {
        let runs = s
            .methods
            .iter()
            .map(|&m| paper::run(&s, m))
            .collect::<Result<Vec<_>, _>>()?;
        for r in &runs {
            r.trajectory
                .save_csv(dir.join(format!("{}_{}.csv", s.name, r.method.slug())))?;
        }
        match s.plant {
            Plant::Shoulder { .. } => shoulder_figure(dir, &s, &runs)?,
            _ => acc_figure(dir, &s, &runs)?,
        }
        md.push_str(&table(&s, &runs));
        md.push('\n');
    }
    std::fs::write(dir.join("table.md"), &md)?;
    print!("{md}");
    println!("wrote results/table.md, results/fig*.png/svg and one CSV per run");
    Ok(())
}
