//! PNG charts (plotters, bitmap back end, the bundled DejaVu Sans font): line charts with
//! linear or logarithmic axes and optional shaded bands, used by `validate`, `figures` and
//! the studies; [`draw_panels`] draws several quantities side by side, each on its own y
//! axis, over one shared x axis.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

/// A plotting failure (file or drawing back end).
#[derive(Debug, thiserror::Error)]
#[error("plotting {path}: {message}")]
pub struct PlotError {
    /// The output file.
    pub path: String,
    /// What failed.
    pub message: String,
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Draw markers at the points.
    pub markers: bool,
    /// Dashed (drawn as markers only when false and `markers` is false: a plain line).
    pub dashed: bool,
    /// A shaded band (x, low, high) in the series' colour, drawn under the lines (e.g. a
    /// confidence interval); empty: none.
    pub band: Vec<(f64, f64, f64)>,
}

/// Axis scaling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Linear.
    Linear,
    /// Base-10 logarithmic (non-positive values are dropped).
    Log,
}

/// A chart definition.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title.
    pub title: String,
    /// x label.
    pub x_label: String,
    /// y label.
    pub y_label: String,
    /// x scale.
    pub x_scale: Scale,
    /// y scale.
    pub y_scale: Scale,
    /// Fixed x range (default: the data's).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range.
    pub y_range: Option<(f64, f64)>,
    /// Equal unit lengths on both axes (for cable shapes).
    pub equal_aspect: bool,
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_err() {
            unreachable!("the bundled DejaVu Sans parses");
        }
    });
}

const PALETTE: [RGBColor; 12] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 0),
    RGBColor(255, 215, 0),
];

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 * lo.abs().max(1.0) };
    (lo - pad, hi + pad)
}

/// A compact tick label.
fn tick(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (100.0..1e5).contains(&a) {
        format!("{v:.0}")
    } else if (1e-2..100.0).contains(&a) {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.1e}")
    }
}

/// A value on an axis of this scale in the axis' drawn (linear) coordinate: log10 of it on a
/// logarithmic axis (NaN for a non-positive value).
fn to_axis(v: f64, s: Scale) -> f64 {
    match s {
        Scale::Linear => v,
        Scale::Log if v > 0.0 => v.log10(),
        Scale::Log => f64::NAN,
    }
}

/// The chart and its series in drawn coordinates (see [`to_axis`]).
fn to_linear(chart: &Chart, series: &[Series]) -> (Chart, Vec<Series>) {
    let (xs, ys) = (chart.x_scale, chart.y_scale);
    let series: Vec<Series> = series
        .iter()
        .map(|s| Series {
            points: s.points.iter().map(|p| (to_axis(p.0, xs), to_axis(p.1, ys))).collect(),
            band: s.band.iter().map(|b| (to_axis(b.0, xs), to_axis(b.1, ys), to_axis(b.2, ys))).collect(),
            ..s.clone()
        })
        .collect();
    let lin = Chart {
        x_range: chart.x_range.map(|r| (to_axis(r.0, xs), to_axis(r.1, xs))),
        y_range: chart.y_range.map(|r| (to_axis(r.0, ys), to_axis(r.1, ys))),
        ..chart.clone()
    };
    (lin, series)
}

/// Draws a chart of `series` into a PNG of `size` pixels.  Logarithmic axes are drawn as
/// linear axes of log10 values with ticks labelled by the values themselves.
pub fn draw(path: &Path, chart: &Chart, series: &[Series], size: (u32, u32)) -> Result<(), PlotError> {
    let (lin, series) = to_linear(chart, series);
    draw_linear(path, &lin, &series, size)
}

fn draw_linear(path: &Path, chart: &Chart, series: &[Series], size: (u32, u32)) -> Result<(), PlotError> {
    register_font();
    let xfmt = move |v: &f64| if chart.x_scale == Scale::Log { tick(10f64.powf(*v)) } else { tick(*v) };
    let yfmt = move |v: &f64| if chart.y_scale == Scale::Log { tick(10f64.powf(*v)) } else { tick(*v) };
    let perr = |e: String| PlotError { path: path.display().to_string(), message: e };
    let mut xr =
        chart.x_range.unwrap_or_else(|| range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0))));
    let mut yr = chart.y_range.unwrap_or_else(|| {
        range(
            series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1).chain(s.band.iter().flat_map(|b| [b.1, b.2]))),
        )
    });
    if chart.equal_aspect {
        // Widen the shorter range so one unit has the same length on both axes.
        let plot_w = size.0 as f64 - 110.0;
        let plot_h = size.1 as f64 - 110.0;
        let per_px = ((xr.1 - xr.0) / plot_w).max((yr.1 - yr.0) / plot_h);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - 0.5 * per_px * plot_w, cx + 0.5 * per_px * plot_w);
        yr = (cy - 0.5 * per_px * plot_h, cy + 0.5 * per_px * plot_h);
    }
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    let mut builder = ChartBuilder::on(&root);
    builder.caption(&chart.title, ("sans-serif", 22)).margin(12).x_label_area_size(44).y_label_area_size(70);
    macro_rules! finish {
        ($ctx:expr) => {{
            let mut ctx = $ctx;
            ctx.configure_mesh()
                .x_labels(8)
                .y_labels(8)
                .x_label_formatter(&xfmt)
                .y_label_formatter(&yfmt)
                .x_desc(chart.x_label.as_str())
                .y_desc(chart.y_label.as_str())
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .draw()
                .map_err(|e| perr(e.to_string()))?;
            for (k, s) in series.iter().enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                let band: Vec<(f64, f64, f64)> = s
                    .band
                    .iter()
                    .copied()
                    .filter(|b| b.0.is_finite() && b.1.is_finite() && b.2.is_finite())
                    .collect();
                if band.len() >= 2 {
                    let outline: Vec<(f64, f64)> = band
                        .iter()
                        .map(|b| (b.0, b.2))
                        .chain(band.iter().rev().map(|b| (b.0, b.1)))
                        .collect();
                    ctx.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18).filled())))
                        .map_err(|e| perr(e.to_string()))?;
                } else if let [b] = band.as_slice() {
                    ctx.draw_series(std::iter::once(PathElement::new(vec![(b.0, b.1), (b.0, b.2)], color)))
                        .map_err(|e| perr(e.to_string()))?;
                }
                let pts: Vec<(f64, f64)> =
                    s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
                let style = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: 2 };
                let anno = if s.dashed {
                    ctx.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style))
                        .map_err(|e| perr(e.to_string()))?
                } else {
                    ctx.draw_series(LineSeries::new(pts.clone(), style)).map_err(|e| perr(e.to_string()))?
                };
                anno.label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
                if s.markers {
                    ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                        .map_err(|e| perr(e.to_string()))?;
                }
            }
            ctx.configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| perr(e.to_string()))?;
        }};
    }
    finish!(builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(|e| perr(e.to_string()))?);
    root.present().map_err(|e| perr(e.to_string()))?;
    Ok(())
}

/// The grid of `n` panels: (columns, rows), filled row by row.
pub fn panel_grid(n: usize) -> (usize, usize) {
    match n {
        0..=3 => (1, n.max(1)),
        4 => (2, 2),
        5 | 6 => (2, 3),
        7..=9 => (3, 3),
        _ => (4, n.div_ceil(4)),
    }
}

/// A PNG size for `n` panels: the single chart's 1100 x 650 for one, and room for every
/// panel's axes and labels for more.
pub fn panels_size(n: usize) -> (u32, u32) {
    match panel_grid(n) {
        (1, 1) => (1100, 650),
        (1, rows) => (1100, 60 + 300 * rows as u32),
        (cols, rows) => (500 + 300 * cols as u32, 60 + 280 * rows as u32),
    }
}

/// An axis in drawn coordinates: its range, its ticks and their labels.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    range: (f64, f64),
    ticks: Vec<f64>,
    labels: Vec<String>,
}

impl Axis {
    /// The label of a tick (plotters hands the formatter the tick positions it was given).
    fn label(&self, v: f64) -> String {
        self.ticks.iter().position(|t| *t == v).map(|i| self.labels[i].clone()).unwrap_or_default()
    }
}

/// A linear coordinate whose key points are the axis' ticks (plotters' own f64 axis picks
/// its ticks itself).
impl plotters::coord::ranged1d::Ranged for Axis {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        plotters::coord::types::RangedCoordf64::from(self.range.0..self.range.1).map(value, limit)
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // Bold lines at the ticks, no light ones.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// Ticks over `lo..hi`, about `target` of them and at least 3, at the multiples of a step of
/// 1, 2 or 5 times a power of ten; with that power.
fn linear_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, i32) {
    let raw = (hi - lo) / target.max(1) as f64;
    if !(raw.is_finite() && raw > 0.0) {
        return (Vec::new(), 0);
    }
    // The steps near the raw one, largest first.
    let p = raw.log10().floor() as i32;
    let steps: Vec<(f64, i32)> =
        (p - 2..=p + 1).rev().flat_map(|k| [5.0, 2.0, 1.0].map(|m| (m * 10f64.powi(k), k))).collect();
    let closest = (0..steps.len())
        .min_by(|&a, &b| (steps[a].0 / raw).ln().abs().total_cmp(&(steps[b].0 / raw).ln().abs()))
        .unwrap_or(0);
    let at = |(step, power): (f64, i32)| {
        let (k0, k1) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
        // k steps as the decimal they are: k m / 10^-power is the f64 nearest to it (0.3, not
        // 0.30000000000000004), and within the range.
        let digit = step / 10f64.powi(power);
        let value = |k: i64| {
            let km = k as f64 * digit.round();
            if power < 0 {
                km / 10f64.powi(-power)
            } else {
                km * 10f64.powi(power)
            }
        };
        (k0..=k1).map(value).filter(|v| (lo..=hi).contains(v)).collect::<Vec<f64>>()
    };
    let mut i = closest;
    while at(steps[i]).len() < 3 && i + 1 < steps.len() {
        i += 1;
    }
    (at(steps[i]), steps[i].1)
}

/// Labels of linear ticks whose step is a digit times `10^power`, in one format: fixed
/// point with the decimals the step needs (none when the ticks are integers) for magnitudes
/// from 1e-3 below 1e5 (below 1e7 for integers), else every label with the exponent of the
/// largest.
fn linear_labels(ticks: &[f64], power: i32) -> Vec<String> {
    let big = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    if big == 0.0 || (1e-3..1e5).contains(&big) || (power >= 0 && big < 1e7) {
        let d = (-power).max(0) as usize;
        return ticks.iter().map(|t| format!("{t:.d$}")).collect();
    }
    let e = big.log10().floor() as i32;
    let d = (e - power).max(0) as usize;
    ticks
        .iter()
        .map(|t| if *t == 0.0 { "0".to_string() } else { format!("{:.d$}e{e}", t / 10f64.powi(e)) })
        .collect()
}

/// Values for the ticks of a logarithmic axis over `10^lo ..= 10^hi`: the values `at` (the
/// data's) where there are 2 to 12 of them in range, else the decades, or 1, 2 and 5 times
/// them, or every digit times them, whichever first gives 3 ticks (thinned to about
/// `target`); else linear ticks.
fn log_values(lo: f64, hi: f64, target: usize, at: &[f64]) -> Vec<f64> {
    let inside = |v: f64| v > 0.0 && v.log10() >= lo - 1e-9 && v.log10() <= hi + 1e-9;
    let mut data: Vec<f64> = at.iter().copied().filter(|v| v.is_finite() && inside(*v)).collect();
    data.sort_by(f64::total_cmp);
    data.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * b.abs());
    if (2..=12).contains(&data.len()) {
        return data;
    }
    let decades = lo.floor() as i32..=hi.ceil() as i32;
    for mantissas in [&[1.0][..], &[1.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]] {
        let v: Vec<f64> = decades
            .clone()
            .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| inside(*v))
            .collect();
        if v.len() >= 3 {
            let stride = v.len().div_ceil(target.max(1) * 3 / 2).max(1);
            return v.into_iter().step_by(stride).collect();
        }
    }
    let (t, _) = linear_ticks(10f64.powf(lo), 10f64.powf(hi), target);
    t.into_iter().filter(|v| inside(*v)).collect()
}

/// The axis over `lo..hi` (drawn coordinates) with about `target` ticks, labelled in one
/// format; on a logarithmic axis the ticks are [`log_values`] (`at`: the data's values),
/// labelled by their values in their shortest form, with exponents on every label as soon as
/// one is below 1e-3 or from 1e5 up.
fn axis(lo: f64, hi: f64, scale: Scale, target: usize, at: &[f64]) -> Axis {
    if scale == Scale::Linear {
        let (ticks, power) = linear_ticks(lo, hi, target);
        let labels = linear_labels(&ticks, power);
        return Axis { range: (lo, hi), ticks, labels };
    }
    // Rounded to 6 digits: log10 and back turns 250 into 249.99999999999997.
    let values: Vec<f64> = log_values(lo, hi, target, at)
        .into_iter()
        .map(|v| format!("{v:.5e}").parse::<f64>().unwrap_or(v))
        .collect();
    let plain = values.iter().all(|v| (1e-3..1e5).contains(v));
    let labels = values.iter().map(|v| if plain { format!("{v}") } else { format!("{v:e}") }).collect();
    Axis { range: (lo, hi), ticks: values.iter().map(|v| v.log10()).collect(), labels }
}

/// A drawing area of the bitmap back end.
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws `panels`, each a chart and its series, into one PNG of `size` pixels: a grid of
/// [`panel_grid`] panels filled row by row under `title`.  Each panel has its own y axis
/// (its chart's y label, scale and range, else its data's) and its chart's title, if any,
/// as caption.  The x axis is shared: the first chart's label, scale and range (else the
/// data's over every panel), labelled under the lowest panel of each column.  A series label
/// has one colour in every panel, and one legend right of the grid names them (none for a
/// single label), so that it never covers data.  Tick labels have one format per axis: fixed
/// point with the decimals the tick step needs (integers without a point), or one exponent
/// for all below 1e-3 and from 1e5 up; a logarithmic axis is ticked at the data's values
/// when there are few of them, else at the decades.  A panel without finite values says so.
pub fn draw_panels(
    path: &Path,
    title: &str,
    panels: &[(Chart, Vec<Series>)],
    size: (u32, u32),
) -> Result<(), PlotError> {
    register_font();
    let perr = |e: String| PlotError { path: path.display().to_string(), message: e };
    let Some((first, _)) = panels.first() else { return Err(perr("no panel to draw".into())) };
    // Every panel in drawn coordinates, on the first chart's x axis.
    let lin: Vec<(Chart, Vec<Series>)> = panels
        .iter()
        .map(|(c, s)| {
            let shared = Chart { x_scale: first.x_scale, x_range: first.x_range, ..c.clone() };
            to_linear(&shared, s)
        })
        .collect();
    let all_x = || panels.iter().flat_map(|(_, s)| s.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let xr = lin[0].0.x_range.unwrap_or_else(|| {
        range(lin.iter().flat_map(|(_, s)| s.iter().flat_map(|s| s.points.iter().map(|p| p.0))))
    });
    let mut labels: Vec<&str> = Vec::new();
    for s in panels.iter().flat_map(|(_, s)| s) {
        if !labels.contains(&s.label.as_str()) {
            labels.push(&s.label);
        }
    }
    let colour = |label: &str| PALETTE[labels.iter().position(|l| *l == label).unwrap_or(0) % PALETTE.len()];
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| perr(e.to_string()))?;
    let body = root.margin(8, 4, 4, 4).titled(title, ("sans-serif", 20)).map_err(|e| perr(e.to_string()))?;
    let font: TextStyle = ("sans-serif", 14).into();
    let width = |t: &str| root.estimate_text_size(t, &font).map_or(8 * t.len() as u32, |s| s.0);
    // The legend right of the grid, or, when its labels are too long for that, under it in
    // as many columns as fit.
    let grid = if labels.len() > 1 {
        let entry = labels.iter().map(|l| width(l)).max().unwrap_or(0) + 64;
        let (w, h) = body.dim_in_pixel();
        if entry <= w / 3 {
            let (grid, legend) = body.split_horizontally(w - entry - 8);
            draw_legend(&legend, &labels, &colour, 1, entry).map_err(perr)?;
            grid
        } else {
            let cols = (w.saturating_sub(16) / entry).max(1) as usize;
            let rows = labels.len().div_ceil(cols) as u32;
            let (grid, legend) = body.split_vertically(h.saturating_sub(30 + 24 * rows));
            draw_legend(&legend, &labels, &colour, cols, entry).map_err(perr)?;
            grid
        }
    } else {
        body
    };
    let (cols, rows) = panel_grid(panels.len());
    let cells = grid.split_evenly((rows, cols));
    let (cell_w, cell_h) = cells[0].dim_in_pixel();
    let x = axis(xr.0, xr.1, first.x_scale, (cell_w / 120).max(3) as usize, &all_x().collect::<Vec<_>>());
    let ys: Vec<Axis> = lin
        .iter()
        .map(|(c, s)| {
            let values: Vec<f64> = s
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1).chain(s.band.iter().flat_map(|b| [b.1, b.2])))
                .filter(|v| v.is_finite())
                .collect();
            // Values that are all 0 (no loop in any run) sit at the bottom of [0, 1], not in
            // the middle of a range reaching below 0.
            let zero = !values.is_empty() && values.iter().all(|v| *v == 0.0);
            let yr =
                c.y_range.unwrap_or_else(|| if zero { (-0.05, 1.05) } else { range(values.into_iter()) });
            axis(yr.0, yr.1, c.y_scale, (cell_h / 75).max(3) as usize, &[])
        })
        .collect();
    // One width of the y label area for every panel: the x axes of a column line up.
    let y_area = ys.iter().flat_map(|a| a.labels.iter()).map(|l| width(l)).max().unwrap_or(0) + 44;
    for (i, ((chart, series), y)) in lin.iter().zip(&ys).enumerate() {
        let lowest = i + cols >= panels.len();
        draw_panel(&cells[i], chart, series, (&x, y), y_area, lowest, &colour).map_err(perr)?;
    }
    root.present().map_err(|e| perr(e.to_string()))?;
    Ok(())
}

/// The legend of [`draw_panels`]: one entry per label, `entry` pixels wide, in `cols`
/// columns filled row by row from the top of `area`, in a frame.
fn draw_legend(
    area: &Area,
    labels: &[&str],
    colour: &dyn Fn(&str) -> RGBColor,
    cols: usize,
    entry: u32,
) -> Result<(), String> {
    let font = ("sans-serif", 14).into_font();
    let rows = labels.len().div_ceil(cols) as i32;
    let (right, bottom) = (12 + entry as i32 * cols as i32, 22 + 24 * rows);
    area.draw(&Rectangle::new([(4, 10), (right, bottom)], BLACK.mix(0.6))).map_err(|e| e.to_string())?;
    for (i, l) in labels.iter().enumerate() {
        let (x, y, c) = (8 + entry as i32 * (i % cols) as i32, 28 + 24 * (i / cols) as i32, colour(l));
        let path = PathElement::new(vec![(x + 4, y), (x + 34, y)], c.stroke_width(2));
        area.draw(&path).map_err(|e| e.to_string())?;
        area.draw(&Circle::new((x + 19, y), 3, c.filled())).map_err(|e| e.to_string())?;
        area.draw(&Text::new(l.to_string(), (x + 42, y - 8), font.clone())).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// One panel of [`draw_panels`]: its frame, mesh, y axis, the x axis' labels where
/// `lowest`, and its series (bands under lines, markers).
fn draw_panel(
    area: &Area,
    chart: &Chart,
    series: &[Series],
    (x, y): (&Axis, &Axis),
    y_area: u32,
    lowest: bool,
    colour: &dyn Fn(&str) -> RGBColor,
) -> Result<(), String> {
    let mut b = ChartBuilder::on(area);
    b.margin(8).margin_top(16).margin_right(18).y_label_area_size(y_area).x_label_area_size(if lowest {
        46
    } else {
        0
    });
    if !chart.title.is_empty() {
        b.caption(&chart.title, ("sans-serif", 15));
    }
    let mut ctx = b.build_cartesian_2d(x.clone(), y.clone()).map_err(|e| e.to_string())?;
    let (xfmt, yfmt) = (|v: &f64| x.label(*v), |v: &f64| y.label(*v));
    let mut mesh = ctx.configure_mesh();
    mesh.x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .y_desc(chart.y_label.as_str())
        .bold_line_style(BLACK.mix(0.12))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15));
    if lowest {
        mesh.x_desc(chart.x_label.as_str());
    }
    mesh.draw().map_err(|e| e.to_string())?;
    let frame = [(x.range.0, y.range.0), (x.range.1, y.range.1)];
    ctx.draw_series(std::iter::once(Rectangle::new(frame, BLACK.mix(0.5)))).map_err(|e| e.to_string())?;
    let mut any = false;
    for s in series {
        let c = colour(&s.label);
        let band: Vec<(f64, f64, f64)> = s
            .band
            .iter()
            .copied()
            .filter(|b| b.0.is_finite() && b.1.is_finite() && b.2.is_finite())
            .collect();
        if band.len() >= 2 {
            let outline: Vec<(f64, f64)> =
                band.iter().map(|b| (b.0, b.2)).chain(band.iter().rev().map(|b| (b.0, b.1))).collect();
            ctx.draw_series(std::iter::once(Polygon::new(outline, c.mix(0.18).filled())))
                .map_err(|e| e.to_string())?;
        } else if let [b] = band.as_slice() {
            ctx.draw_series(std::iter::once(PathElement::new(vec![(b.0, b.1), (b.0, b.2)], c)))
                .map_err(|e| e.to_string())?;
        }
        let pts: Vec<(f64, f64)> =
            s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
        any |= !pts.is_empty();
        let style = ShapeStyle { color: c.to_rgba(), filled: false, stroke_width: 2 };
        if s.dashed {
            ctx.draw_series(DashedLineSeries::new(pts.clone(), 8, 5, style)).map_err(|e| e.to_string())?;
        } else {
            ctx.draw_series(LineSeries::new(pts.clone(), style)).map_err(|e| e.to_string())?;
        }
        if s.markers {
            ctx.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|e| e.to_string())?;
        }
    }
    if !any {
        use plotters::style::text_anchor::{HPos, Pos, VPos};
        let style =
            ("sans-serif", 15).into_font().color(&BLACK.mix(0.6)).pos(Pos::new(HPos::Center, VPos::Center));
        let mid = (0.5 * (x.range.0 + x.range.1), 0.5 * (y.range.0 + y.range.1));
        ctx.draw_series(std::iter::once(Text::new("no values", mid, style))).map_err(|e| e.to_string())?;
    }
    Ok(())
}

impl Chart {
    /// A chart with these labels, linear axes and data-fitted ranges.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            equal_aspect: false,
        }
    }

    /// The same with logarithmic axes.
    pub fn log_log(self) -> Self {
        Chart { x_scale: Scale::Log, y_scale: Scale::Log, ..self }
    }
}

/// A plain line series.
pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
    Series { label: label.into(), points, markers: false, dashed: false, band: Vec::new() }
}

/// A line with markers.
pub fn marked(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
    Series { label: label.into(), points, markers: true, dashed: false, band: Vec::new() }
}

/// A dashed line.
pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
    Series { label: label.into(), points, markers: false, dashed: true, band: Vec::new() }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(lo: f64, hi: f64, target: usize) -> Vec<String> {
        axis(lo, hi, Scale::Linear, target, &[]).labels
    }

    #[test]
    fn an_axis_labels_its_ticks_in_one_format() {
        // Integers as integers, from small counts to step counts.
        assert_eq!(labels(-2.0, 43.0, 4), ["0", "10", "20", "30", "40"]);
        assert_eq!(labels(0.0, 124_000.0, 5), ["0", "20000", "40000", "60000", "80000", "100000", "120000"]);
        // Fixed point with the step's decimals on every label, 0 included.
        assert_eq!(labels(-0.05, 1.05, 4), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        assert_eq!(
            labels(0.0, 0.0035, 5),
            ["0.0000", "0.0005", "0.0010", "0.0015", "0.0020", "0.0025", "0.0030", "0.0035"]
        );
        // Below 1e-3, and from 1e5 up (1e7 for integers): one exponent for all.
        assert_eq!(labels(0.0, 8.5e-4, 4), ["0", "2e-4", "4e-4", "6e-4", "8e-4"]);
        assert_eq!(labels(1.0e5, 1.5e5, 5), ["100000", "110000", "120000", "130000", "140000", "150000"]);
        assert_eq!(labels(0.0, 3.0e7, 5), ["0", "0.5e7", "1.0e7", "1.5e7", "2.0e7", "2.5e7", "3.0e7"]);
        // At least three ticks, whatever the range.
        for (lo, hi) in [(4.6, 5.95), (0.43, 0.47), (-1e-9, 3e-9), (7.0, 300.0)] {
            let a = axis(lo, hi, Scale::Linear, 3, &[]);
            assert!(a.ticks.len() >= 3 && a.ticks.iter().all(|t| (lo..=hi).contains(t)), "{lo} {hi}: {a:?}");
            let exp = a.labels.iter().filter(|l| l.contains('e')).count();
            assert!(exp == 0 || exp == a.labels.iter().filter(|l| *l != "0").count(), "{a:?}");
        }
    }

    #[test]
    fn a_log_axis_is_ticked_at_the_data_s_values_or_the_decades() {
        let at = |v: &[f64]| {
            let (lo, hi) = range(v.iter().map(|x| x.log10()));
            axis(lo, hi, Scale::Log, 5, v).labels
        };
        assert_eq!(at(&[250.0, 500.0, 1000.0, 2000.0, 4000.0]), ["250", "500", "1000", "2000", "4000"]);
        assert_eq!(at(&[1e-4, 2.5e-4, 1e-3]), ["1e-4", "2.5e-4", "1e-3"]);
        // Many values: the decades (and 2 and 5 times them where there are few), with
        // exponents on all once one reaches 1e5.
        let many: Vec<f64> = (0..40).map(|k| 10f64.powf(k as f64 / 8.0)).collect();
        assert_eq!(at(&many), ["1e0", "1e1", "1e2", "1e3", "1e4", "1e5"]);
        let few: Vec<f64> = (0..40).map(|k| 10f64.powf(k as f64 / 39.0)).collect();
        assert_eq!(at(&few), ["1", "2", "5", "10"]);
    }

    #[test]
    fn panels_fill_a_grid_row_by_row() {
        assert_eq!(panel_grid(1), (1, 1));
        assert_eq!(panel_grid(3), (1, 3));
        assert_eq!(panel_grid(4), (2, 2));
        assert_eq!(panel_grid(8), (3, 3));
        assert_eq!(panel_grid(11), (4, 3));
        assert!(panels_size(8).1 > panels_size(1).1);
    }
}
