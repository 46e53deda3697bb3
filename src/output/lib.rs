//! The outputs (the I/O edge of the library): the run summary, the progress bar, the file
//! writers (all implement [`cablesim_run::Sink`]), archive reading, and plots.

pub mod archive;
pub mod blueprint;
pub mod files;
pub mod inspect;
pub mod mcap_read;
pub mod mcap_sink;
pub mod outcome;
pub mod plot;
pub mod progress;
pub mod proto;
pub mod recover;
pub mod replace;
pub mod rerun_sink;
pub mod resume;
pub mod steps;
pub mod style;
pub mod summary;
pub mod topics;

pub use files::FileSinks;
pub use mcap_sink::McapSink;
pub use progress::ProgressSink;
pub use rerun_sink::{RerunSink, RerunTargets, StudyRecording};
pub use summary::{RunSummary, SummarySink};
