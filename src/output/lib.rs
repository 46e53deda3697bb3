//! The outputs (the I/O edge of the library): the run summary, the progress bar, the file
//! writers (all implement [`cablesim_run::Sink`]), archive reading, and plots.

pub mod archive;
pub mod blueprint;
mod files;
mod inspect;
pub mod mcap_read;
mod mcap_sink;
pub mod outcome;
pub mod plot;
mod progress;
pub mod proto;
pub mod recover;
mod replace;
mod rerun_sink;
pub mod resume;
pub mod steps;
mod style;
mod summary;
pub mod topics;

pub use files::FileSinks;
pub use mcap_sink::McapSink;
pub use progress::ProgressSink;
pub use rerun_sink::{RerunSink, RerunTargets, StudyRecording};
pub use summary::{RunSummary, SummarySink};
