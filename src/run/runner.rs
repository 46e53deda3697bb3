//! The run loop: drives a [`Stepper`], hands every [`Sink`] the same records (decimation and
//! reference errors decided here, once), stops on divergence, a failing output or an
//! interruption, and always finishes the sinks.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::core::loops::LoopTracker;
use crate::core::stepper::{StepStats, Stepper};
use crate::run::record::{Outcome, RunContext, StateView, Status, StepRecord};
use crate::run::sink::{Sink, SinkError};
use crate::run::watchdog::{watchdog, RunError};
use crate::scenes::reference::{l1_error, Reference, Scenario};
use crate::scenes::Scene;

pub use crate::scenes::DEFAULT_LOG_EVERY;

/// Steps between restart checkpoints (states that carry the older levels as well); the
/// initial and the final state are always checkpoints.
pub const CHECKPOINT_EVERY: u64 = 10_000;

/// Default bound on the wall time between two flushes of the outputs (`--flush-every`):
/// about what a SIGKILL loses at most.  One second costs nothing measurable: the paper's run
/// closes an archive chunk by size every ~0.1 s anyway, and a slow run (fine grid, Newton)
/// would otherwise keep a chunk open for minutes.
pub const DEFAULT_FLUSH_EVERY: Duration = Duration::from_secs(1);

/// How the runner feeds the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    /// Log the shape every this many steps (and at the start and the end).
    pub log_every: u64,
    /// A restart checkpoint every this many steps (and at the start and the end).
    pub checkpoint_every: u64,
    /// Flag a step for flushing ([`StepRecord::flush`]) once this much wall time has passed
    /// since the last flagged one; `None`: never (the outputs flush by size only).
    pub flush_every: Option<Duration>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            log_every: DEFAULT_LOG_EVERY,
            checkpoint_every: CHECKPOINT_EVERY,
            flush_every: Some(DEFAULT_FLUSH_EVERY),
        }
    }
}

/// What a run returns: its outcome, the stepper at the last accepted level, and the first
/// sink error if a sink failed (a failing sink stops the run; every sink is still finished).
pub struct Finished {
    /// How the run ended.
    pub outcome: Outcome,
    /// The state at the end.
    pub stepper: Stepper,
    /// The first sink error, if any.
    pub sink_error: Option<SinkError>,
    /// The scene's reference solution, if it has one.
    pub reference: Option<std::sync::Arc<dyn Reference>>,
}

/// Live loops as node ranges (the loop's own nodes): first, last, first, last, ...
pub fn loop_node_ranges(tracker: Option<&LoopTracker>, out: &mut Vec<u32>) {
    out.clear();
    if let Some(t) = tracker {
        for (_, c) in t.live() {
            out.push(c.seg_a as u32 + 1);
            out.push(c.seg_b as u32);
        }
    }
}

/// The figures of the stepper's current level as a record's stats (the initial level has
/// no step statistics of its own).
fn level_stats(s: &Stepper) -> StepStats {
    if let Some(st) = s.last_stats() {
        return *st;
    }
    let (mut lo, mut hi, mut at) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for (j, &l) in s.stretch().iter().enumerate() {
        if l < lo {
            lo = l;
            at = j;
        }
        hi = hi.max(l);
    }
    StepStats {
        step: s.step_count(),
        time: s.time(),
        inner_iterations: 0,
        residual_evals: 0,
        final_residual: 0.0,
        dt_star: None,
        lambda_min: lo,
        lambda_min_cell: at,
        lambda_max: hi,
        energy: s.energy(),
        loops: s.loop_tracker().map_or(0, |t| t.count()),
    }
}

/// Builds the record of the stepper's current level.
#[allow(clippy::too_many_arguments)]
fn record<'a>(
    s: &'a Stepper,
    stats: StepStats,
    fresh: bool,
    log_shape: bool,
    checkpoint: bool,
    residuals: bool,
    flush: bool,
    ranges: &'a mut Vec<u32>,
    reference: Option<&dyn Reference>,
) -> StepRecord<'a> {
    if log_shape || checkpoint {
        loop_node_ranges(s.loop_tracker(), ranges);
    } else {
        ranges.clear();
    }
    let reference_error = match (log_shape, reference) {
        (true, Some(r)) => Some(l1_error(r, s.positions(), s.time())),
        _ => None,
    };
    StepRecord {
        stats,
        residuals: if fresh && residuals { s.residual_history() } else { &[] },
        loop_events: if fresh { s.loop_events() } else { &[] },
        state: Some(StateView {
            positions: s.positions(),
            velocities: s.velocities(),
            stretch: s.stretch(),
            loop_ranges: ranges,
            history: checkpoint.then(|| &s.history()[1..]),
        }),
        log_shape,
        checkpoint,
        flush,
        reference_error,
    }
}

/// Runs a scenario to the end (or to a failure, a failing output or an interruption).
pub fn run(
    cfg: &Scene,
    name: &str,
    scenario: Scenario,
    opts: &RunOptions,
    sinks: &mut [&mut dyn Sink],
    stop: &AtomicBool,
) -> Finished {
    let log_every = opts.log_every.max(1);
    let checkpoint_every = opts.checkpoint_every.max(1);
    let mut stepper = Stepper::new(scenario.problem, cfg.numerics.inner, cfg.outputs.loops);
    let ctx = RunContext {
        config: cfg,
        name,
        reference: scenario.reference.clone(),
        steps: scenario.steps,
        log_every,
        started_unix_ns: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i64),
    };
    let reference = scenario.reference.as_deref();
    let start = Instant::now();
    let e0 = stepper.energy().total;
    let mut ranges = Vec::new();
    let mut first_err: Option<SinkError> = None;
    {
        let rec =
            record(&stepper, level_stats(&stepper), false, true, true, false, false, &mut ranges, reference);
        for s in sinks.iter_mut() {
            if let Err(e) = s.start(&ctx, &rec) {
                first_err.get_or_insert(e);
            }
        }
    }
    let mut status = Status::Completed;
    let mut error = None;
    let mut flushed = Instant::now();
    if first_err.is_none() {
        'steps: for _ in 0..scenario.steps {
            if stop.load(Ordering::Relaxed) {
                status = Status::Interrupted;
                break;
            }
            match stepper.step() {
                Ok(stats) => {
                    let k = stats.step;
                    // One clock read per step (tens of ns against a step's tens of us).
                    let flush = opts.flush_every.is_some_and(|d| flushed.elapsed() >= d);
                    if flush {
                        flushed = Instant::now();
                    }
                    let rec = record(
                        &stepper,
                        stats,
                        true,
                        k.is_multiple_of(log_every),
                        k.is_multiple_of(checkpoint_every),
                        cfg.outputs.residuals,
                        flush,
                        &mut ranges,
                        reference,
                    );
                    for s in sinks.iter_mut() {
                        if let Err(e) = s.step(&rec) {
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
    if let Some(e) = &first_err {
        status = Status::OutputFailed;
        error = Some(RunError::OutputFailed { step: stepper.step_count(), message: e.chain() });
    }
    let mut outcome = Outcome {
        status,
        steps: stepper.step_count(),
        time: stepper.time(),
        wall_seconds: start.elapsed().as_secs_f64(),
        error,
        energy: stepper.energy(),
        loops: stepper.loop_tracker().map(|t| t.records.clone()).unwrap_or_default(),
    };
    {
        let k = stepper.step_count();
        let last = record(
            &stepper,
            level_stats(&stepper),
            false,
            !k.is_multiple_of(log_every),
            !k.is_multiple_of(checkpoint_every),
            false,
            false,
            &mut ranges,
            reference,
        );
        for s in sinks.iter_mut() {
            if let Err(e) = s.finish(&outcome, &last) {
                first_err.get_or_insert(e);
            }
        }
    }
    // An output that failed while finishing: the run's figures are complete, its files not.
    if let (Some(e), Status::Completed) = (&first_err, outcome.status) {
        outcome.status = Status::OutputFailed;
        outcome.error = Some(RunError::OutputFailed { step: outcome.steps, message: e.chain() });
    }
    Finished { outcome, stepper, sink_error: first_err, reference: scenario.reference }
}
