//! The comparison as a Rerun recording: every bulk series and the shapes in columns
//! (`send_columns`, one call per entity), the events as rows at their times, and its layout.
//!
//! ```text
//! +---------------------------------+--------------------------------------------+
//! | Cables overlaid (y up), loops   | log10 distance to A: max, L2; threshold    |
//! | thick in each run's tint        +----------------------+---------------------+
//! |                                 | lam min per run      | lam max per run     |
//! +---------------------------------+----------------------+----------+----------+
//! | Events: the runs, loop events,  | E_T per run          | loops    | looping  |
//! | threshold crossings             |                      | alive    | lanes    |
//! +---------------------------------+----------------------+----------+----------+
//! ```
//!
//! Everything lives on the `time` timeline (runs with different steps share no `step`).
//! The per-step plots show a window around the cursor, as a run's layout does; the distance
//! plot shows the whole run (one point per common time).

use std::path::Path;

use rerun::blueprint::{ContainerLike, Horizontal, StateTimelineView, TextLogView, Vertical};
use rerun::{RecordingStream, TimeColumn};

use super::{ArchivedRun, CompareReport, Distance};
use crate::blueprint::{self, Props};
use cablesim_core::loops::LoopEventKind;

/// The runs' colours, in order (Material 600 shades), and their names in the view titles.
const COLOURS: [(u32, &str); 6] = [
    (0x1E88E5FF, "blue"),
    (0xE53935FF, "red"),
    (0x43A047FF, "green"),
    (0x8E24AAFF, "purple"),
    (0xFB8C00FF, "orange"),
    (0x00897BFF, "teal"),
];

fn colour(i: usize) -> (u32, &'static str) {
    COLOURS[i % COLOURS.len()]
}

/// `c` mixed with `towards` by `f` (RGBA, the alpha kept).
fn mix(c: u32, towards: u32, f: f64) -> u32 {
    let ch = |v: u32, s: u32| ((v >> s) & 0xFF) as f64;
    let m = |s: u32| ((ch(c, s) * (1.0 - f) + ch(towards, s) * f).round() as u32) << s;
    m(24) | m(16) | m(8) | (c & 0xFF)
}

/// A loop's highlight: the run's colour turned towards yellow.
fn loop_tint(c: u32) -> u32 {
    mix(c, 0xFFD600FF, 0.55)
}

/// The distances' L2 line: the run's colour, lighter.
fn l2_tint(c: u32) -> u32 {
    mix(c, 0xFFFFFFFF, 0.5)
}

/// log10 of a distance; an exact 0 (identical runs) is left out of the plot (NaN).
fn log10(d: f64) -> f64 {
    if d > 0.0 {
        d.log10()
    } else {
        f64::NAN
    }
}

fn time(ts: impl IntoIterator<Item = f64>) -> [TimeColumn; 1] {
    [TimeColumn::new_duration_secs("time", ts)]
}

fn scalars(
    rec: &RecordingStream,
    entity: &str,
    ts: &[f64],
    vs: impl IntoIterator<Item = f64>,
) -> rerun::RecordingStreamResult<()> {
    rec.send_columns(entity, time(ts.iter().copied()), rerun::Scalars::new(vs).columns_of_unit_batches()?)
}

fn style(rec: &RecordingStream, entity: &str, name: &str, c: u32) -> rerun::RecordingStreamResult<()> {
    rec.log_static(entity, &rerun::SeriesLines::new().with_names([name]).with_colors([c]))
}

/// One run's shapes (and its loops) and per-step series.
fn log_run(rec: &RecordingStream, i: usize, r: &ArchivedRun) -> rerun::RecordingStreamResult<()> {
    let (c, _) = colour(i);
    let l = &r.label;
    let cable = format!("cable/{l}");
    rec.log_static(
        cable.as_str(),
        &rerun::LineStrips2D::update_fields()
            .with_colors([c])
            .with_radii([rerun::Radius::new_ui_points(1.5)]),
    )?;
    let loops = format!("cable/{l}/loops");
    rec.log_static(
        loops.as_str(),
        &rerun::LineStrips2D::update_fields()
            .with_colors([loop_tint(c)])
            .with_radii([rerun::Radius::new_ui_points(4.0)])
            .with_draw_order(10.0 + i as f32),
    )?;
    let ts: Vec<f64> = r.shapes.iter().map(|s| s.time).collect();
    let strip = |s: &super::Shape, a: usize, b: usize| -> Vec<[f32; 2]> {
        (a..=b).map(|k| [s.x[k] as f32, s.y[k] as f32]).collect()
    };
    rec.send_columns(
        cable.as_str(),
        time(ts.iter().copied()),
        rerun::LineStrips2D::update_fields()
            .with_strips(r.shapes.iter().map(|s| strip(s, 0, s.x.len() - 1)))
            .columns_of_unit_batches()?,
    )?;
    let mut strips = Vec::new();
    let mut counts = Vec::new();
    for s in &r.shapes {
        let before = strips.len();
        strips.extend(s.loops.chunks_exact(2).map(|q| strip(s, q[0] as usize, q[1] as usize)));
        counts.push(strips.len() - before);
    }
    rec.send_columns(
        loops.as_str(),
        time(ts.iter().copied()),
        rerun::LineStrips2D::update_fields().with_strips(strips).columns(counts)?,
    )?;
    let t: Vec<f64> = r.series.iter().map(|x| x[0]).collect();
    for (k, what) in [(1, "lam_min"), (2, "lam_max"), (3, "E_T"), (4, "loops")] {
        let e = format!("runs/{l}/{what}");
        style(rec, &e, &format!("{l} {what}"), c)?;
        scalars(rec, &e, &t, r.series.iter().map(|x| x[k]))?;
    }
    // The looping lane: a state change at each event that changes it.
    let lane = format!("looping/{l}");
    rec.log_static(
        lane.as_str(),
        &rerun::StateConfiguration::new().with_values(["none", "looping"]).with_colors([0x9E9E9EFFu32, c]),
    )?;
    let mut state = None;
    let first = r.shapes[0].loops.is_empty();
    for (t, looping) in
        std::iter::once((r.shapes[0].time, !first)).chain(r.events.iter().map(|e| (e.time, e.loops_now > 0)))
    {
        if state != Some(looping) {
            rec.set_duration_secs("time", t);
            rec.log(lane.as_str(), &rerun::StateChange::single(if looping { "looping" } else { "none" }))?;
            state = Some(looping);
        }
    }
    Ok(())
}

/// The events: what each run is, where the scenes differ, the loop events, the threshold
/// crossings.
fn log_events(
    rec: &RecordingStream,
    runs: &[ArchivedRun],
    report: &CompareReport,
) -> rerun::RecordingStreamResult<()> {
    let t0 = runs.iter().map(|r| r.shapes[0].time).fold(f64::INFINITY, f64::min);
    rec.set_duration_secs("time", t0);
    for line in &report.runs {
        rec.log("events", &rerun::TextLog::new(line.as_str()).with_level(rerun::TextLogLevel::INFO))?;
    }
    for d in &report.differences {
        let text = format!("differs ({}): {} = {}", d.kind, d.key, d.values.join(" / "));
        rec.log("events", &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::DEBUG))?;
    }
    let mut events: Vec<(f64, String, &str)> = Vec::new();
    for r in runs {
        for e in &r.events {
            let what = match e.kind {
                LoopEventKind::Formed => "formed",
                LoopEventKind::Closed => "closed",
            };
            let text = format!(
                "[{}] loop {} {what} at t = {:.4}, S = {:.3} .. {:.3} ({} alive)",
                r.label, e.id, e.time, e.s_start, e.s_end, e.loops_now
            );
            let level = if e.kind == LoopEventKind::Formed {
                rerun::TextLogLevel::WARN
            } else {
                rerun::TextLogLevel::INFO
            };
            events.push((e.time, text, level));
        }
    }
    for p in &report.pairs {
        if let Some(t) = p.threshold_time {
            let text = format!(
                "[{} vs {}] the distance reaches {:e} at t = {t:.4}",
                p.run, p.against, report.threshold
            );
            events.push((t, text, rerun::TextLogLevel::ERROR));
        }
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, text, level) in events {
        rec.set_duration_secs("time", t);
        rec.log("events", &rerun::TextLog::new(text).with_level(level))?;
    }
    Ok(())
}

/// The bounding box of every shape (paper coordinates).
fn extent(runs: &[ArchivedRun]) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY];
    for s in runs.iter().flat_map(|r| &r.shapes) {
        for (x, y) in s.x.iter().zip(&s.y).filter(|(x, y)| x.is_finite() && y.is_finite()) {
            b = [b[0].min(*x), b[1].max(*x), b[2].min(*y), b[3].max(*y)];
        }
    }
    if b[0].is_finite() {
        b
    } else {
        [0.0, 1.0, -0.5, 0.5]
    }
}

/// The titles name the colours (legends cover the curves).
fn legend(runs: &[ArchivedRun], from: usize) -> String {
    runs.iter()
        .enumerate()
        .skip(from)
        .map(|(i, r)| format!("{} {}", r.label, colour(i).1))
        .collect::<Vec<_>>()
        .join(", ")
}

fn layout(runs: &[ArchivedRun]) -> (rerun::blueprint::Blueprint, Props) {
    let mut p = Props::default();
    let dt = runs.iter().map(|r| r.scene.numerics.dt).fold(0.0, f64::max);
    let w = blueprint::window(dt);
    let per_run = |what: &str| runs.iter().map(|r| format!("/runs/{}/{what}", r.label)).collect::<Vec<_>>();
    let view = |p: &mut Props, title: String, what: &str| {
        let c = per_run(what);
        let c: Vec<&str> = c.iter().map(String::as_str).collect();
        blueprint::series(p, &title, &c, Some(&w), None)
    };
    let all = legend(runs, 0);
    let cable = blueprint::cable_view(
        &mut p,
        &format!("Cables (y up): {all}; loops thick, tinted yellow"),
        &["/cable/**"],
        blueprint::frame_around(extent(runs)),
    );
    let events: ContainerLike =
        TextLogView::new("Events: runs, differences, loops, threshold").with_origin("/events").into();
    let left = Vertical::new([cable, events]).with_row_shares([3.0, 1.3]);
    let distance = blueprint::series(
        &mut p,
        &format!("log10 distance to A, cable lengths: max ({}), L2 lighter; threshold grey", legend(runs, 1)),
        &["/distance/**"],
        None,
        None,
    );
    let stretch = Horizontal::new([
        view(&mut p, format!("lam min: {all}"), "lam_min"),
        view(&mut p, format!("lam max: {all}"), "lam_max"),
    ]);
    let lanes: ContainerLike =
        StateTimelineView::new(format!("Looping: {all}")).with_origin("/looping").into();
    let energy = Horizontal::new([
        view(&mut p, format!("E_T: {all}"), "E_T"),
        view(&mut p, format!("Loops alive: {all}"), "loops"),
        lanes,
    ])
    .with_column_shares([1.4, 1.0, 1.0]);
    let right = Vertical::new([distance, stretch.into(), energy.into()]).with_row_shares([1.3, 1.0, 1.0]);
    let root = Horizontal::new([left.into(), right.into()]).with_column_shares([1.0, 1.5]);
    (blueprint::blueprint_of(root, "time"), p)
}

/// The application id of comparison recordings.
pub const APPLICATION: &str = "cablesim-compare";

/// Writes the comparison's recording to `path`.
pub fn write_recording(
    path: &Path,
    runs: &[ArchivedRun],
    report: &CompareReport,
    distances: &[Vec<Distance>],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let go = || -> rerun::RecordingStreamResult<RecordingStream> {
        let name = runs.iter().map(|r| r.name.as_str()).collect::<Vec<_>>().join(" vs ");
        let rec = rerun::RecordingStreamBuilder::new(APPLICATION).recording_name(name).save(path)?;
        rec.set_log_time_enabled(false);
        rec.log_static("cable", &rerun::Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        for (i, r) in runs.iter().enumerate() {
            log_run(&rec, i, r)?;
        }
        for (k, (p, d)) in report.pairs.iter().zip(distances).enumerate() {
            let (c, _) = colour(k + 1);
            let ts: Vec<f64> = d.iter().map(|x| x.t).collect();
            let (max, l2) = (format!("distance/{}/log10_max", p.run), format!("distance/{}/log10_l2", p.run));
            style(&rec, &max, &format!("{} max", p.run), c)?;
            scalars(&rec, &max, &ts, d.iter().map(|x| log10(x.max)))?;
            style(&rec, &l2, &format!("{} L2", p.run), l2_tint(c))?;
            scalars(&rec, &l2, &ts, d.iter().map(|x| log10(x.l2)))?;
        }
        let span = report
            .pairs
            .iter()
            .map(|p| p.span)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, s| (a.0.min(s.0), a.1.max(s.1)));
        style(&rec, "distance/threshold", "threshold", 0x9E9E9EFF)?;
        scalars(&rec, "distance/threshold", &[span.0, span.1], [report.threshold.log10(); 2])?;
        log_events(&rec, runs, report)?;
        let (bp, props) = layout(runs);
        blueprint::send_built(&rec, APPLICATION, bp, props)?;
        Ok(rec)
    };
    let rec = go().map_err(|e| err(&e))?;
    rec.flush_blocking().map_err(|e| err(&e))
}
