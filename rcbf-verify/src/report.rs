//! The result of a verification: [`Report`] with its fractions per barrier and for the joint property, the
//! worst counterexamples, the leaf cells, the exit status, a `Display` that reads like a test result, and JSON
//! written by hand. (What the progress callback receives, [`crate::Progress`], is in the configuration's module.)

use std::fmt::{self, Write as _};
use std::time::Duration;

use rcbf_interval::Interval;
use rcbf_runtime::BarrierMethod;

use crate::cell::{JointStatus, Leaf, Status};

/// A state where no input meets the robust row(s) as the filter forms them.
#[derive(Clone, Debug, PartialEq)]
pub struct Counterexample {
    /// The state (inside the band of every barrier in `barriers`).
    pub x: Vec<f64>,
    /// The barrier, or for the joint property the barriers whose bands contain `x`.
    pub barriers: Vec<usize>,
    /// For one barrier, the robust margin: the largest value over $u \in \mathcal U$ of the row's left-hand side
    /// (MM: $\underline q + \min_G G u$; L: the minimum over $\Theta \times \Theta_d$), in the units of
    /// $\dot h$. For the joint property, the max-margin LP's smallest normalised margin $t$ (each row divided by
    /// its largest coefficient in inputs scaled to $[-1, 1]$), dimensionless. Negative.
    pub margin: f64,
    /// The input that attains the margin.
    pub u: Vec<f64>,
    /// The barrier with the smallest true value at the worst parameter below.
    pub worst_barrier: usize,
    /// The parameter and rate, among the vertices, the centre and 16 fixed interior points of
    /// $\Theta \times \Theta_d$, where the true
    /// $\dot h + \alpha(h) = q(x, \theta, \dot\theta) + L_g h(x, \theta)\,u$ at `u` is smallest.
    pub worst_theta: Vec<f64>,
    /// See `worst_theta`.
    pub worst_theta_dot: Vec<f64>,
    /// That smallest true value (it may be non-negative when the filter's enclosures are conservative: the
    /// counterexample is one of the filter's row, which is what the filter must satisfy).
    pub worst_value: f64,
    /// The depth of the cell it was found in.
    pub depth: u32,
}

/// Volumes of the leaf cells by class, for one barrier or the joint property.
///
/// The denominator, `band_volume`, is the volume of the leaf cells that meet the band (the cells not
/// excluded by the enclosure of $h$; for the joint property the cells that meet at least two bands), as a
/// fraction of the region's volume. It contains the band and shrinks towards it as the cells get smaller.
/// `proven`, `refuted` and `undecided` are fractions of it and sum to 1 (0 each when no cell meets the band).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Fractions {
    /// Volume of the leaf cells that meet the band, as a fraction of the region.
    pub band_volume: f64,
    /// Fraction of `band_volume` proven.
    pub proven: f64,
    /// Fraction of `band_volume` refuted.
    pub refuted: f64,
    /// Fraction of `band_volume` undecided.
    pub undecided: f64,
    /// Number of proven leaf cells.
    pub proven_cells: u64,
    /// Number of refuted leaf cells.
    pub refuted_cells: u64,
    /// Number of undecided leaf cells.
    pub undecided_cells: u64,
}

impl Fractions {
    /// `proven + refuted`.
    pub fn decided(&self) -> f64 {
        self.proven + self.refuted
    }

    fn add(&mut self, status: Status, volume: f64) {
        if status == Status::Excluded {
            return;
        }
        self.band_volume += volume;
        match status {
            Status::Proven => {
                self.proven += volume;
                self.proven_cells += 1;
            }
            Status::Refuted => {
                self.refuted += volume;
                self.refuted_cells += 1;
            }
            Status::Undecided => {
                self.undecided += volume;
                self.undecided_cells += 1;
            }
            Status::Excluded => {}
        }
    }

    fn normalise(&mut self) {
        if self.band_volume > 0.0 {
            self.proven /= self.band_volume;
            self.refuted /= self.band_volume;
            self.undecided /= self.band_volume;
        }
    }
}

/// The result for one barrier.
#[derive(Clone, Debug, PartialEq)]
pub struct BarrierReport {
    /// The barrier's name.
    pub name: String,
    /// Its method.
    pub method: BarrierMethod,
    /// Its band thickness ε.
    pub eps: f64,
    /// The fractions of its band.
    pub fractions: Fractions,
    /// Counterexamples found (in any cell, also in cells later split).
    pub counterexamples: u64,
    /// The worst of them (most negative margin first).
    pub worst: Vec<Counterexample>,
}

/// The result for the joint property (models with two barriers or more).
#[derive(Clone, Debug, PartialEq)]
pub struct JointReport {
    /// The fractions of the cells where two bands or more meet.
    pub fractions: Fractions,
    /// Joint counterexamples found: states where every band's row alone can be met but not all at once (a
    /// state where one row alone cannot be met is that barrier's counterexample; its cell is refuted for the
    /// joint property too).
    pub counterexamples: u64,
    /// The worst of them (most negative normalised margin first).
    pub worst: Vec<Counterexample>,
}

/// Why the search stopped before every cell was decided or at the depth limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The cell budget ([`Config::max_cells`](crate::Config::max_cells)) was used up.
    CellLimit,
    /// The time limit passed.
    TimeLimit,
}

/// The result of [`verify`](crate::verify).
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// The model's name.
    pub model: String,
    /// The state names.
    pub states: Vec<String>,
    /// The input names.
    pub inputs: Vec<String>,
    /// The parameter names.
    pub params: Vec<String>,
    /// The region.
    pub region: Vec<Interval>,
    /// $\Theta$.
    pub theta: Vec<Interval>,
    /// $\Theta_d$.
    pub theta_dot: Vec<Interval>,
    /// $\mathcal U$.
    pub input: Vec<Interval>,
    /// Whether the whole safe set was verified instead of the band.
    pub safe_set: bool,
    /// The depth limit.
    pub max_depth: u32,
    /// Per barrier.
    pub barriers: Vec<BarrierReport>,
    /// The joint property, for two barriers or more.
    pub joint: Option<JointReport>,
    /// The leaf cells, in a fixed order (by depth, then in the order of the splits).
    pub leaves: Vec<Leaf>,
    /// Cells evaluated (leaves and split cells).
    pub cells_evaluated: u64,
    /// The depth of the deepest leaf.
    pub deepest: u32,
    /// Wall-clock time of the search.
    pub elapsed: Duration,
    /// Worker threads.
    pub threads: usize,
    /// Why the search stopped early, if it did.
    pub stopped: Option<Stop>,
}

impl Report {
    /// Fills the fractions from the leaves.
    pub(crate) fn tally(&mut self) {
        let nb = self.barriers.len();
        let mut per = vec![Fractions::default(); nb];
        let mut joint = Fractions::default();
        for leaf in &self.leaves {
            let v = leaf.volume();
            for (f, &s) in per.iter_mut().zip(&leaf.status) {
                f.add(s, v);
            }
            let js = match leaf.joint {
                JointStatus::NotApplicable => Status::Excluded,
                JointStatus::Proven => Status::Proven,
                JointStatus::Refuted => Status::Refuted,
                JointStatus::Undecided => Status::Undecided,
            };
            joint.add(js, v);
        }
        for (b, mut f) in self.barriers.iter_mut().zip(per) {
            f.normalise();
            b.fractions = f;
        }
        if let Some(j) = &mut self.joint {
            joint.normalise();
            j.fractions = joint;
        }
    }

    /// Whether any counterexample was found or any leaf cell is refuted.
    pub fn has_counterexample(&self) -> bool {
        self.barriers
            .iter()
            .any(|b| b.counterexamples > 0 || b.fractions.refuted_cells > 0)
            || self
                .joint
                .as_ref()
                .is_some_and(|j| j.counterexamples > 0 || j.fractions.refuted_cells > 0)
    }

    /// Whether every band (and the joint property) is proven: no refuted and no undecided leaf cell.
    pub fn all_proven(&self) -> bool {
        let done = |f: &Fractions| f.refuted_cells == 0 && f.undecided_cells == 0;
        !self.has_counterexample()
            && self.barriers.iter().all(|b| done(&b.fractions))
            && self.joint.as_ref().is_none_or(|j| done(&j.fractions))
    }

    /// The exit status of `rcbf verify`: 0 when every band is proven, 1 when a counterexample was found, 2 when
    /// cells remain undecided and no counterexample was found.
    pub fn exit_code(&self) -> i32 {
        if self.has_counterexample() {
            1
        } else if self.all_proven() {
            0
        } else {
            2
        }
    }

    /// Evaluated cells per second of wall-clock time.
    pub fn cells_per_second(&self) -> f64 {
        self.cells_evaluated as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    fn state_list(&self, x: &[f64]) -> String {
        self.states
            .iter()
            .zip(x)
            .map(|(n, v)| format!("{n} = {v:.6}"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    fn write_counterexample(&self, f: &mut fmt::Formatter<'_>, c: &Counterexample) -> fmt::Result {
        let us = self
            .inputs
            .iter()
            .zip(&c.u)
            .map(|(n, v)| format!("{n} = {v:.6}"))
            .collect::<Vec<_>>()
            .join(", ");
        let th = self
            .params
            .iter()
            .zip(c.worst_theta.iter().zip(&c.worst_theta_dot))
            .map(|(n, (t, r))| format!("{n} = {t:.6} (rate {r:.6})"))
            .collect::<Vec<_>>()
            .join(", ");
        writeln!(
            f,
            "    at {}: margin {:.6e} with {us}; worst θ {th}: ḣ + α(h) of `{}` = {:.6e}",
            self.state_list(&c.x),
            c.margin,
            self.barriers[c.worst_barrier].name,
            c.worst_value
        )
    }

    /// The report as JSON (written by hand; non-finite numbers are `null`): everything but the leaf cells,
    /// of which only the count is given.
    pub fn to_json(&self) -> String {
        let mut s = String::new();
        let intervals = |v: &[Interval]| {
            let items: Vec<String> = v
                .iter()
                .map(|iv| format!("[{}, {}]", num(iv.lo), num(iv.hi)))
                .collect();
            format!("[{}]", items.join(", "))
        };
        let strings = |v: &[String]| {
            let items: Vec<String> = v.iter().map(|x| string(x)).collect();
            format!("[{}]", items.join(", "))
        };
        let nums = |v: &[f64]| {
            let items: Vec<String> = v.iter().map(|x| num(*x)).collect();
            format!("[{}]", items.join(", "))
        };
        let fractions = |f: &Fractions| {
            format!(
                "{{\"band_volume\": {}, \"proven\": {}, \"refuted\": {}, \"undecided\": {}, \
                 \"proven_cells\": {}, \"refuted_cells\": {}, \"undecided_cells\": {}}}",
                num(f.band_volume),
                num(f.proven),
                num(f.refuted),
                num(f.undecided),
                f.proven_cells,
                f.refuted_cells,
                f.undecided_cells
            )
        };
        let cex = |c: &Counterexample| {
            format!(
                "{{\"x\": {}, \"barriers\": [{}], \"margin\": {}, \"u\": {}, \"worst_barrier\": {}, \
                 \"worst_theta\": {}, \"worst_theta_dot\": {}, \"worst_value\": {}, \"depth\": {}}}",
                nums(&c.x),
                c.barriers
                    .iter()
                    .map(|b| b.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                num(c.margin),
                nums(&c.u),
                c.worst_barrier,
                nums(&c.worst_theta),
                nums(&c.worst_theta_dot),
                num(c.worst_value),
                c.depth
            )
        };
        let list = |v: &[Counterexample]| {
            let items: Vec<String> = v.iter().map(cex).collect();
            format!("[{}]", items.join(", "))
        };
        let _ = write!(
            s,
            "{{\n  \"model\": {},\n  \"states\": {},\n  \"inputs\": {},\n  \"params\": {},\n  \
             \"region\": {},\n  \"theta\": {},\n  \"theta_dot\": {},\n  \"input\": {},\n  \
             \"safe_set\": {},\n  \"max_depth\": {},\n  \"exit_code\": {},\n",
            string(&self.model),
            strings(&self.states),
            strings(&self.inputs),
            strings(&self.params),
            intervals(&self.region),
            intervals(&self.theta),
            intervals(&self.theta_dot),
            intervals(&self.input),
            self.safe_set,
            self.max_depth,
            self.exit_code()
        );
        let barriers: Vec<String> = self
            .barriers
            .iter()
            .map(|b| {
                format!(
                    "    {{\"name\": {}, \"method\": {}, \"eps\": {}, \"fractions\": {}, \
                     \"counterexamples\": {}, \"worst\": {}}}",
                    string(&b.name),
                    string(method_name(b.method)),
                    num(b.eps),
                    fractions(&b.fractions),
                    b.counterexamples,
                    list(&b.worst)
                )
            })
            .collect();
        let _ = writeln!(s, "  \"barriers\": [\n{}\n  ],", barriers.join(",\n"));
        match &self.joint {
            Some(j) => {
                let _ = writeln!(
                    s,
                    "  \"joint\": {{\"fractions\": {}, \"counterexamples\": {}, \"worst\": {}}},",
                    fractions(&j.fractions),
                    j.counterexamples,
                    list(&j.worst)
                );
            }
            None => s.push_str("  \"joint\": null,\n"),
        }
        let stopped = match self.stopped {
            None => "null",
            Some(Stop::CellLimit) => "\"cell_limit\"",
            Some(Stop::TimeLimit) => "\"time_limit\"",
        };
        let _ = write!(
            s,
            "  \"cells_evaluated\": {},\n  \"leaves\": {},\n  \"deepest\": {},\n  \"seconds\": {},\n  \
             \"cells_per_second\": {},\n  \"threads\": {},\n  \"stopped\": {}\n}}\n",
            self.cells_evaluated,
            self.leaves.len(),
            self.deepest,
            num(self.elapsed.as_secs_f64()),
            num(self.cells_per_second()),
            self.threads,
            stopped
        );
        s
    }
}

/// The method's name as declared.
pub(crate) fn method_name(m: BarrierMethod) -> &'static str {
    match m {
        BarrierMethod::MixedMonotone => "mm",
        BarrierMethod::Affine => "affine",
    }
}

/// A JSON number (`null` when not finite). `{:?}` prints the shortest representation that reads back to the
/// same `f64` (`1e-7`, `0.5`, `3.0`), which is valid JSON.
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        "null".to_string()
    }
}

/// A JSON string with the escapes JSON requires.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn pct(v: f64) -> String {
    format!("{:.2} %", 100.0 * v)
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let region = self
            .states
            .iter()
            .zip(&self.region)
            .map(|(n, iv)| format!("{n} in [{}, {}]", iv.lo, iv.hi))
            .collect::<Vec<_>>()
            .join(", ");
        writeln!(
            f,
            "verify {} over {region} ({}, depth <= {}, {} threads)",
            self.model,
            if self.safe_set { "safe set" } else { "band" },
            self.max_depth,
            self.threads
        )?;
        let line = |f: &mut fmt::Formatter<'_>, fr: &Fractions, verdict: &str| {
            writeln!(
                f,
                "  proven {}, refuted {}, undecided {} of {} of the region ({} / {} / {} cells) ... {verdict}",
                pct(fr.proven),
                pct(fr.refuted),
                pct(fr.undecided),
                pct(fr.band_volume),
                fr.proven_cells,
                fr.refuted_cells,
                fr.undecided_cells
            )
        };
        let verdict = |fr: &Fractions, cex: u64| {
            if cex > 0 || fr.refuted_cells > 0 {
                "FAILED"
            } else if fr.undecided_cells > 0 {
                "UNDECIDED"
            } else {
                "ok"
            }
        };
        for b in &self.barriers {
            writeln!(
                f,
                "barrier {} ({}, eps = {:.6}):",
                b.name,
                method_name(b.method),
                b.eps
            )?;
            line(f, &b.fractions, verdict(&b.fractions, b.counterexamples))?;
            if b.counterexamples > 0 {
                writeln!(
                    f,
                    "  {} counterexamples; the worst {}:",
                    b.counterexamples,
                    b.worst.len()
                )?;
                for c in b.worst.iter().take(3) {
                    self.write_counterexample(f, c)?;
                }
            }
        }
        if let Some(j) = &self.joint {
            writeln!(f, "joint (one input for every band that meets a cell):")?;
            line(f, &j.fractions, verdict(&j.fractions, j.counterexamples))?;
            if j.counterexamples > 0 {
                writeln!(
                    f,
                    "  {} joint counterexamples; the worst:",
                    j.counterexamples
                )?;
                for c in j.worst.iter().take(3) {
                    self.write_counterexample(f, c)?;
                }
            }
        }
        let stop = match self.stopped {
            None => String::new(),
            Some(Stop::CellLimit) => " (stopped at the cell budget)".to_string(),
            Some(Stop::TimeLimit) => " (stopped at the time limit)".to_string(),
        };
        writeln!(
            f,
            "{} cells evaluated, {} leaves, deepest {}, in {:.2} s ({:.0} cells/s){stop}",
            self.cells_evaluated,
            self.leaves.len(),
            self.deepest,
            self.elapsed.as_secs_f64(),
            self.cells_per_second()
        )?;
        let result = match self.exit_code() {
            0 => "ok: every band proven",
            1 => "FAILED: counterexamples found",
            _ => "UNDECIDED: cells remain undecided, no counterexample",
        };
        write!(f, "verify result: {result}")
    }
}
