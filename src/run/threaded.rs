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

use crate::core::loops::LoopEvent;
use crate::core::model::V2;
use crate::core::stepper::{Restart, StepStats};
use crate::run::record::{Outcome, RunContext, StateView, StepRecord};
use crate::run::sink::{Sink, SinkError};

/// Records handed to the thread at a time (one wake-up of the thread per batch), or fewer
/// once [`HAND_OVER_AFTER`] has passed since the last batch.  A record flagged for flushing
/// is handed over at once, so the wall-time bound on what a kill loses stays that of
/// [`crate::run::RunOptions::flush_every`], plus the queue.  512 rather than 64 (with a
/// queue of 8 rather than 4: 4096 steps in flight rather than 256): the solver, the output
/// thread and the file writers wake each other a tenth as often, and two cores idle less
/// between them.  The main job with default logging, 15 interleaved pairs of
/// `bench/ab_pairs.py ... --logged` each, the CPU time the same: 0.981x (quartiles 0.949 -
/// 1.001) for the leapfrog and 0.960x (0.910 - 1.037) for the paper's scheme
/// (`bench/results/ab_pairs_batch.json`); earlier in the session, without the time bound, 0.962x
/// (0.906 - 0.975) and 0.917x (0.888 - 0.962) (`ab_pairs_batch_without_time_bound.json`).
pub const BATCH: usize = 512;
/// Batches queued before the solver waits for the thread (bounded memory; what the queue
/// holds when the process is killed is lost, as any unflushed output is).
pub const QUEUE: usize = 8;
/// A batch is handed over once this much wall time has passed since the last one, however
/// few records it holds (checked every [`CLOCK_EVERY`] records): a live viewer of a slow
/// run (an RK inner solver, a fine grid) sees its steps within this, not after 512 steps.
pub const HAND_OVER_AFTER: std::time::Duration = std::time::Duration::from_millis(50);
/// Records between two reads of the clock for [`HAND_OVER_AFTER`].
const CLOCK_EVERY: usize = 16;

/// One record, owned: the copy the solver's thread makes.  Its buffers are reused from
/// batch to batch, so a run in steady state allocates nothing here.
#[derive(Debug)]
struct Owned {
    stats: StepStats,
    residuals: Vec<f64>,
    loop_events: Vec<LoopEvent>,
    has_state: bool,
    positions: Vec<V2>,
    velocities: Vec<V2>,
    stretch: Vec<f64>,
    loop_ranges: Vec<u32>,
    history: Option<Vec<Vec<V2>>>,
    restart: Option<Restart>,
    log_shape: bool,
    checkpoint: bool,
    flush: bool,
    reference_error: Option<f64>,
}

impl Owned {
    fn new(r: &StepRecord, with_state: bool) -> Self {
        let mut o = Owned {
            stats: r.stats,
            residuals: Vec::new(),
            loop_events: Vec::new(),
            has_state: false,
            positions: Vec::new(),
            velocities: Vec::new(),
            stretch: Vec::new(),
            loop_ranges: Vec::new(),
            history: None,
            restart: None,
            log_shape: false,
            checkpoint: false,
            flush: false,
            reference_error: None,
        };
        o.fill(r, with_state);
        o
    }

    /// Copies `r` into this record's buffers; the state only where `with_state`.
    fn fill(&mut self, r: &StepRecord, with_state: bool) {
        self.stats = r.stats;
        self.residuals.clear();
        self.residuals.extend_from_slice(r.residuals);
        self.loop_events.clear();
        self.loop_events.extend_from_slice(r.loop_events);
        self.log_shape = r.log_shape;
        self.checkpoint = r.checkpoint;
        self.flush = r.flush;
        self.reference_error = r.reference_error;
        self.has_state = false;
        self.history = None;
        self.restart = None;
        if let (true, Some(s)) = (with_state, r.state) {
            self.has_state = true;
            copy(&mut self.positions, s.positions);
            copy(&mut self.velocities, s.velocities);
            copy(&mut self.stretch, s.stretch);
            copy(&mut self.loop_ranges, s.loop_ranges);
            self.history = s.history.map(<[Vec<V2>]>::to_vec);
            self.restart = s.restart.cloned();
        }
    }

    /// The record again, borrowing this copy.
    fn view(&self) -> StepRecord<'_> {
        StepRecord {
            stats: self.stats,
            residuals: &self.residuals,
            loop_events: &self.loop_events,
            state: self.has_state.then(|| StateView {
                positions: &self.positions,
                velocities: &self.velocities,
                stretch: &self.stretch,
                loop_ranges: &self.loop_ranges,
                history: self.history.as_deref(),
                restart: self.restart.as_ref(),
            }),
            log_shape: self.log_shape,
            checkpoint: self.checkpoint,
            flush: self.flush,
            reference_error: self.reference_error,
        }
    }
}

fn copy<T: Copy>(to: &mut Vec<T>, from: &[T]) {
    to.clear();
    to.extend_from_slice(from);
}

/// Records in use: the first `len` of `records` (the rest are spare buffers).
#[derive(Debug, Default)]
struct Batch {
    records: Vec<Owned>,
    len: usize,
}

impl Batch {
    fn push(&mut self, r: &StepRecord) {
        let with_state = r.log_shape || r.checkpoint;
        match self.records.get_mut(self.len) {
            Some(o) => o.fill(r, with_state),
            None => self.records.push(Owned::new(r, with_state)),
        }
        self.len += 1;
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
            b.len = 0;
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
                    for o in &batch.records[..batch.len] {
                        if let Err(e) = sink.step(&o.view()) {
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
        let (reference, initial) = (ctx.reference.clone(), Owned::new(initial, true));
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
            s.start(&ctx, &initial.view())
        })
    }

    fn step(&mut self, record: &StepRecord) -> Result<(), SinkError> {
        if self.worker.is_none() {
            return Ok(());
        }
        if let Some(e) = self.reported() {
            return Err(e);
        }
        self.batch.push(record);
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
        let (outcome, last) = (outcome.clone(), Owned::new(last, true));
        let finished = self.call(move |s| s.finish(&outcome, &last.view()));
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
