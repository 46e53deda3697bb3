//! A run's outcome in its archive, as a typed record: written by the MCAP sink when the run
//! ends ([`metadata`]), read back by every reader ([`RecordedOutcome`]) instead of being
//! parsed from the text of the outcome entry.  Archives of format 1 have only that entry: its
//! level and text are read by the rule they were written with ([`RecordedOutcome::from_log`]).

use std::collections::BTreeMap;

use cablesim_run::{Outcome, Status};

use crate::archive::ArchiveError;
use crate::topics::{self, outcome_key};

/// How an archived run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedOutcome {
    /// How it ended.
    pub status: Status,
    /// What stopped it; for a completed run, the completion line.
    pub message: String,
    /// Steps accepted and the simulated time reached, as the typed record states them
    /// (`None` when read from a format-1 entry's text).
    pub reached: Option<(u64, f64)>,
    /// Read from the typed record (format 2), not from the text of a format-1 entry.
    pub typed: bool,
}

impl RecordedOutcome {
    /// The outcome of a format-1 archive, from its outcome entry on `/events`: level 2 or
    /// less completed, 3 interrupted, 4 or more diverged, or an output failure when the text
    /// says so (format 1 wrote `run stopped: step K: output failed: ...`).
    pub fn from_log(level: i32, message: &str) -> Self {
        let status = match level {
            ..=2 => Status::Completed,
            3 => Status::Interrupted,
            _ if message.contains(": output failed: ") => Status::OutputFailed,
            _ => Status::Diverged,
        };
        let message = message.strip_prefix("run stopped: ").unwrap_or(message).to_string();
        RecordedOutcome { status, message, reached: None, typed: false }
    }

    /// The outcome of an [`topics::OUTCOME_METADATA`] record.
    pub fn from_metadata(md: &BTreeMap<String, String>) -> Result<Self, ArchiveError> {
        let bad = |what: String| ArchiveError::Config(format!("{}: {what}", topics::OUTCOME_METADATA));
        let label =
            md.get(outcome_key::STATUS).ok_or_else(|| bad(format!("no {} key", outcome_key::STATUS)))?;
        let status = Status::from_label(label).ok_or_else(|| {
            bad(format!(
                "{} = {label:?} is none of completed, diverged, interrupted, output-failed",
                outcome_key::STATUS
            ))
        })?;
        let message = md.get(outcome_key::ERROR).cloned().unwrap_or_default();
        let number = |k: &str| md.get(k).ok_or_else(|| bad(format!("no {k} key")));
        let steps = number(outcome_key::STEPS)?;
        let time = number(outcome_key::TIME)?;
        let reached = match (steps.parse::<u64>(), time.parse::<f64>()) {
            (Ok(s), Ok(t)) if t.is_finite() => (s, t),
            _ => {
                return Err(bad(format!(
                    "steps = {steps:?}, time = {time:?} are not a step count and a time"
                )))
            }
        };
        Ok(RecordedOutcome { status, message, reached: Some(reached), typed: true })
    }

    /// One line for a reader: the status, where it was reached, what stopped it.
    pub fn describe(&self) -> String {
        let mut s = self.status.label().to_string();
        if let Some((k, t)) = self.reached {
            s += &format!(" after {k} steps (t = {t:.6} s)");
        }
        if !self.message.is_empty() {
            s += &format!(": {}", self.message);
        }
        if !self.typed {
            s += " [format 1: read from the outcome entry's text]";
        }
        s
    }
}

/// The typed outcome record of a run's end.
pub fn metadata(o: &Outcome) -> mcap::records::Metadata {
    let error = match o.status {
        Status::Completed => String::new(),
        _ => o.error.as_ref().map(|e| e.to_string()).unwrap_or_default(),
    };
    record(o.status, o.steps, o.time, error)
}

/// The typed outcome record of a run that reached step `steps` at time `time`.
pub fn record(status: Status, steps: u64, time: f64, error: String) -> mcap::records::Metadata {
    let metadata = BTreeMap::from([
        (outcome_key::STATUS.to_string(), status.label().to_string()),
        (outcome_key::STEPS.to_string(), steps.to_string()),
        // Debug formatting of f64 is its shortest round-trip form.
        (outcome_key::TIME.to_string(), format!("{time:?}")),
        (outcome_key::ERROR.to_string(), error),
    ]);
    mcap::records::Metadata { name: topics::OUTCOME_METADATA.into(), metadata }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cablesim_run::RunError;

    fn outcome(status: Status, error: Option<RunError>) -> Outcome {
        Outcome {
            status,
            steps: 17,
            time: 0.0085,
            wall_seconds: 0.0,
            error,
            energy: Default::default(),
            loops: Vec::new(),
        }
    }

    #[test]
    fn every_status_survives_the_typed_record_and_the_format_1_text_reads_as_it_was_written() {
        let failed = || RunError::OutputFailed { step: 17, message: "disk full".into() };
        for (status, error) in [
            (Status::Completed, None),
            (Status::Interrupted, None),
            (Status::Diverged, Some(RunError::Recorded("step 17: singular".into()))),
            (Status::OutputFailed, Some(failed())),
        ] {
            let o = outcome(status, error);
            let md = metadata(&o);
            let back = RecordedOutcome::from_metadata(&md.metadata).unwrap();
            assert_eq!(back.status, status);
            assert_eq!(back.reached, Some((17, 0.0085)), "the time round-trips exactly");
            assert!(back.typed);
            // The same outcome as format 1 wrote it: the entry's text and level.
            let (text, failed) = o.text();
            let level = match status {
                Status::Completed => 2,
                Status::Interrupted => 3,
                _ => 4,
            };
            assert_eq!(failed, level > 2);
            let old = RecordedOutcome::from_log(level, &text);
            assert_eq!(old.status, status, "{text}");
            assert!(!old.typed);
            if status != Status::Completed && status != Status::Interrupted {
                assert_eq!(
                    old.message, back.message,
                    "the typed error is the entry's text without its prefix"
                );
            }
        }
        let mut md = metadata(&outcome(Status::Completed, None)).metadata;
        md.insert(outcome_key::STATUS.into(), "finished".into());
        let e = RecordedOutcome::from_metadata(&md).unwrap_err().to_string();
        assert!(e.contains("status = \"finished\""), "{e}");
    }
}
