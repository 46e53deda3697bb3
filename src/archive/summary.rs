//! The run's figures, collected from the per-step records and written as JSON.

use serde::{Deserialize, Serialize};

use cablesim_core::loops::LoopRecord;
use cablesim_run::{Outcome, RunContext, Sink, SinkError, Status, StepRecord};
use cablesim_scenes::Scene;

/// Everything `--summary` writes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunSummary {
    /// Run name.
    pub name: String,
    /// cablesim version.
    pub version: String,
    /// Full configuration.
    pub config: Scene,
    /// How the run ended.
    pub status: Status,
    /// Failure message, when diverged.
    pub error: Option<String>,
    /// Steps accepted.
    pub steps: u64,
    /// Simulated time reached.
    pub time: f64,
    /// Wall time of the step loop (solve plus every sink), seconds.
    pub wall_seconds: f64,
    /// Smallest cell stretch over the run, and the step where it occurred.
    pub lambda_min: f64,
    /// Step of `lambda_min`.
    pub lambda_min_step: u64,
    /// Largest cell stretch over the run.
    pub lambda_max: f64,
    /// Step of `lambda_max`.
    pub lambda_max_step: u64,
    /// Every loop that formed, with the steps it formed and closed.
    pub loops: Vec<LoopRecord>,
    /// Loop events (formations + closings).
    pub loop_events: usize,
    /// `E_T` at the initial level.
    pub initial_energy: f64,
    /// `E_T` at the last level.
    pub final_energy: f64,
    /// Largest `E_T` over the run.
    pub max_energy: f64,
    /// Dissipated energy D at the end.
    pub dissipated: f64,
    /// Pressure work W_p at the end.
    pub pressure_work: f64,
    /// Work of the prescribed ends at the end.
    pub boundary_work: f64,
    /// Work of body forces at the end.
    pub source_work: f64,
    /// Budget error `E_T + D - W_p - W_b - W_s - E_T(0)` at the end.
    pub energy_budget_error: f64,
    /// Largest |budget error| over the run.
    pub energy_budget_error_max: f64,
    /// Largest |budget error| relative to the largest of E_T(0), max E_T and the work put in.
    pub energy_budget_error_relative: f64,
    /// Mean inner iterations per step.
    pub inner_iterations_mean: f64,
    /// Largest inner iterations in one step.
    pub inner_iterations_max: u32,
    /// Residual evaluations in all.
    pub residual_evals: u64,
    /// Largest final (accepted) inner residual over the run.
    pub final_residual_max: f64,
    /// Mean pseudo-time step (RK inner solver only).
    pub dt_star_mean: Option<f64>,
    /// The largest local error estimate of a step (positions, cable lengths), its step and
    /// the estimates' sum over the run (a bound-like measure of the time error put in;
    /// `None` when no step had one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error_estimate: Option<ErrorEstimate>,
    /// An adaptive run's steps: their sizes and the attempts rejected (`None`: fixed steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_sizes: Option<StepSizes>,
    /// Messages written to the MCAP archive per topic (empty without an archive).
    #[serde(default)]
    pub archive_messages: std::collections::BTreeMap<String, u64>,
    /// A resumed run (`cablesim resume`): the checkpoint step it continued from.  Every
    /// figure above still covers the whole run, except `wall_seconds` (the resumed part's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed_from_step: Option<u64>,
}

/// The local error estimates of a run's steps, summed up.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ErrorEstimate {
    /// The largest estimate.
    pub max: f64,
    /// Its step.
    pub max_step: u64,
    /// The sum over the steps that have one.
    pub sum: f64,
    /// Steps with an estimate.
    pub steps: u64,
}

/// The sizes of an adaptive run's accepted steps.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepSizes {
    /// The smallest step and its step number.
    pub min: f64,
    /// Its step.
    pub min_step: u64,
    /// The largest step.
    pub max: f64,
    /// Its step.
    pub max_step: u64,
    /// The mean step (time over steps).
    pub mean: f64,
    /// Attempts rejected in all (estimate above the tolerance, failed inner solve, the
    /// leapfrog's stability limit).
    pub rejected: u64,
}

/// Collects a [`RunSummary`].
#[derive(Debug, Default)]
pub struct SummarySink {
    name: String,
    config: Option<Scene>,
    lmin: (f64, u64),
    lmax: (f64, u64),
    iters: u64,
    iters_max: u32,
    evals: u64,
    res_max: f64,
    budget_max: f64,
    e_max: f64,
    e0: f64,
    dts_sum: f64,
    dts_n: u64,
    events: usize,
    est: Option<ErrorEstimate>,
    sizes: Option<StepSizes>,
    adaptive: bool,
    /// The summary, once the run has finished.
    pub summary: Option<RunSummary>,
}

impl Sink for SummarySink {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        self.name = ctx.name.to_string();
        self.config = Some(ctx.config.clone());
        self.adaptive = ctx.config.numerics.adaptive.is_some();
        self.lmin = (initial.stats.lambda_min, 0);
        self.lmax = (initial.stats.lambda_max, 0);
        self.e0 = initial.stats.energy.total;
        self.e_max = self.e0;
        Ok(())
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let st = &r.stats;
        if st.lambda_min < self.lmin.0 {
            self.lmin = (st.lambda_min, st.step);
        }
        if st.lambda_max > self.lmax.0 {
            self.lmax = (st.lambda_max, st.step);
        }
        self.iters += st.inner_iterations as u64;
        self.iters_max = self.iters_max.max(st.inner_iterations);
        self.evals += st.residual_evals as u64;
        self.res_max = self.res_max.max(st.final_residual);
        self.budget_max = self.budget_max.max(st.energy.budget_error.abs());
        self.e_max = self.e_max.max(st.energy.total);
        if let Some(d) = st.dt_star {
            self.dts_sum += d;
            self.dts_n += 1;
        }
        self.events += r.loop_events.len();
        if let Some(e) = st.error_estimate {
            let acc = self.est.get_or_insert(ErrorEstimate { max: e, max_step: st.step, sum: 0.0, steps: 0 });
            if e > acc.max {
                (acc.max, acc.max_step) = (e, st.step);
            }
            acc.sum += e;
            acc.steps += 1;
        }
        if self.adaptive {
            let z = self.sizes.get_or_insert(StepSizes {
                min: st.dt,
                min_step: st.step,
                max: st.dt,
                max_step: st.step,
                mean: 0.0,
                rejected: 0,
            });
            if st.dt < z.min {
                (z.min, z.min_step) = (st.dt, st.step);
            }
            if st.dt > z.max {
                (z.max, z.max_step) = (st.dt, st.step);
            }
            z.rejected += st.rejected as u64;
        }
        Ok(())
    }

    /// The summary takes the step statistics alone.
    fn reads_states(&self) -> bool {
        false
    }

    fn finish(&mut self, o: &Outcome, _last: &StepRecord) -> Result<(), SinkError> {
        let e = o.energy;
        let scale = self
            .e0
            .max(self.e_max)
            .max(e.pressure_work.abs() + e.boundary_work.abs() + e.source_work.abs())
            .max(f64::MIN_POSITIVE);
        let steps = o.steps.max(1);
        self.summary = Some(RunSummary {
            name: self.name.clone(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.config.clone().expect("start() ran"),
            status: o.status,
            error: o.error.as_ref().map(|e| e.to_string()),
            steps: o.steps,
            time: o.time,
            wall_seconds: o.wall_seconds,
            lambda_min: self.lmin.0,
            lambda_min_step: self.lmin.1,
            lambda_max: self.lmax.0,
            lambda_max_step: self.lmax.1,
            loops: o.loops.clone(),
            loop_events: self.events,
            initial_energy: self.e0,
            final_energy: e.total,
            max_energy: self.e_max,
            dissipated: e.dissipated,
            pressure_work: e.pressure_work,
            boundary_work: e.boundary_work,
            source_work: e.source_work,
            energy_budget_error: e.budget_error,
            energy_budget_error_max: self.budget_max,
            energy_budget_error_relative: self.budget_max / scale,
            inner_iterations_mean: self.iters as f64 / steps as f64,
            inner_iterations_max: self.iters_max,
            residual_evals: self.evals,
            final_residual_max: self.res_max,
            dt_star_mean: (self.dts_n > 0).then(|| self.dts_sum / self.dts_n as f64),
            error_estimate: self.est,
            step_sizes: self.sizes.map(|z| StepSizes { mean: o.time / steps as f64, ..z }),
            archive_messages: Default::default(),
            resumed_from_step: None,
        });
        Ok(())
    }
}

impl RunSummary {
    /// Writes the summary as pretty JSON, whole or not at all: into `.NAME.partial-PID`
    /// beside it, then renamed to `path` (an earlier summary there deleted just before).  A
    /// run killed while it writes leaves no empty or half summary, which `resume` would take
    /// for the sign of a finished run.  (Not
    /// synced: a kill does not lose the page cache, and on ext4 an fsync here commits the
    /// journal, which waits for the recording's and the archive's data: 0.1 s at the end of
    /// the main job.)  A path that is not a regular file (`--summary /dev/stdout`, a pipe, a
    /// symlink) is written through, as given.
    pub fn write_json(&self, path: &std::path::Path) -> Result<(), SinkError> {
        let io = |source| SinkError::Io { sink: "summary", source };
        let mut text = serde_json::to_string_pretty(self)
            .map_err(|e| SinkError::Backend { sink: "summary", source: Box::new(e) })?;
        text.push('\n');
        let regular = match std::fs::symlink_metadata(path) {
            Ok(m) => m.is_file(),
            Err(e) => e.kind() == std::io::ErrorKind::NotFound,
        };
        let (Some(name), true) = (path.file_name(), regular) else {
            return std::fs::write(path, text).map_err(io);
        };
        let tmp = path.with_file_name(format!(".{}.partial-{}", name.to_string_lossy(), std::process::id()));
        // An earlier summary is deleted before the rename rather than renamed over: ext4
        // (`auto_da_alloc`) writes a file's data back to the disk when it replaces another by
        // a rename, which is I/O a short run waits for (the peer comparison's runs rewrite
        // their summaries: `bench/results/`, "summary replacement").  The summary is missing for the microseconds in between, which a
        // resume treats as an unfinished run, as it must treat a kill at any other moment
        // before the rename.
        let written = std::fs::write(&tmp, text)
            .and_then(|()| match std::fs::remove_file(path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
                _ => Ok(()),
            })
            .and_then(|()| std::fs::rename(&tmp, path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        written.map_err(io)
    }

    /// Whether `path` holds a whole summary (one a finished run wrote): a JSON object.  (Any
    /// complete JSON is whole, the write being atomic; not its fields, which another version
    /// of cablesim may name differently.)
    pub fn is_whole(path: &std::path::Path) -> bool {
        std::fs::read_to_string(path)
            .is_ok_and(|t| serde_json::from_str::<serde_json::Value>(&t).is_ok_and(|v| v.is_object()))
    }
}
