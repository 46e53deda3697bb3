//! The Rerun recording: the cable as a line strip coloured by stretch (drawn with y up), the
//! stretch profile as a bar chart, scalar series (never decimated), the inner residuals in
//! log10 (each step's history as a bar chart, every iteration on the `inner` timeline), loop
//! events on the timeline, a per-scene default layout ([`crate::blueprint`]), and the
//! configuration as recording properties.  Timelines: `step` (sequence), `time` (simulation
//! time), `inner` (global inner-iteration counter).  Wall-clock `log_time` is off; the
//! recording's start time is the run's (archived, so a replay has the same).
//!
//! Entities (positions in paper coordinates; `cable` carries a static mirror transform so
//! that the 2D view, whose y axis points down, shows y up):
//! * `cable` (segments coloured by stretch), `cable/loops` (loops highlighted while they
//!   exist, with loop detection), `cable/reference` (the scene's reference solution, when it
//!   has one);
//! * `stretch/profile` (bar chart of lam over the cells, abscissa S), `stretch/min`,
//!   `stretch/max`, `stretch/half` (the lam = 0.5 line, two points);
//! * `energy/E_T`, `energy/D`, `energy/W_p`, `energy/W_b` (when an end is prescribed to
//!   move), `energy/budget_relative`
//!   (`E_T + D - W - E_T(0)` over `max(E_T(0), |W|)`, the watchdog's scale);
//! * `solver/iterations`, `solver/log10_final_residual` (per step),
//!   `solver/convergence` (bar chart: this step's log10 residual per iteration, index 0 the
//!   predictor), `solver/log10_residual` (every iteration, `inner` timeline only);
//! * `accuracy/log10_local_error` (per step, every scheme: log10 of the step's local error
//!   estimate in the positions, `StepStats::error_estimate`);
//! * `reference/l1_error` (logged steps, scenes with a reference solution);
//! * `loops/count`, `loops/state` (state lane: "looping" / "none"), with loop detection;
//!   `events` (WARN text log).

use rerun::{RecordingStream, RecordingStreamBuilder, TimeColumn};

use std::sync::Arc;

use crate::blueprint::{self, Layout};
use cablesim_archive::style::{loop_event_text, run_properties, stretch_rgb8};
use cablesim_archive::topics::APPLICATION_ID;
use cablesim_core::loops::LoopEvent;
use cablesim_core::model::V2;
use cablesim_core::stepper::StepStats;
use cablesim_run::watchdog::ENERGY_SCALE_FLOOR;
use cablesim_run::{Outcome, RunContext, Sink, SinkError, StepRecord};
use cablesim_scenes::Reference;

use super::proto;

mod columns;
use columns::{Shapes, SHAPE_BATCH};

fn err(e: impl std::error::Error + Send + Sync + 'static) -> SinkError {
    SinkError::Backend { sink: "rerun", source: Box::new(e) }
}

/// Where a spawned viewer listens unless told otherwise: this machine only.  The Rerun
/// CLI's own default is every interface (0.0.0.0), and its gRPC proxy hands the run's stream
/// to any viewer that connects.
pub const LOOPBACK: std::net::IpAddr = std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST);

/// Where the recording goes besides (or instead of) the file.
#[derive(Debug, Clone, Default)]
pub struct RerunTargets {
    /// The `.rrd` file, if any.
    pub file: Option<std::path::PathBuf>,
    /// Spawn a viewer and stream to it.
    pub spawn: bool,
    /// The address the spawned viewer listens on (`None`: [`LOOPBACK`], this machine only).
    pub bind: Option<std::net::IpAddr>,
    /// Stream to a viewer at this URL (`rerun+http://host:port/proxy`).
    pub connect: Option<String>,
}

/// The scalar series, one value per step, batched into `send_columns` calls.
///
/// The residual evaluations per step are left to the archive (`/diagnostics`): the
/// iterations say the same for Newton, and the logging budget went to each step's
/// convergence history instead.
const SERIES: [&str; 12] = [
    "stretch/min",
    "stretch/max",
    "energy/E_T",
    "energy/D",
    "energy/W_p",
    "energy/W_b",
    "energy/budget_relative",
    "solver/iterations",
    "solver/log10_final_residual",
    "loops/count",
    "accuracy/log10_local_error",
    "accuracy/log10_dt",
];

/// Steps per batch of the scalar series (see `scalars`).
const SERIES_BATCH: usize = 4096;

/// Index of `loops/count` in [`SERIES`] (not logged without loop detection).
const LOOPS_COUNT: usize = 9;
/// Indices of the inner solver's series in [`SERIES`] (not logged for the explicit scheme).
const SOLVER: [usize; 2] = [7, 8];
/// Index of `energy/W_b` in [`SERIES`] (not logged when neither end is prescribed to move:
/// fixed and free ends do no work).
const END_WORK: usize = 5;
/// Index of `accuracy/log10_dt` in [`SERIES`] (logged only for adaptive steps).
const STEP_SIZE: usize = 11;

/// One step's scalar values, in the order of `SERIES`.
pub type SeriesRow = [f64; 12];

/// log10 of a residual; a zero residual (the initial level has none) is left out of the
/// plots (NaN).
fn log10(r: f64) -> f64 {
    if r > 0.0 {
        r.log10()
    } else {
        f64::NAN
    }
}

/// The energy budget error relative to the energy put in: `E_T(0)` (recovered from the step's
/// own figures, so a replay computes the same) or the work done, whichever is larger, with
/// the watchdog's floor.
pub fn budget_relative(st: &StepStats) -> f64 {
    let e = &st.energy;
    let work = e.pressure_work.abs() + e.boundary_work.abs() + e.source_work.abs();
    let e0 = e.total + e.dissipated - e.pressure_work - e.boundary_work - e.source_work - e.budget_error;
    e.budget_error / e0.abs().max(work).max(ENERGY_SCALE_FLOOR)
}

/// Builds the row of `SERIES` values of a step from its figures.
pub fn series_row(st: &StepStats) -> SeriesRow {
    let d = proto::StepDiagnostics::from(st);
    [
        d.lambda_min,
        d.lambda_max,
        d.total_energy,
        d.dissipated,
        d.pressure_work,
        d.boundary_work,
        budget_relative(st),
        d.inner_iterations as f64,
        log10(d.final_residual),
        d.loops as f64,
        st.error_estimate.map_or(f64::NAN, log10),
        log10(st.dt),
    ]
}

/// Colours of the series: distinct within every view.
const SERIES_STYLE: [(&str, &str, u32); 15] = [
    ("stretch/min", "lam min", 0x1E88E5FF),
    ("stretch/max", "lam max", 0xE53935FF),
    ("stretch/half", "lam = 0.5", 0x757575FF),
    ("energy/E_T", "E_T", 0x6A1B9AFF),
    ("energy/D", "D (dissipated)", 0xEF6C00FF),
    ("energy/W_p", "W_p (pressure work)", 0x2E7D32FF),
    ("energy/W_b", "W_b (end work)", 0x00838FFF),
    ("energy/budget_relative", "(E_T + D - W_p - W_b - W_s - E_T(0)) / max(E_T(0), |W|)", 0xC62828FF),
    ("solver/iterations", "inner iterations", 0x1565C0FF),
    ("solver/log10_final_residual", "log10 final residual", 0xAD1457FF),
    ("solver/log10_residual", "log10 residual per inner iteration", 0x4527A0FF),
    ("loops/count", "loops alive", 0xF57F17FF),
    ("accuracy/log10_local_error", "log10 local error estimate", 0x00897BFF),
    ("accuracy/log10_dt", "log10 step size", 0x5D4037FF),
    ("reference/l1_error", "L1 error against the reference", 0x43A047FF),
];

/// Logs cablesim records into a recording stream.
struct RerunLogger {
    rec: RecordingStream,
    /// The deletion of the earlier run's file, if there was one.
    _replaced: cablesim_archive::replace::Replaced,
    layout: Layout,
    steps: Vec<i64>,
    times: Vec<f64>,
    rows: Vec<SeriesRow>,
    /// Per step: this step's log10 residual history (`solver/convergence`).
    conv: Vec<rerun::components::TensorData>,
    res_inner: Vec<i64>,
    res_values: Vec<f64>,
    inner_counter: i64,
    looping: Option<bool>,
    /// Bounding box of every logged shape (x min, x max, y min, y max).
    extent: [f64; 4],
    /// Every step's largest stretch and relative budget error, thinned to a bounded sample
    /// (the fixed axes of the final layout).
    lam_max: blueprint::AxisSample,
    budget: blueprint::AxisSample,
    lam_lo: f64,
    last: (u64, f64),
    /// What the shapes keep constant is logged (static): widths, the loops' colour and draw
    /// order, the profile's abscissa.
    shape_statics: bool,
    /// Shapes waiting to be sent in columns (see [`Shapes`]).
    shapes: Shapes,
    /// A live viewer is attached (or rows were asked for): each shape goes out as rows when
    /// it is computed (`log_shape_rows`), not in batches of [`SHAPE_BATCH`].
    live: bool,
}

impl RerunLogger {
    /// Opens the recording for a run named `name` with the given targets.
    fn open(
        name: &str,
        targets: &RerunTargets,
        properties: &[(&'static str, String)],
        study: Option<&StudyRecording>,
        started_unix_ns: i64,
        layout: Layout,
    ) -> Result<Self, SinkError> {
        use rerun::sink::{FileSink, GrpcSink, LogSink};
        // A file-only recording is chunked by row count alone (no time-based flush), so the
        // same sequence of log calls gives the same chunks: a replay reproduces the direct
        // recording chunk for chunk.  Live viewers get the low-latency batcher instead.
        let live = targets.spawn || targets.connect.is_some();
        // `CABLESIM_RERUN_SHAPE_ROWS=1` logs a file's shapes as rows too (three `log` calls
        // per shape, merged by the file's batcher), as before they were sent in columns: the
        // benchmark of the viewer's load against the column logging (docs/comparing.md).
        let rows = live || std::env::var_os("CABLESIM_RERUN_SHAPE_ROWS").is_some_and(|v| v == "1");
        let batcher = if live {
            rerun::log::ChunkBatcherConfig::LOW_LATENCY
        } else {
            rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_bytes: u64::MAX,
                flush_num_rows: 128,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            }
        };
        let app = match study {
            Some(st) => rerun::ApplicationId::try_new(st.application_id.as_str()).map_err(err)?,
            None => APPLICATION_ID.into(),
        };
        // The layout is sent once the initial level is logged (see `Sink::start`).
        let builder = RecordingStreamBuilder::new(app)
            .batcher_config(batcher)
            .recording_id(name)
            .send_properties(true)
            .recording_name(name)
            .recording_started(started_unix_ns);
        // Spawn (and fail) before creating the file, so a missing viewer leaves no empty file.
        let mut url = targets.connect.clone();
        if targets.spawn {
            let bind = targets.bind.unwrap_or(LOOPBACK);
            let opts =
                rerun::SpawnOptions { extra_args: vec![format!("--bind={bind}")], ..Default::default() };
            let info = rerun::spawn(&opts).map_err(err)?;
            url = Some(format!("rerun+http://127.0.0.1:{}/proxy", info.port));
        }
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        let mut replaced = cablesim_archive::replace::Replaced::default();
        if let Some(f) = &targets.file {
            replaced = cablesim_archive::replace::make_way(f)
                .map_err(|source| SinkError::Io { sink: "rerun", source })?;
            sinks.push(Box::new(FileSink::new(f).map_err(err)?));
        }
        if let Some(u) = url {
            let uri: rerun::external::re_uri::ProxyUri = u.parse().map_err(err)?;
            sinks.push(Box::new(GrpcSink::new(uri)));
        }
        let rec = builder.set_sinks(sinks).map_err(err)?;
        rec.set_log_time_enabled(false);
        let mut props = rerun::AnyValues::default();
        for (k, v) in properties {
            props = props.with_component::<rerun::components::Text>(*k, [v.as_str()]);
        }
        rec.send_property(APPLICATION_ID, &props).map_err(err)?;
        if let Some(st) = study {
            let mut props = rerun::AnyValues::default();
            for (k, v) in &st.properties {
                let field = rerun::ComponentIdentifier::try_new(k).map_err(err)?;
                props = props.with_component::<rerun::components::Text>(field, [v.as_str()]);
            }
            rec.send_property(STUDY_PROPERTIES, &props).map_err(err)?;
        }
        log_statics(&rec, &layout)?;
        Ok(RerunLogger {
            rec,
            _replaced: replaced,
            layout,
            steps: Vec::with_capacity(1024),
            times: Vec::with_capacity(1024),
            rows: Vec::with_capacity(1024),
            conv: Vec::with_capacity(1024),
            res_inner: Vec::new(),
            res_values: Vec::new(),
            inner_counter: 0,
            looping: None,
            extent: [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
            lam_max: Default::default(),
            budget: Default::default(),
            lam_lo: f64::INFINITY,
            last: (0, 0.0),
            shape_statics: false,
            shapes: Shapes::default(),
            live: rows,
        })
    }

    fn at(&self, step: u64, time: f64) {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("time", time);
    }

    /// The lam = 0.5 line the paper relates loops to: one point at this step.
    fn half_line(&self, step: u64, time: f64) -> Result<(), SinkError> {
        self.at(step, time);
        self.rec.log("stretch/half", &rerun::Scalars::single(0.5)).map_err(err)
    }

    /// One step's scalars and inner residuals (buffered, sent in batches).
    fn scalars(&mut self, step: u64, time: f64, row: SeriesRow, residuals: &[f64]) -> Result<(), SinkError> {
        self.steps.push(step as i64);
        self.times.push(time);
        self.rows.push(row);
        self.lam_max.push(row[1] as f32);
        self.budget.push(row[6] as f32);
        self.lam_lo = self.lam_lo.min(row[0]);
        self.last = (step, time);
        if self.layout.solver {
            let hist: Vec<f32> = residuals.iter().map(|&r| log10(r) as f32).collect();
            self.conv.push(hist.into());
        }
        if self.layout.residuals {
            for &r in residuals {
                self.res_inner.push(self.inner_counter);
                self.res_values.push(log10(r));
                self.inner_counter += 1;
            }
        }
        // 4096 steps per `send_columns` batch (the row count `rerun rrd optimize` compacts
        // to): the web viewer's load time follows the recording's chunk count, not its bytes
        // (measured: `bench/results/HISTORY.md`, "The viewer's responsiveness").  A flush
        // (`--flush-every`) still cuts a batch short.
        if self.steps.len() >= SERIES_BATCH {
            self.flush_series()?;
        }
        Ok(())
    }

    /// The layout for what was logged so far: the cable framed to the bounding box of every
    /// logged shape; once the run is over, the stretch axis fixed to the run's range (clipped
    /// where a short spike would flatten the rest, [`blueprint::robust_axis`]).
    fn send_layout(&mut self, finished: bool) -> Result<(), SinkError> {
        if self.extent[0].is_finite() {
            self.layout.frame = blueprint::frame_around(self.extent);
        }
        if finished {
            // lam min and max share the axis: its top from lam max, its bottom from lam min
            // and the lam = 0.5 line.
            let top = self.lam_max.extremes().1.max(1.0) as f64;
            // The bottom: below lam min and the lam = 0.5 line, with a margin (the line must
            // not sit on the axis).
            let base = if self.lam_lo.is_finite() { self.lam_lo.min(0.5) } else { 0.5 };
            let lo = (base - 0.08 * (top.min(3.0) - base).max(0.5)).max(0.0);
            self.layout.stretch_axis = blueprint::robust_axis(self.lam_max.values(), Some(lo), false)
                .or((top.is_finite() && top > lo).then_some((lo, top + 0.05 * (top - lo))));
            let (b0, b1) = self.budget.extremes();
            let (b0, b1) = (b0.min(0.0), b1.max(0.0));
            let pad = 0.05 * (b1 - b0) as f64;
            self.layout.budget_axis = blueprint::robust_axis(self.budget.values(), None, true)
                .or(((b1 > b0) && pad.is_finite()).then_some((b0 as f64 - pad, b1 as f64 + pad)));
        }
        blueprint::send(&self.rec, &self.layout).map_err(err)
    }

    /// The cable shape: segments coloured by stretch, the stretch profile, live loops
    /// highlighted (`loops`: material ranges as node index ranges), and the reference with
    /// the error against it.
    #[allow(clippy::too_many_arguments)]
    fn shape(
        &mut self,
        step: u64,
        time: f64,
        pts: &[V2],
        stretch: &[f64],
        loops: &[u32],
        reference: Option<(&dyn Reference, f64)>,
    ) -> Result<(), SinkError> {
        self.at(step, time);
        let n = stretch.len();
        let f = |p: &V2| [p.x as f32, p.y as f32];
        if !self.shape_statics {
            // What does not change from shape to shape is static: the segments' and the
            // loops' widths, the loops' colour and draw order, the bars' abscissa (S at the
            // cell centres), widths and colour.
            self.rec
                .log_static(
                    "cable",
                    &rerun::LineStrips2D::update_fields().with_radii([rerun::Radius::new_ui_points(2.0)]),
                )
                .map_err(err)?;
            if self.layout.loops {
                self.rec
                    .log_static(
                        "cable/loops",
                        &rerun::LineStrips2D::update_fields()
                            .with_colors([0xFFD600FFu32])
                            .with_radii([rerun::Radius::new_ui_points(4.0)])
                            .with_draw_order(10.0),
                    )
                    .map_err(err)?;
            }
            let ds = 1.0 / n as f64;
            let centres: Vec<f32> = (0..n).map(|j| ((j as f64 + 0.5) * ds) as f32).collect();
            self.rec
                .log_static(
                    "stretch/profile",
                    &rerun::BarChart::update_fields()
                        .with_abscissa(centres)
                        .with_widths(vec![ds as f32; n])
                        .with_color(0x1E88E5FFu32),
                )
                .map_err(err)?;
            self.shape_statics = true;
        }
        let sh = &mut self.shapes;
        sh.steps.push(step as i64);
        sh.times.push(time);
        sh.segments.extend((0..n).flat_map(|j| {
            let ([x0, y0], [x1, y1]) = (f(&pts[j]), f(&pts[j + 1]));
            [x0, y0, x1, y1]
        }));
        sh.colors.extend(stretch.iter().map(|&l| {
            let [r, g, b] = stretch_rgb8(l);
            rerun::Color::from_rgb(r, g, b)
        }));
        sh.counts.push(n);
        if self.layout.loops {
            let before = sh.loops.len();
            sh.loops.extend(
                loops.chunks_exact(2).map(|r| pts[r[0] as usize..=r[1] as usize].iter().map(f).collect()),
            );
            sh.loop_counts.push(sh.loops.len() - before);
        }
        sh.profiles.push(stretch.iter().map(|&l| l as f32).collect::<Vec<f32>>().into());
        for p in pts {
            self.extent = [
                self.extent[0].min(p.x),
                self.extent[1].max(p.x),
                self.extent[2].min(p.y),
                self.extent[3].max(p.y),
            ];
        }
        if self.live || self.shapes.len() >= SHAPE_BATCH {
            self.flush_shapes()?;
        }
        if let Some((r, l1)) = reference {
            let m = pts.len() - 1;
            let rp: Vec<[f32; 2]> = (0..=m).map(|i| f(&r.position(i as f64 / m as f64, time))).collect();
            self.rec.log("reference/l1_error", &rerun::Scalars::single(l1)).map_err(err)?;
            self.rec
                .log(
                    "cable/reference",
                    &rerun::LineStrips2D::new([rp])
                        .with_colors([0x43A047FFu32])
                        .with_labels([r.describe_short()]),
                )
                .map_err(err)?;
        }
        Ok(())
    }

    /// A loop event: WARN text on the timeline, and the state lane.
    fn loop_event(&mut self, e: &LoopEvent) -> Result<(), SinkError> {
        if !self.layout.loops {
            return Ok(());
        }
        self.at(e.step, e.time);
        let level = rerun::TextLogLevel::WARN;
        self.rec.log("events", &rerun::TextLog::new(loop_event_text(e)).with_level(level)).map_err(err)?;
        self.set_looping(e.step, e.time, e.loops_now > 0)
    }

    /// The looping state lane (logged on changes only).
    fn set_looping(&mut self, step: u64, time: f64, looping: bool) -> Result<(), SinkError> {
        if self.looping != Some(looping) {
            self.at(step, time);
            self.rec
                .log("loops/state", &rerun::StateChange::single(if looping { "looping" } else { "none" }))
                .map_err(err)?;
            self.looping = Some(looping);
        }
        Ok(())
    }

    /// A final text entry with the outcome.
    fn outcome(&mut self, step: u64, time: f64, text: &str, failed: bool) -> Result<(), SinkError> {
        self.at(step, time);
        let level = if failed { rerun::TextLogLevel::ERROR } else { rerun::TextLogLevel::INFO };
        self.rec.log("events", &rerun::TextLog::new(text).with_level(level)).map_err(err)
    }

    /// Sends what is buffered and closes the recording (the RRD footer is written when the
    /// file sink is dropped).
    fn close(mut self) -> Result<(), SinkError> {
        self.flush_series()?;
        self.flush_shapes()?;
        let r = self.rec.flush_with_timeout(std::time::Duration::from_secs(10));
        self.rec.disconnect();
        r.map_err(err)
    }
}

/// A run of a study: the study's application id (so `rerun DIR/runs/*/*.rrd` opens the
/// runs side by side) and the run's parameters, sent as the recording property
/// `study`.
#[derive(Debug, Clone)]
pub struct StudyRecording {
    /// The application id.
    pub application_id: String,
    /// (key, value) pairs.
    pub properties: Vec<(String, String)>,
}

/// The recording-property group of a study run's parameters.
pub const STUDY_PROPERTIES: &str = "study";

/// Writes the Rerun recording of a run (or of its replay: the same records give the same
/// recording).
pub struct RerunSink {
    targets: RerunTargets,
    logger: Option<RerunLogger>,
    reference: Option<Arc<dyn Reference>>,
    study: Option<StudyRecording>,
}

impl RerunSink {
    /// A sink with these targets.
    pub fn new(targets: RerunTargets) -> Self {
        RerunSink { targets, logger: None, reference: None, study: None }
    }

    /// A sink for a study's run.
    pub fn for_study(targets: RerunTargets, study: StudyRecording) -> Self {
        RerunSink { study: Some(study), ..RerunSink::new(targets) }
    }

    fn shape(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let Some(s) = r.state else { return Ok(()) };
        let reference = match (&self.reference, r.reference_error) {
            (Some(re), Some(l1)) => Some((re.as_ref(), l1)),
            _ => None,
        };
        let lg = lg_of(&mut self.logger)?;
        lg.shape(r.step(), r.time(), s.positions, s.stretch, s.loop_ranges, reference)
    }
}

/// The recording's static entries: the series' names and colours (only for the entities the
/// scene logs), the cable's y-up transform, the convergence chart's colour and the loop
/// state's values.
fn log_statics(rec: &rerun::RecordingStream, layout: &Layout) -> Result<(), SinkError> {
    // Series styling (static).
    for (path, name, color) in SERIES_STYLE {
        // Only the entities the scene logs (a static style alone makes an entity).
        let logged = match path {
            "loops/count" => layout.loops,
            "energy/W_b" => layout.end_work,
            "reference/l1_error" => layout.reference,
            "solver/log10_residual" => layout.residuals,
            "solver/iterations" | "solver/log10_final_residual" => layout.solver,
            "accuracy/log10_dt" => layout.adaptive,
            _ => true,
        };
        if !logged {
            continue;
        }
        if path == "solver/log10_residual" {
            rec.log_static(path, &rerun::SeriesPoints::new().with_names([name]).with_colors([color]))
                .map_err(err)?;
        } else {
            rec.log_static(path, &rerun::SeriesLines::new().with_names([name]).with_colors([color]))
                .map_err(err)?;
        }
    }
    // The paper draws y up; Rerun's 2D views draw y down: the cable (and what hangs below
    // it) is mirrored by its transform, its positions stay the paper's.
    rec.log_static("cable", &rerun::Transform3D::from_scale([1.0, -1.0, 1.0])).map_err(err)?;
    if layout.solver {
        rec.log_static("solver/convergence", &rerun::BarChart::update_fields().with_color(0x4527A0FFu32))
            .map_err(err)?;
    }
    if layout.loops {
        rec.log_static(
            "loops/state",
            &rerun::StateConfiguration::new()
                .with_values(["none", "looping"])
                .with_colors([0x9E9E9EFFu32, 0xE53935FFu32]),
        )
        .map_err(err)?;
    }
    Ok(())
}

/// The logger of a started sink (the runner and the archive readers hand records in order:
/// this is the error, not a panic, should one not).
fn lg_of(logger: &mut Option<RerunLogger>) -> Result<&mut RerunLogger, SinkError> {
    logger.as_mut().ok_or_else(|| SinkError::Backend {
        sink: "rerun",
        source: Box::<dyn std::error::Error + Send + Sync>::from("a record before the recording was started"),
    })
}

impl Sink for RerunSink {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        let o = &ctx.config.outputs;
        use cablesim_scenes::spec::EndKind;
        let moves = |k: EndKind| matches!(k, EndKind::Velocity | EndKind::Path | EndKind::Sinusoid);
        let ends = &ctx.config.ends;
        let solver = !ctx.config.numerics.scheme.is_explicit();
        let layout = Layout {
            end_work: moves(ends.left.kind) || moves(ends.right.kind),
            solver,
            adaptive: ctx.config.numerics.adaptive.is_some(),
            // An explicit scheme has no inner iterations to log.
            ..Layout::new(ctx.reference.is_some(), o.loops, o.residuals && solver, ctx.config.numerics.dt)
        };
        let live = self.targets.spawn || self.targets.connect.is_some();
        self.logger = Some(RerunLogger::open(
            ctx.name,
            &self.targets,
            &run_properties(ctx),
            self.study.as_ref(),
            ctx.started_unix_ns,
            layout,
        )?);
        self.reference = ctx.reference.clone();
        self.shape(initial)?;
        let lg = lg_of(&mut self.logger)?;
        if lg.layout.loops {
            let looping = initial.state.is_some_and(|s| !s.loop_ranges.is_empty());
            lg.set_looping(0, 0.0, looping)?;
        }
        lg.half_line(0, 0.0)?;
        if !live {
            // A file gets its layout at the end, framed to the whole run (a file cut by a
            // kill has none: `recover` and `replay` rebuild it with one).
            return Ok(());
        }
        // A live viewer gets it now.  It names the `step` timeline: the initial level goes
        // out first (a viewer would otherwise start on a timeline it does not know yet); the
        // viewer may not be listening yet, hence the bounded wait.
        lg.flush_shapes()?;
        let _ = lg.rec.flush_with_timeout(std::time::Duration::from_secs(2));
        lg.send_layout(false)
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let lg = lg_of(&mut self.logger)?;
        lg.scalars(r.step(), r.time(), series_row(&r.stats), r.residuals)?;
        for e in r.loop_events {
            lg.loop_event(e)?;
        }
        if r.log_shape {
            self.shape(r)?;
        }
        // A live viewer is sent what is buffered at each wall-time flush.  A file's chunks
        // are cut by row counts alone: where the flushes fall depends on the machine's
        // speed, and the recording must not (a fresh, a resumed and a replayed run write the
        // same chunks).  After a kill the archive is the record (`cablesim resume` rewrites
        // the recording from it).
        let lg = lg_of(&mut self.logger)?;
        if r.flush && lg.live {
            lg.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self, o: &Outcome, last: &StepRecord) -> Result<(), SinkError> {
        if self.logger.is_none() {
            return Ok(());
        }
        if last.log_shape {
            self.shape(last)?;
        }
        let Some(mut lg) = self.logger.take() else { return Ok(()) };
        let (text, failed) = o.text();
        lg.outcome(o.steps, o.time, &text, failed)?;
        let (step, time) = lg.last;
        lg.half_line(step, time)?;
        // The final layout: framed to the whole run.
        lg.flush_series()?;
        lg.send_layout(true)?;
        lg.close()
    }
}
