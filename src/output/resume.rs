//! `cablesim resume`: continuing a run from its archive.
//!
//! A run's archive holds restart checkpoints (`/cable/checkpoint`: the four levels, the
//! velocities and stretches, and [`proto::RestartState`], the rest of the stepper's state) at
//! the start, every `checkpoint_every` steps, at every flushed step and at the end.  To resume:
//!
//! 1. [`resume_point`] reads the archive with the bounded, checked reader (an unfinished
//!    archive is read up to its last complete record or chunk) and picks its last checkpoint
//!    `K`, with the run's scene, name and cadences from the metadata record (an archive cut
//!    before its first checkpoint starts again from the scene: `K` = 0);
//! 2. [`ResumePoint::stepper`] restores the stepper at `K` ([`Stepper::restore`]: every array
//!    is checked against the scene first);
//! 3. [`ResumePoint::reemit`] hands the outputs the run's records up to `K` again, rebuilt
//!    from the archive (as a replay does), with the flags the run gave them, so the new files
//!    hold the same messages, chunks and recording as the run's own up to `K`;
//! 4. the runner continues from `K` ([`cablesim_run::resume`]).
//!
//! The steps after `K` are recomputed, bit for bit what the run would have computed: the files
//! of a resumed run equal an uninterrupted run's (tests/it/resume.rs).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::archive::{self, ArchiveError, Record};
use crate::proto;
use crate::topics::{self, key};
use cablesim_core::inner::{InnerSolver, DEFAULT_JACOBIAN_AGE};
use cablesim_core::model::V2;
use cablesim_core::stepper::{StepStats, Stepper};
use cablesim_run::{
    Finished, RunContext, RunOptions, Sink, SinkError, StateView, Status, StepRecord, CHECKPOINT_EVERY,
};
use cablesim_scenes::reference::Scenario;
use cablesim_scenes::Scene;

/// `path` with `.resuming` appended: where a resumed run writes each of its files until its
/// new archive holds everything up to the checkpoint.
pub fn resuming_name(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".resuming");
    PathBuf::from(s)
}

/// The outputs of a resumed run, as its caller arranged them (the command line's files on
/// their thread, a study's sinks).
pub trait ResumeOutputs {
    /// The sinks to hand records to; `reemitting` while the records before the checkpoint
    /// are handed over again (a progress bar would count them as new steps).
    fn sinks(&mut self, reemitting: bool) -> Vec<&mut dyn Sink>;
    /// Writes everything handed over so far through to the new archive and syncs it.
    fn sync_archive(&mut self) -> Result<(), SinkError>;
}

/// Why a resume stopped before its first new step (nothing of the old files replaced).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ResumeError {
    /// The checkpoint does not restore into a stepper of the archived scene.
    #[error("restoring {path}")]
    Restore {
        /// The archive.
        path: String,
        /// Why.
        #[source]
        source: ArchiveError,
    },
    /// The records before the checkpoint could not be read back.
    #[error("re-emitting {path}")]
    Reemit {
        /// The archive.
        path: String,
        /// Why.
        #[source]
        source: ArchiveError,
    },
    /// The new archive could not be written through.
    #[error("writing the archive")]
    Sync(#[source] SinkError),
    /// A new file could not take the old one's name.
    #[error("replacing {path}")]
    Replace {
        /// The old file.
        path: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

/// Continues the archived run of `point` under the name `name`:
/// restores the stepper from the checkpoint, re-emits the records before it into `outputs`,
/// makes the new archive durable, puts each new file in place of the old one (`files`:
/// (written, final) pairs, written under [`resuming_name`]s), then runs the remaining steps.
/// A kill before the renames leaves the old files as they were; after them, a new archive
/// to resume from.  The command line's `resume` and a study's takeover of a killed run both
/// go through here.
pub fn continue_run(
    point: &ResumePoint,
    name: &str,
    scenario: Scenario,
    opts: &RunOptions,
    outputs: &mut impl ResumeOutputs,
    files: &[(PathBuf, PathBuf)],
    stop: &AtomicBool,
) -> Result<Finished, ResumeError> {
    let archive = &point.archive;
    let path = || archive.display().to_string();
    let stepper = point.stepper(&scenario).map_err(|source| ResumeError::Restore { path: path(), source })?;
    {
        let ctx = point.context(name, &scenario);
        let mut sinks = outputs.sinks(true);
        point
            .reemit(&ctx, &stepper, &mut sinks)
            .map_err(|source| ResumeError::Reemit { path: path(), source })?;
    }
    // The recording needs no sync: a later resume rewrites it whole from the archive (and a
    // sync would cut its chunks where the uninterrupted run's are not cut).
    outputs.sync_archive().map_err(ResumeError::Sync)?;
    for (written, to) in files {
        std::fs::rename(written, to)
            .map_err(|source| ResumeError::Replace { path: to.display().to_string(), source })?;
    }
    Ok(cablesim_run::resume(&point.config, stepper, scenario, opts, &mut outputs.sinks(false), stop))
}

/// How the archived run ended, where it says so.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ended {
    /// No outcome entry: the run was killed (or its archive cut).
    Cut,
    /// It completed all its steps: nothing to resume.
    Completed(String),
    /// Interrupted (Ctrl-C, SIGTERM) or stopped by a failing output: resumable.
    Stopped(String),
    /// It diverged: a resume would repeat the same steps and fail the same way.
    Diverged(String),
}

/// Where an archived run can continue.
#[derive(Debug, Clone)]
pub struct ResumePoint {
    /// The archive it was read from.
    pub archive: PathBuf,
    /// The run's scene (validated).
    pub config: Scene,
    /// The run's name (file stem of its outputs).
    pub name: String,
    /// Its shape decimation.
    pub log_every: u64,
    /// Its checkpoint cadence in steps.
    pub checkpoint_every: u64,
    /// Its wall-clock start, ns since the Unix epoch (the recording's start time; 0 for an
    /// archive written before it was archived).
    pub started_unix_ns: i64,
    /// The checkpoint to continue from (checked against the scene); `None` when the archive
    /// was cut before its first one: the run starts again from the scene (its initial level
    /// is the scene's own), into the same files.
    pub checkpoint: Option<proto::CableState>,
    /// How the run ended.
    pub ended: Ended,
    /// The last step the archive holds (past the checkpoint where the run went on).
    pub last_step: u64,
    /// For an unfinished archive: where it was cut and what was read.
    pub recovery: Option<String>,
}

/// Finds the last restart checkpoint of an archive.
pub fn resume_point(path: &Path) -> Result<ResumePoint, ArchiveError> {
    let md = archive::run_metadata(path)?;
    let mut config = archive::config_of(&md)?;
    let name = md.get(key::NAME).cloned().unwrap_or_default();
    let int = |k: &str, default: Option<u64>| -> Result<u64, ArchiveError> {
        match (md.get(k), default) {
            (Some(v), _) => v
                .parse::<u64>()
                .ok()
                .filter(|v| *v > 0)
                .ok_or_else(|| ArchiveError::Config(format!("{k} = {v:?} is not a positive integer"))),
            (None, Some(d)) => Ok(d),
            (None, None) => Err(ArchiveError::Config(format!("no {k} key"))),
        }
    };
    let log_every = int(key::LOG_EVERY, None)?;
    let checkpoint_every = int(key::CHECKPOINT_EVERY, Some(CHECKPOINT_EVERY))?;
    let mut best: Option<proto::CableState> = None;
    let mut last_step = 0;
    let mut lagged = false;
    let read = archive::stream(
        path,
        |_, _| {},
        |_, _, rec| {
            match rec {
                Record::Checkpoint(c) if c.restart.is_some() || c.step == 0 => {
                    lagged |= c.restart.as_ref().is_some_and(|r| r.jacobian_level.is_some());
                    best = Some(c)
                }
                Record::Diagnostics(d) => last_step = d.step,
                _ => {}
            }
            Ok(())
        },
    )?;
    let recovery = read.recovery();
    // An archive without `newton_jacobian_age` whose checkpoints carry a Newton matrix was
    // written by the builds that lagged the matrix before they archived the key
    // (7d3197e..b2543cd, tests/data/archives/b2543cd-*): their lag was the default.
    if lagged && !md.contains_key(key::JACOBIAN_AGE) {
        if let InnerSolver::Newton { jacobian_age } = &mut config.numerics.inner.solver {
            *jacobian_age = DEFAULT_JACOBIAN_AGE;
        }
    }
    // The typed outcome (or, in a format-1 archive, its entry's text read by that format's rule).
    let ended = match read.outcome {
        None => Ended::Cut,
        Some(o) => match o.status {
            Status::Completed => Ended::Completed(o.message),
            Status::Interrupted | Status::OutputFailed => Ended::Stopped(o.message),
            Status::Diverged => Ended::Diverged(o.message),
        },
    };
    if let Some(c) = &best {
        let dt = config.numerics.dt;
        let expected = c.step as f64 * dt;
        if c.dt != dt || (c.time - expected).abs() > 1e-9 * expected.max(1.0) {
            return Err(ArchiveError::Inconsistent(format!(
                "the checkpoint of step {} has dt {} and time {}, the scene dt {dt} (time {expected})",
                c.step, c.dt, c.time
            )));
        }
    } else if recovery.is_none() {
        // A finished archive always holds its initial checkpoint.
        return Err(ArchiveError::Inconsistent("the archive holds no checkpoint".into()));
    }
    let started_unix_ns = md.get(key::STARTED).and_then(|v| v.parse().ok()).unwrap_or(0);
    Ok(ResumePoint {
        archive: path.to_path_buf(),
        config,
        name,
        log_every,
        checkpoint_every,
        started_unix_ns,
        checkpoint: best,
        ended,
        last_step,
        recovery,
    })
}

/// The three older levels of a checkpoint (`history`, 6 values per node, checked to be
/// that long by the reader).
fn older_levels(h: &[f64], nodes: usize) -> [Vec<V2>; 3] {
    let level = |k: usize| {
        h[2 * k * nodes..2 * (k + 1) * nodes].chunks_exact(2).map(|p| V2::new(p[0], p[1])).collect()
    };
    [level(0), level(1), level(2)]
}

impl ResumePoint {
    /// What the sinks are told at the start of the resumed run: the run's own name,
    /// cadences and start time, as the killed run told them (`name` may differ from the
    /// archive's where the caller names the run: a study names it by its id).
    pub fn context<'a>(&'a self, name: &'a str, scenario: &Scenario) -> RunContext<'a> {
        RunContext {
            config: &self.config,
            name,
            reference: scenario.reference.clone(),
            steps: scenario.steps,
            log_every: self.log_every,
            checkpoint_every: self.checkpoint_every,
            started_unix_ns: self.started_unix_ns,
        }
    }

    /// The step the run continues from.
    pub fn step(&self) -> u64 {
        self.checkpoint.as_ref().map_or(0, |c| c.step)
    }

    /// Simulation time of that step.
    pub fn time(&self) -> f64 {
        self.checkpoint.as_ref().map_or(0.0, |c| c.time)
    }

    /// The stepper at the checkpoint, for `scenario` (built from [`ResumePoint::config`]).
    pub fn stepper(&self, scenario: &Scenario) -> Result<Stepper, ArchiveError> {
        let cfg = &self.config;
        let fresh = || {
            Stepper::new(scenario.problem.clone(), cfg.numerics.inner, cfg.outputs.loops)
                .map_err(|e| ArchiveError::Inconsistent(format!("the archived scene: {e}")))
        };
        let Some(c) = &self.checkpoint else { return fresh() };
        let Some(restart) = &c.restart else {
            // Step 0 of an archive written before checkpoints carried the restart state: the
            // initial level is the scene's own.
            return fresh();
        };
        let bad = |e: String| ArchiveError::Inconsistent(format!("the checkpoint of step {}: {e}", c.step));
        let n = c.x.len();
        if c.history.len() != 6 * n {
            return Err(bad(format!(
                "{} older-level values with a restart state, expected {}",
                c.history.len(),
                6 * n
            )));
        }
        let (positions, vel) = archive::positions(c)?;
        let [h1, h2, h3] = older_levels(&c.history, n);
        let levels = [positions, h1, h2, h3];
        let r = restart.to_restart(c.step, c.dt).map_err(bad)?;
        if r.loops.is_some() != cfg.outputs.loops {
            return Err(bad(format!(
                "loop detection {} in the checkpoint, {} in the scene",
                r.loops.is_some(),
                cfg.outputs.loops
            )));
        }
        Stepper::restore(scenario.problem.clone(), cfg.numerics.inner, levels, vel, c.stretch.clone(), r)
            .map_err(|e| bad(e.0))
    }

    /// Hands `sinks` the run's records from the start to the checkpoint, rebuilt from the
    /// point's archive with the flags the run gave them: `start` with the initial level,
    /// then `step` for each step up to the checkpoint's.  Without a checkpoint, `start` with
    /// the initial level of `stepper` (fresh).
    pub fn reemit(
        &self,
        ctx: &RunContext,
        stepper: &Stepper,
        sinks: &mut [&mut dyn Sink],
    ) -> Result<u64, ArchiveError> {
        if self.checkpoint.is_none() {
            cablesim_run::start(ctx, stepper, sinks)?;
            return Ok(0);
        }
        let until = self.step();
        let has_reference = ctx.reference.is_some();
        let mut started = false;
        let mut emitted = 0u64;
        let mut pending = Pending::default();
        let restart_initial =
            self.checkpoint.as_ref().and_then(|c| c.restart.as_ref()).and_then(|r| r.initial_energy.clone());
        let mut done = false;
        archive::stream(
            &self.archive,
            |_, _| {},
            |_, _, rec| {
                if done {
                    return Ok(());
                }
                match rec {
                    Record::Checkpoint(c) if !started => pending.checkpoint = Some(c),
                    Record::State(s) if !started => {
                        // The initial level: the start writes its checkpoint, then its state.
                        let c = pending.checkpoint.take().unwrap_or_else(|| s.clone());
                        let mut st = archive::initial_stats(&s);
                        if let Some(e) = &restart_initial {
                            st.energy = e.to_snapshot().map_err(ArchiveError::Inconsistent)?;
                        }
                        let rec =
                            pending_record(&c, Some(&s), st, &[], &[], true, true, false, has_reference)?;
                        with_record(&rec, |r| {
                            for k in sinks.iter_mut() {
                                k.start(ctx, r)?;
                            }
                            Ok(())
                        })?;
                        started = true;
                        if until == 0 {
                            done = true;
                        }
                    }
                    Record::Diagnostics(d) => {
                        if let Some(p) = pending.take() {
                            self.emit(p, ctx, sinks, has_reference)?;
                            emitted += 1;
                        }
                        if d.step > until {
                            done = true;
                        } else {
                            pending.diag = Some(d);
                        }
                    }
                    Record::Residual(r) if pending.diag.is_some() => pending.residuals.push(r.residual),
                    Record::LoopEvent(e) if pending.diag.is_some() => pending.events.push(e.to_event()),
                    Record::State(s) if pending.diag.is_some() => pending.state = Some(s),
                    Record::Checkpoint(c) if pending.diag.is_some() => pending.checkpoint = Some(c),
                    Record::Log(l) if l.name == topics::OUTCOME_LOG_NAME => {
                        if let Some(p) = pending.take() {
                            self.emit(p, ctx, sinks, has_reference)?;
                            emitted += 1;
                        }
                        done = true;
                    }
                    _ => {}
                }
                Ok(())
            },
        )?;
        if !done {
            if let Some(p) = pending.take() {
                self.emit(p, ctx, sinks, has_reference)?;
                emitted += 1;
            }
        }
        if !started || emitted != until {
            return Err(ArchiveError::Inconsistent(format!(
                "the archive holds {emitted} steps before its checkpoint of step {until}"
            )));
        }
        Ok(emitted)
    }

    /// One step's record with the flags the run gave it: the shape on the decimation's steps,
    /// a checkpoint on the flushed steps and every `checkpoint_every` steps (a state or a
    /// checkpoint the run's finish wrote at its last step is not a step's).
    fn emit(
        &self,
        p: Pending,
        ctx: &RunContext,
        sinks: &mut [&mut dyn Sink],
        has_reference: bool,
    ) -> Result<(), ArchiveError> {
        let Some(d) = p.diag else { return Ok(()) };
        let k = d.step;
        let log_shape = k.is_multiple_of(ctx.log_every) && p.state.is_some();
        let checkpoint = (d.flushed || k.is_multiple_of(self.checkpoint_every)) && p.checkpoint.is_some();
        let base = match (&p.state, &p.checkpoint) {
            (Some(s), _) if log_shape => Some(s),
            (_, Some(c)) if checkpoint => Some(c),
            _ => None,
        };
        let stats = d.to_stats();
        let cp = if checkpoint { p.checkpoint.as_ref() } else { None };
        let rec = match base {
            Some(b) => pending_record(
                cp.unwrap_or(b),
                if log_shape { p.state.as_ref() } else { None },
                stats,
                &p.residuals,
                &p.events,
                log_shape,
                checkpoint,
                d.flushed,
                has_reference,
            )?,
            None => Owned {
                stats,
                residuals: p.residuals,
                events: p.events,
                state: None,
                log_shape: false,
                checkpoint: false,
                flush: d.flushed,
                reference_error: None,
            },
        };
        with_record(&rec, |r| {
            for s in sinks.iter_mut() {
                s.step(r)?;
            }
            Ok(())
        })
    }
}

/// One archived step, gathered from its messages.
#[derive(Default)]
struct Pending {
    diag: Option<proto::StepDiagnostics>,
    residuals: Vec<f64>,
    events: Vec<cablesim_core::loops::LoopEvent>,
    state: Option<proto::CableState>,
    checkpoint: Option<proto::CableState>,
}

impl Pending {
    fn take(&mut self) -> Option<Pending> {
        self.diag.is_some().then(|| std::mem::take(self))
    }
}

/// An owned state: positions, velocities, stretches, loop ranges, and for a checkpoint its
/// older levels and restart state.
struct OwnedState {
    positions: Vec<V2>,
    velocities: Vec<V2>,
    stretch: Vec<f64>,
    loop_ranges: Vec<u32>,
    history: Option<Vec<Vec<V2>>>,
    restart: Option<cablesim_core::stepper::Restart>,
}

/// An owned record (what [`StepRecord`] borrows).
struct Owned {
    stats: StepStats,
    residuals: Vec<f64>,
    events: Vec<cablesim_core::loops::LoopEvent>,
    state: Option<OwnedState>,
    log_shape: bool,
    checkpoint: bool,
    flush: bool,
    reference_error: Option<f64>,
}

/// The record of an archived level: its arrays from `base` (the checkpoint where it is one),
/// its reference error from the logged `state`.
#[allow(clippy::too_many_arguments)]
fn pending_record(
    base: &proto::CableState,
    state: Option<&proto::CableState>,
    stats: StepStats,
    residuals: &[f64],
    events: &[cablesim_core::loops::LoopEvent],
    log_shape: bool,
    checkpoint: bool,
    flush: bool,
    has_reference: bool,
) -> Result<Owned, ArchiveError> {
    let n = base.x.len();
    let (positions, velocities) = archive::positions(base)?;
    let (history, restart) = if checkpoint && base.history.len() == 6 * n {
        let h = &base.history;
        let levels = older_levels(h, n).to_vec();
        let r = match &base.restart {
            Some(r) => Some(r.to_restart(base.step, base.dt).map_err(|e| {
                ArchiveError::Inconsistent(format!("the checkpoint of step {}: {e}", base.step))
            })?),
            None => None,
        };
        (Some(levels), r)
    } else {
        (None, None)
    };
    Ok(Owned {
        stats,
        residuals: residuals.to_vec(),
        events: events.to_vec(),
        state: Some(OwnedState {
            positions,
            velocities,
            stretch: base.stretch.clone(),
            loop_ranges: base.loop_ranges.clone(),
            history,
            restart,
        }),
        log_shape,
        checkpoint,
        flush,
        reference_error: match (state, has_reference) {
            (Some(s), true) => Some(s.reference_l1),
            _ => None,
        },
    })
}

/// Calls `f` with the record `o` borrows as.
fn with_record(
    o: &Owned,
    f: impl FnOnce(&StepRecord) -> Result<(), cablesim_run::SinkError>,
) -> Result<(), ArchiveError> {
    let state = o.state.as_ref().map(|s| StateView {
        positions: &s.positions,
        velocities: &s.velocities,
        stretch: &s.stretch,
        loop_ranges: &s.loop_ranges,
        history: s.history.as_deref(),
        restart: s.restart.as_ref(),
    });
    let rec = StepRecord {
        stats: o.stats,
        residuals: &o.residuals,
        loop_events: &o.events,
        state,
        log_shape: o.log_shape,
        checkpoint: o.checkpoint,
        flush: o.flush,
        reference_error: o.reference_error,
    };
    f(&rec).map_err(ArchiveError::Sink)
}
