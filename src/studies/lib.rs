//! Many-run studies, each driving its runs through [`cablesim_run::runner`] (so the watchdog
//! guards every run): validation against the exact solution, planned many-run studies (and
//! the looping sweep, their shorthand), the paper's figures, the benchmarks, the
//! stability report, the compressed cable's growth rates and a run's Lyapunov exponent.

pub mod bench;
pub mod figures;
pub mod growth;
pub mod kernels;
pub mod lyapunov;
pub mod parallel;
pub mod stability;
pub mod study;
pub mod sweep;
pub mod validate;

use std::sync::atomic::AtomicBool;

use cablesim_run::{Finished, RunError, RunOptions, Sink, Status};
use cablesim_scenes::{ConfigError, Scene};

/// Why a study's run did not produce its figures.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunFailure {
    /// The configuration was refused.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The run stopped early (a failed step, or the watchdog).
    #[error(transparent)]
    Run(#[from] RunError),
}

impl serde::Serialize for RunFailure {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

/// Runs a configuration through the runner with these sinks (no files, no interruption).
pub fn run(cfg: &Scene, sinks: &mut [&mut dyn Sink]) -> Result<Finished, ConfigError> {
    let scenario = cablesim_scenes::build(cfg)?;
    // No files here: no flush cadence (and no clock read per step in the benchmarks' short runs).
    let opts = RunOptions { flush_every: None, ..RunOptions::default() };
    Ok(cablesim_run::run(cfg, "study", scenario, &opts, sinks, &AtomicBool::new(false)))
}

/// The failure of a finished run, if it did not complete.
pub fn failure(f: &Finished) -> Option<RunFailure> {
    match (f.outcome.status, &f.outcome.error) {
        (Status::Completed, _) => None,
        (_, Some(e)) => Some(RunFailure::Run(e.clone())),
        (_, None) => Some(RunFailure::Run(RunError::Recorded(format!("run {:?}", f.outcome.status)))),
    }
}
