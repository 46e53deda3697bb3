//! The archive read back as the run's records: the one reader that `inspect`, `replay`,
//! `resume` (and through it the studies' resumed runs) use.
//!
//! [`read_steps`] streams an archive with [`crate::archive::stream`] (bounded, checked, up to
//! the last complete record of a cut file) and groups its messages as the run wrote them: the
//! initial level ([`Item::Initial`]: its state, after the checkpoint the start wrote), then
//! per step its diagnostics and the messages that follow them ([`ArchivedStep`]: residuals,
//! loop events, the state and checkpoint the run wrote for it), then the outcome entry
//! ([`Item::End`]).  [`ArchivedStep::record`] and [`initial_record`] rebuild the
//! [`OwnedRecord`] the runner handed its sinks, with the flags it gave them, so one rule
//! decides what a replayed or re-emitted step is.

use std::collections::BTreeMap;
use std::path::Path;

use crate::archive::{self, ArchiveError, Record, Streamed};
use crate::proto;
use crate::topics;
use cablesim_core::loops::LoopEvent;
use cablesim_core::model::V2;
use cablesim_core::stepper::StepStats;
use cablesim_run::{OwnedRecord, OwnedState};

/// One archived step: its diagnostics and what the run wrote after them up to the next
/// step's (after the last step, also what the run's finish wrote: see
/// [`ArchivedStep::finish_state`]).
#[derive(Debug, Clone, Default)]
pub struct ArchivedStep {
    /// `/diagnostics`: the step's figures.
    pub diag: proto::StepDiagnostics,
    /// `/solver/residual`: the residual after each inner iteration (index 0: the predictor).
    pub residuals: Vec<f64>,
    /// `/loops/events`: the loop events the step detected.
    pub events: Vec<LoopEvent>,
    /// `/cable/state`: the shape logged at this step, if any (the last one written).
    pub state: Option<proto::CableState>,
    /// `/cable/checkpoint`: the checkpoint written at this step, if any (the last one).
    pub checkpoint: Option<proto::CableState>,
}

/// What [`read_steps`] hands its callback, in the order the run wrote it.
// One `Initial` per archive, moved once: its size against a step's costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Item {
    /// The initial level: its state, and the checkpoint the start wrote before it (none in
    /// archives written before the start wrote one).
    Initial {
        /// `/cable/state` of step 0.
        state: proto::CableState,
        /// `/cable/checkpoint` of step 0.
        checkpoint: Option<proto::CableState>,
    },
    /// One step, complete.
    Step(ArchivedStep),
    /// The run's outcome entry: no step follows.
    End,
}

/// The run's cadences, from its metadata: which archived states were a step's own.
#[derive(Debug, Clone, Copy)]
pub struct Cadence {
    /// Shapes were logged every this many steps.
    pub log_every: u64,
    /// Checkpoints were written every this many steps (and, by earlier builds, at every
    /// flushed step).
    pub checkpoint_every: u64,
    /// The scene's step (what a step of an archive written before adaptive steps took).
    pub dt: f64,
}

/// Reads an archive as [`Item`]s (see the module's documentation); `on_meta` sees each
/// metadata record.  `on_item` returns whether to go on: after `false` no item follows
/// (the file is still read to its end, for the figures [`Streamed`] reports).  A step
/// before the initial state is an inconsistent archive.
pub fn read_steps(
    path: &Path,
    on_meta: impl FnMut(&str, &BTreeMap<String, String>),
    mut on_item: impl FnMut(Item) -> Result<bool, ArchiveError>,
) -> Result<Streamed, ArchiveError> {
    let mut initial_checkpoint = None;
    let mut started = false;
    let mut pending: Option<ArchivedStep> = None;
    let mut going = true;
    let mut give = |item: Item, going: &mut bool| -> Result<(), ArchiveError> {
        if *going {
            *going = on_item(item)?;
        }
        Ok(())
    };
    let read = archive::stream(path, on_meta, |_, _, rec| {
        if !going {
            return Ok(());
        }
        match rec {
            Record::Checkpoint(c) if !started => initial_checkpoint = Some(c),
            Record::State(state) if !started => {
                started = true;
                give(Item::Initial { state, checkpoint: initial_checkpoint.take() }, &mut going)?;
            }
            Record::Diagnostics(d) if !started => {
                return Err(ArchiveError::Inconsistent(format!(
                    "the diagnostics of step {} come before the initial state",
                    d.step
                )));
            }
            Record::Diagnostics(diag) => {
                if let Some(p) = pending.take() {
                    give(Item::Step(p), &mut going)?;
                }
                pending = Some(ArchivedStep { diag, ..Default::default() });
            }
            Record::Log(l) if l.name == topics::OUTCOME_LOG_NAME => {
                if let Some(p) = pending.take() {
                    give(Item::Step(p), &mut going)?;
                }
                give(Item::End, &mut going)?;
            }
            rec => {
                let Some(p) = pending.as_mut() else { return Ok(()) };
                match rec {
                    Record::Residual(r) => p.residuals.push(r.residual),
                    Record::LoopEvent(e) => p.events.push(e.to_event()),
                    Record::State(s) => p.state = Some(s),
                    Record::Checkpoint(c) => p.checkpoint = Some(c),
                    _ => {}
                }
            }
        }
        Ok(())
    })?;
    if let Some(p) = pending.take() {
        give(Item::Step(p), &mut going)?;
    }
    Ok(read)
}

impl ArchivedStep {
    /// The step number.
    pub fn step(&self) -> u64 {
        self.diag.step
    }

    /// The record the runner handed its sinks at this step: the shape on the decimation's
    /// steps, the checkpoint on the flushed steps and every `checkpoint_every` steps (a state
    /// or a checkpoint the run's finish wrote after its last step is not the step's).  A
    /// checkpoint's older levels and restart state are decoded only with `restart` (a
    /// resume needs them; a replay into the viewer does not, and reads an archive whose
    /// restart states it could not decode).
    pub fn record(
        &self,
        cadence: Cadence,
        has_reference: bool,
        restart: bool,
    ) -> Result<OwnedRecord, ArchiveError> {
        let k = self.diag.step;
        let shape = self.state.as_ref().filter(|_| k.is_multiple_of(cadence.log_every));
        let checkpoint = self
            .checkpoint
            .as_ref()
            .filter(|_| self.diag.flushed || k.is_multiple_of(cadence.checkpoint_every));
        Ok(OwnedRecord {
            stats: self.diag.to_stats(cadence.dt),
            residuals: self.residuals.clone(),
            loop_events: self.events.clone(),
            // A checkpoint carries the same level as the shape, and its older levels.
            state: checkpoint
                .or(shape)
                .map(|b| owned_state(b, restart && checkpoint.is_some()))
                .transpose()?,
            log_shape: shape.is_some(),
            checkpoint: checkpoint.is_some(),
            flush: self.diag.flushed,
            reference_error: shape.filter(|_| has_reference).map(|s| s.reference_l1),
        })
    }

    /// The last shape the run's finish logged after this step (its last), where the
    /// decimation did not log that step.
    pub fn finish_state(&self, cadence: Cadence) -> Option<&proto::CableState> {
        self.state.as_ref().filter(|_| !self.diag.step.is_multiple_of(cadence.log_every))
    }
}

/// The record the runner handed its sinks' `start`: the initial level, its shape logged and
/// flagged a checkpoint as the start flags it, its arrays from the checkpoint where the start
/// archived one (with its older levels and the initial energy, with `restart`: see
/// [`ArchivedStep::record`]).
pub fn initial_record(
    state: &proto::CableState,
    checkpoint: Option<&proto::CableState>,
    has_reference: bool,
    restart: bool,
) -> Result<OwnedRecord, ArchiveError> {
    let mut stats = initial_stats(state);
    let restart_state = checkpoint.and_then(|c| c.restart.as_ref()).filter(|_| restart);
    if let Some(e) = restart_state.and_then(|r| r.initial_energy.as_ref()) {
        stats.energy = e.to_snapshot().map_err(ArchiveError::Inconsistent)?;
    }
    Ok(OwnedRecord {
        stats,
        state: Some(owned_state(checkpoint.unwrap_or(state), restart)?),
        log_shape: true,
        checkpoint: true,
        reference_error: has_reference.then_some(state.reference_l1),
        ..Default::default()
    })
}

/// The figures of an archived level that has no diagnostics of its own (the initial level,
/// the finish's): its step, time, stretches and loops (its energies are not archived in a
/// plain state).
pub fn initial_stats(s: &proto::CableState) -> StepStats {
    StepStats::of_level(s.step, s.time, s.dt, &s.stretch, Default::default(), s.loop_ranges.len() / 2)
}

/// A plain record of an archived level without diagnostics: its shape, no inner iterations.
pub fn shape_record(s: &proto::CableState, has_reference: bool) -> Result<OwnedRecord, ArchiveError> {
    Ok(OwnedRecord {
        stats: initial_stats(s),
        state: Some(owned_state(s, false)?),
        log_shape: true,
        reference_error: has_reference.then_some(s.reference_l1),
        ..Default::default()
    })
}

/// An archived state as a record's state; with its older levels and restart state where
/// `checkpoint` (and the archive has them).
fn owned_state(base: &proto::CableState, checkpoint: bool) -> Result<OwnedState, ArchiveError> {
    let n = base.x.len();
    let (positions, velocities) = archive::positions(base)?;
    let (history, restart) = if checkpoint && base.history.len() == 6 * n {
        let levels = older_levels(&base.history, n).to_vec();
        let restart = match &base.restart {
            Some(r) => Some(r.to_restart(base.step, base.dt).map_err(|e| {
                ArchiveError::Inconsistent(format!("the checkpoint of step {}: {e}", base.step))
            })?),
            None => None,
        };
        (Some(levels), restart)
    } else {
        (None, None)
    };
    Ok(OwnedState {
        positions,
        velocities,
        stretch: base.stretch.clone(),
        loop_ranges: base.loop_ranges.clone(),
        history,
        restart,
    })
}

/// The three older levels of a checkpoint (`history`, 6 values per node, checked to be
/// that long by the reader).
pub(crate) fn older_levels(h: &[f64], nodes: usize) -> [Vec<V2>; 3] {
    let level = |k: usize| {
        h[2 * k * nodes..2 * (k + 1) * nodes].chunks_exact(2).map(|p| V2::new(p[0], p[1])).collect()
    };
    [level(0), level(1), level(2)]
}
