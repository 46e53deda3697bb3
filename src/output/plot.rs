//! PNG charts (plotters, bitmap back end, the bundled DejaVu Sans font): line charts with
//! linear or logarithmic axes and optional shaded bands, used by `validate`, `figures` and
//! the studies.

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

/// Draws a chart of `series` into a PNG of `size` pixels.  Logarithmic axes are drawn as
/// linear axes of log10 values with ticks labelled by the values themselves.
pub fn draw(path: &Path, chart: &Chart, series: &[Series], size: (u32, u32)) -> Result<(), PlotError> {
    let tx = |v: f64, s: Scale| {
        if s == Scale::Log {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    };
    let series: Vec<Series> = series
        .iter()
        .map(|s| Series {
            points: s.points.iter().map(|p| (tx(p.0, chart.x_scale), tx(p.1, chart.y_scale))).collect(),
            band: s
                .band
                .iter()
                .map(|b| (tx(b.0, chart.x_scale), tx(b.1, chart.y_scale), tx(b.2, chart.y_scale)))
                .collect(),
            ..s.clone()
        })
        .collect();
    let lin = Chart {
        x_range: chart.x_range.map(|r| (tx(r.0, chart.x_scale), tx(r.1, chart.x_scale))),
        y_range: chart.y_range.map(|r| (tx(r.0, chart.y_scale), tx(r.1, chart.y_scale))),
        ..chart.clone()
    };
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
