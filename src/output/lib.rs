//! The outputs besides the archive: the Rerun recording and its layout ([`RerunSink`],
//! [`blueprint`]), `replay` (an archive into a recording), the run summary, the progress bar,
//! both files as one sink ([`FileSinks`]) and plots.  The archive crate's modules are
//! re-exported under their names, so `cablesim_output::archive` is
//! `cablesim_archive::archive`.

pub mod blueprint;
pub mod compare;
pub mod ensemble;
pub mod estimate;
mod files;
pub mod plot;
mod progress;
pub mod replay;
mod rerun_sink;
pub mod series;

pub use cablesim_archive::summary::{ErrorEstimate, RunSummary, SummarySink};
pub use cablesim_archive::{
    archive, mcap_read, outcome, proto, recover, resume, steps, topics, wall_checkpoint, McapSink,
};
pub use files::FileSinks;
pub use progress::ProgressSink;
pub use rerun_sink::{RerunSink, RerunTargets, StudyRecording, LOOPBACK};
