//! Pictures of a 2-D slice of a result (feature `plot`): [`Report::plot_slice`].
//!
//! The leaf cells are boxes in all $n$ state dimensions. A picture shows the **slice** through the region at
//! fixed values of the other coordinates (default: the region's centre): the cells that contain those values,
//! drawn as rectangles in the two chosen coordinates. A slice rather than a projection, because a projection
//! would stack cells of different classes on top of each other, while the slice shows exactly the classes
//! of the states it contains. Cells outside every band are left blank. The level set $h = 0$ of every barrier is
//! drawn at the centre of $\Theta$ (the nominal parameter), found by marching squares on a grid of the slice.
//! Text uses the bundled DejaVu Sans, so the pictures render without system fonts.

use std::path::Path;
use std::sync::OnceLock;

use plotters::backend::{BitMapBackend, DrawingBackend, SVGBackend};
use plotters::chart::ChartBuilder;
use plotters::coord::Shift;
use plotters::drawing::{DrawingArea, IntoDrawingArea};
use plotters::element::{PathElement, Rectangle, Text};
use plotters::style::{Color as _, FontStyle, IntoFont, RGBColor, BLACK, WHITE};
use rcbf_interval::Interval;
use rcbf_runtime::Model;

use crate::cell::Status;
use crate::report::Report;

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

const PROVEN: RGBColor = RGBColor(102, 187, 106);
const REFUTED: RGBColor = RGBColor(229, 57, 53);
const UNDECIDED: RGBColor = RGBColor(255, 193, 7);

/// Why a picture could not be drawn.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// A coordinate index beyond the number of states, or the same coordinate twice.
    #[error("coordinates ({0}, {1}) of a slice: two different state indices below {2} are needed")]
    Coordinates(usize, usize, usize),
    /// `at` has the wrong length.
    #[error("`at` has {found} values, the model has {expected} states")]
    At {
        /// The number of states.
        expected: usize,
        /// The length given.
        found: usize,
    },
    /// The file name does not end in `.png` or `.svg`.
    #[error("{0}: the picture's file name must end in .png or .svg")]
    Format(String),
    /// A barrier index beyond the model's.
    #[error("barrier {0} of a slice: the model has {1} barriers")]
    Barrier(usize, usize),
    /// A window that is empty or not finite.
    #[error("the window of a slice must be finite with lo < hi in both coordinates")]
    Window,
    /// The bundled font could not be read.
    #[error("the bundled font DejaVuSans.ttf could not be parsed")]
    Font,
    /// Drawing or writing failed.
    #[error("{path}: {reason}")]
    Draw {
        /// The file.
        path: String,
        /// What failed.
        reason: String,
    },
}

/// Options of [`Report::plot_slice`].
#[derive(Clone, Debug, PartialEq)]
pub struct SliceOptions {
    /// The values of the coordinates not drawn (length $n$; the drawn ones are ignored). Default: the region's
    /// centre.
    pub at: Option<Vec<f64>>,
    /// Colour the cells by one barrier's class instead of the overall class (refuted if any barrier or the
    /// joint property is refuted, else undecided if any is, else proven).
    pub barrier: Option<usize>,
    /// Picture size in pixels.
    pub size: (u32, u32),
    /// Grid points per axis for the level sets $h = 0$.
    pub grid: usize,
    /// Title (default: the model's name and the slice).
    pub title: Option<String>,
    /// The part of the slice drawn, `((x_lo, x_hi), (y_lo, y_hi))` in the two coordinates (default: the
    /// region's); a window smaller than the region zooms in (the level sets are computed on the window).
    pub window: Option<((f64, f64), (f64, f64))>,
}

impl Default for SliceOptions {
    fn default() -> Self {
        SliceOptions {
            at: None,
            barrier: None,
            size: (900, 600),
            grid: 200,
            title: None,
            window: None,
        }
    }
}

fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
    });
    ok.then_some(()).ok_or(PlotError::Font)
}

/// What a slice shows, computed before drawing.
struct Slice {
    title: String,
    x_name: String,
    y_name: String,
    x: (f64, f64),
    y: (f64, f64),
    /// Rectangles by class, drawn proven, undecided, refuted (the last on top).
    cells: Vec<((f64, f64, f64, f64), Status)>,
    /// Segments of the level sets.
    level: Vec<((f64, f64), (f64, f64))>,
    note: String,
}

impl Report {
    /// Draws the slice of the result in the state coordinates `dims` (horizontal, vertical) to `path`, PNG or
    /// SVG by its extension. `model` is the verified model (it evaluates $h$ for the level sets). See the
    /// module documentation of the feature for what is drawn.
    pub fn plot_slice<M: Model + ?Sized>(
        &self,
        model: &M,
        path: impl AsRef<Path>,
        dims: (usize, usize),
        options: &SliceOptions,
    ) -> Result<(), PlotError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let n = self.states.len();
        let (a, b) = dims;
        if a >= n || b >= n || a == b {
            return Err(PlotError::Coordinates(a, b, n));
        }
        if let Some(i) = options.barrier.filter(|&i| i >= self.barriers.len()) {
            return Err(PlotError::Barrier(i, self.barriers.len()));
        }
        let at = match &options.at {
            Some(v) if v.len() != n => {
                return Err(PlotError::At {
                    expected: n,
                    found: v.len(),
                })
            }
            Some(v) => v.clone(),
            None => self.region.iter().map(|iv| iv.mid()).collect(),
        };
        if let Some(((x0, x1), (y0, y1))) = options.window {
            if !(x0 < x1 && y0 < y1 && [x0, x1, y0, y1].iter().all(|v| v.is_finite())) {
                return Err(PlotError::Window);
            }
        }
        let slice = self.slice(model, dims, &at, options);
        register_font()?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let draw_err = |reason: String| PlotError::Draw {
            path: shown.clone(),
            reason,
        };
        match ext.as_deref() {
            Some("png") => {
                let root = BitMapBackend::new(path, options.size).into_drawing_area();
                draw(root, &slice).map_err(draw_err)
            }
            Some("svg") => {
                let root = SVGBackend::new(path, options.size).into_drawing_area();
                draw(root, &slice).map_err(draw_err)
            }
            _ => Err(PlotError::Format(shown)),
        }
    }

    fn slice<M: Model + ?Sized>(
        &self,
        model: &M,
        (a, b): (usize, usize),
        at: &[f64],
        options: &SliceOptions,
    ) -> Slice {
        let n = self.states.len();
        let others: Vec<usize> = (0..n).filter(|&k| k != a && k != b).collect();
        let (xr, yr) = match options.window {
            Some(((x0, x1), (y0, y1))) => (Interval::new(x0, x1), Interval::new(y0, y1)),
            None => (self.region[a], self.region[b]),
        };
        let mut cells = Vec::new();
        for leaf in &self.leaves {
            if others.iter().any(|&k| !leaf.cell[k].contains(at[k])) {
                continue;
            }
            let class = match options.barrier {
                Some(i) => Some(leaf.status[i]).filter(|s| *s != Status::Excluded),
                None => leaf.overall(),
            };
            if let Some(s) = class {
                // Clipped to the window (plotters would draw a rectangle past the plotting area).
                let (x, y) = (leaf.cell[a], leaf.cell[b]);
                let (x0, x1) = (x.lo.max(xr.lo), x.hi.min(xr.hi));
                let (y0, y1) = (y.lo.max(yr.lo), y.hi.min(yr.hi));
                if x0 < x1 && y0 < y1 {
                    cells.push(((x0, x1, y0, y1), s));
                }
            }
        }
        let rank = |s: Status| match s {
            Status::Refuted => 2,
            Status::Undecided => 1,
            _ => 0,
        };
        cells.sort_by_key(|(_, s)| rank(*s));
        let theta: Vec<f64> = self.theta.iter().map(|iv| iv.mid()).collect();
        let g = options.grid.max(2);
        let mut level = Vec::new();
        let mut x = at.to_vec();
        for i in 0..self.barriers.len() {
            let mut vals = vec![0.0; (g + 1) * (g + 1)];
            let coord = |iv: rcbf_interval::Interval, k: usize| {
                iv.lo + (iv.hi - iv.lo) * k as f64 / g as f64
            };
            for r in 0..=g {
                for c in 0..=g {
                    x[a] = coord(xr, c);
                    x[b] = coord(yr, r);
                    vals[r * (g + 1) + c] = model.barrier(i, &x, &theta);
                }
            }
            level.extend(marching_squares(&vals, g, |c, r| {
                (coord(xr, c), coord(yr, r))
            }));
        }
        let note = others
            .iter()
            .map(|&k| format!("{} = {:.4}", self.states[k], at[k]))
            .collect::<Vec<_>>()
            .join(", ");
        Slice {
            title: options.title.clone().unwrap_or_else(|| {
                let what = match options.barrier {
                    Some(i) => format!("barrier {}", self.barriers[i].name),
                    None => "all barriers".to_string(),
                };
                format!("{}: {what}", self.model)
            }),
            x_name: self.states[a].clone(),
            y_name: self.states[b].clone(),
            x: (xr.lo, xr.hi),
            y: (yr.lo, yr.hi),
            cells,
            level,
            note,
        }
    }
}

/// The segments of the zero level set of a grid of values (`(g + 1)²`, row-major, rows along the vertical),
/// with `at(c, r)` the position of a grid point. Cells whose corners are not all finite are skipped.
fn marching_squares(
    v: &[f64],
    g: usize,
    at: impl Fn(usize, usize) -> (f64, f64),
) -> Vec<((f64, f64), (f64, f64))> {
    let w = g + 1;
    let mut out = Vec::new();
    let cross = |p: (usize, usize), q: (usize, usize)| {
        let (vp, vq) = (v[p.1 * w + p.0], v[q.1 * w + q.0]);
        let t = if vp == vq { 0.5 } else { vp / (vp - vq) };
        let (a, b) = (at(p.0, p.1), at(q.0, q.1));
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    };
    for r in 0..g {
        for c in 0..g {
            // Corners counter-clockwise from the lower left.
            let corners = [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)];
            let vals: Vec<f64> = corners.iter().map(|&(x, y)| v[y * w + x]).collect();
            if vals.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let edges: Vec<(f64, f64)> = (0..4)
                .filter(|&e| (vals[e] >= 0.0) != (vals[(e + 1) % 4] >= 0.0))
                .map(|e| cross(corners[e], corners[(e + 1) % 4]))
                .collect();
            match edges.len() {
                2 => out.push((edges[0], edges[1])),
                // A saddle: pair the crossings in order (either pairing is a valid polyline of the level set at
                // this resolution).
                4 => {
                    out.push((edges[0], edges[1]));
                    out.push((edges[2], edges[3]));
                }
                _ => {}
            }
        }
    }
    out
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, s: &Slice) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| x.to_string();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let (w, _) = root.dim_in_pixel();
    let legend_w = 190.min(w / 3);
    let (chart_area, legend) = root.split_horizontally(w - legend_w);
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(&s.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(s.x.0..s.x.1, s.y.0..s.y.1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&s.x_name)
        .y_desc(&s.y_name)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .draw()
        .map_err(|x| e(&x))?;
    let colour = |st: Status| match st {
        Status::Proven => PROVEN,
        Status::Refuted => REFUTED,
        _ => UNDECIDED,
    };
    chart
        .draw_series(s.cells.iter().map(|&((x0, x1, y0, y1), st)| {
            Rectangle::new([(x0, y0), (x1, y1)], colour(st).filled())
        }))
        .map_err(|x| e(&x))?;
    chart
        .draw_series(
            s.level
                .iter()
                .map(|&(p, q)| PathElement::new(vec![p, q], BLACK.stroke_width(2))),
        )
        .map_err(|x| e(&x))?;
    // The legend, outside the data.
    let font = ("sans-serif", 15).into_font();
    let small = ("sans-serif", 12).into_font();
    let mut y = 60;
    for (c, label) in [
        (PROVEN, "proven"),
        (REFUTED, "refuted"),
        (UNDECIDED, "undecided"),
    ] {
        legend
            .draw(&Rectangle::new([(10, y), (34, y + 16)], c.filled()))
            .map_err(|x| e(&x))?;
        legend
            .draw(&Text::new(label, (42, y), font.clone()))
            .map_err(|x| e(&x))?;
        y += 26;
    }
    legend
        .draw(&PathElement::new(
            vec![(10, y + 8), (34, y + 8)],
            BLACK.stroke_width(2),
        ))
        .map_err(|x| e(&x))?;
    legend
        .draw(&Text::new("h = 0", (42, y), font.clone()))
        .map_err(|x| e(&x))?;
    y += 20;
    legend
        .draw(&Text::new("(θ at the centre of Θ)", (10, y), small.clone()))
        .map_err(|x| e(&x))?;
    y += 26;
    legend
        .draw(&Text::new(
            "blank: outside every band",
            (10, y),
            small.clone(),
        ))
        .map_err(|x| e(&x))?;
    if !s.note.is_empty() {
        y += 26;
        legend
            .draw(&Text::new("slice at", (10, y), small.clone()))
            .map_err(|x| e(&x))?;
        for part in s.note.split(", ") {
            y += 16;
            legend
                .draw(&Text::new(part.to_string(), (10, y), small.clone()))
                .map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
