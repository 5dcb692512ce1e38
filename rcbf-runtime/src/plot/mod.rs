//! Pictures of closed-loop runs (feature `plot`): [`Trajectory::plot`] draws the states, the inputs, every
//! barrier $h_i(x, \theta^*)$ and $\theta^*$ against $t$, as PNG and SVG, and the line charts underneath
//! ([`Chart`], [`stacked`]) are public for figures of one's own (the paper's figures are drawn with them).
//!
//! Text uses the bundled DejaVu Sans (no system fonts needed), legends sit in a column right of the data, and
//! the model's names are shown with Greek letters and subscripts where they spell them ([`pretty_name`]:
//! `phi1` is drawn as φ₁, `theta` as θ).

mod draw;

use std::path::Path;

use crate::sim::Trajectory;

/// Why a picture could not be drawn.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The bundled font could not be read.
    #[error("the bundled font DejaVuSans.ttf could not be parsed")]
    Font,
    /// No chart to draw, or more than [`MAX_PANELS`].
    #[error("{path}: {count} charts in one figure (1 to {MAX_PANELS} fit)")]
    Panels {
        /// The file stem.
        path: String,
        /// How many were given.
        count: usize,
    },
    /// Data or an explicit range that cannot be drawn (a range that is not finite or too narrow).
    #[error("{path}: {reason}")]
    Data {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// Drawing or writing failed.
    #[error("{path}: {reason}")]
    Draw {
        /// The file.
        path: String,
        /// What failed.
        reason: String,
    },
}

/// The most charts [`stacked`] puts into one figure.
pub const MAX_PANELS: usize = 16;

/// Width of a figure (px).
pub const WIDTH: u32 = 1000;

/// One line of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Its legend entry (none when empty).
    pub label: String,
    /// The points `(x, y)`; a non-finite point leaves a gap.
    pub points: Vec<(f64, f64)>,
    /// Its colour.
    pub color: Color,
    /// Drawn dashed.
    pub dashed: bool,
}

/// Palette entries: `C0`–`C6` are the Okabe–Ito colours, distinguishable with the common colour-vision
/// deficiencies (`C6`, yellow, is pale on white: use it last).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Color {
    /// Blue #0072B2.
    C0,
    /// Vermillion #D55E00.
    C1,
    /// Bluish green #009E73.
    C2,
    /// Orange #E69F00.
    C3,
    /// Sky blue #56B4E9.
    C4,
    /// Reddish purple #CC79A7.
    C5,
    /// Yellow #F0E442.
    C6,
    /// Black.
    Black,
    /// Grey #999999.
    Grey,
}

impl Color {
    /// The palette in order, for the `i`-th line of a chart (black and grey last).
    pub const CYCLE: [Color; 9] = [
        Color::C0,
        Color::C1,
        Color::C2,
        Color::C3,
        Color::C5,
        Color::C4,
        Color::Black,
        Color::C6,
        Color::Grey,
    ];

    /// The `i`-th colour of [`Color::CYCLE`], cycling.
    pub fn nth(i: usize) -> Color {
        Color::CYCLE[i % Color::CYCLE.len()]
    }

    fn rgb(self) -> plotters::style::RGBColor {
        use plotters::style::RGBColor;
        match self {
            Color::C0 => RGBColor(0x00, 0x72, 0xB2),
            Color::C1 => RGBColor(0xD5, 0x5E, 0x00),
            Color::C2 => RGBColor(0x00, 0x9E, 0x73),
            Color::C3 => RGBColor(0xE6, 0x9F, 0x00),
            Color::C4 => RGBColor(0x56, 0xB4, 0xE9),
            Color::C5 => RGBColor(0xCC, 0x79, 0xA7),
            Color::C6 => RGBColor(0xF0, 0xE4, 0x42),
            Color::Black => RGBColor(0x00, 0x00, 0x00),
            Color::Grey => RGBColor(0x99, 0x99, 0x99),
        }
    }
}

/// A horizontal reference line (e.g. $h = 0$, $\varphi_{\max}$), labelled at its left end.
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Its height.
    pub y: f64,
    /// Its label (none when empty).
    pub label: String,
}

/// One panel: a title, axis labels, lines and reference lines.
#[derive(Debug, Clone, Copy)]
pub struct Chart<'a> {
    /// Caption above the panel (none when empty).
    pub title: &'a str,
    /// The x axis' description (only the last panel of a stacked figure shows it).
    pub x_label: &'a str,
    /// The y axis' description.
    pub y_label: &'a str,
    /// The lines.
    pub series: &'a [Series],
    /// The reference lines (drawn when inside the y range).
    pub hlines: &'a [HLine],
    /// The y range; `None` fits the data with a 5 % margin, always including the reference lines.
    pub y_range: Option<(f64, f64)>,
}

/// Writes one chart to `<stem>.png` and `<stem>.svg` ([`WIDTH`] × 560 px).
pub fn line_chart(stem: &Path, chart: &Chart<'_>) -> Result<(), PlotError> {
    draw::write_figure(stem, std::slice::from_ref(chart), (WIDTH, 560), false)
}

/// Several charts stacked vertically in one figure, sharing one x range (that of all their data) so that they
/// line up: writes `<stem>.png` and `<stem>.svg` ([`WIDTH`] × `panel_height`·n px; 360 is the paper's).
pub fn stacked(stem: &Path, charts: &[Chart<'_>], panel_height: u32) -> Result<(), PlotError> {
    if charts.is_empty() || charts.len() > MAX_PANELS {
        return Err(PlotError::Panels {
            path: stem.display().to_string(),
            count: charts.len(),
        });
    }
    // At most MAX_PANELS charts, so the product fits in a u32 for any sane panel height.
    let height = panel_height
        .clamp(120, 2000)
        .saturating_mul(charts.len() as u32);
    draw::write_figure(stem, charts, (WIDTH, height), true)
}

/// A model's name as drawn: a Greek letter's name (`theta`, `phi`, `Omega`, …) becomes the letter, trailing
/// digits become subscripts, and a name with `_` keeps the part after it as a subscript where Unicode has the
/// letters (`tau_e` is τₑ; otherwise the underscore stays). Other names are unchanged.
///
/// ```
/// use rcbf_runtime::plot::pretty_name;
/// assert_eq!(pretty_name("phi1"), "φ₁");
/// assert_eq!(pretty_name("theta"), "θ");
/// assert_eq!(pretty_name("tau_e"), "τₑ");
/// assert_eq!(pretty_name("vl"), "vl");
/// assert_eq!(pretty_name("bh12"), "bh₁₂");
/// ```
pub fn pretty_name(name: &str) -> String {
    let (stem, sub) = match name.split_once('_') {
        Some((a, b)) if !a.is_empty() && !b.is_empty() => (a, Some(b)),
        _ => (name, None),
    };
    // Trailing digits of the stem (when there is no explicit subscript).
    let (base, digits) = match sub {
        Some(_) => (stem, ""),
        None => {
            let cut = stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
            if cut == 0 {
                (stem, "")
            } else {
                stem.split_at(cut)
            }
        }
    };
    let mut out = greek(base).map_or_else(|| base.to_string(), |g| g.to_string());
    let subscript = sub.unwrap_or(digits);
    match subscript
        .chars()
        .map(subscript_char)
        .collect::<Option<String>>()
    {
        Some(s) => out.push_str(&s),
        None => {
            out.push('_');
            out.push_str(subscript);
        }
    }
    out
}

fn greek(name: &str) -> Option<char> {
    const LETTERS: [(&str, char, char); 24] = [
        ("alpha", 'α', 'Α'),
        ("beta", 'β', 'Β'),
        ("gamma", 'γ', 'Γ'),
        ("delta", 'δ', 'Δ'),
        ("epsilon", 'ε', 'Ε'),
        ("zeta", 'ζ', 'Ζ'),
        ("eta", 'η', 'Η'),
        ("theta", 'θ', 'Θ'),
        ("iota", 'ι', 'Ι'),
        ("kappa", 'κ', 'Κ'),
        ("lambda", 'λ', 'Λ'),
        ("mu", 'μ', 'Μ'),
        ("nu", 'ν', 'Ν'),
        ("xi", 'ξ', 'Ξ'),
        ("omicron", 'ο', 'Ο'),
        ("pi", 'π', 'Π'),
        ("rho", 'ρ', 'Ρ'),
        ("sigma", 'σ', 'Σ'),
        ("tau", 'τ', 'Τ'),
        ("upsilon", 'υ', 'Υ'),
        ("phi", 'φ', 'Φ'),
        ("chi", 'χ', 'Χ'),
        ("psi", 'ψ', 'Ψ'),
        ("omega", 'ω', 'Ω'),
    ];
    let lower = name.to_ascii_lowercase();
    let capital = name.starts_with(|c: char| c.is_ascii_uppercase());
    LETTERS
        .iter()
        .find(|(n, _, _)| *n == lower)
        .map(|&(_, small, big)| if capital { big } else { small })
}

fn subscript_char(c: char) -> Option<char> {
    Some(match c {
        '0'..='9' => char::from_u32(0x2080 + (c as u32 - '0' as u32))?,
        'a' => 'ₐ',
        'e' => 'ₑ',
        'h' => 'ₕ',
        'i' => 'ᵢ',
        'j' => 'ⱼ',
        'k' => 'ₖ',
        'l' => 'ₗ',
        'm' => 'ₘ',
        'n' => 'ₙ',
        'o' => 'ₒ',
        'p' => 'ₚ',
        'r' => 'ᵣ',
        's' => 'ₛ',
        't' => 'ₜ',
        'u' => 'ᵤ',
        'v' => 'ᵥ',
        'x' => 'ₓ',
        _ => return None,
    })
}

/// Options of [`Trajectory::plot_with`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// Caption of the first panel (none when empty).
    pub title: String,
    /// Height of each panel (px).
    pub panel_height: u32,
    /// One panel per state instead of one for all states (states of different units or scales).
    pub panel_per_state: bool,
}

impl Default for PlotOptions {
    fn default() -> Self {
        PlotOptions {
            title: String::new(),
            panel_height: 300,
            panel_per_state: false,
        }
    }
}

/// One series per index of `value(record)`, named by `names` through `label`.
fn series_of(
    traj: &Trajectory,
    names: &[String],
    label: impl Fn(&str) -> String,
    value: impl Fn(&crate::sim::Record, usize) -> f64,
) -> Vec<Series> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| Series {
            label: label(n),
            points: traj.records.iter().map(|r| (r.t, value(r, i))).collect(),
            color: Color::nth(i),
            dashed: false,
        })
        .collect()
}

impl Trajectory {
    /// Draws the run into `<stem>.png` and `<stem>.svg` with the default [`PlotOptions`]: panels of the states,
    /// the inputs, the barriers $h_i(x, \theta^*)$ (with the line $h = 0$) and $\theta^*$ (when the model has
    /// parameters) against $t$, each line named by the model.
    pub fn plot(&self, stem: impl AsRef<Path>) -> Result<(), PlotError> {
        self.plot_with(stem, &PlotOptions::default())
    }

    /// [`Trajectory::plot`] with options.
    pub fn plot_with(
        &self,
        stem: impl AsRef<Path>,
        options: &PlotOptions,
    ) -> Result<(), PlotError> {
        let plain = |n: &str| pretty_name(n);
        let states = series_of(self, &self.state_names, plain, |r, i| r.x[i]);
        let inputs = series_of(self, &self.input_names, plain, |r, i| r.u[i]);
        let barriers = series_of(
            self,
            &self.barrier_names,
            |n| format!("h {}", pretty_name(n)),
            |r, i| r.h[i],
        );
        let params = series_of(
            self,
            &self.param_names,
            |n| format!("{}*", pretty_name(n)),
            |r, i| r.theta[i],
        );
        let zero = [HLine {
            y: 0.0,
            label: "h = 0".to_string(),
        }];
        let state_titles: Vec<String> = self
            .state_names
            .iter()
            .map(|n| format!("state {}", pretty_name(n)))
            .collect();
        let mut charts: Vec<Chart<'_>> = Vec::new();
        let chart = |title: &'static str, y_label: &'static str, series| Chart {
            title,
            x_label: "t [s]",
            y_label,
            series,
            hlines: &[],
            y_range: None,
        };
        if options.panel_per_state {
            for (i, s) in states.iter().enumerate() {
                charts.push(Chart {
                    title: &state_titles[i],
                    series: std::slice::from_ref(s),
                    ..chart("", "x", &[])
                });
            }
        } else {
            charts.push(chart("states x(t)", "x", &states));
        }
        charts.push(chart("inputs u(t)", "u", &inputs));
        charts.push(Chart {
            hlines: &zero,
            ..chart("barriers h(x, θ*)", "h", &barriers)
        });
        if !params.is_empty() {
            charts.push(chart("true parameters θ*(t)", "θ*", &params));
        }
        charts.truncate(MAX_PANELS);
        if !options.title.is_empty() {
            charts[0].title = &options.title;
        }
        stacked(stem.as_ref(), &charts, options.panel_height)
    }
}
