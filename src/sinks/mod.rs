//! Observers of a run (the I/O edge of the library): the run summary, the progress bar,
//! and the file writers.  All implement [`crate::runner::Sink`].

pub mod progress;
pub mod summary;

pub use progress::ProgressSink;
pub use summary::{RunSummary, SummarySink};
