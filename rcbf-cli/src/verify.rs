//! `rcbf verify`: the model read from the file and interpreted (an installed binary cannot compile it), the
//! verifier over its region, the report on stdout, and the JSON and pictures asked for.
//!
//! The interpreter (`rcbf-interp`) evaluates the same quantities with the same operations as the code
//! `rcbf_model!` generates, to the bit (its tests compare the two on every model of the repository), so this
//! command and `rcbf::verify::verify` on the compiled model classify every cell the same way.

use crate::args::{RegionBound, VerifyArgs};
use rcbf_interp::InterpretedModel;
use rcbf_runtime::{Interval, Model};
use rcbf_verify::{Config, Progress, Report, SliceOptions};
use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The exit status of a verification that could not run: the file cannot be read, the declaration has errors,
/// no such model, a bad region, or the verifier refused its configuration. (0, 1 and 2 are the verifier's
/// answers: every band proven, a counterexample, cells left undecided.)
pub(crate) const EXIT_CANNOT_RUN: u8 = 3;

/// Runs `rcbf verify` and maps its outcome to the exit status.
pub(crate) fn run(a: &VerifyArgs) -> ExitCode {
    match verify(a) {
        Ok(report) => ExitCode::from(u8::try_from(report.exit_code()).unwrap_or(EXIT_CANNOT_RUN)),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_CANNOT_RUN)
        }
    }
}

fn verify(a: &VerifyArgs) -> Result<Report, String> {
    let file = a.file.display();
    let src = std::fs::read_to_string(&a.file).map_err(|e| format!("cannot read {file}: {e}"))?;
    let model =
        InterpretedModel::from_source(&src, &a.model).map_err(|e| format!("{file}: {e}"))?;
    let region = region(&model, &a.region, "--region")?;
    let bar = (!a.quiet && std::io::stderr().is_terminal()).then(Bar::new);
    let mut config = Config::new().region(&region).safe_set(a.safe_set);
    if let Some(eps) = a.band {
        config = config.band(eps);
    }
    if let Some(depth) = a.depth {
        config = config.max_depth(depth);
    }
    if let Some(limit) = a.time_limit {
        config = config.time_limit(limit);
    }
    if let Some(bar) = &bar {
        config = config.progress(|p: &Progress| bar.show(p));
    }
    let report = rcbf_verify::verify(&model, &config).map_err(|e| e.to_string())?;
    if let Some(bar) = &bar {
        bar.clear();
    }
    let text = report.to_string();
    print!("{text}");
    if !text.ends_with('\n') {
        println!();
    }
    if let Some(path) = &a.json {
        std::fs::write(path, report.to_json())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!("report written to {}", path.display());
    }
    if let Some(dir) = &a.png {
        pictures(&model, &report, dir, "png")?;
    }
    if let Some(dir) = &a.svg {
        pictures(&model, &report, dir, "svg")?;
    }
    Ok(report)
}

/// The region: the declared one with the intervals of `flag` (`--region`, or `check`'s `--states`) in place of
/// the named states' (every state, for a model that declares none).
pub(crate) fn region(
    model: &InterpretedModel,
    given: &[RegionBound],
    flag: &str,
) -> Result<Vec<Interval>, String> {
    let names = model.state_names();
    let mut region: Vec<Option<Interval>> = match model.default_region() {
        Some(r) => r.iter().copied().map(Some).collect(),
        None => vec![None; names.len()],
    };
    for b in given {
        let Some(i) = names.iter().position(|n| *n == b.name) else {
            return Err(format!(
                "{flag} names `{}`, which is not a state of `{}` (its states: {})",
                b.name,
                model.name(),
                names.join(", ")
            ));
        };
        region[i] = Some(Interval::new(b.lo, b.hi));
    }
    let missing: Vec<&str> = names
        .iter()
        .zip(&region)
        .filter(|(_, r)| r.is_none())
        .map(|(n, _)| *n)
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "`{}` declares no region, so {flag} must bound every state (missing: {}); or declare one in the \
             model: `region {} in [LO, HI], ...;`",
            model.name(),
            missing.join(", "),
            missing[0]
        ));
    }
    Ok(region.into_iter().flatten().collect())
}

/// One picture per pair of states, named `MODEL_STATE_STATE.EXT` (`ext` is `png` or `svg`), each a slice
/// through the region's centre.
fn pictures(
    model: &InterpretedModel,
    report: &Report,
    dir: &std::path::Path,
    ext: &str,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let names = model.state_names();
    for i in 0..names.len() {
        for j in i + 1..names.len() {
            let path = dir.join(format!("{}_{}_{}.{ext}", model.name(), names[i], names[j]));
            report
                .plot_slice(model, &path, (i, j), &SliceOptions::default())
                .map_err(|e| e.to_string())?;
            println!("picture written to {}", path.display());
        }
    }
    Ok(())
}

/// A one-line progress display on stderr (only when stderr is a terminal), redrawn at most ten times a second.
/// The verifier may call it from its worker threads, hence the lock.
struct Bar {
    last: Mutex<Option<Instant>>,
}

impl Bar {
    fn new() -> Bar {
        Bar {
            last: Mutex::new(None),
        }
    }

    fn show(&self, p: &Progress) {
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        let now = Instant::now();
        if last.is_some_and(|t| now.duration_since(t) < Duration::from_millis(100)) {
            return;
        }
        *last = Some(now);
        let share = if p.level_len == 0 {
            1.0
        } else {
            p.level_done as f64 / p.level_len as f64
        };
        let filled = (share * 20.0).round() as usize;
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r[{}{}] depth {}/{}  {} cells  {} counterexamples  {:.1} s ",
            "#".repeat(filled.min(20)),
            "-".repeat(20 - filled.min(20)),
            p.depth,
            p.max_depth,
            p.cells_evaluated,
            p.counterexamples,
            p.elapsed.as_secs_f64()
        );
        let _ = err.flush();
    }

    fn clear(&self) {
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r{}\r", " ".repeat(90));
        let _ = err.flush();
    }
}
