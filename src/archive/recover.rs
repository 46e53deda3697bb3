//! `cablesim recover`: turns an unfinished or damaged archive into a finished one.
//!
//! The archive is read with the same bounded, checked reader as `inspect` and `replay`
//! ([`crate::archive::stream`]: up to its last complete record or chunk, every state
//! checked against the archive's configuration), then its schemas, channels, metadata and
//! messages are copied in file order into a new archive written like the run's own (chunked,
//! indexed, with summary and statistics; compressed with zstd whatever the input's chunks
//! were: a recovery runs once, off any solver's path, and its file is kept), and an outcome entry is appended on `/events`
//! (`foxglove.Log`, name `cablesim`) that says where and why the original was cut and what
//! was recovered.  The new file is written beside its destination and renamed into place
//! once complete.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::archive::{self, ArchiveError, Record};
use crate::mcap_read::{self, LIMITS};
use crate::mcap_sink::{stamp, write_options};
use crate::outcome;
use crate::proto;
use crate::topics::{self, schema};
use cablesim_run::Status;
use cablesim_scenes::spec::ArchiveCompression;

/// What `recover` did.
#[derive(Debug, Clone)]
pub struct Recovered {
    /// The archive written, `None` when the input was complete (nothing written).
    pub out: Option<PathBuf>,
    /// Messages copied.
    pub messages: u64,
    /// Steps with diagnostics copied.
    pub steps: u64,
    /// The last of them: step and simulation time.
    pub last: Option<(u64, f64)>,
    /// Where and why the input was cut, and what was read (`None` when complete).
    pub statement: Option<String>,
}

/// The default destination: `NAME.mcap` -> `NAME.recovered.mcap`.
pub fn default_output(input: &Path) -> PathBuf {
    let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    input.with_file_name(format!("{stem}.recovered.mcap"))
}

type Writer = mcap::Writer<BufWriter<File>>;

/// Recovers `input` into `output` (which must be another file).
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, ArchiveError> {
    let mut outcome: Option<(i32, String)> = None;
    let read = archive::stream(
        input,
        |_, _| {},
        |_, _, rec| {
            if let Record::Log(l) = rec {
                if l.name == topics::OUTCOME_LOG_NAME {
                    outcome = Some((l.level, l.message));
                }
            }
            Ok(())
        },
    )?;
    let Some(statement) = read.recovery() else {
        return Ok(Recovered { out: None, messages: 0, steps: read.steps, last: read.last, statement: None });
    };
    let tmp = output.with_extension("mcap.partial");
    let io = |source| ArchiveError::Io { path: tmp.display().to_string(), source };
    let file = File::create(&tmp).map_err(io)?;
    let mut w = write_options(ArchiveCompression::Zstd).create(BufWriter::new(file))?;
    match copy(input, &mut w, &read, outcome, &statement) {
        Ok(messages) => {
            // The writer is finished: its destructor has nothing left to do.
            drop(w);
            std::fs::rename(&tmp, output)
                .map_err(|source| ArchiveError::Io { path: output.display().to_string(), source })?;
            Ok(Recovered {
                out: Some(output.to_path_buf()),
                messages,
                steps: read.steps,
                last: read.last,
                statement: Some(statement),
            })
        }
        Err(e) => {
            // mcap 0.25's destructor finishes the file again and panics after a failed write.
            std::mem::forget(w);
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Copies the readable part of `input` into `w`, appends the outcome entry and finishes the
/// file; returns the messages copied (the outcome entry included).
fn copy(
    input: &Path,
    w: &mut Writer,
    read: &archive::Streamed,
    outcome: Option<(i32, String)>,
    statement: &str,
) -> Result<u64, ArchiveError> {
    let buf = archive::read_file(input)?;
    let mut schemas: BTreeMap<u16, u16> = BTreeMap::new();
    let mut channels: BTreeMap<u16, u16> = BTreeMap::new();
    let mut events: Option<u16> = None;
    let mut messages = 0u64;
    // An archive cut before its first message: the outcome entry is at its start.
    let mut last_ns = read.log_time_base;
    let mut seq = 0u32;
    // The same reader as the first pass, over the same bytes: it stops at the same record.
    mcap_read::scan(&buf, &LIMITS, |rec| -> Result<(), ArchiveError> {
        match rec {
            mcap::records::Record::Schema { header, data } => {
                let id = w.add_schema(&header.name, &header.encoding, &data)?;
                schemas.insert(header.id, id);
            }
            mcap::records::Record::Channel(c) => {
                let Some(&sid) = schemas.get(&c.schema_id) else { return Ok(()) };
                let id = w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata)?;
                if c.topic == topics::EVENTS {
                    events = Some(id);
                }
                channels.insert(c.id, id);
            }
            mcap::records::Record::Metadata(m) => w.write_metadata(&m)?,
            mcap::records::Record::Message { header, data } => {
                let Some(&id) = channels.get(&header.channel_id) else { return Ok(()) };
                w.write_to_known_channel(&mcap::records::MessageHeader { channel_id: id, ..header }, &data)?;
                messages += 1;
                last_ns = last_ns.max(header.log_time);
                seq = seq.max(header.sequence);
            }
            _ => {}
        }
        Ok(())
    })??;
    let events = match events {
        Some(id) => id,
        None => {
            let sid = w.add_schema(schema::LOG, "protobuf", &proto::log_schema())?;
            w.add_channel(sid, topics::EVENTS, "protobuf", &BTreeMap::new())?
        }
    };
    let note = format!("archive recovered by cablesim recover: {statement}");
    let (level, message) = match outcome {
        // The run's own outcome survived (only the summary was lost): keep its level.
        Some((level, m)) => (level, format!("{m} [{note}]")),
        None => (3, format!("run interrupted: {note}")),
    };
    // One millisecond after the last message, as a run's own outcome entry, in the archive's
    // own clock (the run's start + simulated time, or simulated time in an older archive);
    // its timestamp is its log time, as the run's.
    let log_time = last_ns.saturating_add(1_000_000);
    let log = proto::Log {
        timestamp: Some(stamp(log_time)),
        level,
        message,
        name: topics::OUTCOME_LOG_NAME.into(),
        file: String::new(),
        line: 0,
    };
    let header = mcap::records::MessageHeader {
        channel_id: events,
        sequence: seq.wrapping_add(1),
        log_time,
        publish_time: log_time,
    };
    w.write_to_known_channel(&header, &prost::Message::encode_to_vec(&log))?;
    // The typed outcome with the same note (after the run's own, if that was copied: the
    // last outcome record is the one that counts).
    let status = read.outcome.as_ref().map_or(Status::Interrupted, |o| o.status);
    let (steps, time) = read.last.unwrap_or((0, 0.0));
    w.write_metadata(&outcome::record(status, steps, time, log.message.clone()))?;
    w.finish()?;
    Ok(messages + 1)
}
