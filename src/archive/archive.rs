//! Reading the MCAP archive back: the checked message reader ([`stream`]) under every reader
//! (the steps of [`crate::steps`], `inspect`, `recover`, resume, and the Rerun crate's replay).
//!
//! It streams the file's records in order through the bounded reader of
//! [`crate::mcap_read`] (a linear read: an archive whose summary was lost, or that was
//! cut anywhere, is read up to its last complete record or chunk, and [`Streamed`] says where
//! and why it stops).  Every state is checked against the archive's own configuration (node
//! count, loop ranges, older levels) before it is used.

use std::collections::BTreeMap;
use std::path::Path;

use prost::Message as _;

pub use crate::inspect::{inspect, inspect_archive, Inspection};
use crate::mcap_read::{self, Ending, ScanError, LIMITS};
use crate::outcome::RecordedOutcome;
use crate::proto;
use crate::topics::{self, key, schema};
use cablesim_core::model::V2;
use cablesim_scenes::Scene;

/// What reading an archive may fail with.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ArchiveError {
    /// The file could not be read.
    #[error("reading {path}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Writing an MCAP file failed.
    #[error("writing MCAP")]
    Mcap(#[from] mcap::McapError),
    /// The file is not an MCAP archive at all.
    #[error(transparent)]
    NotMcap(#[from] ScanError),
    /// A message did not decode with its schema.
    #[error("message on {topic} at log time {log_time} ns does not decode")]
    Decode {
        /// Channel topic.
        topic: String,
        /// Its log time.
        log_time: u64,
        /// The error.
        #[source]
        source: prost::DecodeError,
    },
    /// A cablesim topic carries another schema.
    #[error("channel {topic} has schema {schema:?}, expected {expected} (not a cablesim archive?)")]
    Schema {
        /// Channel topic.
        topic: String,
        /// Its schema.
        schema: String,
        /// The schema cablesim writes there.
        expected: &'static str,
    },
    /// The archive lacks the run metadata record.
    #[error("the archive has no cablesim.run metadata record (not written by cablesim?)")]
    NoRunMetadata,
    /// The archive is cut (or damaged) before the part a reader needs.
    #[error("the archive is unreadable before its {what}: {why}")]
    CutEarly {
        /// What is missing (the run metadata, the initial state).
        what: &'static str,
        /// Where and why the file stops being readable.
        why: String,
    },
    /// The run configuration in the archive does not parse.
    #[error("the run configuration in the archive is invalid: {0}")]
    Config(String),
    /// Written by a newer cablesim, in a format this build does not read.
    #[error(
        "the archive is of format {0}, written by a newer cablesim; this build reads formats 1 to {max}",
        max = topics::ARCHIVE_FORMAT
    )]
    NewerFormat(u32),
    /// A message contradicts the archive's own configuration or itself.
    #[error("inconsistent archive: {0}")]
    Inconsistent(String),
    /// Writing the recording failed.
    #[error("writing the recording")]
    Sink(#[from] cablesim_run::SinkError),
}

/// One decoded message of the archive.
#[derive(Debug, Clone, PartialEq)]
pub enum Record {
    /// `/cable/state`.
    State(proto::CableState),
    /// `/cable/checkpoint`: a state with the older levels.
    Checkpoint(proto::CableState),
    /// `/cable/scene`.
    Scene(proto::SceneUpdate),
    /// `/diagnostics`.
    Diagnostics(proto::StepDiagnostics),
    /// `/solver/residual`.
    Residual(proto::InnerResidual),
    /// `/loops/events`.
    LoopEvent(proto::LoopEvent),
    /// `/events`.
    Log(proto::Log),
}

/// Per-channel figures.
#[derive(Debug, Clone, Default)]
pub struct ChannelInfo {
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Messages.
    pub count: u64,
    /// First log time, ns (see [`Streamed::simulated`] for its simulated time).
    pub first_ns: u64,
    /// Last log time, ns.
    pub last_ns: u64,
    /// Whether log times never decreased.
    pub monotonic: bool,
}

/// What a read of an archive found, besides what the callbacks took.
#[derive(Debug, Clone)]
pub struct Streamed {
    /// Per-channel figures.
    pub channels: BTreeMap<String, ChannelInfo>,
    /// How the read ended.
    pub ending: Ending,
    /// File size, bytes.
    pub size: u64,
    /// Steps with diagnostics read.
    pub steps: u64,
    /// The last of them: step and simulation time.
    pub last: Option<(u64, f64)>,
    /// Steps the run planned (from its metadata).
    pub planned: Option<u64>,
    /// What the archive's log times are offset by (see [`log_time_base`]).
    pub log_time_base: u64,
    /// The archive's format ([`topics::ARCHIVE_FORMAT`]; 1 for an archive without the key).
    pub format: u32,
    /// How the run ended, as the archive records it: the typed record (format 2), else the
    /// outcome entry's text read by the format-1 rule; `None` for an archive cut before its
    /// run ended.
    pub outcome: Option<RecordedOutcome>,
}

impl Streamed {
    /// The simulated time, s, of a log time of this archive (negative for a log time before
    /// the base, which cablesim does not write).
    pub fn simulated(&self, log_time: u64) -> f64 {
        (i128::from(log_time) - i128::from(self.log_time_base)) as f64 * 1e-9
    }

    /// What was recovered from an unfinished archive (`None` when it is complete).
    pub fn recovery(&self) -> Option<String> {
        let why = self.ending.describe(self.size)?;
        let last = match self.last {
            Some((s, t)) => format!("up to step {s} (t = {t:.6} s)"),
            None => "no step".into(),
        };
        let planned = self.planned.map(|p| format!(" of {p} planned")).unwrap_or_default();
        Some(format!("the archive is unfinished: {why}; read {} steps{planned}, {last}", self.steps))
    }
}

/// The schema cablesim writes on a topic, `None` for a topic it does not write.
fn expected_schema(topic: &str) -> Option<&'static str> {
    Some(match topic {
        topics::STATE | topics::CHECKPOINT => schema::CABLE_STATE,
        topics::SCENE => schema::SCENE_UPDATE,
        topics::DIAGNOSTICS => schema::STEP_DIAGNOSTICS,
        topics::RESIDUAL => schema::INNER_RESIDUAL,
        topics::LOOP_EVENTS => schema::LOOP_EVENT,
        topics::EVENTS => schema::LOG,
        _ => return None,
    })
}

/// The run configuration of a metadata record, validated.
pub fn config_of(md: &BTreeMap<String, String>) -> Result<Scene, ArchiveError> {
    let text = md.get(key::CONFIG).ok_or_else(|| ArchiveError::Config("no config key".into()))?;
    let mut cfg: Scene = serde_json::from_str(text).map_err(|e| ArchiveError::Config(e.to_string()))?;
    // Written before the Newton matrix was lagged: that run used the exact Jacobian.
    if !md.contains_key(key::JACOBIAN_AGE) {
        if let cablesim_core::inner::InnerSolver::Newton { jacobian_age } = &mut cfg.numerics.inner.solver {
            *jacobian_age = 0;
        }
    }
    cfg.validate().map_err(|e| ArchiveError::Config(e.to_string()))?;
    Ok(cfg)
}

/// What the log times of an archive with this run metadata are offset by, ns since the Unix
/// epoch: its `log_time_base_ns` (the run's start; log time = base + simulated ns), or 0 for
/// an archive written before log times were dated (log time = simulated ns) or whose value
/// does not parse.
pub fn log_time_base(md: &BTreeMap<String, String>) -> u64 {
    md.get(key::LOG_TIME_BASE).and_then(|v| v.parse().ok()).unwrap_or(0)
}

/// Checks an archived state against the configuration's node count and against itself:
/// five arrays of one length per node (stretch one per cell), loop ranges as ordered pairs
/// of node indices, and no older levels or all three of them (a checkpoint).
pub fn check_state(s: &proto::CableState, cfg: &Scene, checkpoint: bool) -> Result<(), ArchiveError> {
    let nodes = cfg.cable.cells + 1;
    let n = s.x.len();
    let bad = |what: String| {
        Err(ArchiveError::Inconsistent(format!(
            "the {} of step {} {what}",
            if checkpoint { "checkpoint" } else { "state" },
            s.step
        )))
    };
    if n != nodes || s.y.len() != n || s.vx.len() != n || s.vy.len() != n || s.stretch.len() + 1 != n {
        return bad(format!(
            "has arrays x {n}, y {}, vx {}, vy {}, stretch {}; the archive's configuration has {} cells \
             ({nodes} nodes, {} stretches)",
            s.y.len(),
            s.vx.len(),
            s.vy.len(),
            s.stretch.len(),
            cfg.cable.cells,
            cfg.cable.cells
        ));
    }
    let levels = if checkpoint { [0, 6 * n] } else { [0, 0] };
    if !levels.contains(&s.history.len()) {
        return bad(format!("has {} older-level values, expected 0 or {}", s.history.len(), 6 * n));
    }
    if !s.loop_ranges.len().is_multiple_of(2)
        || s.loop_ranges.chunks_exact(2).any(|r| r[0] > r[1] || r[1] as usize >= n)
    {
        return bad(format!("has loop ranges {:?} that are not ordered node pairs below {n}", s.loop_ranges));
    }
    if !s.time.is_finite() || s.step > cfg.numerics.steps {
        return bad(format!("has time {} / step beyond the run's {} steps", s.time, cfg.numerics.steps));
    }
    Ok(())
}

/// Reads a whole file, naming it on failure.
pub fn read_file(path: &Path) -> Result<Vec<u8>, ArchiveError> {
    std::fs::read(path).map_err(|source| ArchiveError::Io { path: path.display().to_string(), source })
}

/// Streams an archive: calls `on_meta` for each metadata record and `on_record` for each
/// message, in file order; returns the per-channel figures and how the read ended.  The
/// archive must be cablesim's (its run metadata before its first message, the schemas it
/// writes on its topics); each state is checked with [`check_state`] before `on_record`
/// sees it.
pub fn stream(
    path: &Path,
    mut on_meta: impl FnMut(&str, &BTreeMap<String, String>),
    mut on_record: impl FnMut(&str, u64, Record) -> Result<(), ArchiveError>,
) -> Result<Streamed, ArchiveError> {
    let buf = read_file(path)?;
    let mut channels: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
    let mut schemas: BTreeMap<u16, String> = BTreeMap::new();
    let mut info: BTreeMap<String, ChannelInfo> = BTreeMap::new();
    let mut cfg: Option<Scene> = None;
    let mut planned = None;
    let mut log_time_base = 0;
    let mut format = 1;
    let mut outcome: Option<RecordedOutcome> = None;
    let mut steps = 0u64;
    let mut last = None;
    let ending = mcap_read::scan(&buf, &LIMITS, |rec| {
        match rec {
            mcap::records::Record::Schema { header, .. } => {
                schemas.insert(header.id, header.name.clone());
            }
            mcap::records::Record::Channel(c) => {
                let schema = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                if let Some(expected) = expected_schema(&c.topic) {
                    if schema != expected {
                        return Err(ArchiveError::Schema { topic: c.topic.clone(), schema, expected });
                    }
                }
                channels.insert(c.id, (c.topic.clone(), schema, c.message_encoding.clone()));
            }
            mcap::records::Record::Metadata(m) => {
                if m.name == topics::RUN_METADATA && cfg.is_none() {
                    format = format_of(&m.metadata)?;
                    cfg = Some(config_of(&m.metadata)?);
                    planned = m.metadata.get(key::STEPS_PLANNED).and_then(|v| v.parse().ok());
                    log_time_base = self::log_time_base(&m.metadata);
                }
                if m.name == topics::OUTCOME_METADATA {
                    outcome = Some(RecordedOutcome::from_metadata(&m.metadata)?);
                }
                on_meta(&m.name, &m.metadata);
            }
            mcap::records::Record::Message { header, data } => {
                let Some((topic, schema, encoding)) = channels.get(&header.channel_id) else { return Ok(()) };
                if expected_schema(topic).is_none() {
                    return Ok(());
                }
                let Some(cfg) = &cfg else { return Err(ArchiveError::NoRunMetadata) };
                let e = info.entry(topic.clone()).or_insert_with(|| ChannelInfo {
                    schema: schema.clone(),
                    encoding: encoding.clone(),
                    first_ns: header.log_time,
                    monotonic: true,
                    ..Default::default()
                });
                if e.count > 0 && header.log_time < e.last_ns {
                    e.monotonic = false;
                }
                e.count += 1;
                e.last_ns = header.log_time;
                let dec = |r: Result<Record, prost::DecodeError>| {
                    r.map_err(|source| ArchiveError::Decode {
                        topic: topic.clone(),
                        log_time: header.log_time,
                        source,
                    })
                };
                let d = &data[..];
                let record = match topic.as_str() {
                    topics::STATE => dec(proto::CableState::decode(d).map(Record::State))?,
                    topics::CHECKPOINT => dec(proto::CableState::decode(d).map(Record::Checkpoint))?,
                    topics::SCENE => dec(proto::SceneUpdate::decode(d).map(Record::Scene))?,
                    topics::DIAGNOSTICS => dec(proto::StepDiagnostics::decode(d).map(Record::Diagnostics))?,
                    topics::RESIDUAL => dec(proto::InnerResidual::decode(d).map(Record::Residual))?,
                    topics::LOOP_EVENTS => dec(proto::LoopEvent::decode(d).map(Record::LoopEvent))?,
                    _ => dec(proto::Log::decode(d).map(Record::Log))?,
                };
                match &record {
                    // The typed record, written after the entry, takes precedence.
                    Record::Log(l) if l.name == topics::OUTCOME_LOG_NAME && outcome.is_none() => {
                        outcome = Some(RecordedOutcome::from_log(l.level, &l.message));
                    }
                    Record::State(s) => check_state(s, cfg, false)?,
                    Record::Checkpoint(s) => check_state(s, cfg, true)?,
                    Record::Diagnostics(d) => {
                        steps += 1;
                        last = Some((d.step, d.time));
                    }
                    _ => {}
                }
                on_record(topic, header.log_time, record)?;
            }
            _ => {}
        }
        Ok(())
    })??;
    if cfg.is_none() {
        return Err(match &ending {
            Ending::Cut { .. } => ArchiveError::CutEarly {
                what: "cablesim.run metadata record",
                why: ending.describe(buf.len() as u64).unwrap_or_default(),
            },
            _ => ArchiveError::NoRunMetadata,
        });
    }
    Ok(Streamed {
        channels: info,
        ending,
        size: buf.len() as u64,
        steps,
        last,
        planned,
        log_time_base,
        format,
        outcome,
    })
}

/// The archive format of a run metadata record: 1 without the key; a newer format than this
/// build reads is refused (its records may mean something this reader does not know).
fn format_of(md: &BTreeMap<String, String>) -> Result<u32, ArchiveError> {
    let Some(v) = md.get(key::FORMAT_VERSION) else { return Ok(1) };
    match v.parse::<u32>() {
        Ok(f) if (1..=topics::ARCHIVE_FORMAT).contains(&f) => Ok(f),
        Ok(f) if f > topics::ARCHIVE_FORMAT => Err(ArchiveError::NewerFormat(f)),
        _ => Err(ArchiveError::Config(format!("{} = {v:?} is not a format number", key::FORMAT_VERSION))),
    }
}

/// The run metadata record of an archive (read up to the first message).
pub fn run_metadata(path: &Path) -> Result<BTreeMap<String, String>, ArchiveError> {
    let mut md = None;
    // Metadata precedes the messages; stop decoding at the first message.
    let r = stream(
        path,
        |name, m| {
            if name == topics::RUN_METADATA && md.is_none() {
                md = Some(m.clone());
            }
        },
        |_, _, _| Err(ArchiveError::NoRunMetadata),
    );
    match (md, r) {
        (Some(m), Ok(_) | Err(ArchiveError::NoRunMetadata)) => Ok(m),
        (_, Err(e)) => Err(e),
        (None, Ok(_)) => Err(ArchiveError::NoRunMetadata),
    }
}

/// The positions of an archived state, checked against its own arrays.
pub(crate) fn positions(s: &proto::CableState) -> Result<(Vec<V2>, Vec<V2>), ArchiveError> {
    let n = s.x.len();
    if n < 2 || s.y.len() != n || s.vx.len() != n || s.vy.len() != n || s.stretch.len() + 1 != n {
        return Err(ArchiveError::Inconsistent(format!(
            "the state of step {} has inconsistent arrays (x {}, y {}, vx {}, vy {}, stretch {})",
            s.step,
            n,
            s.y.len(),
            s.vx.len(),
            s.vy.len(),
            s.stretch.len()
        )));
    }
    let p = s.x.iter().zip(&s.y).map(|(&x, &y)| V2::new(x, y)).collect();
    let v = s.vx.iter().zip(&s.vy).map(|(&x, &y)| V2::new(x, y)).collect();
    Ok((p, v))
}
