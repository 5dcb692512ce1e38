//! The drawing: ranges, clipping, ticks and the panels, shared by [`super::stacked`] and
//! [`crate::Trajectory::plot`].
//!
//! No system fonts are used: DejaVu Sans is bundled (`assets/fonts/`, licence beside it) and registered with
//! plotters' `ab_glyph` support as its "sans-serif", so the pictures render on a machine that has only the Rust
//! toolchain, with the Greek letters and subscripts of the labels. The SVG files contain the text as `<text>`
//! elements, drawn by the viewer's own sans-serif font.
//!
//! Nothing here panics on bad data: non-finite points are left out (the line has a gap there), empty or
//! all-NaN data give an empty chart with a default range, a panic inside plotters is caught, and every failure
//! (an unwritable path, an invalid `y_range`) comes back as a [`PlotError`] naming the file.

use std::error::Error;
use std::ffi::OsString;
use std::ops::Range;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::backend::{BitMapBackend, DrawingBackend, SVGBackend};
use plotters::chart::ChartBuilder;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::drawing::{DrawingArea, IntoDrawingArea};
use plotters::element::{Circle, EmptyElement, PathElement, Text};
use plotters::series::{DashedLineSeries, LineSeries};
use plotters::style::{
    Color as _, FontStyle, IntoFont, RGBColor, ShapeStyle, TextStyle, BLACK, WHITE,
};

use super::{Chart, PlotError};

const Y_TICKS: usize = 8;
const TICK_FONT: (&str, u32) = ("sans-serif", 14);
/// Used when there is no finite data at all.
const DEFAULT_RANGE: (f64, f64) = (0.0, 1.0);
/// A fitted range narrower than this, relative to its magnitude, is widened (an explicit one is refused): closer to
/// the f64 resolution of its end points, plotters puts several ticks on the same value and the labels repeat.
const MIN_RELATIVE_SPAN: f64 = 1e-9;

static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Registers the bundled font as plotters' "sans-serif" (the family its captions, labels and legends use).
fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

/// A chart with its ranges fixed and its lines cut into the drawable pieces.
struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    x: (f64, f64),
    y: (f64, f64),
    lines: Vec<Line>,
    hlines: Vec<(f64, String)>,
}

struct Line {
    label: String,
    color: RGBColor,
    dashed: bool,
    /// Pieces of the polyline inside the plotting rectangle (cut at non-finite points and where it leaves it).
    runs: Vec<Vec<(f64, f64)>>,
}

/// Draws the charts stacked in one figure of `size` pixels into `<stem>.png` and `<stem>.svg`.
pub(super) fn write_figure(
    stem: &Path,
    charts: &[Chart<'_>],
    size: (u32, u32),
    shared_x: bool,
) -> Result<(), PlotError> {
    let png = with_suffix(stem, ".png");
    let svg = with_suffix(stem, ".svg");
    register_font()?;
    let panels = prepare(charts, shared_x).map_err(|reason| PlotError::Data {
        path: png.display().to_string(),
        reason,
    })?;

    guarded(&png, || {
        render(BitMapBackend::new(&png, size).into_drawing_area(), &panels)
    })?;
    let mut text = String::new();
    guarded(&svg, || {
        render(
            SVGBackend::with_string(&mut text, size).into_drawing_area(),
            &panels,
        )
    })?;
    std::fs::write(&svg, text).map_err(|e| PlotError::Draw {
        path: svg.display().to_string(),
        reason: e.to_string(),
    })?;
    Ok(())
}

/// `<stem>.png` even when the stem has a dot in it (`fig1.v2` gives `fig1.v2.png`, not `fig1.png`).
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut name = OsString::from(stem.as_os_str());
    name.push(suffix);
    PathBuf::from(name)
}

/// Runs a drawing step, turning its error, or a panic inside plotters, into an error naming `path`.
fn guarded<E: std::fmt::Display>(
    path: &Path,
    f: impl FnOnce() -> Result<(), E>,
) -> Result<(), PlotError> {
    let reason = match panic::catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return Ok(()),
        Ok(Err(e)) => e.to_string(),
        Err(_) => "plotters panicked while drawing".to_string(),
    };
    Err(PlotError::Draw {
        path: path.display().to_string(),
        reason,
    })
}

fn prepare(charts: &[Chart<'_>], shared_x: bool) -> Result<Vec<Panel>, String> {
    let finite_points = |c: &Chart<'_>| -> Vec<(f64, f64)> {
        c.series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    };
    let shared = fit(
        charts
            .iter()
            .flat_map(|c| finite_points(c).into_iter().map(|p| p.0)),
        0.0,
    )
    .map_err(|e| format!("x data: {e}"))?;
    let last = charts.len().saturating_sub(1);
    charts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let points = finite_points(c);
            let x = if shared_x {
                shared
            } else {
                fit(points.iter().map(|p| p.0), 0.0).map_err(|e| format!("x data: {e}"))?
            };
            let hline_ys = c.hlines.iter().map(|h| h.y).filter(|y| y.is_finite());
            let y = match c.y_range {
                None => fit(points.iter().map(|p| p.1).chain(hline_ys), 0.05)
                    .map_err(|e| format!("y data of chart {:?}: {e}", c.title))?,
                Some(r) => {
                    check_range(r).map_err(|e| format!("y_range of chart {:?}: {e}", c.title))?
                }
            };
            let lines = c
                .series
                .iter()
                .map(|s| Line {
                    label: s.label.clone(),
                    color: s.color.rgb(),
                    dashed: s.dashed,
                    runs: clip_polyline(&s.points, x, y),
                })
                .collect();
            let hlines = c
                .hlines
                .iter()
                .filter(|h| h.y.is_finite() && y.0 <= h.y && h.y <= y.1)
                .map(|h| (h.y, h.label.clone()))
                .collect();
            Ok(Panel {
                title: c.title.to_string(),
                // In a stacked figure the panels share the x axis: only the last one names it.
                x_label: if shared_x && i != last {
                    String::new()
                } else {
                    c.x_label.to_string()
                },
                y_label: c.y_label.to_string(),
                x,
                y,
                lines,
                hlines,
            })
        })
        .collect()
}

/// The range of the finite `values`, widened by `margin` times its width on each side; `DEFAULT_RANGE` when there
/// are none. Constant (or nearly constant) values get a range around them.
fn fit(values: impl Iterator<Item = f64>, margin: f64) -> Result<(f64, f64), String> {
    let mut bounds: Option<(f64, f64)> = None;
    for v in values.filter(|v| v.is_finite()) {
        bounds = Some(match bounds {
            None => (v, v),
            Some((lo, hi)) => (lo.min(v), hi.max(v)),
        });
    }
    let Some((lo, hi)) = bounds else {
        return Ok(DEFAULT_RANGE);
    };
    let span = hi - lo;
    if !span.is_finite() {
        return Err(format!(
            "the data range [{lo:e}, {hi:e}] is too wide to plot"
        ));
    }
    let (lo, hi) = (lo - margin * span, hi + margin * span);
    widen(lo, hi).ok_or_else(|| format!("the data range [{lo:e}, {hi:e}] is too wide to plot"))
}

/// An explicit range: finite, increasing and not too narrow for its magnitude.
fn check_range((lo, hi): (f64, f64)) -> Result<(f64, f64), String> {
    if !(lo.is_finite() && hi.is_finite() && lo < hi && (hi - lo).is_finite()) {
        return Err(format!("({lo}, {hi}) is not a finite increasing range"));
    }
    if hi - lo < MIN_RELATIVE_SPAN * lo.abs().max(hi.abs()) {
        return Err(format!("({lo}, {hi}) is too narrow for its magnitude"));
    }
    Ok((lo, hi))
}

/// Gives a constant range (`lo == hi`) 10 % of its magnitude on each side (1 around 0) and makes any range at
/// least `MIN_RELATIVE_SPAN` of its magnitude wide; `None` if that overflows.
fn widen(lo: f64, hi: f64) -> Option<(f64, f64)> {
    let magnitude = lo.abs().max(hi.abs());
    let mid = lo / 2.0 + hi / 2.0;
    let range = if hi - lo <= 0.0 {
        let pad = if magnitude == 0.0 {
            1.0
        } else {
            (0.1 * magnitude).max(f64::MIN_POSITIVE)
        };
        (mid - pad, mid + pad)
    } else if hi - lo < MIN_RELATIVE_SPAN * magnitude {
        let pad = MIN_RELATIVE_SPAN * magnitude / 2.0;
        (mid - pad, mid + pad)
    } else {
        (lo, hi)
    };
    (range.0.is_finite() && range.1.is_finite() && (range.1 - range.0).is_finite()).then_some(range)
}

/// Cuts a polyline into the pieces that lie inside the rectangle `x` by `y`: at non-finite points (a gap) and
/// where it leaves the rectangle (clipped, so that nothing is drawn over the axes and every coordinate handed to
/// plotters is small). An isolated finite point inside the rectangle is a run of one point.
fn clip_polyline(points: &[(f64, f64)], x: (f64, f64), y: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let inside = |p: &(f64, f64)| x.0 <= p.0 && p.0 <= x.1 && y.0 <= p.1 && p.1 <= y.1;
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    // Whether `current` ends at the current point itself, so that the next segment continues it.
    let mut open = false;
    let flush = |current: &mut Vec<(f64, f64)>, runs: &mut Vec<Vec<(f64, f64)>>| {
        if current.len() > 1 {
            runs.push(std::mem::take(current));
        }
        current.clear();
    };
    for (i, p) in points.iter().enumerate() {
        let prev_finite = i > 0 && finite(&points[i - 1]);
        let next = points.get(i + 1).filter(|q| finite(q));
        if !finite(p) {
            continue;
        }
        if !prev_finite && next.is_none() && inside(p) {
            // An isolated point: no segment touches it.
            runs.push(vec![*p]);
        }
        match next.and_then(|q| clip_segment(*p, *q, x, y)) {
            Some((a, b, starts_at_p, ends_at_q)) => {
                if !(open && starts_at_p) {
                    flush(&mut current, &mut runs);
                    current.push(a);
                }
                current.push(b);
                open = ends_at_q;
            }
            None => {
                flush(&mut current, &mut runs);
                open = false;
            }
        }
    }
    flush(&mut current, &mut runs);
    runs
}

/// Liang-Barsky clipping of the segment `p`-`q` to the rectangle; returns the clipped end points and whether they
/// are `p` and `q` themselves. Computed on halved coordinates so that differences of finite values cannot overflow.
#[allow(clippy::type_complexity)]
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    x: (f64, f64),
    y: (f64, f64),
) -> Option<((f64, f64), (f64, f64), bool, bool)> {
    let (px, py) = (p.0 / 2.0, p.1 / 2.0);
    let (dx, dy) = (q.0 / 2.0 - px, q.1 / 2.0 - py);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (d, lo, hi, s) in [
        (dx, x.0 / 2.0, x.1 / 2.0, px),
        (dy, y.0 / 2.0, y.1 / 2.0, py),
    ] {
        if d == 0.0 {
            if s < lo || s > hi {
                return None;
            }
            continue;
        }
        let (ta, tb) = ((lo - s) / d, (hi - s) / d);
        let (enter, leave) = if d > 0.0 { (ta, tb) } else { (tb, ta) };
        t0 = t0.max(enter);
        t1 = t1.min(leave);
        if t0 > t1 {
            return None;
        }
    }
    let at = |t: f64| (2.0 * (px + t * dx), 2.0 * (py + t * dy));
    let starts_at_p = t0 <= 0.0;
    let ends_at_q = t1 >= 1.0;
    let a = if starts_at_p { p } else { at(t0) };
    let b = if ends_at_q { q } else { at(t1) };
    Some((a, b, starts_at_p, ends_at_q))
}

/// A tick label for `v` on an axis spanning `span`: fixed-point with as many decimals as the tick spacing needs
/// for moderate magnitudes, scientific otherwise. (plotters' own float printer can overflow an integer.)
fn tick_label(v: f64, span: f64) -> String {
    let magnitude = v.abs();
    if !v.is_finite() || magnitude <= span * 1e-9 {
        return if v.is_finite() {
            "0".to_string()
        } else {
            format!("{v}")
        };
    }
    let step = span / 10.0;
    let text = if (1e-3..1e6).contains(&magnitude) {
        let decimals = (-step.log10().floor()).clamp(0.0, 15.0) as usize;
        format!("{v:.decimals$}")
    } else {
        let decimals = (magnitude.log10().floor() - step.log10().floor()).clamp(0.0, 15.0) as usize;
        format!("{v:.decimals$e}")
    };
    trim_zeros(&text)
}

/// "1.2500" -> "1.25", "3.000" -> "3", "1.500e3" -> "1.5e3".
fn trim_zeros(text: &str) -> String {
    let (mantissa, exponent) = match text.find('e') {
        Some(i) => text.split_at(i),
        None => (text, ""),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').trim_end_matches('.')
    } else {
        mantissa
    };
    format!("{mantissa}{exponent}")
}

fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Panel],
) -> Result<(), Box<dyn Error + 'static>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    // Room for the widest y tick label of all panels (so that stacked panels line up) and the axis description.
    let font = TextStyle::from(TICK_FONT.into_font());
    let mut widest = 0;
    for panel in panels {
        let span = panel.y.1 - panel.y.0;
        for v in RangedCoordf64::from(panel.y.0..panel.y.1).key_points(Y_TICKS) {
            widest = widest.max(root.estimate_text_size(&tick_label(v, span), &font)?.0);
        }
    }
    let y_label_area = widest.clamp(20, 400) + 45;
    // The legends sit right of the plotting areas, never over the data: one column as wide as the widest label
    // of all panels (so that the panels line up), or none when no line is labelled.
    let legend_font = TextStyle::from(LEGEND_FONT.into_font());
    let mut legend = 0;
    for panel in panels {
        for label in panel
            .lines
            .iter()
            .map(|l| &l.label)
            .filter(|l| !l.is_empty())
        {
            legend = legend.max(root.estimate_text_size(label, &legend_font)?.0);
        }
    }
    let (width, _) = root.dim_in_pixel();
    let legend_width = if legend == 0 {
        0
    } else {
        (legend + LEGEND_SAMPLE + 3 * LEGEND_PAD).min(width / 2)
    };
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (chart_area, legend_area) = if legend_width == 0 {
            (area.clone(), None)
        } else {
            let (w, _) = area.dim_in_pixel();
            let (a, b) = area.split_horizontally(w - legend_width);
            (a, Some(b))
        };
        draw_panel(&chart_area, panel, y_label_area)?;
        if let Some(legend_area) = legend_area {
            draw_legend(&legend_area, panel)?;
        }
    }
    root.present()?;
    Ok(())
}

const LEGEND_FONT: (&str, u32) = ("sans-serif", 14);
/// Length of the line sample in front of a legend label (px).
const LEGEND_SAMPLE: u32 = 28;
const LEGEND_PAD: u32 = 8;
const LEGEND_ROW: i32 = 20;

/// The legend of a panel in the column right of its plotting area: a line sample (dashed where the line is) and
/// the label, one row per labelled line, starting level with the top of the plotting area.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), Box<dyn Error + 'static>>
where
    DB::ErrorType: 'static,
{
    let font = LEGEND_FONT.into_font().color(&BLACK);
    // Below the caption, where the plotting area starts (margin 12 and a 22 px caption with its gap).
    let mut y = if panel.title.is_empty() { 20 } else { 52 };
    let x0 = LEGEND_PAD as i32;
    let sample = LEGEND_SAMPLE as i32;
    for line in panel.lines.iter().filter(|l| !l.label.is_empty()) {
        let style = ShapeStyle::from(line.color).stroke_width(2);
        if line.dashed {
            let third = sample / 3;
            area.draw(&PathElement::new([(x0, y), (x0 + third, y)], style))?;
            area.draw(&PathElement::new(
                [(x0 + 2 * third, y), (x0 + sample, y)],
                style,
            ))?;
        } else {
            area.draw(&PathElement::new([(x0, y), (x0 + sample, y)], style))?;
        }
        area.draw(&Text::new(
            line.label.clone(),
            (x0 + sample + LEGEND_PAD as i32, y - 8),
            font.clone(),
        ))?;
        y += LEGEND_ROW;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    y_label_area: u32,
) -> Result<(), Box<dyn Error + 'static>>
where
    DB::ErrorType: 'static,
{
    let x_range: Range<f64> = panel.x.0..panel.x.1;
    let y_range: Range<f64> = panel.y.0..panel.y.1;
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .x_label_area_size(if panel.x_label.is_empty() { 30 } else { 50 })
        .y_label_area_size(y_label_area);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, ("sans-serif", 22));
    }
    let mut chart = builder.build_cartesian_2d(x_range, y_range)?;

    let (x_span, y_span) = (panel.x.1 - panel.x.0, panel.y.1 - panel.y.0);
    let x_fmt = move |v: &f64| tick_label(*v, x_span);
    let y_fmt = move |v: &f64| tick_label(*v, y_span);
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(10)
        .y_labels(Y_TICKS)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .axis_style(BLACK.mix(0.6))
        .label_style(TICK_FONT)
        .axis_desc_style(("sans-serif", 16));
    if !panel.x_label.is_empty() {
        mesh.x_desc(panel.x_label.as_str());
    }
    if !panel.y_label.is_empty() {
        mesh.y_desc(panel.y_label.as_str());
    }
    mesh.draw()?;

    let reference = ShapeStyle::from(BLACK.mix(0.55)).stroke_width(1);
    for (y, label) in &panel.hlines {
        chart.draw_series(DashedLineSeries::new(
            [(panel.x.0, *y), (panel.x.1, *y)],
            6,
            4,
            reference,
        ))?;
        if !label.is_empty() {
            let font = ("sans-serif", 13).into_font().color(&BLACK.mix(0.7));
            chart.draw_series(std::iter::once(
                EmptyElement::at((panel.x.0, *y)) + Text::new(label.clone(), (6, -17), font),
            ))?;
        }
    }

    for line in &panel.lines {
        let style = ShapeStyle::from(line.color).stroke_width(2);
        for run in &line.runs {
            if let [p] = run.as_slice() {
                chart.draw_series(std::iter::once(Circle::new(*p, 3, style.filled())))?;
            } else if line.dashed {
                chart.draw_series(DashedLineSeries::new(run.iter().copied(), 10, 6, style))?;
            } else {
                let to_px = |p: &(f64, f64)| chart.backend_coord(p);
                for piece in smooth_pieces(run, to_px) {
                    chart.draw_series(LineSeries::new(piece, style))?;
                }
            }
        }
    }
    Ok(())
}

/// The pieces of a solid polyline that the bitmap backend can stroke: points that fall on the pixel of the
/// previous one are dropped (a zero-length segment has no direction), and the line is cut where it turns back
/// by more than 140°. plotters strokes a wide polyline as one polygon with mitred corners, and the miter of a
/// nearly reversing corner (a chattering input) reaches far outside the data, across the panels below; each
/// piece ends at the corner instead, which looks the same at this width.
fn smooth_pieces(
    run: &[(f64, f64)],
    to_px: impl Fn(&(f64, f64)) -> (i32, i32),
) -> Vec<Vec<(f64, f64)>> {
    let mut pieces = Vec::new();
    let mut piece: Vec<(f64, f64)> = Vec::new();
    let mut px: Vec<(i32, i32)> = Vec::new();
    for p in run {
        let q = to_px(p);
        if px.last() == Some(&q) {
            continue;
        }
        if let [.., a, b] = px.as_slice() {
            let u = (f64::from(b.0 - a.0), f64::from(b.1 - a.1));
            let v = (f64::from(q.0 - b.0), f64::from(q.1 - b.1));
            let cos = (u.0 * v.0 + u.1 * v.1) / (u.0.hypot(u.1) * v.0.hypot(v.1));
            if cos < -0.766 {
                // The corner at the last point: it ends this piece and starts the next.
                let corner = piece[piece.len() - 1];
                pieces.push(std::mem::take(&mut piece));
                piece.push(corner);
                let last = px[px.len() - 1];
                px.clear();
                px.push(last);
            }
        }
        piece.push(*p);
        px.push(q);
    }
    if piece.len() > 1 {
        pieces.push(piece);
    }
    pieces
}
