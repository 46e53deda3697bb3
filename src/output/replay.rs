//! `cablesim replay`: the Rerun recording of a run rebuilt from its archive alone.  The
//! archive's steps ([`cablesim_archive::steps::read_steps`]) become the run's records again
//! and drive the same [`RerunSink`] the run used.

use std::collections::BTreeMap;
use std::path::Path;

use crate::rerun_sink::{RerunSink, RerunTargets};
use cablesim_archive::archive::{config_of, run_metadata, ArchiveError};
use cablesim_archive::outcome::RecordedOutcome;
use cablesim_archive::proto;
use cablesim_archive::steps::{initial_record, initial_stats, read_steps, shape_record, Cadence, Item};
use cablesim_archive::topics::key;
use cablesim_run::{Outcome, OwnedRecord, RunContext, RunError, Sink, Status};
use cablesim_scenes::Scene;

/// What a replay produced.
#[derive(Debug, Clone, Default)]
pub struct ReplayReport {
    /// Steps with diagnostics.
    pub steps: u64,
    /// Shapes logged.
    pub shapes: u64,
    /// Loop events.
    pub loop_events: u64,
    /// The last archived state (bit-exact copy of the run's final state).
    pub final_state: Option<proto::CableState>,
    /// The last checkpoint (the final state with its older levels: a restart point).
    pub final_checkpoint: Option<proto::CableState>,
    /// For an unfinished archive: where it was cut and what was read (see
    /// [`cablesim_archive::archive::Streamed::recovery`]).
    pub recovery: Option<String>,
}

/// What a replay tells its sink at the start: the archived run's own name, cadences and
/// start time.
fn archived_context<'a>(
    md: &BTreeMap<String, String>,
    cfg: &'a Scene,
    name: &'a str,
    scenario: &cablesim_scenes::Scenario,
) -> Result<RunContext<'a>, ArchiveError> {
    let get = |k: &str| md.get(k).cloned().unwrap_or_default();
    let log_every: u64 = get(key::LOG_EVERY).parse().map_err(|_| {
        ArchiveError::Config(format!("log_every = {:?} is not an integer", get(key::LOG_EVERY)))
    })?;
    Ok(RunContext {
        config: cfg,
        name,
        reference: scenario.reference.clone(),
        steps: scenario.steps,
        log_every,
        checkpoint_every: md
            .get(key::CHECKPOINT_EVERY)
            .and_then(|v| v.parse().ok())
            .unwrap_or(cablesim_run::CHECKPOINT_EVERY),
        // Archives written before the start time was archived replay with the epoch.
        started_unix_ns: get(key::STARTED).parse().unwrap_or(0),
    })
}

/// Rebuilds the Rerun recording of a run from its archive alone: the archive's messages
/// become the run's records again and drive the same sink the run used, so the recording
/// has the same entities, timelines and values as the direct one.
pub fn replay(path: &Path, targets: &RerunTargets) -> Result<ReplayReport, ArchiveError> {
    let md = run_metadata(path)?;
    let get = |k: &str| md.get(k).cloned().unwrap_or_default();
    let cfg: Scene = config_of(&md)?;
    let scenario = cablesim_scenes::build(&cfg).map_err(|e| ArchiveError::Config(e.to_string()))?;
    let name = get(key::NAME);
    let has_reference = scenario.reference.is_some();
    let ctx = archived_context(&md, &cfg, &name, &scenario)?;
    let cadence = Cadence {
        log_every: ctx.log_every,
        checkpoint_every: ctx.checkpoint_every,
        dt: ctx.config.numerics.dt,
    };
    let mut sink = RerunSink::new(targets.clone());
    let mut report = ReplayReport::default();
    // The last shape of a run whose last step the decimation did not log was logged by the
    // run's finish, after that step: it is replayed by the finish too, so that the chunks
    // are cut where the run cut them.
    let mut deferred: Option<proto::CableState> = None;
    let read = read_steps(
        path,
        |_, _| {},
        |item| {
            match item {
                Item::Initial { state, checkpoint } => {
                    sink.start(
                        &ctx,
                        &initial_record(&state, checkpoint.as_ref(), has_reference, false)?.view(),
                    )?;
                    report.shapes += 1;
                    report.final_state = Some(state);
                    report.final_checkpoint = checkpoint;
                }
                Item::Step(s) => {
                    let r = s.record(cadence, has_reference, false)?;
                    report.steps += 1;
                    report.loop_events += r.loop_events.len() as u64;
                    report.shapes += u64::from(r.log_shape);
                    sink.step(&r.view())?;
                    if let Some(f) = s.finish_state(cadence) {
                        deferred = Some(f.clone());
                    }
                    if s.state.is_some() {
                        report.final_state = s.state;
                    }
                    if s.checkpoint.is_some() {
                        report.final_checkpoint = s.checkpoint;
                    }
                }
                Item::End => {}
            }
            Ok(true)
        },
    )?;
    let Some(final_state) = report.final_state.as_ref() else {
        return Err(match read.ending.describe(read.size) {
            Some(why) if !read.ending.data_complete() => {
                ArchiveError::CutEarly { what: "initial state", why }
            }
            _ => ArchiveError::Inconsistent("the archive holds no initial state".into()),
        });
    };
    report.recovery = read.recovery();
    // The outcome as the run recorded it; an archive cut short has none.
    let recorded = read.outcome.clone().unwrap_or_else(|| {
        let why = report.recovery.clone().unwrap_or_else(|| "the archive has no outcome entry".into());
        RecordedOutcome {
            status: Status::Interrupted,
            message: format!("run interrupted ({why})"),
            reached: None,
            typed: false,
        }
    });
    let status = recorded.status;
    let error = matches!(status, Status::Diverged | Status::OutputFailed)
        .then(|| RunError::Recorded(recorded.message));
    let o = Outcome {
        status,
        steps: final_state.step,
        time: final_state.time,
        wall_seconds: 0.0,
        error,
        energy: Default::default(),
        loops: Vec::new(),
    };
    let last = match &deferred {
        Some(s) => shape_record(s, has_reference)?,
        None => OwnedRecord { stats: initial_stats(final_state), ..Default::default() },
    };
    report.shapes += u64::from(last.log_shape);
    sink.finish(&o, &last.view())?;
    Ok(report)
}
