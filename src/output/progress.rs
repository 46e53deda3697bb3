//! A progress bar on standard error for runs that take more than a moment.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use cablesim_run::{Outcome, RunContext, Sink, SinkError, StepRecord};

/// Shows a bar once the run has lasted `delay`; hidden when standard error is not a
/// terminal (indicatif's rule), so logs and CI stay clean.
#[derive(Debug)]
pub struct ProgressSink {
    delay: Duration,
    started: Option<Instant>,
    bar: Option<ProgressBar>,
    total: u64,
}

impl Default for ProgressSink {
    fn default() -> Self {
        ProgressSink { delay: Duration::from_millis(700), started: None, bar: None, total: 0 }
    }
}

impl Sink for ProgressSink {
    fn start(&mut self, ctx: &RunContext, _initial: &StepRecord) -> Result<(), SinkError> {
        self.started = Some(Instant::now());
        self.total = ctx.steps;
        Ok(())
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let st = &r.stats;
        // Check the clock only every 256 steps: the bar must cost nothing per step.
        if !st.step.is_multiple_of(256) {
            return Ok(());
        }
        if self.bar.is_none() && self.started.is_some_and(|t| t.elapsed() >= self.delay) {
            let bar = ProgressBar::with_draw_target(Some(self.total), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} steps  t={msg}  {per_sec}  eta {eta}")
                    .expect("static template"),
            );
            self.bar = Some(bar);
        }
        if let Some(b) = &self.bar {
            b.set_position(st.step);
            b.set_message(format!("{:.3}  loops={}", st.time, st.loops));
        }
        Ok(())
    }

    /// The bar shows the step, the time and the loop count alone.
    fn reads_states(&self) -> bool {
        false
    }

    fn finish(&mut self, _o: &Outcome, _last: &StepRecord) -> Result<(), SinkError> {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        Ok(())
    }
}
