//! An in-memory recording sink: what tests and studies read back from a run (step figures,
//! loop events, the states at chosen steps, the outcome).

use std::collections::BTreeSet;

use crate::record::{Outcome, RunContext, StepRecord};
use crate::sink::{Sink, SinkError};
use cablesim_core::loops::LoopEvent;
use cablesim_core::model::V2;
use cablesim_core::stepper::StepStats;

/// A state kept by the [`Recorder`].
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedState {
    /// Step.
    pub step: u64,
    /// Simulation time.
    pub time: f64,
    /// Node positions.
    pub positions: Vec<V2>,
    /// Cell stretches.
    pub stretch: Vec<f64>,
}

/// Keeps the records of a run in memory.
#[derive(Debug, Clone, Default)]
pub struct Recorder {
    /// Steps whose state to keep (besides the ones asked for with `keep_logged`).
    keep: BTreeSet<u64>,
    /// Keep the states the runner logs (its decimation).
    keep_logged: bool,
    /// Keep every step's figures.
    keep_stats: bool,
    /// The step figures (step 0 first when kept).
    pub stats: Vec<StepStats>,
    /// The states kept, in step order.
    pub states: Vec<RecordedState>,
    /// Every loop event.
    pub loop_events: Vec<LoopEvent>,
    /// Smallest stretch over the steps taken.
    pub lambda_min: f64,
    /// The outcome, once the run has finished.
    pub outcome: Option<Outcome>,
}

impl Recorder {
    /// A recorder keeping the outcome, the loop events and the smallest stretch only.
    pub fn new() -> Self {
        Recorder { lambda_min: f64::INFINITY, ..Default::default() }
    }

    /// Also keeps the states of these steps.
    pub fn states_at(mut self, steps: impl IntoIterator<Item = u64>) -> Self {
        self.keep.extend(steps);
        self
    }

    /// Also keeps the states the runner logs.
    pub fn logged_states(mut self) -> Self {
        self.keep_logged = true;
        self
    }

    /// Also keeps every step's figures.
    pub fn step_stats(mut self) -> Self {
        self.keep_stats = true;
        self
    }

    /// The kept state of step `k`.
    pub fn state(&self, k: u64) -> Option<&RecordedState> {
        self.states.iter().find(|s| s.step == k)
    }

    fn take(&mut self, r: &StepRecord) {
        self.lambda_min = self.lambda_min.min(r.stats.lambda_min);
        if self.keep_stats {
            self.stats.push(r.stats);
        }
        self.loop_events.extend_from_slice(r.loop_events);
        let wanted = self.keep.contains(&r.step()) || (self.keep_logged && r.log_shape);
        if let (true, Some(s)) = (wanted, r.state) {
            if self.states.last().is_none_or(|last| last.step != r.step()) {
                self.states.push(RecordedState {
                    step: r.step(),
                    time: r.time(),
                    positions: s.positions.to_vec(),
                    stretch: s.stretch.to_vec(),
                });
            }
        }
    }
}

impl Sink for Recorder {
    fn start(&mut self, _ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        // The smallest stretch is over the steps taken (the initial level is the scene's).
        let lambda_min = self.lambda_min;
        self.take(initial);
        self.lambda_min = lambda_min;
        Ok(())
    }

    fn step(&mut self, record: &StepRecord) -> Result<(), SinkError> {
        self.take(record);
        Ok(())
    }

    fn finish(&mut self, outcome: &Outcome, last: &StepRecord) -> Result<(), SinkError> {
        if let (true, true, Some(s)) = (self.keep_logged, last.log_shape, last.state) {
            self.states.push(RecordedState {
                step: last.step(),
                time: last.time(),
                positions: s.positions.to_vec(),
                stretch: s.stretch.to_vec(),
            });
        }
        self.outcome = Some(outcome.clone());
        Ok(())
    }
}
