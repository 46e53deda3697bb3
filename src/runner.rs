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
    #[error("{sink}")]
    Io {
        /// Which sink.
        sink: &'static str,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// A back end's own error.
    #[error("{sink}")]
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
    pub error: Option<RunError>,
}

/// Why a run stopped early: a failed step, or a breakdown the runner's watchdog saw.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The stepper failed (inner solve, singular Jacobian).
    #[error(transparent)]
    Step(#[from] StepError),
    /// The energy grew by more than any source explains.
    #[error(
        "step {step} (t = {time:.6}): energy growth not explained by the work done: E_T + D - W - E_T(0) = \
         {excess:.4e} against a scale of {scale:.4e} (E_T(0) and the work put in); smallest stretch \
         {stretch:.4} at cell {cell}; {hint}"
    )]
    EnergyGrowth {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// The unexplained energy.
        excess: f64,
        /// Its scale.
        scale: f64,
        /// Cell of the smallest stretch.
        cell: usize,
        /// That stretch.
        stretch: f64,
        /// Likely cause.
        hint: String,
    },
    /// The state stopped being finite.
    #[error(
        "step {step} (t = {time:.6}): non-finite state (stretch range {lo} .. {hi}, E_T {energy}); {hint}"
    )]
    NonFinite {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// Smallest stretch.
        lo: f64,
        /// Largest stretch.
        hi: f64,
        /// Energy.
        energy: f64,
        /// Likely cause.
        hint: String,
    },
}

/// Unexplained energy growth that stops a run, as a fraction of the energy scale
/// max(E_T(0), |W_p| + |W_b| + |W_s|).  The paper's own run never exceeds 0.16 (the transient
/// after the load switch-off, then 0.084); an unstable integration passes 0.5 within a few
/// dozen steps of taking off exponentially.
pub const ENERGY_GROWTH_LIMIT: f64 = 0.5;

/// Steps before the energy check starts.
pub const WATCHDOG_WARMUP_STEPS: u64 = 50;

fn likely_cause(cfg: &RunConfig) -> String {
    use crate::scheme::TimeScheme;
    match cfg.scheme {
        TimeScheme::Paper if cfg.mu == 0.0 => "inviscid run with the 5-level scheme: undamped modes grow \
            (amplification about 1 + (5/12)(w dt)^4 per step for w dt < 1.29); use mu > 0 or --scheme \
            generalized-alpha"
            .to_string(),
        TimeScheme::Paper => format!(
            "the viscosity mu = {} does not damp the 5-level scheme's growing modes on this grid (damping per \
             step of the shortest wave 4 mu dt / dS^2 = {:.3}); raise mu or use --scheme generalized-alpha",
            cfg.mu,
            4.0 * cfg.mu * cfg.dt * (cfg.cells * cfg.cells) as f64
        ),
        TimeScheme::GeneralizedAlpha { .. } => {
            "the step is too large for the stiffness of this state (compression?); reduce --dt".to_string()
        }
    }
}

/// The runner's checks after each accepted step.
fn watchdog(cfg: &RunConfig, e0: f64, st: &StepStats) -> Result<(), RunError> {
    let e = st.energy;
    if !(st.lambda_min.is_finite() && st.lambda_max.is_finite() && e.total.is_finite()) {
        return Err(RunError::NonFinite {
            step: st.step,
            time: st.time,
            lo: st.lambda_min,
            hi: st.lambda_max,
            energy: e.total,
            hint: likely_cause(cfg),
        });
    }
    let scale = e0.abs().max(e.pressure_work.abs() + e.boundary_work.abs() + e.source_work.abs());
    // After a warm-up: on the first steps of an impulsive start the work done is tiny and its
    // quadrature crude, so the ratio means nothing yet.
    if st.step > WATCHDOG_WARMUP_STEPS && scale > 0.0 && e.budget_error > ENERGY_GROWTH_LIMIT * scale {
        return Err(RunError::EnergyGrowth {
            step: st.step,
            time: st.time,
            excess: e.budget_error,
            scale,
            cell: st.lambda_min_cell,
            stretch: st.lambda_min,
            hint: likely_cause(cfg),
        });
    }
    Ok(())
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
    let e0 = stepper.energy().total;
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
                    // After the sinks: the files hold the step that tripped the watchdog.
                    if let Err(e) = watchdog(cfg, e0, &stats) {
                        status = Status::Diverged;
                        error = Some(e);
                        break;
                    }
                }
                Err(e) => {
                    status = Status::Diverged;
                    error = Some(e.into());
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
