//! The run's two files, the Rerun recording and the MCAP archive, as one sink: the command
//! line runs it on one output thread ([`cablesim_run::Threaded`]), beside the solver.

use crate::rerun_sink::RerunSink;
use cablesim_archive::McapSink;
use cablesim_run::{Outcome, RunContext, Sink, SinkError, StepRecord};

/// The recording and the archive of a run (either may be off).
#[derive(Default)]
pub struct FileSinks {
    /// The Rerun recording.
    pub rerun: Option<RerunSink>,
    /// The MCAP archive.
    pub mcap: Option<McapSink>,
}

impl FileSinks {
    /// Whether there is anything to write.
    pub fn any(&self) -> bool {
        self.rerun.is_some() || self.mcap.is_some()
    }

    fn each(&mut self) -> impl Iterator<Item = &mut dyn Sink> {
        let r = self.rerun.as_mut().map(|s| s as &mut dyn Sink);
        let m = self.mcap.as_mut().map(|s| s as &mut dyn Sink);
        r.into_iter().chain(m)
    }
}

/// As the runner treats a list of sinks: each is started and finished even if another
/// fails (the first error is returned); a step stops at the first failing one.
impl Sink for FileSinks {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        self.each().map(|s| s.start(ctx, initial)).fold(Ok(()), Result::and)
    }

    fn step(&mut self, record: &StepRecord) -> Result<(), SinkError> {
        self.each().try_for_each(|s| s.step(record))
    }

    fn finish(&mut self, outcome: &Outcome, last: &StepRecord) -> Result<(), SinkError> {
        self.each().map(|s| s.finish(outcome, last)).fold(Ok(()), Result::and)
    }
}
