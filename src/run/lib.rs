//! One run: the loop that drives a [`cablesim_core::stepper::Stepper`] ([`runner`]), the
//! per-level record every sink receives ([`record`]), the [`Sink`] trait ([`sink`]), a
//! wrapper that runs a sink on a thread of its own ([`threaded`]), the watchdog
//! ([`watchdog`]) and an in-memory recording sink for tests and studies ([`memory`]).

pub mod memory;
pub mod record;
pub mod runner;
pub mod sink;
pub mod threaded;
pub mod watchdog;

pub use memory::Recorder;
pub use record::{Outcome, OwnedRecord, OwnedState, RunContext, StateView, Status, StepRecord};
pub use runner::{
    context, resume, run, start, Finished, RunOptions, CHECKPOINT_EVERY, DEFAULT_FLUSH_EVERY,
    DEFAULT_LOG_EVERY,
};
pub use sink::{Sink, SinkError};
pub use threaded::Threaded;
pub use watchdog::RunError;
