//! An ensemble in one Rerun recording (`cablesim study view`): per point of a study, every
//! replica's cable drawn at once (a fan of faint strips, loops tinted), the ensemble's mean
//! shape, the loops each replica has formed so far, the ensemble's mean and 95 % interval of
//! lam min, loops alive and E_T over time, its spread (the largest standard deviation of a
//! node's position over the replicas), and the merged per-window statistics with their
//! bootstrap intervals.  One tab per point, named by its values; every entity of point k lives
//! under `pK/`.
//!
//! The runs are read one at a time ([`crate::compare::read_run`]) and sent in columns, so
//! the memory is one run's plus the point's sums.  The mean shape and the per-step statistics
//! are taken over the replicas that have the reference replica's time (to a millionth of a
//! step) at that shape or step; the interval of a mean over n replicas is
//! mean +- t(0.975, n - 1) s / sqrt(n) (Student's t: the replicas are independent draws of
//! the perturbation).  The fan's strips keep at most `max_nodes` nodes each (evenly spaced
//! in S, both ends kept): it shows the spread, the mean shape keeps every node.

use std::path::{Path, PathBuf};

use rerun::blueprint::{BarChartView, ContainerLike, Horizontal, Tabs, Vertical};
use rerun::{RecordingStream, RecordingStreamResult, TimeColumn};

use crate::blueprint::{self, Props};
use crate::compare::{read_run, ArchivedRun};
use cablesim_core::loops::LoopEventKind;

/// One replica's archive.
#[derive(Debug, Clone)]
pub struct Replica {
    /// Its replica number.
    pub replica: u64,
    /// The archive.
    pub path: PathBuf,
}

/// A merged per-window statistic: the window's mid time, mean and 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowStat {
    /// The window's mid time.
    pub t: f64,
    /// The mean over the point's completed runs.
    pub mean: f64,
    /// The interval's bounds.
    pub ci: (f64, f64),
}

/// One point of the study.
#[derive(Debug, Clone)]
pub struct Point {
    /// Its values (`cable.mu = 0.00025`), the tab's name.
    pub label: String,
    /// Its replicas' archives.
    pub replicas: Vec<Replica>,
    /// Merged per-window statistics by family (`formed`: the loop probability, `loops`: the
    /// crossings), in window order; empty before `study merge`.
    pub windows: Vec<(String, Vec<WindowStat>)>,
}

/// How the ensemble is drawn.
#[derive(Debug, Clone, Copy)]
pub struct ViewOptions {
    /// Nodes per strip of the fan, at most.
    pub max_nodes: usize,
    /// Every this many logged shapes go into the fan and the mean.
    pub every: usize,
}

/// What was drawn, per point.
#[derive(Debug, Clone, Default)]
pub struct PointReport {
    /// The point.
    pub label: String,
    /// Replicas drawn.
    pub drawn: usize,
    /// Replicas that could not be read, and why.
    pub skipped: Vec<(u64, String)>,
    /// Shape times of the mean.
    pub shapes: usize,
    /// The ensemble's spread at each shape time of two replicas or more: the largest
    /// standard deviation of a node's position over the replicas, cable lengths.
    pub spread: Vec<(f64, f64)>,
}

/// Student's t quantile t(0.975, df): the standard table to 4 decimals for 1 ..= 30 degrees
/// of freedom, above that the Cornish–Fisher expansion to 1/df^3 (within 1e-5 there).
pub fn t975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281, 2.2010, 2.1788,
        2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860, 2.0796, 2.0739, 2.0687, 2.0639,
        2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423,
    ];
    match df {
        0 => f64::NAN,
        1..=30 => TABLE[df - 1],
        _ => {
            let (z, v) = (1.959_963_985_f64, df as f64);
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            z + (z3 + z) / (4.0 * v)
                + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
        }
    }
}

/// Running sums of one series at the reference times.
#[derive(Default)]
struct Sums {
    n: Vec<u32>,
    s: Vec<f64>,
    s2: Vec<f64>,
}

impl Sums {
    fn new(len: usize) -> Self {
        Sums { n: vec![0; len], s: vec![0.0; len], s2: vec![0.0; len] }
    }

    fn add(&mut self, i: usize, v: f64) {
        if v.is_finite() {
            self.n[i] += 1;
            self.s[i] += v;
            self.s2[i] += v * v;
        }
    }

    /// Mean and the 95 % interval of the mean at `i` (NaN below two values).
    fn interval(&self, i: usize) -> (f64, f64, f64) {
        let n = self.n[i] as usize;
        if n < 2 {
            let m = if n == 1 { self.s[i] } else { f64::NAN };
            return (m, f64::NAN, f64::NAN);
        }
        let m = self.s[i] / n as f64;
        let var = ((self.s2[i] - n as f64 * m * m) / (n - 1) as f64).max(0.0);
        let h = t975(n - 1) * (var / n as f64).sqrt();
        (m, m - h, m + h)
    }
}

/// The ensemble's accumulators of one point, on its reference replica's times.
struct Accumulated {
    shape_t: Vec<f64>,
    /// The reference replica's shapes (the sums are of the others' deviations from it, so
    /// that a spread of 1e-9 is not lost to cancellation against positions of order 1).
    ref_x: Vec<Vec<f64>>,
    ref_y: Vec<Vec<f64>>,
    /// Per shape time and node: sums of the deviations dx, dy and of dx^2 + dy^2.
    dx: Vec<Vec<f64>>,
    dy: Vec<Vec<f64>>,
    d2: Vec<Vec<f64>>,
    mean_n: Vec<u32>,
    step_t: Vec<f64>,
    series: [Sums; 3],
    /// Per replica drawn: its loops' formation times.
    formed: Vec<(u64, Vec<f64>)>,
}

/// Index of each of `times` in `reference` (both increasing), where they agree to `tol`.
fn matches(reference: &[f64], times: &[f64], tol: f64) -> Vec<Option<usize>> {
    let mut j = 0;
    times
        .iter()
        .map(|&t| {
            while j < reference.len() && reference[j] < t - tol {
                j += 1;
            }
            (j < reference.len() && (reference[j] - t).abs() <= tol).then_some(j)
        })
        .collect()
}

fn time(ts: impl IntoIterator<Item = f64>) -> [TimeColumn; 1] {
    [TimeColumn::new_duration_secs("time", ts)]
}

/// Sends one replica's fan strips (and its loops) and adds it to the point's sums.
fn add_replica(
    rec: &RecordingStream,
    k: usize,
    rep: u64,
    run: &ArchivedRun,
    o: &ViewOptions,
    acc: &mut Accumulated,
) -> RecordingStreamResult<()> {
    let shapes: Vec<&crate::compare::Shape> = run.shapes.iter().step_by(o.every.max(1)).collect();
    let n = run.cells();
    let m = n.min(o.max_nodes.max(2));
    let nodes: Vec<usize> = (0..=m).map(|j| (j * n + m / 2) / m).collect();
    let fan = format!("p{k}/fan/r{rep}");
    // Styles are per entity: each replica's strips and loops get theirs.
    rec.log_static(
        fan.as_str(),
        &rerun::LineStrips2D::update_fields()
            .with_colors([0x90CAF9FFu32])
            .with_radii([rerun::Radius::new_ui_points(0.75)]),
    )?;
    rec.log_static(
        format!("{fan}/loops").as_str(),
        &rerun::LineStrips2D::update_fields()
            .with_colors([0xFFD600A0u32])
            .with_radii([rerun::Radius::new_ui_points(2.0)])
            .with_draw_order(10.0),
    )?;
    let ts: Vec<f64> = shapes.iter().map(|s| s.time).collect();
    rec.send_columns(
        fan.as_str(),
        time(ts.iter().copied()),
        rerun::LineStrips2D::update_fields()
            .with_strips(
                shapes
                    .iter()
                    .map(|s| nodes.iter().map(|&i| [s.x[i] as f32, s.y[i] as f32]).collect::<Vec<_>>()),
            )
            .columns_of_unit_batches()?,
    )?;
    let (mut strips, mut counts) = (Vec::new(), Vec::new());
    for s in &shapes {
        let before = strips.len();
        strips.extend(s.loops.chunks_exact(2).map(|q| {
            (q[0] as usize..=q[1] as usize).map(|i| [s.x[i] as f32, s.y[i] as f32]).collect::<Vec<_>>()
        }));
        counts.push(strips.len() - before);
    }
    rec.send_columns(
        format!("{fan}/loops").as_str(),
        time(ts.iter().copied()),
        rerun::LineStrips2D::update_fields().with_strips(strips).columns(counts)?,
    )?;
    let tol = 1e-6 * run.scene.numerics.dt;
    if acc.shape_t.is_empty() {
        acc.shape_t = ts.clone();
        acc.ref_x = shapes.iter().map(|s| s.x.clone()).collect();
        acc.ref_y = shapes.iter().map(|s| s.y.clone()).collect();
        acc.dx = vec![vec![0.0; n + 1]; ts.len()];
        acc.dy = vec![vec![0.0; n + 1]; ts.len()];
        acc.d2 = vec![vec![0.0; n + 1]; ts.len()];
        acc.mean_n = vec![0; ts.len()];
        acc.step_t = run.series.iter().map(|r| r[0]).collect();
        acc.series = std::array::from_fn(|_| Sums::new(acc.step_t.len()));
    }
    if acc.ref_x.first().is_some_and(|x| x.len() == n + 1) {
        for (s, j) in shapes.iter().zip(matches(&acc.shape_t, &ts, tol)) {
            let Some(j) = j else { continue };
            acc.mean_n[j] += 1;
            for i in 0..=n {
                let (dx, dy) = (s.x[i] - acc.ref_x[j][i], s.y[i] - acc.ref_y[j][i]);
                acc.dx[j][i] += dx;
                acc.dy[j][i] += dy;
                acc.d2[j][i] += dx * dx + dy * dy;
            }
        }
    }
    let st: Vec<f64> = run.series.iter().map(|r| r[0]).collect();
    for (r, j) in run.series.iter().zip(matches(&acc.step_t, &st, tol)) {
        let Some(j) = j else { continue };
        // lam min, loops alive, E_T.
        for (q, c) in [1, 4, 3].into_iter().enumerate() {
            acc.series[q].add(j, r[c]);
        }
    }
    let formed = run.events.iter().filter(|e| e.kind == LoopEventKind::Formed).map(|e| e.time).collect();
    acc.formed.push((rep, formed));
    Ok(())
}

/// The mean, its interval's bounds as three series at every `stride`-th step.
fn send_interval(
    rec: &RecordingStream,
    base: &str,
    t: &[f64],
    sums: &Sums,
    stride: usize,
) -> RecordingStreamResult<()> {
    let idx: Vec<usize> = (0..t.len()).step_by(stride).collect();
    let vals: Vec<(f64, f64, f64)> = idx.iter().map(|&i| sums.interval(i)).collect();
    let ts: Vec<f64> = idx.iter().map(|&i| t[i]).collect();
    for (what, f) in [("mean", 0usize), ("ci_low", 1), ("ci_high", 2)] {
        let v = vals.iter().map(|x| [x.0, x.1, x.2][f]);
        rec.send_columns(
            format!("{base}/{what}").as_str(),
            time(ts.iter().copied()),
            rerun::Scalars::new(v).columns_of_unit_batches()?,
        )?;
    }
    Ok(())
}

/// Static styles: the series' names and colours, the fan's and the mean's strips.
fn styles(rec: &RecordingStream, k: usize) -> RecordingStreamResult<()> {
    let line = |e: String, name: &str, c: u32| {
        rec.log_static(e.as_str(), &rerun::SeriesLines::new().with_names([name]).with_colors([c]))
    };
    line(format!("p{k}/ensemble/log10_spread"), "spread", 0x6A1B9AFF)?;
    for q in ["lam_min", "loops", "E_T"] {
        line(format!("p{k}/ensemble/{q}/mean"), "mean", 0x1E88E5FF)?;
        line(format!("p{k}/ensemble/{q}/ci_low"), "95 % low", 0x90CAF9FF)?;
        line(format!("p{k}/ensemble/{q}/ci_high"), "95 % high", 0x90CAF9FF)?;
    }
    for q in ["formed", "loops"] {
        for (what, c) in [("mean", 0xE65100FFu32), ("ci_low", 0xFFB74DFF), ("ci_high", 0xFFB74DFF)] {
            rec.log_static(
                format!("p{k}/windows/{q}/{what}").as_str(),
                &rerun::SeriesPoints::new().with_names([what]).with_colors([c]).with_marker_sizes([4.0]),
            )?;
        }
    }
    rec.log_static(
        format!("p{k}/mean").as_str(),
        &rerun::LineStrips2D::update_fields()
            .with_colors([0xD81B60FFu32])
            .with_radii([rerun::Radius::new_ui_points(2.5)])
            .with_draw_order(20.0),
    )?;
    rec.log_static(format!("p{k}/fan").as_str(), &rerun::Transform3D::from_scale([1.0, -1.0, 1.0]))?;
    rec.log_static(format!("p{k}/mean").as_str(), &rerun::Transform3D::from_scale([1.0, -1.0, 1.0]))
}

/// Sends what the point's sums and its replicas' loops give: the mean shape, the intervals,
/// the loops formed per replica, the merged window statistics.
fn send_point(
    rec: &RecordingStream,
    k: usize,
    p: &Point,
    acc: &Accumulated,
) -> RecordingStreamResult<Vec<(f64, f64)>> {
    let kept: Vec<usize> = (0..acc.shape_t.len()).filter(|&j| acc.mean_n[j] > 0).collect();
    let strips = kept.iter().map(|&j| {
        let n = f64::from(acc.mean_n[j]);
        (0..acc.ref_x[j].len())
            .map(|i| {
                [(acc.ref_x[j][i] + acc.dx[j][i] / n) as f32, (acc.ref_y[j][i] + acc.dy[j][i] / n) as f32]
            })
            .collect::<Vec<_>>()
    });
    rec.send_columns(
        format!("p{k}/mean").as_str(),
        time(kept.iter().map(|&j| acc.shape_t[j])),
        rerun::LineStrips2D::update_fields().with_strips(strips).columns_of_unit_batches()?,
    )?;
    // The spread: the largest standard deviation of a node's position over the replicas.
    let spread: Vec<(f64, f64)> = kept
        .iter()
        .filter(|&&j| acc.mean_n[j] >= 2)
        .map(|&j| {
            let n = f64::from(acc.mean_n[j]);
            let var = (0..acc.d2[j].len())
                .map(|i| {
                    let m2 = (acc.dx[j][i] / n).powi(2) + (acc.dy[j][i] / n).powi(2);
                    ((acc.d2[j][i] / n - m2) * n / (n - 1.0)).max(0.0)
                })
                .fold(0.0, f64::max);
            (acc.shape_t[j], var.sqrt())
        })
        .collect();
    rec.send_columns(
        format!("p{k}/ensemble/log10_spread").as_str(),
        time(spread.iter().map(|x| x.0)),
        rerun::Scalars::new(spread.iter().map(|x| if x.1 > 0.0 { x.1.log10() } else { f64::NAN }))
            .columns_of_unit_batches()?,
    )?;
    let stride = acc.step_t.len().div_ceil(4000).max(1);
    for (q, name) in ["lam_min", "loops", "E_T"].iter().enumerate() {
        send_interval(rec, &format!("p{k}/ensemble/{name}"), &acc.step_t, &acc.series[q], stride)?;
    }
    // Loops formed so far per replica (a bar each, in replica order) at each shape time.
    let bars: Vec<rerun::components::TensorData> = acc
        .shape_t
        .iter()
        .map(|&t| {
            let v: Vec<f32> =
                acc.formed.iter().map(|(_, f)| f.iter().filter(|&&x| x <= t).count() as f32).collect();
            v.into()
        })
        .collect();
    let abscissa: Vec<f32> = acc.formed.iter().map(|(r, _)| *r as f32).collect();
    rec.log_static(
        format!("p{k}/loops_formed").as_str(),
        &rerun::BarChart::update_fields().with_abscissa(abscissa).with_color(0xF9A825FFu32),
    )?;
    rec.send_columns(
        format!("p{k}/loops_formed").as_str(),
        time(acc.shape_t.iter().copied()),
        rerun::BarChart::update_fields().with_many_values(bars).columns_of_unit_batches()?,
    )?;
    for (fam, stats) in &p.windows {
        let ts: Vec<f64> = stats.iter().map(|s| s.t).collect();
        for (what, f) in [("mean", 0usize), ("ci_low", 1), ("ci_high", 2)] {
            let v = stats.iter().map(|s| [s.mean, s.ci.0, s.ci.1][f]);
            rec.send_columns(
                format!("p{k}/windows/{fam}/{what}").as_str(),
                time(ts.iter().copied()),
                rerun::Scalars::new(v).columns_of_unit_batches()?,
            )?;
        }
    }
    Ok(spread)
}

/// The bounding box of a point's shapes (paper coordinates), from its mean sums and the
/// extremes seen.
fn frame(extent: [f64; 4]) -> [f64; 4] {
    if extent[0].is_finite() {
        blueprint::frame_around(extent)
    } else {
        [-0.1, 1.1, -0.6, 0.6]
    }
}

/// One point's tab.
fn tab(p: &mut Props, k: usize, point: &Point, extent: [f64; 4]) -> ContainerLike {
    let fan = blueprint::cable_view(
        p,
        &format!("{}: every replica (light blue, loops yellow), mean shape (pink)", point.label),
        &[&format!("/p{k}/fan/**"), &format!("/p{k}/mean")],
        frame(extent),
    );
    let bars = p.view(
        BarChartView::new("Loops formed so far, one bar per replica")
            .with_origin(format!("/p{k}/loops_formed")),
        &[("PlotLegend", &blueprint::no_legend())],
    );
    let band = |p: &mut Props, title: &str, base: &str| {
        let c: Vec<String> =
            ["mean", "ci_low", "ci_high"].iter().map(|w| format!("/p{k}/{base}/{w}")).collect();
        let c: Vec<&str> = c.iter().map(String::as_str).collect();
        blueprint::series(p, title, &c, None, None)
    };
    let spread = blueprint::series(
        p,
        "log10 spread: the largest standard deviation of a node's position over the replicas",
        &[&format!("/p{k}/ensemble/log10_spread")],
        None,
        None,
    );
    let mut right = vec![
        spread,
        band(p, "lam min: ensemble mean (blue), 95 % interval of the mean (light)", "ensemble/lam_min"),
        band(p, "Loops alive: mean, 95 % interval", "ensemble/loops"),
        band(p, "E_T: mean, 95 % interval", "ensemble/E_T"),
    ];
    for (fam, _) in &point.windows {
        let title = match fam.as_str() {
            "formed" => {
                "Loop probability per window (merged): mean (orange), 95 % bootstrap interval".to_string()
            }
            "loops" => "Crossings per window (merged): mean, 95 % bootstrap interval".to_string(),
            f => format!("{f} per window (merged): mean, 95 % bootstrap interval"),
        };
        right.push(band(p, &title, &format!("windows/{fam}")));
    }
    let left = Vertical::new([fan, bars]).with_row_shares([3.0, 1.2]);
    Horizontal::new([left.into(), Vertical::new(right).into()])
        .with_column_shares([1.2, 1.0])
        .with_name(point.label.clone())
        .into()
}

/// The application id of ensemble recordings.
pub const APPLICATION: &str = "cablesim-ensemble";

/// Writes the recording of `points` to `path` (the study's name as the recording's).
pub fn write(
    path: &Path,
    study: &str,
    points: &[Point],
    o: &ViewOptions,
) -> Result<Vec<PointReport>, String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let rec = rerun::RecordingStreamBuilder::new(APPLICATION)
        .recording_name(format!("{study} (ensemble)"))
        .save(path)
        .map_err(|e| err(&e))?;
    rec.set_log_time_enabled(false);
    let mut p = Props::default();
    let mut tabs = Vec::new();
    let mut reports = Vec::new();
    for (k, point) in points.iter().enumerate() {
        styles(&rec, k).map_err(|e| err(&e))?;
        let mut acc = Accumulated {
            shape_t: Vec::new(),
            ref_x: Vec::new(),
            ref_y: Vec::new(),
            dx: Vec::new(),
            dy: Vec::new(),
            d2: Vec::new(),
            mean_n: Vec::new(),
            step_t: Vec::new(),
            series: Default::default(),
            formed: Vec::new(),
        };
        let mut report = PointReport { label: point.label.clone(), ..Default::default() };
        let mut extent = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
        for r in &point.replicas {
            let run = match read_run(&r.path, &format!("r{}", r.replica), (0.0, f64::INFINITY)) {
                Ok(run) => run,
                Err(e) => {
                    report.skipped.push((r.replica, format!("{}: {e}", r.path.display())));
                    continue;
                }
            };
            for s in &run.shapes {
                for (x, y) in s.x.iter().zip(&s.y).filter(|(x, y)| x.is_finite() && y.is_finite()) {
                    extent = [extent[0].min(*x), extent[1].max(*x), extent[2].min(*y), extent[3].max(*y)];
                }
            }
            add_replica(&rec, k, r.replica, &run, o, &mut acc).map_err(|e| err(&e))?;
            report.drawn += 1;
        }
        report.spread = send_point(&rec, k, point, &acc).map_err(|e| err(&e))?;
        report.shapes = acc.mean_n.iter().filter(|&&n| n > 0).count();
        tabs.push(tab(&mut p, k, point, extent));
        reports.push(report);
    }
    let bp = blueprint::blueprint_of(Tabs::new(tabs), "time");
    blueprint::send_built(&rec, APPLICATION, bp, p).map_err(|e| err(&e))?;
    rec.flush_blocking().map_err(|e| err(&e))?;
    Ok(reports)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_t_quantile_matches_the_tables() {
        // t(0.975, df) from the standard tables (Abramowitz & Stegun 26.10).
        for (df, t) in
            [(1, 12.706), (2, 4.303), (3, 3.182), (5, 2.571), (10, 2.228), (31, 2.040), (120, 1.980)]
        {
            assert!((t975(df) - t).abs() < 1.5e-3, "df {df}: {} against {t}", t975(df));
        }
    }

    #[test]
    fn the_interval_of_a_mean_is_student_s() {
        // Values 1, 2, 3: mean 2, s = 1, half-width t(0.975, 2) / sqrt(3).
        let mut s = Sums::new(1);
        for v in [1.0, 2.0, 3.0, f64::NAN] {
            s.add(0, v);
        }
        let (m, lo, hi) = s.interval(0);
        let h = 4.3027 / 3f64.sqrt();
        assert!((m - 2.0).abs() < 1e-15 && (lo - (2.0 - h)).abs() < 1e-12 && (hi - (2.0 + h)).abs() < 1e-12);
    }

    #[test]
    fn times_are_matched_to_the_reference_within_the_tolerance() {
        let r = [0.0, 0.1, 0.2, 0.3];
        assert_eq!(matches(&r, &[0.1 + 1e-12, 0.25, 0.3], 1e-9), vec![Some(1), None, Some(3)]);
    }
}
