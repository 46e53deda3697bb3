//! The one trait every output implements, and what it may fail with.

use crate::record::{Outcome, RunContext, StepRecord};

/// What a sink may fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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

/// An error with its causes on one line, `error: cause: cause ...`.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s += ": ";
        s += &c.to_string();
        cause = c.source();
    }
    s
}

impl SinkError {
    /// The error with its causes, `sink: cause: cause ...`.
    pub fn chain(&self) -> String {
        error_chain(self)
    }
}

/// Observer of a run.  Every method defaults to doing nothing; every sink receives the same
/// records, so two sinks cannot disagree about what happened.
pub trait Sink {
    /// Before the first step, with the initial level's record.
    fn start(&mut self, _ctx: &RunContext, _initial: &StepRecord) -> Result<(), SinkError> {
        Ok(())
    }
    /// After each accepted step.
    fn step(&mut self, _record: &StepRecord) -> Result<(), SinkError> {
        Ok(())
    }
    /// Whether the sink reads the levels' logged states: shapes, restart checkpoints and the
    /// reference errors of logged shapes.  When no sink does, the runner does not build them
    /// (a scene pays for no logging it does not use).  Default: it does.
    fn reads_states(&self) -> bool {
        true
    }
    /// Once at the end, whatever the outcome, with the last accepted level (its shape and
    /// checkpoint flags set where the last step's record did not already log them).
    fn finish(&mut self, _outcome: &Outcome, _last: &StepRecord) -> Result<(), SinkError> {
        Ok(())
    }
}

/// A sink that does nothing.
impl Sink for () {
    fn reads_states(&self) -> bool {
        false
    }
}
