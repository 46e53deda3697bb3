//! The run loop: drives a [`Stepper`], calls every [`Sink`] with the same per-step records,
//! stops on divergence or interruption, and always finishes the sinks.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::config::RunConfig;
use crate::scenes::{Reference, Scenario};
use crate::stepper::{StepError, StepStats, Stepper};

/// What a sink may fail with.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// An I/O error of a file-writing sink.
    #[error("{sink}: {source}")]
    Io {
        /// Which sink.
        sink: &'static str,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// A back end's own error.
    #[error("{sink}: {source}")]
    Backend {
        /// Which sink.
        sink: &'static str,
        /// The error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// What every sink is told at the start.
pub struct RunContext<'a> {
    /// The validated configuration.
    pub config: &'a RunConfig,
    /// Run name (file stem).
    pub name: &'a str,
    /// The scene's reference solution, if any.
    pub reference: Option<&'a dyn Reference>,
    /// Steps the run will take if nothing stops it.
    pub steps: u64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// All steps taken.
    Completed,
    /// A step failed (see the error).
    Diverged,
    /// Stopped by Ctrl-C / SIGTERM.
    Interrupted,
}

/// The end of a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// How it ended.
    pub status: Status,
    /// Steps accepted.
    pub steps: u64,
    /// Wall time of the loop, seconds.
    pub wall_seconds: f64,
    /// The failure, when diverged.
    pub error: Option<StepError>,
}

/// Observer of a run.  Every method defaults to doing nothing; every sink receives the same
/// records, so two sinks cannot disagree about what happened.
pub trait Sink {
    /// Before the first step; the stepper holds the initial level.
    fn start(&mut self, _ctx: &RunContext, _stepper: &Stepper) -> Result<(), SinkError> {
        Ok(())
    }
    /// After each accepted step (the residual history and loop events of the step are on
    /// the stepper).
    fn step(&mut self, _stats: &StepStats, _stepper: &Stepper) -> Result<(), SinkError> {
        Ok(())
    }
    /// Once at the end, whatever the outcome (a file sink finishes its file here).
    fn finish(&mut self, _outcome: &Outcome, _stepper: &Stepper) -> Result<(), SinkError> {
        Ok(())
    }
}

/// A sink that does nothing.
impl Sink for () {}

/// What a run returns: its outcome, the stepper at the last accepted level, and the first
/// sink error if a sink failed (a failing sink stops the run; every sink is still finished).
pub struct Finished {
    /// How the run ended.
    pub outcome: Outcome,
    /// The state at the end.
    pub stepper: Stepper,
    /// The first sink error, if any.
    pub sink_error: Option<SinkError>,
}

/// Runs a scenario to the end (or to a failure or an interruption).
pub fn run(
    cfg: &RunConfig,
    name: &str,
    scenario: Scenario,
    sinks: &mut [&mut dyn Sink],
    stop: &AtomicBool,
) -> Finished {
    let mut stepper = Stepper::new(scenario.problem, cfg.inner, cfg.detect_loops);
    let ctx =
        RunContext { config: cfg, name, reference: scenario.reference.as_deref(), steps: scenario.steps };
    let start = Instant::now();
    let mut first_err: Option<SinkError> = None;
    for s in sinks.iter_mut() {
        if let Err(e) = s.start(&ctx, &stepper) {
            first_err.get_or_insert(e);
        }
    }
    let mut status = Status::Completed;
    let mut error = None;
    if first_err.is_none() {
        'steps: for _ in 0..scenario.steps {
            if stop.load(Ordering::Relaxed) {
                status = Status::Interrupted;
                break;
            }
            match stepper.step() {
                Ok(stats) => {
                    for s in sinks.iter_mut() {
                        if let Err(e) = s.step(&stats, &stepper) {
                            first_err = Some(e);
                            break 'steps;
                        }
                    }
                }
                Err(e) => {
                    status = Status::Diverged;
                    error = Some(e);
                    break;
                }
            }
        }
    }
    let outcome =
        Outcome { status, steps: stepper.step_count(), wall_seconds: start.elapsed().as_secs_f64(), error };
    for s in sinks.iter_mut() {
        if let Err(e) = s.finish(&outcome, &stepper) {
            first_err.get_or_insert(e);
        }
    }
    Finished { outcome, stepper, sink_error: first_err }
}
