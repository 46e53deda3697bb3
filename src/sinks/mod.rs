//! Observers of a run (the I/O edge of the library): the run summary, the progress bar,
//! and the file writers.  All implement [`crate::runner::Sink`].

pub mod mcap_sink;
pub mod progress;
pub mod proto;
pub mod rerun_sink;
pub mod summary;

/// Default shape decimation of the Rerun and MCAP sinks (`--log-every`), chosen from the
/// logging-cost measurements in the README.
pub const DEFAULT_LOG_EVERY: u64 = 50;

pub use mcap_sink::McapSink;
pub use progress::ProgressSink;
pub use rerun_sink::{RerunSink, RerunTargets};
pub use summary::{RunSummary, SummarySink};
