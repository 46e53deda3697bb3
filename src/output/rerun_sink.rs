//! The Rerun recording: the cable as a line strip coloured by stretch, the stretch profile,
//! scalar series (never decimated), inner residuals on their own timeline, loop events on
//! the timeline, a per-scene default blueprint, and the configuration as recording
//! properties.  Timelines: `step` (sequence), `time` (simulation time), `inner` (global
//! inner-iteration counter).  Wall-clock `log_time` is off.
//!
//! Entities:
//! * `cable` (segments coloured by stretch), `cable/loops` (loops highlighted while they
//!   exist), `cable/reference` (the scene's reference solution, when it has one);
//! * `stretch/profile` (lam against S), `stretch/min`, `stretch/max`;
//! * `energy/E_T`, `energy/D`, `energy/W_p`, `energy/W_b`, `energy/budget_error`;
//! * `solver/iterations`, `solver/final_residual`, `solver/residual` (every iteration);
//! * `reference/l1_error` (logged steps, scenes with a reference solution);
//! * `loops/count`, `loops/state` (state lane: "looping" / "none"), `events` (WARN text log).

use rerun::blueprint::{
    Blueprint, Horizontal, StateTimelineView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, RecordingStreamBuilder, TimeColumn};

use std::sync::Arc;

use crate::core::loops::LoopEvent;
use crate::core::model::V2;
use crate::core::stepper::StepStats;
use crate::output::style::{loop_event_text, run_properties, stretch_color};
use crate::output::topics::APPLICATION_ID;
use crate::run::{Outcome, RunContext, Sink, SinkError, StepRecord};
use crate::scenes::Reference;

use super::proto;

fn err(e: impl std::error::Error + Send + Sync + 'static) -> SinkError {
    SinkError::Backend { sink: "rerun", source: Box::new(e) }
}

/// Where the recording goes besides (or instead of) the file.
#[derive(Debug, Clone, Default)]
pub struct RerunTargets {
    /// The `.rrd` file, if any.
    pub file: Option<std::path::PathBuf>,
    /// Spawn a viewer and stream to it.
    pub spawn: bool,
    /// Stream to a viewer at this URL (`rerun+http://host:port/proxy`).
    pub connect: Option<String>,
}

/// The scalar series, one value per step, batched into `send_columns` calls.
const SERIES: [&str; 11] = [
    "stretch/min",
    "stretch/max",
    "energy/E_T",
    "energy/D",
    "energy/W_p",
    "energy/W_b",
    "energy/budget_error",
    "solver/iterations",
    "solver/final_residual",
    "loops/count",
    "solver/residual_evals",
];

/// One step's scalar values, in the order of [`SERIES`].
pub type SeriesRow = [f64; 11];

/// Builds the row of [`SERIES`] values of a step from its figures.
pub fn series_row(st: &StepStats) -> SeriesRow {
    let d = proto::StepDiagnostics::from(st);
    [
        d.lambda_min,
        d.lambda_max,
        d.total_energy,
        d.dissipated,
        d.pressure_work,
        d.boundary_work,
        d.budget_error,
        d.inner_iterations as f64,
        d.final_residual,
        d.loops as f64,
        d.residual_evals as f64,
    ]
}

/// Logs cablesim records into a recording stream.
struct RerunLogger {
    rec: RecordingStream,
    steps: Vec<i64>,
    times: Vec<f64>,
    rows: Vec<SeriesRow>,
    res_inner: Vec<i64>,
    res_steps: Vec<i64>,
    res_times: Vec<f64>,
    res_values: Vec<f64>,
    inner_counter: i64,
    looping: Option<bool>,
}

/// Default layout: cable and stretch views on the left, energy, residual and loop lanes on
/// the right, the event log below.
fn blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Vertical::new([
            rerun::blueprint::Spatial2DView::new("Cable").with_origin("/cable").into(),
            rerun::blueprint::Spatial2DView::new("Stretch profile lam(S)")
                .with_origin("/stretch/profile")
                .into(),
        ])
        .with_row_shares([3.0, 2.0])
        .into(),
        Vertical::new([
            TimeSeriesView::new("Stretch min / max")
                .with_origin("/stretch")
                .with_contents(["/stretch/min", "/stretch/max"])
                .into(),
            TimeSeriesView::new("Energy").with_origin("/energy").into(),
            TimeSeriesView::new("Error against the reference").with_origin("/reference").into(),
            TimeSeriesView::new("Inner residual").with_origin("/solver").into(),
            StateTimelineView::new("Loops").with_origin("/loops/state").into(),
            TextLogView::new("Events").with_origin("/events").into(),
        ])
        .with_row_shares([2.0, 2.0, 1.0, 2.0, 1.0, 2.0])
        .into(),
    ]))
    .with_auto_views(false)
    .with_time_panel(TimePanel::new().with_timeline("step"))
}

impl RerunLogger {
    /// Opens the recording for a run named `name` with the given targets.
    fn open(
        name: &str,
        targets: &RerunTargets,
        properties: &[(&'static str, String)],
        study: Option<&StudyRecording>,
    ) -> Result<Self, SinkError> {
        use rerun::sink::{FileSink, GrpcSink, LogSink};
        // A file-only recording is chunked by row count alone (no time-based flush), so the
        // same sequence of log calls gives the same chunks: a replay reproduces the direct
        // recording chunk for chunk.  Live viewers get the low-latency batcher instead.
        let live = targets.spawn || targets.connect.is_some();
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
        let builder = RecordingStreamBuilder::new(app)
            .batcher_config(batcher)
            .recording_id(name)
            .send_properties(true)
            .recording_name(name)
            .recording_started(0i64)
            .with_blueprint(blueprint());
        // Spawn (and fail) before creating the file, so a missing viewer leaves no empty file.
        let mut url = targets.connect.clone();
        if targets.spawn {
            let info = rerun::spawn(&rerun::SpawnOptions::default()).map_err(err)?;
            url = Some(format!("rerun+http://127.0.0.1:{}/proxy", info.port));
        }
        let mut sinks: Vec<Box<dyn LogSink>> = Vec::new();
        if let Some(f) = &targets.file {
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
        // Series styling (static).
        for (path, name) in [
            ("stretch/min", "lam min"),
            ("stretch/max", "lam max"),
            ("energy/E_T", "E_T"),
            ("energy/D", "D (dissipated)"),
            ("energy/W_p", "W_p (pressure work)"),
            ("energy/W_b", "W_b (end work)"),
            ("energy/budget_error", "E_T + D - W_p - W_b - E_T(0)"),
            ("solver/iterations", "inner iterations"),
            ("solver/final_residual", "final residual"),
            ("solver/residual_evals", "residual evaluations"),
            ("loops/count", "loops"),
            ("reference/l1_error", "L1 error against the reference"),
        ] {
            rec.log_static(path, &rerun::SeriesLines::new().with_names([name])).map_err(err)?;
        }
        rec.log_static(
            "solver/residual",
            &rerun::SeriesPoints::new().with_names(["residual per inner iteration"]),
        )
        .map_err(err)?;
        rec.log_static(
            "loops/state",
            &rerun::StateConfiguration::new()
                .with_values(["none", "looping"])
                .with_colors([0x9E9E9EFFu32, 0xE53935FFu32]),
        )
        .map_err(err)?;
        Ok(RerunLogger {
            rec,
            steps: Vec::with_capacity(1024),
            times: Vec::with_capacity(1024),
            rows: Vec::with_capacity(1024),
            res_inner: Vec::new(),
            res_steps: Vec::new(),
            res_times: Vec::new(),
            res_values: Vec::new(),
            inner_counter: 0,
            looping: None,
        })
    }

    fn at(&self, step: u64, time: f64) {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("time", time);
    }

    /// One step's scalars and inner residuals (buffered, sent in batches).
    fn scalars(&mut self, step: u64, time: f64, row: SeriesRow, residuals: &[f64]) -> Result<(), SinkError> {
        self.steps.push(step as i64);
        self.times.push(time);
        self.rows.push(row);
        for &r in residuals {
            self.res_inner.push(self.inner_counter);
            self.res_steps.push(step as i64);
            self.res_times.push(time);
            self.res_values.push(r);
            self.inner_counter += 1;
        }
        if self.steps.len() >= 1000 {
            self.flush_series()?;
        }
        Ok(())
    }

    /// Sends what is buffered and has the recording written through to its targets, without
    /// waiting (bounded loss: the runner flags a step for this at least every
    /// `--flush-every`).  The chunks are cut here; the flag is archived, so a replay cuts
    /// them at the same steps and rebuilds the same chunks.
    fn flush(&mut self) -> Result<(), SinkError> {
        self.flush_series()?;
        self.rec.flush_async().map_err(err)
    }

    fn flush_series(&mut self) -> Result<(), SinkError> {
        if !self.steps.is_empty() {
            for (k, path) in SERIES.iter().enumerate() {
                self.rec
                    .send_columns(
                        *path,
                        [
                            TimeColumn::new_sequence("step", self.steps.iter().copied()),
                            TimeColumn::new_duration_secs("time", self.times.iter().copied()),
                        ],
                        rerun::Scalars::new(self.rows.iter().map(|r| r[k]))
                            .columns_of_unit_batches()
                            .map_err(err)?,
                    )
                    .map_err(err)?;
            }
        }
        if !self.res_values.is_empty() {
            self.rec
                .send_columns(
                    "solver/residual",
                    [
                        TimeColumn::new_sequence("inner", self.res_inner.iter().copied()),
                        TimeColumn::new_sequence("step", self.res_steps.iter().copied()),
                        TimeColumn::new_duration_secs("time", self.res_times.iter().copied()),
                    ],
                    rerun::Scalars::new(self.res_values.iter().copied())
                        .columns_of_unit_batches()
                        .map_err(err)?,
                )
                .map_err(err)?;
        }
        self.steps.clear();
        self.times.clear();
        self.rows.clear();
        self.res_inner.clear();
        self.res_steps.clear();
        self.res_times.clear();
        self.res_values.clear();
        Ok(())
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
        let segs: Vec<[[f32; 2]; 2]> = (0..n).map(|j| [f(&pts[j]), f(&pts[j + 1])]).collect();
        let colors: Vec<rerun::Color> = stretch
            .iter()
            .map(|&l| {
                let [r, g, b] = stretch_color(l);
                rerun::Color::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
            })
            .collect();
        self.rec
            .log(
                "cable",
                &rerun::LineStrips2D::new(segs)
                    .with_colors(colors)
                    .with_radii([rerun::Radius::new_ui_points(2.0)]),
            )
            .map_err(err)?;
        let strips: Vec<Vec<[f32; 2]>> = loops
            .chunks_exact(2)
            .map(|r| pts[r[0] as usize..=r[1] as usize].iter().map(f).collect())
            .collect();
        self.rec
            .log(
                "cable/loops",
                &rerun::LineStrips2D::new(strips)
                    .with_colors([0xFFD600FFu32])
                    .with_radii([rerun::Radius::new_ui_points(4.0)])
                    .with_draw_order(10.0),
            )
            .map_err(err)?;
        let ds = 1.0 / n as f64;
        let profile: Vec<[f32; 2]> =
            stretch.iter().enumerate().map(|(j, &l)| [((j as f64 + 0.5) * ds) as f32, l as f32]).collect();
        self.rec
            .log(
                "stretch/profile",
                &rerun::LineStrips2D::new([profile, vec![[0.0, 1.0], [1.0, 1.0]]])
                    .with_colors([0x1E88E5FFu32, 0x9E9E9EFFu32])
                    .with_labels(["lam(S)", "lam = 1"]),
            )
            .map_err(err)?;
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
        let r = self.rec.flush_with_timeout(std::time::Duration::from_secs(10));
        self.rec.disconnect();
        r.map_err(err)
    }
}

/// A run of a study: the study's application id (so `rerun DIR/runs/*/*.rrd` opens the
/// runs side by side) and the run's parameters, sent as the recording property
/// [`STUDY_PROPERTIES`].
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
        let lg = self.logger.as_mut().expect("started");
        lg.shape(r.step(), r.time(), s.positions, s.stretch, s.loop_ranges, reference)
    }
}

impl Sink for RerunSink {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        self.logger =
            Some(RerunLogger::open(ctx.name, &self.targets, &run_properties(ctx), self.study.as_ref())?);
        self.reference = ctx.reference.clone();
        self.shape(initial)?;
        let looping = initial.state.is_some_and(|s| !s.loop_ranges.is_empty());
        self.logger.as_mut().expect("opened").set_looping(0, 0.0, looping)
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let lg = self.logger.as_mut().expect("started");
        lg.scalars(r.step(), r.time(), series_row(&r.stats), r.residuals)?;
        for e in r.loop_events {
            lg.loop_event(e)?;
        }
        if r.log_shape {
            self.shape(r)?;
        }
        if r.flush {
            self.logger.as_mut().expect("started").flush()?;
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
        let mut lg = self.logger.take().expect("checked");
        let (text, failed) = o.text();
        lg.outcome(o.steps, o.time, &text, failed)?;
        lg.close()
    }
}
