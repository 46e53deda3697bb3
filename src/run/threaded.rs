//! A sink on a thread of its own: the solver's thread only copies each record into a
//! recycled buffer and hands batches of them over a bounded channel; the wrapped sink
//! (encoding, compression set-up, file writes) runs beside the solver.  On two cores the
//! outputs then cost the step loop little more than the copy.
//!
//! The wrapped sink receives the same records in the same order, with one difference: a
//! step's state is handed over only where the record logs the shape or is a checkpoint (as
//! in a replay, whose records carry the state at the archived steps only).  Sinks that use
//! the state elsewhere (none of the file writers do) must not be wrapped.
//!
//! A failing sink is noticed by the runner at the next step after the thread has reported
//! it: the run stops at most [`QUEUE`] x [`BATCH`] steps after the failing one (the files of
//! a failed output are incomplete anyway).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::record::{Outcome, OwnedRecord, OwnedState, RunContext, StepRecord};
use crate::sink::{Sink, SinkError};

/// Records handed to the thread at a time (one wake-up of the thread per batch), or fewer
/// once [`HAND_OVER_AFTER`] has passed since the last batch.  A record flagged for flushing
/// is handed over at once, so the wall-time bound on what a kill loses stays that of
/// [`crate::RunOptions::flush_every`], plus the queue.  Large batches (with a queue of
/// [`QUEUE`]) let the solver, the output thread and the file writers wake each other
/// rarely, so two cores idle less between them (measured side by side: `bench/results/`,
/// "output batches").
pub const BATCH: usize = 512;
/// Batches queued before the solver waits for the thread (bounded memory; what the queue
/// holds when the process is killed is lost, as any unflushed output is).
pub const QUEUE: usize = 8;
/// A batch is handed over once this much wall time has passed since the last one, however
/// few records it holds (checked every `CLOCK_EVERY` records): a live viewer of a slow
/// run (an RK inner solver, a fine grid) sees its steps within this, not after 512 steps.
pub const HAND_OVER_AFTER: std::time::Duration = std::time::Duration::from_millis(50);
/// Records between two reads of the clock for [`HAND_OVER_AFTER`].
const CLOCK_EVERY: usize = 16;

/// A batch keeps as many state copies as its records hold, not one per record: a state
/// per record slot, filled wherever a shape step happened to fall in a batch, grew to a
/// state in every slot of each batch in flight over a run, all of it faulted in page by
/// page on the solver's thread (`bench/results/`, "state pool").  The records' own `state`
/// stays `None`; `state_of` points into `states`.
/// Records in use: the first `len` of `records`, their states the first `n_states` of
/// `states` (the rest are spare buffers).
#[derive(Debug, Default)]
struct Batch {
    records: Vec<OwnedRecord>,
    state_of: Vec<Option<usize>>,
    len: usize,
    states: Vec<OwnedState>,
    n_states: usize,
}

impl Batch {
    /// A batch of one record, with its state.
    fn one(r: &StepRecord) -> Self {
        let mut b = Batch::default();
        b.push(r, true);
        b
    }

    /// Appends a copy of `r`; its state only where `with_state`.
    fn push(&mut self, r: &StepRecord, with_state: bool) {
        if self.records.len() == self.len {
            self.records.push(OwnedRecord::default());
            self.state_of.push(None);
        }
        self.records[self.len].fill_but_state(r);
        self.state_of[self.len] = None;
        if let (true, Some(s)) = (with_state, r.state) {
            if self.states.len() == self.n_states {
                self.states.push(OwnedState::default());
            }
            self.states[self.n_states].fill(&s);
            self.state_of[self.len] = Some(self.n_states);
            self.n_states += 1;
        }
        self.len += 1;
    }

    /// Empties the batch (its buffers are kept).
    fn clear(&mut self) {
        self.len = 0;
        self.n_states = 0;
    }

    /// Record `i` again, borrowing this copy.
    fn view(&self, i: usize) -> StepRecord<'_> {
        self.records[i].view_with(self.state_of[i].map(|k| self.states[k].view()))
    }
}

type Call<S> = Box<dyn FnOnce(&mut S) -> Result<(), SinkError> + Send>;

/// What the solver's thread sends.
enum Msg<S> {
    Steps(Batch),
    /// Run this on the sink (after every record sent before) and answer.
    Call(Call<S>, SyncSender<Result<(), SinkError>>),
}

/// The running thread and its channels.
struct Worker<S> {
    tx: SyncSender<Msg<S>>,
    spent: Receiver<Batch>,
    handle: JoinHandle<S>,
    /// Set by the thread once the sink has failed; the error waits in `error`.
    failed: Arc<AtomicBool>,
    error: Arc<Mutex<Option<SinkError>>>,
}

/// A sink run on a thread of its own (see the module's documentation).
pub struct Threaded<S: Sink + Send + 'static> {
    /// The sink while no thread runs it: before the start and after the finish.
    inner: Option<S>,
    worker: Option<Worker<S>>,
    batch: Batch,
    /// When the last batch was handed over.
    sent: std::time::Instant,
}

impl<S: Sink + Send + 'static> Threaded<S> {
    /// Wraps `sink`; its thread starts with the run.
    pub fn new(sink: S) -> Self {
        Threaded { inner: Some(sink), worker: None, batch: Batch::default(), sent: std::time::Instant::now() }
    }

    /// The sink, when no thread runs it (before the start, after the finish).
    pub fn inner(&self) -> Option<&S> {
        self.inner.as_ref()
    }

    /// Runs `f` on the sink after every record handed over so far, and waits for it (e.g.
    /// to make the files durable).
    pub fn call(
        &mut self,
        f: impl FnOnce(&mut S) -> Result<(), SinkError> + Send + 'static,
    ) -> Result<(), SinkError> {
        if self.worker.is_none() {
            return match self.inner.as_mut() {
                Some(s) => f(s),
                None => Ok(()),
            };
        }
        self.send_batch()?;
        let w = self.worker.as_ref().expect("checked");
        let (reply_tx, reply_rx) = sync_channel(1);
        if w.tx.send(Msg::Call(Box::new(f), reply_tx)).is_err() {
            return Err(self.stopped());
        }
        reply_rx.recv().unwrap_or_else(|_| Err(self.stopped()))
    }

    /// The error the thread reported, if it has.
    fn reported(&self) -> Option<SinkError> {
        let w = self.worker.as_ref()?;
        if !w.failed.load(Ordering::Acquire) {
            return None;
        }
        w.error.lock().map_or(None, |mut e| e.take())
    }

    fn stopped(&self) -> SinkError {
        SinkError::Backend {
            sink: "output thread",
            source: Box::<dyn std::error::Error + Send + Sync>::from("the output thread stopped"),
        }
    }

    /// Hands the current batch over (waiting while the queue is full).
    fn send_batch(&mut self) -> Result<(), SinkError> {
        if self.batch.len == 0 {
            return Ok(());
        }
        let w = self.worker.as_ref().expect("started");
        let spare = w.spent.try_recv().map(|mut b| {
            b.clear();
            b
        });
        let full = std::mem::replace(&mut self.batch, spare.unwrap_or_default());
        self.sent = std::time::Instant::now();
        if w.tx.send(Msg::Steps(full)).is_err() {
            return Err(self.reported().unwrap_or_else(|| self.stopped()));
        }
        Ok(())
    }

    /// Waits for the thread to end and takes the sink back.
    fn join(&mut self) -> Result<(), SinkError> {
        let Some(w) = self.worker.take() else { return Ok(()) };
        drop(w.tx);
        match w.handle.join() {
            Ok(s) => {
                self.inner = Some(s);
                Ok(())
            }
            Err(_) => Err(SinkError::Backend {
                sink: "output thread",
                source: Box::<dyn std::error::Error + Send + Sync>::from("the output thread panicked"),
            }),
        }
    }
}

/// The thread: records in order into the sink; after a failure, records are dropped but
/// calls (the finish) still reach the sink, as the runner still finishes a failed sink.
fn serve<S: Sink>(
    mut sink: S,
    rx: Receiver<Msg<S>>,
    spent: Sender<Batch>,
    failed: &AtomicBool,
    error: &Mutex<Option<SinkError>>,
) -> S {
    for msg in rx {
        match msg {
            Msg::Steps(batch) => {
                if !failed.load(Ordering::Relaxed) {
                    for i in 0..batch.len {
                        if let Err(e) = sink.step(&batch.view(i)) {
                            if let Ok(mut slot) = error.lock() {
                                *slot = Some(e);
                            }
                            failed.store(true, Ordering::Release);
                            break;
                        }
                    }
                }
                // The solver may have ended already: a spent batch nobody takes is dropped.
                let _ = spent.send(batch);
            }
            Msg::Call(f, reply) => {
                let _ = reply.send(f(&mut sink));
            }
        }
    }
    sink
}

impl<S: Sink + Send + 'static> Sink for Threaded<S> {
    /// Starts the thread and the sink on it, and waits for the start (a sink that cannot
    /// open its files fails the start, as unwrapped).  Every call of the sink is made on its
    /// thread: a Rerun recording keeps its times per thread, and one thread logging
    /// everything batches its rows as an unwrapped sink does, chunk for chunk.
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        let Some(sink) = self.inner.take() else { return Ok(()) };
        let (tx, rx) = sync_channel::<Msg<S>>(QUEUE);
        let (spent_tx, spent) = channel();
        let failed = Arc::new(AtomicBool::new(false));
        let error = Arc::new(Mutex::new(None));
        let (f, e) = (Arc::clone(&failed), Arc::clone(&error));
        let handle = std::thread::Builder::new()
            .name("cablesim-outputs".into())
            .spawn(move || serve(sink, rx, spent_tx, &f, &e))
            .map_err(|source| SinkError::Io { sink: "output thread", source })?;
        self.worker = Some(Worker { tx, spent, handle, failed, error });
        let (config, name) = (ctx.config.clone(), ctx.name.to_string());
        let (reference, initial) = (ctx.reference.clone(), Batch::one(initial));
        let (steps, log_every, checkpoint_every, started_unix_ns) =
            (ctx.steps, ctx.log_every, ctx.checkpoint_every, ctx.started_unix_ns);
        self.call(move |s| {
            let ctx = RunContext {
                config: &config,
                name: &name,
                reference,
                steps,
                log_every,
                checkpoint_every,
                started_unix_ns,
            };
            s.start(&ctx, &initial.view(0))
        })
    }

    fn step(&mut self, record: &StepRecord) -> Result<(), SinkError> {
        if self.worker.is_none() {
            return Ok(());
        }
        if let Some(e) = self.reported() {
            return Err(e);
        }
        self.batch.push(record, record.log_shape || record.checkpoint || record.flush);
        let n = self.batch.len;
        if n >= BATCH
            || record.flush
            || (n.is_multiple_of(CLOCK_EVERY) && self.sent.elapsed() >= HAND_OVER_AFTER)
        {
            self.send_batch()?;
        }
        Ok(())
    }

    fn finish(&mut self, outcome: &Outcome, last: &StepRecord) -> Result<(), SinkError> {
        if self.worker.is_none() {
            return Ok(());
        }
        let sent = self.send_batch();
        let (outcome, last) = (outcome.clone(), Batch::one(last));
        let finished = self.call(move |s| s.finish(&outcome, &last.view(0)));
        // An error of a step not reported yet comes first: it happened before the finish.
        let earlier = self.reported();
        let joined = self.join();
        match (earlier, sent, finished, joined) {
            (Some(e), ..) => Err(e),
            (None, Err(e), ..) | (None, Ok(()), Err(e), _) | (None, Ok(()), Ok(()), Err(e)) => Err(e),
            (None, Ok(()), Ok(()), Ok(())) => Ok(()),
        }
    }
}

impl<S: Sink + Send + 'static> Drop for Threaded<S> {
    /// A run abandoned without its finish (a panic): the thread ends with the channel.
    fn drop(&mut self) {
        let _ = self.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::StateView;
    use cablesim_core::energy::EnergySnapshot;
    use cablesim_core::model::V2;
    use cablesim_core::stepper::StepStats;

    fn stats(step: u64) -> StepStats {
        StepStats {
            step,
            time: step as f64 * 1e-3,
            dt: 1e-3,
            rejected: 0,
            inner_iterations: 0,
            residual_evals: 0,
            final_residual: 0.0,
            dt_star: None,
            lambda_min: 1.0,
            lambda_min_cell: 0,
            lambda_max: 1.0,
            energy: EnergySnapshot::default(),
            loops: 0,
            error_estimate: None,
        }
    }

    /// Batches recycled as in a run (the shape every 50 steps, so a shape step falls on a
    /// different slot of each batch of 512): each record gets back its own state, and a
    /// batch holds as many state copies as its records ever held at once (11), not a copy
    /// per slot that a shape step once fell on (256 at the end of such a run).
    #[test]
    fn a_recycled_batch_gives_each_record_its_own_state_and_keeps_no_more_copies_than_it_held() {
        let mut batch = Batch::default();
        let (mut most, mut step) = (0, 0u64);
        for _ in 0..60 {
            batch.clear();
            let mut want = Vec::new();
            for _ in 0..BATCH {
                step += 1;
                let p = [V2::new(step as f64, 0.5), V2::new(0.25, -(step as f64))];
                let v = [V2::new(1.0, step as f64); 2];
                let stretch = [step as f64 + 0.5];
                let state = StateView {
                    positions: &p,
                    velocities: &v,
                    stretch: &stretch,
                    loop_ranges: &[],
                    history: None,
                    restart: None,
                };
                let log_shape = step.is_multiple_of(50);
                let r = StepRecord {
                    stats: stats(step),
                    residuals: &[],
                    loop_events: &[],
                    state: Some(state),
                    log_shape,
                    checkpoint: false,
                    flush: false,
                    reference_error: None,
                };
                batch.push(&r, log_shape);
                want.push((step, log_shape.then_some((p, v, stretch))));
            }
            most = most.max(want.iter().filter(|w| w.1.is_some()).count());
            for (i, (step, state)) in want.iter().enumerate() {
                let got = batch.view(i);
                assert_eq!(got.step(), *step);
                match (got.state, state) {
                    (None, None) => {}
                    (Some(g), Some((p, v, s))) => {
                        assert_eq!(
                            (g.positions, g.velocities, g.stretch),
                            (&p[..], &v[..], &s[..]),
                            "step {step}"
                        )
                    }
                    (g, w) => panic!("step {step}: state {:?}, expected {:?}", g.is_some(), w.is_some()),
                }
            }
        }
        assert_eq!(most, BATCH.div_ceil(50));
        assert_eq!(batch.states.len(), most);
        assert_eq!(batch.records.len(), BATCH);
    }
}
