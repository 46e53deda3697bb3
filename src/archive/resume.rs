//! `cablesim resume`: continuing a run from its archive.
//!
//! A run's archive holds restart checkpoints (`/cable/checkpoint`: the four levels, the
//! velocities and stretches, and [`proto::RestartState`], the rest of the stepper's state) at
//! the start, every `checkpoint_every` steps and at the end (archives of earlier builds also
//! at every flushed step); the latest flushed step's is beside it.  To resume:
//!
//! 1. [`resume_point`] reads the archive with the bounded, checked reader (an unfinished
//!    archive is read up to its last complete record or chunk) and picks its last checkpoint
//!    `K`, with the run's scene, name and cadences from the metadata record (an archive cut
//!    before its first checkpoint starts again from the scene: `K` = 0), or the wall-time
//!    checkpoint beside it ([`wall_checkpoint`]) where that is the run's, later, and of a
//!    step the archive holds;
//! 2. [`ResumePoint::stepper`] restores the stepper at `K` ([`Stepper::restore`]: every array
//!    is checked against the scene first);
//! 3. [`ResumePoint::reemit`] hands the outputs the run's records up to `K` again, rebuilt
//!    from the archive (as a replay does), with the flags the run gave them, so the new files
//!    hold the same messages, chunks and recording as the run's own up to `K`;
//! 4. the runner continues from `K` ([`cablesim_run::resume`]).
//!
//! The steps after `K` are recomputed, bit for bit what the run would have computed: the files
//! of a resumed run equal an uninterrupted run's (tests/it/resume.rs).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use crate::archive::{self, ArchiveError};
use crate::proto;
use crate::steps::{self, Cadence, Item};
use crate::topics::key;
use crate::wall_checkpoint;
use cablesim_core::inner::{InnerSolver, DEFAULT_JACOBIAN_AGE};
use cablesim_core::stepper::Stepper;
use cablesim_run::{Finished, RunContext, RunOptions, Sink, SinkError, Status, CHECKPOINT_EVERY};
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
    // Before the renames, a failure (a full disk, most often) leaves the old files and no
    // part of the new ones.
    let discard = |e: ResumeError| {
        for (written, _) in files {
            let _ = std::fs::remove_file(written);
        }
        e
    };
    {
        let ctx = point.context(name, &scenario);
        let mut sinks = outputs.sinks(true);
        point
            .reemit(&ctx, &stepper, &mut sinks)
            .map_err(|source| discard(ResumeError::Reemit { path: path(), source }))?;
    }
    // The recording needs no sync: a later resume rewrites it whole from the archive (and a
    // sync would cut its chunks where the uninterrupted run's are not cut).
    outputs.sync_archive().map_err(|e| discard(ResumeError::Sync(e)))?;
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
    /// The checkpoint is the wall-time one beside the archive ([`wall_checkpoint`]).
    pub from_wall_checkpoint: bool,
    /// What was set aside (a wall-time checkpoint that is damaged, another run's, or ahead
    /// of the archive), for the user.
    pub warnings: Vec<String>,
}

/// Finds the last restart checkpoint of an archive.
pub fn resume_point(path: &Path) -> Result<ResumePoint, ArchiveError> {
    let md = archive::run_metadata(path)?;
    let mut config = archive::config_of(&md)?;
    let name = md.get(key::NAME).cloned().unwrap_or_default();
    let log_every = positive(&md, key::LOG_EVERY, None)?;
    let checkpoint_every = positive(&md, key::CHECKPOINT_EVERY, Some(CHECKPOINT_EVERY))?;
    // The wall-time checkpoint beside the archive, if it is this run's (one that is damaged
    // or another's is set aside with a warning: the archive's own checkpoints still hold).
    let identity = wall_checkpoint::identity_of(&md);
    let side_path = wall_checkpoint::path_for(path);
    let mut warnings = Vec::new();
    let side = wall_checkpoint::read(&side_path, identity)
        .unwrap_or_else(|e| {
            warnings.push(format!("{} set aside: {e}", side_path.display()));
            None
        })
        .filter(|c| c.restart.is_some());
    let (mut side_time, mut from_wall) = (None, false);
    let mut best: Option<proto::CableState> = None;
    let mut last_step = 0;
    let mut lagged = false;
    let read = steps::read_steps(
        path,
        |_, _| {},
        |item| {
            let checkpoint = match item {
                Item::Initial { checkpoint, .. } => checkpoint,
                Item::Step(s) => {
                    last_step = s.step();
                    if side.as_ref().is_some_and(|c| c.step == s.step()) {
                        side_time = Some(s.diag.time);
                    }
                    s.checkpoint
                }
                Item::End => None,
            };
            if let Some(c) = checkpoint.filter(|c| c.restart.is_some() || c.step == 0) {
                lagged |= c.restart.as_ref().is_some_and(|r| r.jacobian_level.is_some());
                best = Some(c);
            }
            Ok(true)
        },
    )?;
    if let Some(c) = side {
        match later_checkpoint(c, side_time, best.as_ref(), last_step) {
            Ok(Some(c)) => {
                best = Some(c);
                from_wall = true;
            }
            Ok(None) => {}
            Err(e) => warnings.push(format!("{} set aside: {e}", side_path.display())),
        }
    }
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
    if let Some(c) = best.as_ref().filter(|_| config.numerics.adaptive.is_some()) {
        // An adaptive run's checkpoint: its controller keeps the time the state says.
        let kept = c.restart.as_ref().and_then(|r| r.controller.as_ref()).and_then(|k| k.time);
        if kept != Some(c.time) {
            return Err(ArchiveError::Inconsistent(format!(
                "the checkpoint of step {} at time {} has the step controller's time {kept:?}",
                c.step, c.time
            )));
        }
    } else if let Some(c) = &best {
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
        from_wall_checkpoint: from_wall,
        warnings,
    })
}

/// The metadata's positive integer `k` (`default` where it has none).
fn positive(md: &BTreeMap<String, String>, k: &str, default: Option<u64>) -> Result<u64, ArchiveError> {
    match (md.get(k), default) {
        (Some(v), _) => v
            .parse::<u64>()
            .ok()
            .filter(|v| *v > 0)
            .ok_or_else(|| ArchiveError::Config(format!("{k} = {v:?} is not a positive integer"))),
        (None, Some(d)) => Ok(d),
        (None, None) => Err(ArchiveError::Config(format!("no {k} key"))),
    }
}

/// The wall-time checkpoint `c` where it is later than the archive's last checkpoint `best`
/// and the archive holds its step at its time (`at`: the archive's time of that step, if it
/// holds it; `last_step`: its last).
fn later_checkpoint(
    c: proto::CableState,
    at: Option<f64>,
    best: Option<&proto::CableState>,
    last_step: u64,
) -> Result<Option<proto::CableState>, String> {
    if best.is_some_and(|b| c.step <= b.step) {
        return Ok(None);
    }
    match at {
        Some(t) if t == c.time => Ok(Some(c)),
        Some(t) => Err(format!("its step {} is at t = {}, the archive's at t = {t}", c.step, c.time)),
        None => Err(format!("the archive holds no step {} (it ends at step {last_step})", c.step)),
    }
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
        let [h1, h2, h3] = steps::older_levels(&c.history, n);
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
        let cadence = Cadence {
            log_every: ctx.log_every,
            checkpoint_every: self.checkpoint_every,
            dt: ctx.config.numerics.dt,
        };
        // The run's initial energy, as the checkpoint the run continues from carries it.
        let initial_energy = match self.checkpoint.as_ref().and_then(|c| c.restart.as_ref()) {
            Some(r) => r
                .initial_energy
                .as_ref()
                .map(|e| e.to_snapshot())
                .transpose()
                .map_err(ArchiveError::Inconsistent)?,
            None => None,
        };
        let (mut started, mut emitted) = (false, 0u64);
        steps::read_steps(
            &self.archive,
            |_, _| {},
            |item| match item {
                Item::Initial { state, checkpoint } => {
                    let mut r = steps::initial_record(&state, checkpoint.as_ref(), has_reference, true)?;
                    if let Some(e) = initial_energy {
                        r.stats.energy = e;
                    }
                    for k in sinks.iter_mut() {
                        k.start(ctx, &r.view())?;
                    }
                    started = true;
                    Ok(until > 0)
                }
                Item::Step(s) if s.step() <= until => {
                    let r = s.record(cadence, has_reference, true)?;
                    for k in sinks.iter_mut() {
                        k.step(&r.view())?;
                    }
                    emitted += 1;
                    Ok(s.step() < until)
                }
                Item::Step(_) | Item::End => Ok(false),
            },
        )?;
        if !started || emitted != until {
            return Err(ArchiveError::Inconsistent(format!(
                "the archive holds {emitted} steps before its checkpoint of step {until}"
            )));
        }
        Ok(emitted)
    }
}
