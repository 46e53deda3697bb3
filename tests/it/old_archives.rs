//! Archives written by earlier builds are read by this one.  `tests/data/archives/` holds small
//! archives made by the last build before each change of what an archive holds
//! (`tools/make_old_archives.sh` says which and remakes them); every reader path is run on
//! each: the archive's format and typed outcome, `inspect`, `replay`, and `resume` of a cut
//! copy, which must reach the same final state as the old build's uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::Command;

use cablesim::output::archive::{stream, Record};
use cablesim::output::proto::CableState;
use cablesim::run::Status;

use crate::cli::tempdir;

/// The corpus: (commit, what its archives lack that later ones have).
const CORPUS: [(&str, &str); 4] = [
    ("e29d1d9", "the run's start time; restart state in checkpoints (resumes from step 0)"),
    ("fc6b7f1", "the log time base (log time = simulated time)"),
    ("b2543cd", "newton_jacobian_age (its checkpoints carry the lagged Newton matrix)"),
    ("c632d2f", "the format version and the typed outcome record"),
];

fn archive(commit: &str, what: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/data/archives/{commit}-{what}.mcap"))
}

fn cablesim(args: &[&str], file: &Path) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cablesim")).args(args).arg(file).output().unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (out.status.code().unwrap_or(-1), text(&out.stdout), text(&out.stderr))
}

/// The last `/cable/state` of an archive, and the archive's format and outcome status.
fn last_state(path: &Path) -> (CableState, u32, Option<Status>) {
    let mut last = None;
    let read = stream(
        path,
        |_, _| {},
        |_, _, rec| {
            if let Record::State(s) = rec {
                last = Some(s);
            }
            Ok(())
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (last.expect("a state"), read.format, read.outcome.map(|o| o.status))
}

#[test]
fn archives_of_every_earlier_format_are_read_replayed_and_resumed() {
    let dir = tempdir("old-archives");
    for (commit, lacks) in CORPUS {
        let case = format!("{commit} (without {lacks})");
        // The completed run: format 1, its outcome read from the entry's text.
        let done = archive(commit, "completed");
        let (last, format, status) = last_state(&done);
        assert_eq!((format, status), (1, Some(Status::Completed)), "{case}");
        assert_eq!(last.step, 200, "{case}");
        let (code, text, err) = cablesim(&["inspect"], &done);
        assert_eq!(code, 0, "{case}: {err}");
        assert!(text.contains("(format 1)") && text.contains("outcome: completed"), "{case}: {text}");
        // Replay: a copy, so the recording lands in the temporary folder.
        let copy = dir.join(format!("{commit}.mcap"));
        std::fs::copy(&done, &copy).unwrap();
        let (code, text, err) = cablesim(&["replay"], &copy);
        assert_eq!(code, 0, "{case}: {err}");
        assert!(text.contains("replayed 200 steps"), "{case}: {text}");
        // Resume a copy cut at 70 %: the run goes on from its last checkpoint (step 0 where
        // checkpoints had no restart state) with this build, to the old build's final state.
        let bytes = std::fs::read(&done).unwrap();
        let cut = dir.join(format!("{commit}-cut.mcap"));
        std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
        let (code, _, err) = cablesim(&["resume", "--quiet"], &cut);
        assert_eq!(code, 0, "{case}: {err}");
        let (resumed, format, status) = last_state(&cut);
        assert_eq!(
            (format, status),
            (2, Some(Status::Completed)),
            "{case}: rewritten in this build's format"
        );
        assert_eq!(resumed.step, 200, "{case}");
        // The old build's final state.  Bit for bit from c632d2f on (this build's arithmetic,
        // bench/results/workspace_identical.json); the older builds added some sums in
        // another order, which moves this 200-step run by 1.5e-13 (measured from e29d1d9's
        // archive, resumed from its step 0).  A restart read wrongly (a level, dt, a lost
        // pressure step) moves it by more than 1e-4: 1e-10 tells the two apart.
        let worst = [(&resumed.x, &last.x), (&resumed.y, &last.y)]
            .iter()
            .flat_map(|(a, b)| a.iter().zip(b.iter()).map(|(p, q)| (p - q).abs()))
            .fold(0.0f64, f64::max);
        let bound = if commit == "c632d2f" { 0.0 } else { 1e-10 };
        assert!(worst <= bound, "{case}: the resumed run ends {worst:e} from the old build's state");
        // The diverged run: read as diverged with its diagnosis, and refused by resume.
        let diverged = archive(commit, "diverged");
        let (_, format, status) = last_state(&diverged);
        assert_eq!((format, status), (1, Some(Status::Diverged)), "{case}");
        let (code, text, err) = cablesim(&["inspect"], &diverged);
        assert_eq!(code, 0, "{case}: {err}");
        assert!(text.contains("outcome: diverged: step 1 (t = 0.000500): "), "{case}: {text}");
        let copy = dir.join(format!("{commit}-diverged.mcap"));
        std::fs::copy(&diverged, &copy).unwrap();
        let (code, _, err) = cablesim(&["resume"], &copy);
        assert_eq!(code, 2, "{case}: {err}");
        assert!(err.contains("the run stopped on its own"), "{case}: {err}");
    }
}

#[test]
fn an_archive_of_a_newer_format_is_refused_by_name() {
    // This build's own archive with its format number raised: every reader names the
    // format and writes nothing.
    let dir = tempdir("newer-format");
    let out = Command::new(env!("CARGO_BIN_EXE_cablesim"))
        .args([
            "run",
            "pressure-impact",
            "--cells",
            "100",
            "--steps",
            "20",
            "--no-rrd",
            "--quiet",
            "--name",
            "n",
        ])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let path = dir.join("n.mcap");
    let bytes = std::fs::read(&path).unwrap();
    // "format_version" then its value "2" as MCAP strings (u32 length, bytes): same length.
    let key = b"format_version\x01\x00\x00\x002";
    let at = bytes.windows(key.len()).position(|w| w == key).expect("the format key");
    let mut newer = bytes.clone();
    newer[at + key.len() - 1] = b'9';
    std::fs::write(&path, &newer).unwrap();
    for cmd in ["inspect", "replay", "resume", "recover"] {
        let before: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        let (code, _, err) = cablesim(&[cmd], &path);
        assert_eq!(code, 1, "{cmd}: {err}");
        assert!(
            err.contains("format 9, written by a newer cablesim; this build reads formats 1 to 2"),
            "{cmd}: {err}"
        );
        let after: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(before, after, "{cmd} wrote something");
    }
}
