//! The MCAP archive: chunked, LZ4 (or zstd, `outputs.mcap_compression`), indexed, with summary and statistics; protobuf messages
//! with their schemas embedded.  Channels (times below; increasing on every channel):
//!
//! | topic | message | when | simulated time in the message |
//! |---|---|---|---|
//! | `/cable/state` | `cablesim.CableState` | every logged step, the initial and the final level | `time` |
//! | `/cable/checkpoint` | `cablesim.CableState` with the older levels and the restart state | initial, every `--checkpoint-every` steps (10,000), final | `time` |
//! | `/cable/scene` | `foxglove.SceneUpdate` | every logged step (Foxglove 3D panel) | – (entity `timestamp` = log time) |
//! | `/diagnostics` | `cablesim.StepDiagnostics` | every step | `time` |
//! | `/solver/residual` | `cablesim.InnerResidual` | every inner iteration (log time + iteration ns) | `time` |
//! | `/loops/events` | `cablesim.LoopEvent` | each loop formed or closed | `time` |
//! | `/events` | `foxglove.Log` | each loop event (WARN), and the run's end (1 ms after its last step) | – (`timestamp` = log time) |
//!
//! Times.  Every message's `log_time` (and `publish_time`, the same value) is
//! `started_unix_ns + simulated time in ns`: the run's wall-clock start (the metadata's
//! `started_unix_ns`, also archived as `log_time_base_ns`) plus the simulated time of the
//! record.  Viewers read log times as Unix time (Rerun's `message_log_time` and
//! `message_publish_time` timelines, Foxglove's playback clock), so they show the real date of
//! the run, and the spacing between messages is the simulated time (a run of 50 simulated
//! seconds spans 50 s from its start, whatever its wall time).  It is not the wall-clock time
//! at which each record was produced, on purpose: that would make two runs of one scene, a
//! replay, and a resumed run (which rewrites the archive from its records, then recomputes
//! the rest) write different bytes; with the start as the only wall-clock input (fixed by
//! `SOURCE_DATE_EPOCH`, and kept by `resume`) the archive stays a deterministic function of
//! the run.  `publish_time` is not the simulated time: Rerun turns it into a timestamp
//! timeline of its own, which would show 1970 again; the simulated time is in the payloads
//! (the table's last column) and is `log_time - log_time_base_ns` for every message.  The
//! `timestamp` of `foxglove.Log` and `foxglove.SceneUpdate` (Rerun's `timestamp` timeline,
//! Foxglove's log panel) is the log time too.  Archives written before this convention have
//! log time = simulated time and no `log_time_base_ns`; the readers take them as base 0.
//!
//! A metadata record `cablesim.run` holds the full configuration (JSON) and versions.
//!
//! Bounded loss: chunks are closed by size (the mcap crate's default) and after every step
//! the runner flags for flushing ([`StepRecord::flush`], at least every `--flush-every` of
//! wall time), and the closed chunk is written through to the file; so a process killed at
//! any moment leaves an archive whose complete chunks hold everything up to about that long
//! before the kill (`cablesim recover` finishes it).  The flushed step's restart state goes
//! to the wall-time checkpoint beside the archive ([`crate::wall_checkpoint`]), not into
//! it: the archive's messages do not depend on when the flushes fell
//! (`StepDiagnostics.flushed` is false in the archives this build writes; older ones set it
//! and hold a checkpoint at each flushed step).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use crate::outcome;
use crate::style::{loop_event_text, run_properties, stretch_rgb8};
use crate::topics::{self, key, schema, MCAP_CRATE_VERSION};
use cablesim_core::loops::LoopEvent;
use cablesim_run::{Outcome, RunContext, Sink, SinkError, StateView, Status, StepRecord};
use cablesim_scenes::spec::ArchiveCompression;

use super::proto;

/// Channel ids of the archive.
#[derive(Debug, Clone, Copy)]
struct Channels {
    state: u16,
    checkpoint: u16,
    scene: u16,
    diag: u16,
    residual: u16,
    loop_events: u16,
    log: u16,
}

/// Messages handed to the writer thread at a time (one wake-up of the thread per batch, not
/// per message: a run writes ~300,000 messages, most of them 50-byte diagnostics).
const BATCH: usize = 512;
/// Batches queued for the writer thread before the solver waits.
const QUEUE: usize = 16;

/// Encoded messages: their headers and where each ends in one shared byte buffer (no
/// allocation per message; the buffers come back from the thread and are reused).
#[derive(Default)]
struct Messages {
    headers: Vec<(mcap::records::MessageHeader, usize)>,
    bytes: Vec<u8>,
}

impl Messages {
    fn len(&self) -> usize {
        self.headers.len()
    }

    fn clear(&mut self) {
        self.headers.clear();
        self.bytes.clear();
    }
}

/// Messages, whether to close the chunk and flush the file after them, and whom to tell
/// once that is done ([`McapSink::sync`]).
/// A batch of messages, the order to flush after it, who waits for it, and a metadata
/// record to write after its messages (the run's outcome, with the last batch).
struct Batch {
    messages: Messages,
    flush: bool,
    done: Option<SyncSender<()>>,
    meta: Option<mcap::records::Metadata>,
    /// The wall-time checkpoint to write once the flushed chunk is in the file.
    side: Option<Vec<u8>>,
}

impl Batch {
    fn of(messages: Messages, flush: bool) -> Self {
        Batch { messages, flush, done: None, meta: None, side: None }
    }
}

type McapWriter = mcap::Writer<BufWriter<File>>;

/// The thread that owns the MCAP writer: chunking, compression and indexing run there,
/// beside the solver (the archive costs the solve little on two cores).  Messages arrive
/// encoded, in order, over a bounded channel; the first write error ends the thread and is
/// reported by the next send or by `finish`.
struct WriterThread {
    tx: SyncSender<Batch>,
    /// Written batches coming back for reuse.
    spent: Receiver<Messages>,
    handle: JoinHandle<Result<(), mcap::McapError>>,
    pending: Messages,
}

impl WriterThread {
    fn spawn(mut w: McapWriter, side_path: PathBuf) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel::<Batch>(QUEUE);
        let (spent_tx, spent) = channel::<Messages>();
        let handle = std::thread::Builder::new().name("cablesim-mcap".into()).spawn(move || {
            let written = rx.into_iter().try_for_each(|b| {
                let Batch { messages: mut batch, flush, done, meta, side } = b;
                let mut start = 0;
                for &(h, end) in &batch.headers {
                    w.write_to_known_channel(&h, &batch.bytes[start..end])?;
                    start = end;
                }
                if let Some(m) = meta {
                    w.write_metadata(&m)?;
                }
                // Close the chunk and write it (and the buffered file) through.
                if flush {
                    w.flush()?;
                }
                // After the chunk: the archive holds the checkpoint's step.
                if let Some(bytes) = side {
                    crate::wall_checkpoint::write(&side_path, &bytes)?;
                }
                if let Some(d) = done {
                    let _ = d.send(());
                }
                batch.clear();
                // The sink may be gone already: a batch nobody takes back is dropped.
                let _ = spent_tx.send(batch);
                Ok(())
            });
            // The sender is gone: the run has ended; close the file (summary, index, footer).
            match written.and_then(|()| w.finish()) {
                Ok(_) => Ok(()),
                Err(e) => {
                    abandon(w);
                    Err(e)
                }
            }
        })?;
        Ok(WriterThread { tx, spent, handle, pending: Messages::default() })
    }

    /// Encodes one message into the batch; hands the batch over when full.  `false` when
    /// the thread has stopped (on a write error).
    fn push(&mut self, header: mcap::records::MessageHeader, encode: impl FnOnce(&mut Vec<u8>)) -> bool {
        encode(&mut self.pending.bytes);
        self.pending.headers.push((header, self.pending.bytes.len()));
        self.pending.len() < BATCH || self.send(false)
    }

    /// The pending batch, replaced by a spent one (or a new one).
    fn take(&mut self) -> Messages {
        let spare = self.spent.try_recv().unwrap_or_default();
        std::mem::replace(&mut self.pending, spare)
    }

    /// Hands the batch over, with the order to close the chunk and flush after it.
    fn send(&mut self, flush: bool) -> bool {
        if self.pending.len() == 0 && !flush {
            return true;
        }
        let batch = self.take();
        self.tx.send(Batch::of(batch, flush)).is_ok()
    }

    /// Hands the batch over with the order to flush, then to write `side` (a wall-time
    /// checkpoint's bytes).
    fn send_with_checkpoint(&mut self, side: Vec<u8>) -> bool {
        let batch = self.take();
        self.tx.send(Batch { side: Some(side), ..Batch::of(batch, true) }).is_ok()
    }

    /// Hands the batch over with the order to flush, and waits until the thread has written
    /// everything through to the file.  `false` when the thread has stopped.
    fn sync(&mut self) -> bool {
        let batch = self.take();
        let (done_tx, done_rx) = sync_channel(1);
        self.tx.send(Batch { done: Some(done_tx), ..Batch::of(batch, true) }).is_ok()
            && done_rx.recv().is_ok()
    }

    /// Hands over the last batch with `last` (a metadata record to write after it), then
    /// waits for the thread: `Ok` once the file is complete, or the write error it hit.
    fn join(mut self, last: Option<mcap::records::Metadata>) -> Result<(), SinkError> {
        let batch = self.take();
        let _ = self.tx.send(Batch { meta: last, ..Batch::of(batch, false) });
        drop(self.tx);
        match self.handle.join() {
            Ok(r) => r.map_err(err),
            Err(_) => Err(SinkError::Backend {
                sink: "mcap",
                source: Box::<dyn std::error::Error + Send + Sync>::from("the MCAP writer thread panicked"),
            }),
        }
    }
}

/// Drops a writer that has failed without running its destructor: mcap 0.25's `Drop`
/// finishes the file again and panics ("self.writer should never be None") once a write has
/// failed.  The file is incomplete anyway; its handle closes when the process exits.
fn abandon(w: McapWriter) {
    std::mem::forget(w);
}

/// How cablesim writes archives (the run's sink, and `recover`): chunked, compressed as
/// asked, indexed.
pub(crate) fn write_options(compression: ArchiveCompression) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .compression(Some(match compression {
            ArchiveCompression::Lz4 => mcap::Compression::Lz4,
            ArchiveCompression::Zstd => mcap::Compression::Zstd,
        }))
        .compression_threads(0)
        .profile("cablesim")
        .library(concat!("cablesim/", env!("CARGO_PKG_VERSION"), " mcap-rs/0.25"))
}

/// Writes `<name>.mcap`.
pub struct McapSink {
    path: PathBuf,
    writer: Option<WriterThread>,
    ch: Option<Channels>,
    /// Time step of the run (archived with every state).
    dt: f64,
    /// What the log times are offset by: the run's start, ns since the Unix epoch.
    base: u64,
    seq: u32,
    /// Metadata added to the run's record besides the run properties.
    extra: BTreeMap<String, String>,
    /// Messages archived per topic (for summaries and tests).  Counted as they are handed
    /// to the writer thread; emptied when the archive could not be completed, since an
    /// unfinished file has no summary to check them against.
    counts: BTreeMap<&'static str, u64>,
    /// The deletion of the earlier run's file, if there was one.
    replaced: crate::replace::Replaced,
    /// Scratch space of the scene's encoding.
    line: Vec<u8>,
    /// The wall-time checkpoint beside the archive ([`crate::wall_checkpoint`]).
    side: PathBuf,
    /// The archive continues a run (a resume): its wall-time checkpoint is the one resumed
    /// from, kept until this run writes its own.
    continuing: bool,
    /// The run's identity, as its wall-time checkpoints carry it.
    identity: u32,
}

impl std::fmt::Debug for McapSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink").field("path", &self.path).field("counts", &self.counts).finish()
    }
}

/// A record handed to the sink before its start (the runner and the archive readers keep
/// the order; this is the error, not a panic, should one not).
fn not_started() -> SinkError {
    SinkError::Backend {
        sink: "mcap",
        source: Box::<dyn std::error::Error + Send + Sync>::from("a record before the archive was started"),
    }
}

fn err(e: mcap::McapError) -> SinkError {
    SinkError::Backend { sink: "mcap", source: Box::new(e) }
}

/// Simulation time in nanoseconds.
fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// The log-time base of a run that started at `started_unix_ns` (a start before the epoch,
/// only possible through `SOURCE_DATE_EPOCH`, counts as the epoch).
fn base_of(started_unix_ns: i64) -> u64 {
    started_unix_ns.max(0) as u64
}

/// A protobuf timestamp of a log time (ns since the Unix epoch).
pub(crate) fn stamp(unix_ns: u64) -> prost_types::Timestamp {
    prost_types::Timestamp {
        seconds: (unix_ns / 1_000_000_000) as i64,
        nanos: (unix_ns % 1_000_000_000) as i32,
    }
}

impl McapSink {
    /// Messages archived per topic, counted as they are handed to the writer thread; empty
    /// when the archive could not be completed (an unfinished file has no summary to check
    /// them against).
    pub fn counts(&self) -> &BTreeMap<&'static str, u64> {
        &self.counts
    }

    /// A sink writing `path`.
    pub fn new(path: &Path) -> Self {
        McapSink {
            path: path.to_path_buf(),
            writer: None,
            ch: None,
            dt: 0.0,
            base: 0,
            seq: 0,
            extra: BTreeMap::new(),
            counts: BTreeMap::new(),
            replaced: Default::default(),
            line: Vec::new(),
            side: crate::wall_checkpoint::path_for(path),
            continuing: false,
            identity: 0,
        }
    }

    /// The archive continues the run archived at `archive` (it is written under another
    /// name until it takes that one): its wall-time checkpoint is `archive`'s, and the one
    /// there (which the resume may start from) is kept until this run writes its own.
    pub fn continuing(mut self, archive: &Path) -> Self {
        self.side = crate::wall_checkpoint::path_for(archive);
        self.continuing = true;
        self
    }

    /// Adds `key = value` to the archive's run metadata record.
    pub fn with_metadata(mut self, key: &str, value: String) -> Self {
        self.extra.insert(key.to_string(), value);
        self
    }

    /// Writes everything handed over so far through to the file and waits until it is
    /// there (the current chunk is closed): what a kill after this call leaves is readable
    /// up to here.
    pub fn sync(&mut self) -> Result<(), SinkError> {
        let Some(w) = self.writer.as_mut() else { return Ok(()) };
        if w.sync() {
            return Ok(());
        }
        Err(self.stopped())
    }

    /// The error of a writer thread that has stopped (on a write error): the file is
    /// incomplete, so the counts are dropped.
    fn stopped(&mut self) -> SinkError {
        self.counts.clear();
        let Some(t) = self.writer.take() else { return not_started() };
        t.join(None).err().unwrap_or_else(|| SinkError::Backend {
            sink: "mcap",
            source: Box::<dyn std::error::Error + Send + Sync>::from("the MCAP writer thread stopped early"),
        })
    }

    /// The log time of a record at simulated time `t`: the run's start + `t`, in ns (see the
    /// module's Times).
    fn at(&self, t: f64) -> u64 {
        self.base.saturating_add(ns(t))
    }

    /// Archives `msg` on `channel` at `log_time` (also its publish time: see the module's
    /// Times).
    fn write(
        &mut self,
        topic: &'static str,
        channel: u16,
        log_time: u64,
        msg: &impl prost::Message,
    ) -> Result<(), SinkError> {
        // Encoding into a Vec cannot fail (it grows as needed).
        self.write_with(topic, channel, log_time, |b| {
            let _ = msg.encode(b);
        })
    }

    /// [`Self::write`] of a message `encode` appends to the batch's bytes.
    fn write_with(
        &mut self,
        topic: &'static str,
        channel: u16,
        log_time: u64,
        encode: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), SinkError> {
        self.seq = self.seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time,
            publish_time: log_time,
        };
        let Some(w) = self.writer.as_mut() else { return Err(not_started()) };
        if !w.push(header, encode) {
            // The thread stopped on a write error: report it (the file is incomplete).
            return Err(self.stopped());
        }
        *self.counts.entry(topic).or_insert(0) += 1;
        Ok(())
    }

    /// Hands what is queued to the writer thread with the order to close the chunk and
    /// write it through.
    fn flush(&mut self) -> Result<(), SinkError> {
        let Some(w) = self.writer.as_mut() else { return Err(not_started()) };
        if w.send(true) {
            return Ok(());
        }
        Err(self.stopped())
    }

    /// [`Self::flush`], then the wall-time checkpoint of `r` (a flushed step that is not an
    /// archived checkpoint) beside the archive.
    fn flush_with_checkpoint(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let Some(state) = self.cable_state(r, true).filter(|s| s.restart.is_some()) else {
            return self.flush();
        };
        let bytes = crate::wall_checkpoint::encode(self.identity, &state);
        let Some(w) = self.writer.as_mut() else { return Err(not_started()) };
        if w.send_with_checkpoint(bytes) {
            return Ok(());
        }
        Err(self.stopped())
    }

    /// Schemas, channels and the run's metadata record.
    fn register(
        w: &mut McapWriter,
        ctx: &RunContext,
        extra: &BTreeMap<String, String>,
    ) -> Result<(Channels, u32), SinkError> {
        let project = proto::cablesim_schema();
        let none = BTreeMap::new();
        let mut channel = |schema: &str, data: &[u8], topic: &str| -> Result<u16, SinkError> {
            let id = w.add_schema(schema, "protobuf", data).map_err(err)?;
            w.add_channel(id, topic, "protobuf", &none).map_err(err)
        };
        let ch = Channels {
            state: channel(schema::CABLE_STATE, &project, topics::STATE)?,
            checkpoint: channel(schema::CABLE_STATE, &project, topics::CHECKPOINT)?,
            scene: channel(schema::SCENE_UPDATE, &proto::scene_update_schema(), topics::SCENE)?,
            diag: channel(schema::STEP_DIAGNOSTICS, &project, topics::DIAGNOSTICS)?,
            residual: channel(schema::INNER_RESIDUAL, &project, topics::RESIDUAL)?,
            loop_events: channel(schema::LOOP_EVENT, &project, topics::LOOP_EVENTS)?,
            log: channel(schema::LOG, &proto::log_schema(), topics::EVENTS)?,
        };
        let mut md: BTreeMap<String, String> =
            run_properties(ctx).into_iter().map(|(k, v)| (k.to_string(), v)).collect();
        md.insert(key::FORMAT_VERSION.to_string(), topics::ARCHIVE_FORMAT.to_string());
        md.insert(key::MCAP_CRATE.to_string(), MCAP_CRATE_VERSION.to_string());
        md.insert(key::STEPS_PLANNED.to_string(), ctx.steps.to_string());
        md.insert(key::CHECKPOINT_EVERY.to_string(), ctx.checkpoint_every.to_string());
        let base = base_of(ctx.started_unix_ns);
        md.insert(key::LOG_TIME_BASE.to_string(), base.to_string());
        md.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        if let Some(r) = &ctx.reference {
            md.insert(key::REFERENCE.to_string(), r.describe());
        }
        let identity = crate::wall_checkpoint::identity_of(&md);
        w.write_metadata(&mcap::records::Metadata { name: topics::RUN_METADATA.into(), metadata: md })
            .map_err(err)?;
        // The resolved scene as a file of its own: the archive alone says what was run.
        w.attach(&mcap::Attachment {
            log_time: base,
            create_time: base,
            name: format!("{}.scene.toml", ctx.name),
            media_type: "application/toml".into(),
            data: std::borrow::Cow::Owned(cablesim_scenes::load::to_toml(ctx.config).into_bytes()),
        })
        .map_err(err)?;
        Ok((ch, identity))
    }

    /// The level of `r` as a `cablesim.CableState`: with the three older levels and the
    /// restart state as a `checkpoint`.
    fn cable_state(&self, r: &StepRecord, checkpoint: bool) -> Option<proto::CableState> {
        let StateView { positions: p, velocities: v, stretch: lam, loop_ranges, history: older, restart } =
            r.state?;
        let mut history = Vec::new();
        if let (true, Some(levels)) = (checkpoint, older) {
            history.reserve(6 * p.len());
            for level in levels {
                for q in level {
                    history.push(q.x);
                    history.push(q.y);
                }
            }
        }
        Some(proto::CableState {
            step: r.step(),
            time: r.time(),
            x: p.iter().map(|q| q.x).collect(),
            y: p.iter().map(|q| q.y).collect(),
            vx: v.iter().map(|q| q.x).collect(),
            vy: v.iter().map(|q| q.y).collect(),
            stretch: lam.to_vec(),
            history,
            // The level's step: the scene's, or an adaptive run's last.
            dt: if r.stats.dt > 0.0 { r.stats.dt } else { self.dt },
            loop_ranges: loop_ranges.to_vec(),
            reference_l1: if checkpoint { 0.0 } else { r.reference_error.unwrap_or(0.0) },
            restart: if checkpoint { restart.map(proto::RestartState::from) } else { None },
        })
    }

    /// Archives the state on `/cable/state` (with the Foxglove scene), or, as a
    /// `checkpoint`, with the three older levels on `/cable/checkpoint` (a restart point).
    fn write_shape(&mut self, r: &StepRecord, checkpoint: bool) -> Result<(), SinkError> {
        let Some(ch) = self.ch else { return Err(not_started()) };
        let Some(state) = self.cable_state(r, checkpoint) else { return Ok(()) };
        let t = r.time();
        if checkpoint {
            return self.write(topics::CHECKPOINT, ch.checkpoint, self.at(t), &state);
        }
        self.write(topics::STATE, ch.state, self.at(t), &state)?;
        let Some(StateView { positions: p, stretch: lam, .. }) = r.state else { return Ok(()) };
        // Foxglove line strip coloured per node by the stretch of the adjacent cells.
        let n = lam.len();
        let rgb = (0..=n).map(|i| {
            stretch_rgb8(if i == 0 {
                lam[0]
            } else if i == n {
                lam[n - 1]
            } else {
                0.5 * (lam[i - 1] + lam[i])
            })
        });
        let at = self.at(t);
        let stamp = stamp(at);
        let mut line = std::mem::take(&mut self.line);
        let written = self.write_with(topics::SCENE, ch.scene, at, |b| {
            proto::scene::encode_cable_scene(b, &mut line, (stamp.seconds, stamp.nanos), p, rgb)
        });
        self.line = line;
        written
    }

    fn write_loop_event(&mut self, e: &LoopEvent) -> Result<(), SinkError> {
        let Some(ch) = self.ch else { return Err(not_started()) };
        let at = self.at(e.time);
        self.write(topics::LOOP_EVENTS, ch.loop_events, at, &proto::LoopEvent::from(e))?;
        let log = proto::Log {
            timestamp: Some(stamp(at)),
            level: 3,
            message: loop_event_text(e),
            name: topics::LOOPS_LOG_NAME.into(),
            file: String::new(),
            line: 0,
        };
        self.write(topics::EVENTS, ch.log, at, &log)
    }
}

impl Sink for McapSink {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        let io = |source| SinkError::Io { sink: "mcap", source };
        self.replaced = crate::replace::make_way(&self.path).map_err(io)?;
        let file = File::create(&self.path).map_err(io)?;
        let mut w =
            write_options(ctx.config.outputs.mcap_compression).create(BufWriter::new(file)).map_err(err)?;
        let registered = Self::register(&mut w, ctx, &self.extra);
        let (ch, identity) = match registered {
            Ok(x) => x,
            Err(e) => {
                abandon(w);
                return Err(e);
            }
        };
        // A fresh run's archive replaces an earlier run's: so does its wall-time checkpoint
        // (a resume keeps the one it started from until it writes its own).
        if !self.continuing {
            match std::fs::remove_file(&self.side) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(e)),
                _ => {}
            }
        }
        self.identity = identity;
        let side = self.side.clone();
        self.writer =
            Some(WriterThread::spawn(w, side).map_err(|source| SinkError::Io { sink: "mcap", source })?);
        self.ch = Some(ch);
        self.dt = ctx.config.numerics.dt;
        self.base = base_of(ctx.started_unix_ns);
        self.write_shape(initial, true)?;
        self.write_shape(initial, false)
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        let Some(ch) = self.ch else { return Err(not_started()) };
        let t = r.time();
        // `flushed` stays false: where the wall-time flushes fell is not the run's data.
        let diag = proto::StepDiagnostics::from(&r.stats);
        self.write(topics::DIAGNOSTICS, ch.diag, self.at(t), &diag)?;
        for (k, &res) in r.residuals.iter().enumerate() {
            let m = proto::InnerResidual { step: r.step(), time: t, iteration: k as u32, residual: res };
            self.write(topics::RESIDUAL, ch.residual, self.at(t) + k as u64, &m)?;
        }
        for e in r.loop_events {
            self.write_loop_event(e)?;
        }
        if r.log_shape {
            self.write_shape(r, false)?;
        }
        if r.checkpoint {
            self.write_shape(r, true)?;
        }
        if r.flush && !r.checkpoint {
            self.flush_with_checkpoint(r)?;
        } else if r.flush {
            self.flush()?;
        }
        Ok(())
    }

    fn finish(&mut self, o: &Outcome, last: &StepRecord) -> Result<(), SinkError> {
        if self.writer.is_none() {
            return Ok(());
        }
        // The last state is archived (and is a checkpoint) whatever the decimation.
        if last.log_shape {
            self.write_shape(last, false)?;
        }
        if last.checkpoint {
            self.write_shape(last, true)?;
        }
        let Some(ch) = self.ch else { return Err(not_started()) };
        let (message, failed) = o.text();
        let level = match o.status {
            Status::Completed => 2,
            Status::Interrupted => 3,
            Status::Diverged | Status::OutputFailed => 4,
        };
        debug_assert_eq!(failed, level > 2);
        // One millisecond after the last step's records.
        let at = self.at(o.time) + 1_000_000;
        let log = proto::Log {
            timestamp: Some(stamp(at)),
            level,
            message,
            name: topics::OUTCOME_LOG_NAME.into(),
            file: String::new(),
            line: 0,
        };
        self.write(topics::EVENTS, ch.log, at, &log)?;
        // The typed outcome after it: the archive's last record before its summary.
        let Some(writer) = self.writer.take() else { return Err(not_started()) };
        let done = writer.join(Some(outcome::metadata(o)));
        match &done {
            Err(_) => self.counts.clear(),
            // The archive is whole, its last state a checkpoint: the wall-time one is spent.
            Ok(()) => {
                let _ = std::fs::remove_file(&self.side);
            }
        }
        done
    }
}
