//! The run loop: drives a [`Stepper`], hands every [`Sink`] the same records (decimation and
//! reference errors decided here, once), stops on divergence, a failing output or an
//! interruption, and always finishes the sinks.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::record::{Outcome, RunContext, StateView, Status, StepRecord};
use crate::sink::{Sink, SinkError};
use crate::watchdog::{watchdog, RunError};
use cablesim_core::loops::LoopTracker;
use cablesim_core::stepper::{Restart, StepStats, Stepper};
use cablesim_scenes::reference::{l1_error, Reference, Scenario};
use cablesim_scenes::Scene;

pub use cablesim_scenes::DEFAULT_LOG_EVERY;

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
    StepStats::of_level(
        s.step_count(),
        s.time(),
        s.dt(),
        s.stretch(),
        s.energy(),
        s.loop_tracker().map_or(0, |t| t.count()),
    )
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
    restart: &'a mut Option<Restart>,
    reference: Option<&dyn Reference>,
) -> StepRecord<'a> {
    // A flushed level carries what a checkpoint does: the archive's writer keeps it beside
    // the archive as the wall-time checkpoint (not in the archive: see `StepRecord::flush`).
    let restart_point = checkpoint || flush;
    if log_shape || restart_point {
        loop_node_ranges(s.loop_tracker(), ranges);
    } else {
        ranges.clear();
    }
    *restart = restart_point.then(|| s.restart());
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
            history: restart_point.then(|| &s.history()[1..]),
            restart: restart.as_ref(),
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
    // A validated scene builds a valid problem: each of `ProblemError`'s cases is a key the
    // scene's check refuses first.
    let stepper = Stepper::new(scenario.problem.clone(), cfg.numerics.inner, cfg.outputs.loops)
        .expect("a validated scene builds a valid problem");
    let ctx = context(cfg, name, &scenario, opts);
    let first_err = start(&ctx, &stepper, sinks).err();
    drive(cfg, stepper, scenario, opts, sinks, stop, first_err)
}

/// Starts every sink with the record of the stepper's current level (a fresh stepper's
/// initial level); every sink is started even if one fails, and the first error returned.
pub fn start(ctx: &RunContext, stepper: &Stepper, sinks: &mut [&mut dyn Sink]) -> Result<(), SinkError> {
    let (mut ranges, mut restart) = (Vec::new(), None);
    let reference = ctx.reference.as_deref();
    let rec = record(
        stepper,
        level_stats(stepper),
        false,
        true,
        true,
        false,
        false,
        &mut ranges,
        &mut restart,
        reference,
    );
    let mut first_err = None;
    for s in sinks.iter_mut() {
        if let Err(e) = s.start(ctx, &rec) {
            first_err.get_or_insert(e);
        }
    }
    first_err.map_or(Ok(()), Err)
}

/// The wall-clock start of a run, ns since the Unix epoch: now, or the `SOURCE_DATE_EPOCH`
/// environment variable's seconds where it is set (the reproducible-builds convention: two
/// runs made with it write the same recording start time, so their recordings compare
/// equal; the tests use it).
pub fn started_unix_ns() -> i64 {
    if let Some(s) = std::env::var("SOURCE_DATE_EPOCH").ok().and_then(|v| v.trim().parse::<i64>().ok()) {
        return s.saturating_mul(1_000_000_000);
    }
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
}

/// What every sink is told at the start of a run of `scenario`.
pub fn context<'a>(cfg: &'a Scene, name: &'a str, scenario: &Scenario, opts: &RunOptions) -> RunContext<'a> {
    RunContext {
        config: cfg,
        name,
        reference: scenario.reference.clone(),
        steps: scenario.steps,
        log_every: opts.log_every.max(1),
        checkpoint_every: opts.checkpoint_every.max(1),
        started_unix_ns: started_unix_ns(),
    }
}

/// Continues a run from a restored stepper (see [`Stepper::restore`]) whose sinks have
/// already been started and handed the records up to its level (by the caller, from the
/// archive of the run: they are re-emitted, not recomputed), to the end of `scenario`.
pub fn resume(
    cfg: &Scene,
    stepper: Stepper,
    scenario: Scenario,
    opts: &RunOptions,
    sinks: &mut [&mut dyn Sink],
    stop: &AtomicBool,
) -> Finished {
    drive(cfg, stepper, scenario, opts, sinks, stop, None)
}

/// The step loop from the stepper's level to the scenario's last step, and the finish.
fn drive(
    cfg: &Scene,
    mut stepper: Stepper,
    scenario: Scenario,
    opts: &RunOptions,
    sinks: &mut [&mut dyn Sink],
    stop: &AtomicBool,
    mut first_err: Option<SinkError>,
) -> Finished {
    let log_every = opts.log_every.max(1);
    let checkpoint_every = opts.checkpoint_every.max(1);
    let reference = scenario.reference.as_deref();
    // Shapes, checkpoints and reference errors only for a sink that reads them (a run with
    // the summary alone, as the peer benchmark times it, computes none).
    let states = sinks.iter().any(|s| s.reads_states());
    let start = Instant::now();
    let e0 = stepper.initial_energy().total;
    let mut ranges = Vec::new();
    let mut restart = None;
    let mut status = Status::Completed;
    let mut error = None;
    let mut flushed = Instant::now();
    if first_err.is_none() {
        'steps: loop {
            // A fixed-step run ends by its step count, an adaptive one at its horizon.
            let done = match stepper.adaptive() {
                Some(_) => stepper.at_horizon(),
                None => stepper.step_count() >= scenario.steps,
            };
            if done {
                break;
            }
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
                    // Checkpoints fall on step counts only, so the archive does not depend on
                    // the machine's speed; a flushed step's restart state goes beside it.
                    let rec = record(
                        &stepper,
                        stats,
                        true,
                        states && k.is_multiple_of(log_every),
                        states && k.is_multiple_of(checkpoint_every),
                        cfg.outputs.residuals,
                        flush,
                        &mut ranges,
                        &mut restart,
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
        loops: stepper.loop_tracker().map(|t| t.records().to_vec()).unwrap_or_default(),
    };
    {
        let k = stepper.step_count();
        let last = record(
            &stepper,
            level_stats(&stepper),
            false,
            states && !k.is_multiple_of(log_every),
            states && !k.is_multiple_of(checkpoint_every),
            false,
            false,
            &mut ranges,
            &mut restart,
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
