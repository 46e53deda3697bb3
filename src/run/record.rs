//! The record stream: what the runner hands every sink, at the start, after each accepted
//! step and at the end.  A replay rebuilds the same records from an archive, so a direct
//! run and its replay drive the outputs identically.

use std::sync::Arc;

use cablesim_core::energy::EnergySnapshot;
use cablesim_core::loops::{LoopEvent, LoopRecord};
use cablesim_core::model::V2;
use cablesim_core::stepper::{Restart, StepStats};
use cablesim_scenes::reference::Reference;
use cablesim_scenes::Scene;

/// The state of one level.
#[derive(Debug, Clone, Copy)]
pub struct StateView<'a> {
    /// Node positions (N+1).
    pub positions: &'a [V2],
    /// Node velocities (N+1).
    pub velocities: &'a [V2],
    /// Cell stretches (N).
    pub stretch: &'a [f64],
    /// Live loops as node ranges (first, last, first, last, ...); filled where the record
    /// logs the shape or is a checkpoint.
    pub loop_ranges: &'a [u32],
    /// The three older levels the 5-level scheme restarts from; set on checkpoints and
    /// flushed levels.
    pub history: Option<&'a [Vec<V2>]>,
    /// The rest of the stepper's state (accelerations, energy budget, loop tracker, ...);
    /// set with `history`.
    pub restart: Option<&'a Restart>,
}

/// One level's record, the same for every sink.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    /// The step's figures (step 0: the initial level, no inner iterations).
    pub stats: StepStats,
    /// Position-equivalent residual after each inner iteration (index 0: the predictor).
    pub residuals: &'a [f64],
    /// Loop events the step detected.
    pub loop_events: &'a [LoopEvent],
    /// The level's state: always there in a run; in a replay, at the archived steps.
    pub state: Option<StateView<'a>>,
    /// The outputs log the shape of this level (the runner's decimation, `--log-every`;
    /// always at the start, and at the end if the last step was not logged).
    pub log_shape: bool,
    /// This level is a restart checkpoint (its state carries the older levels).
    pub checkpoint: bool,
    /// The outputs write what they buffer through to their files after this level (the
    /// runner's wall-time cadence, [`crate::RunOptions::flush_every`]: what a killed
    /// run can lose), and the level's restart state is kept beside the archive.  Where
    /// these fall depends on the machine's speed, so no output lets them change its data:
    /// the archive closes a chunk, the recording's chunks stay where the step counts put
    /// them.
    pub flush: bool,
    /// L1 profile error against the scene's reference where it has one, on logged shapes.
    pub reference_error: Option<f64>,
}

impl StepRecord<'_> {
    /// Step number.
    pub fn step(&self) -> u64 {
        self.stats.step
    }
    /// Simulation time.
    pub fn time(&self) -> f64 {
        self.stats.time
    }
}

/// An owned copy of a [`StateView`]: what a record's state is when it must outlive the
/// step (a batch handed to a thread, a step read back from an archive).
#[derive(Debug, Clone, Default)]
pub struct OwnedState {
    /// Node positions (N+1).
    pub positions: Vec<V2>,
    /// Node velocities (N+1).
    pub velocities: Vec<V2>,
    /// Cell stretches (N).
    pub stretch: Vec<f64>,
    /// Live loops as node ranges (see [`StateView::loop_ranges`]).
    pub loop_ranges: Vec<u32>,
    /// The three older levels, on checkpoints.
    pub history: Option<Vec<Vec<V2>>>,
    /// The rest of the stepper's state, on checkpoints.
    pub restart: Option<Restart>,
}

impl OwnedState {
    /// Copies `s` into this state's buffers (reused: refilling allocates nothing once the
    /// buffers are the size of the cable, but for a checkpoint's older levels).
    pub fn fill(&mut self, s: &StateView) {
        copy(&mut self.positions, s.positions);
        copy(&mut self.velocities, s.velocities);
        copy(&mut self.stretch, s.stretch);
        copy(&mut self.loop_ranges, s.loop_ranges);
        self.history = s.history.map(<[Vec<V2>]>::to_vec);
        self.restart = s.restart.cloned();
    }

    /// The view this copy borrows as.
    pub fn view(&self) -> StateView<'_> {
        StateView {
            positions: &self.positions,
            velocities: &self.velocities,
            stretch: &self.stretch,
            loop_ranges: &self.loop_ranges,
            history: self.history.as_deref(),
            restart: self.restart.as_ref(),
        }
    }
}

/// An owned copy of a [`StepRecord`]: the one owned form of a record, used by the threaded
/// sink's batches and by the archive's reader.
#[derive(Debug, Clone, Default)]
pub struct OwnedRecord {
    /// See [`StepRecord::stats`].
    pub stats: StepStats,
    /// See [`StepRecord::residuals`].
    pub residuals: Vec<f64>,
    /// See [`StepRecord::loop_events`].
    pub loop_events: Vec<LoopEvent>,
    /// See [`StepRecord::state`].
    pub state: Option<OwnedState>,
    /// See [`StepRecord::log_shape`].
    pub log_shape: bool,
    /// See [`StepRecord::checkpoint`].
    pub checkpoint: bool,
    /// See [`StepRecord::flush`].
    pub flush: bool,
    /// See [`StepRecord::reference_error`].
    pub reference_error: Option<f64>,
}

impl OwnedRecord {
    /// A copy of `r`, with its state.
    pub fn of(r: &StepRecord) -> Self {
        let mut o = OwnedRecord::default();
        o.fill_but_state(r);
        o.state = r.state.map(|s| {
            let mut c = OwnedState::default();
            c.fill(&s);
            c
        });
        o
    }

    /// Copies `r` into this record's buffers (reused), but for its state, which is left
    /// `None` (a holder of many records may keep their states apart: see
    /// [`OwnedRecord::view_with`]).
    pub fn fill_but_state(&mut self, r: &StepRecord) {
        self.stats = r.stats;
        copy(&mut self.residuals, r.residuals);
        copy(&mut self.loop_events, r.loop_events);
        self.state = None;
        self.log_shape = r.log_shape;
        self.checkpoint = r.checkpoint;
        self.flush = r.flush;
        self.reference_error = r.reference_error;
    }

    /// The record this copy borrows as.
    pub fn view(&self) -> StepRecord<'_> {
        self.view_with(self.state.as_ref().map(OwnedState::view))
    }

    /// The record this copy borrows as, with `state` in place of its own.
    pub fn view_with<'a>(&'a self, state: Option<StateView<'a>>) -> StepRecord<'a> {
        StepRecord {
            stats: self.stats,
            residuals: &self.residuals,
            loop_events: &self.loop_events,
            state,
            log_shape: self.log_shape,
            checkpoint: self.checkpoint,
            flush: self.flush,
            reference_error: self.reference_error,
        }
    }
}

fn copy<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

/// What every sink is told at the start.
pub struct RunContext<'a> {
    /// The validated configuration.
    pub config: &'a Scene,
    /// Run name (file stem).
    pub name: &'a str,
    /// The scene's reference solution, if any.
    pub reference: Option<Arc<dyn Reference>>,
    /// Steps the run will take if nothing stops it.
    pub steps: u64,
    /// Shape decimation: the shape is logged every this many steps.
    pub log_every: u64,
    /// A restart checkpoint every this many steps (and at the start and the end).
    pub checkpoint_every: u64,
    /// Wall-clock start of the run, ns since the Unix epoch (archived: a replay has the
    /// run's, not its own).
    pub started_unix_ns: i64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// All steps taken.
    Completed,
    /// A step failed or the watchdog stopped the run (see the error).
    Diverged,
    /// Stopped by Ctrl-C / SIGTERM.
    Interrupted,
    /// An output failed; the run stopped at the last step the outputs took.
    OutputFailed,
}

impl Status {
    /// The status as the summary and the archive spell it (`completed`, `diverged`,
    /// `interrupted`, `output-failed`).
    pub fn label(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::Diverged => "diverged",
            Status::Interrupted => "interrupted",
            Status::OutputFailed => "output-failed",
        }
    }

    /// The status of a [`Status::label`].
    pub fn from_label(s: &str) -> Option<Status> {
        [Status::Completed, Status::Diverged, Status::Interrupted, Status::OutputFailed]
            .into_iter()
            .find(|x| x.label() == s)
    }
}

/// The end of a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// How it ended.
    pub status: Status,
    /// Steps accepted.
    pub steps: u64,
    /// Simulation time of the last accepted level.
    pub time: f64,
    /// Wall time of the loop, seconds.
    pub wall_seconds: f64,
    /// The failure, unless completed or interrupted.
    pub error: Option<crate::watchdog::RunError>,
    /// Energies and budget of the last accepted level.
    pub energy: EnergySnapshot,
    /// Every loop that formed, with the steps it formed and closed.
    pub loops: Vec<LoopRecord>,
}

impl Outcome {
    /// The final line of a run as the outputs record it, and whether it is a failure.
    pub fn text(&self) -> (String, bool) {
        match self.status {
            Status::Completed => (format!("run completed: {} steps", self.steps), false),
            Status::Interrupted => (format!("run interrupted after {} steps", self.steps), true),
            Status::Diverged | Status::OutputFailed => (
                format!("run stopped: {}", self.error.as_ref().map(|e| e.to_string()).unwrap_or_default()),
                true,
            ),
        }
    }
}
