//! Hostile and damaged files: every reader path (`inspect`, `replay`, `recover`, `resume`) ends each
//! case of a corpus with a clear error (exit 1 for damaged data, 2 for bad arguments) or a
//! documented partial recovery (exit 0, a warning saying where the file was cut and what was
//! read); none panics or aborts.  And the fixes of issue 12's panics and overflow.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::archive::venv_bin;
use crate::cli::tempdir;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

/// Runs the CLI; the exit code (`None`: killed by a signal, e.g. an abort), stdout, stderr.
fn cli(args: &[&str], file: &Path) -> (Option<i32>, String, String) {
    let out = cablesim().args(args).arg(file).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The three reader paths on one file; returns the exit codes.  Asserts what holds for every
/// case: no panic, no abort, exit 0, 1 or 2, an error message on exit 1 or 2, and on exit 0
/// for a damaged file, the warning that says what was recovered.
fn all_readers(file: &Path, case: &str, damaged: bool) -> [i32; 3] {
    let (codes, resume) = all_readers_and(file, case, damaged, true);
    // The crafted files hold no run to continue: `resume` refuses them as damaged data.
    assert_eq!(resume.map(|r| r.0), Some(1), "{case}: resume");
    codes
}

/// What `resume` did with a file: its exit code, and on success the final state's bits.
type Resumed = (i32, Option<Vec<u64>>);

/// [`all_readers`], and with `resume`, `cablesim resume` on a copy of the file too (it runs
/// the rest of the run where the file is resumable): its exit code, and the final state of
/// the archive it finished.
fn all_readers_and(file: &Path, case: &str, damaged: bool, resume: bool) -> ([i32; 3], Option<Resumed>) {
    let out = file.with_extension("out.mcap");
    let _ = std::fs::remove_file(&out);
    let resumed = resume.then(|| {
        let copy = file.with_extension("resume.mcap");
        std::fs::copy(file, &copy).unwrap();
        let (code, stdout, stderr) = cli(&["resume", "--quiet", "--no-rrd"], &copy);
        let what = format!("{case}: resume: exit {code:?}\nstdout: {stdout}\nstderr: {stderr}");
        assert!(!stderr.contains("panicked"), "{what}");
        let code = code.unwrap_or_else(|| panic!("killed by a signal: {what}"));
        assert!([0, 1, 2].contains(&code), "{what}");
        if code != 0 {
            assert!(stderr.contains("error: "), "{what}");
        }
        (code, (code == 0).then(|| final_state(&copy)))
    });
    let runs = [
        cli(&["inspect"], file),
        cli(&["replay", "--no-rrd"], file),
        cli(&["recover", "-o", out.to_str().unwrap()], file),
    ];
    let mut codes = [0; 3];
    for (k, (code, stdout, stderr)) in runs.into_iter().enumerate() {
        let what = format!(
            "{case}: {}: exit {code:?}\nstdout: {stdout}\nstderr: {stderr}",
            ["inspect", "replay", "recover"][k]
        );
        assert!(!stderr.contains("panicked"), "{what}");
        let code = code.unwrap_or_else(|| panic!("killed by a signal: {what}"));
        assert!([0, 1, 2].contains(&code), "{what}");
        if code != 0 {
            assert!(stderr.starts_with("error: "), "{what}");
        } else if damaged && k < 2 {
            assert!(stderr.contains("warning: ") && stderr.contains("unfinished"), "{what}");
        }
        codes[k] = code;
    }
    (codes, resumed)
}

/// The bits of an archive's last checkpoint: positions, velocities, stretches, older levels.
fn final_state(path: &Path) -> Vec<u64> {
    let mut last = None;
    cablesim::output::archive::stream(
        path,
        |_, _| {},
        |_, _, rec| {
            if let cablesim::output::archive::Record::Checkpoint(c) = rec {
                last = Some(c);
            }
            Ok(())
        },
    )
    .unwrap();
    let c = last.expect("a checkpoint");
    [&c.x, &c.y, &c.vx, &c.vy, &c.stretch, &c.history]
        .iter()
        .flat_map(|v| v.iter().map(|x| x.to_bits()))
        .collect()
}

/// A small real archive with several chunks (a chunk closes every 20 ms of wall time), LZ4
/// as a run writes it by default.
fn real_archive(dir: &Path) -> PathBuf {
    real_archive_with(dir, &[])
}

fn real_archive_with(dir: &Path, extra: &[&str]) -> PathBuf {
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "2500", "--quiet", "--no-rrd", "--flush-every", "0.02"])
        .args(extra)
        .args(["--name", "good", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    dir.join("good.mcap")
}

/// The other chunk compression: a zstd archive cut inside a chunk is read, recovered and
/// resumed as an LZ4 one is (the truncation sweep above runs on LZ4).  The cut chunk is
/// dropped whole; the recovered file holds exactly the messages of the chunks before it.
#[test]
fn a_zstd_archive_cut_inside_a_chunk_keeps_every_chunk_before_it() {
    let dir = tempdir("hostile-zstd");
    let good = real_archive_with(&dir, &["--mcap-compression", "zstd"]);
    let buf = std::fs::read(&good).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("summary");
    assert!(summary.chunk_indexes.iter().all(|c| c.compression == "zstd"));
    let with_messages: Vec<_> =
        summary.chunk_indexes.iter().filter(|c| !c.message_index_offsets.is_empty()).collect();
    assert!(with_messages.len() >= 3, "{} chunks with messages", with_messages.len());
    let c = with_messages[with_messages.len() / 2];
    let cut = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let f = dir.join("cut.mcap");
    std::fs::write(&f, &buf[..cut]).unwrap();
    let (codes, resumed) = all_readers_and(&f, &format!("zstd cut at {cut}"), true, true);
    assert_eq!(codes, [0, 0, 0]);
    let (code, state) = resumed.unwrap();
    assert_eq!(code, 0);
    assert!(state.unwrap() == final_state(&good), "the resumed run ends elsewhere");
    // The messages of the chunks before the cut one (from the uncut file's message indexes),
    // and recover's own outcome entry on /events: that is the recovered file.
    let before: usize = summary
        .chunk_indexes
        .iter()
        .filter(|k| k.chunk_start_offset < c.chunk_start_offset && !k.message_index_offsets.is_empty())
        .map(|k| summary.read_message_indexes(&buf, k).unwrap().values().map(Vec::len).sum::<usize>())
        .sum();
    let rec = std::fs::read(f.with_extension("out.mcap")).unwrap();
    let stats = mcap::Summary::read(&rec).unwrap().expect("recovered summary").stats.unwrap();
    assert_eq!(stats.message_count, before as u64 + 1);
}

/// Deterministic pseudo-random numbers (xorshift64*), so a failing case can be replayed.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

#[test]
fn truncations_at_many_offsets_are_recovered_up_to_the_last_complete_chunk_or_refused() {
    let dir = tempdir("hostile-cut");
    let good = real_archive(&dir);
    let buf = std::fs::read(&good).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("summary");
    let chunks = summary.chunk_indexes.len();
    assert!(chunks >= 3, "{chunks} chunks");
    let footer = mcap::read::footer(&buf).unwrap();
    let data_end = footer.summary_start as usize;
    // The end of the first chunk with messages (the one before holds schemas and channels,
    // the run metadata record sits between them).
    let first = summary
        .chunk_indexes
        .iter()
        .find(|c| !c.message_index_offsets.is_empty())
        .expect("a chunk with messages");
    let first_chunk_end = (first.chunk_start_offset + first.chunk_length) as usize;
    // Inside the magic and the header, around and inside each chunk, inside the summary and
    // the footer.
    let mut offsets: Vec<usize> = vec![1, 4, 7, 8, 9, 12, 16, 30, 60, 100, 200, 400, 800];
    for c in &summary.chunk_indexes {
        let (s, l) = (c.chunk_start_offset as usize, c.chunk_length as usize);
        offsets.extend([s, s + 1, s + 9, s + 40, s + l / 2, s + l - 1, s + l, s + l + 5]);
    }
    offsets.extend([
        data_end - 1,
        data_end,
        data_end + 1,
        data_end + 100,
        buf.len() - 30,
        buf.len() - 9,
        buf.len() - 1,
    ]);
    offsets.sort_unstable();
    offsets.dedup();
    let mut recovered = Vec::new();
    let mut partial = 0;
    let whole = final_state(&good);
    let mut resumed = 0;
    for (i, &n) in offsets.iter().enumerate() {
        let f = dir.join(format!("cut-{n}.mcap"));
        std::fs::write(&f, &buf[..n]).unwrap();
        // `resume` on a sample of the cuts (each resumable one runs the rest of the run).
        let (codes, resume) = all_readers_and(&f, &format!("cut at {n} of {}", buf.len()), true, i % 6 == 0);
        if let Some((code, state)) = resume {
            // A cut after the first chunk of messages holds a checkpoint (step 0 at least),
            // one before it at most the run's metadata (the run then starts again from its
            // scene), one inside the header nothing (refused as damaged data).  Whatever is
            // resumed ends in the uninterrupted run's final state, bit for bit.
            if n >= first_chunk_end {
                assert_eq!(code, 0, "cut at {n}");
            }
            if code == 0 {
                assert!(state.unwrap() == whole, "cut at {n}: the resumed run ends elsewhere");
                resumed += 1;
            } else {
                assert_eq!(code, 1, "cut at {n}");
            }
        }
        // A file cut after its first complete chunk of messages holds the run metadata and
        // the initial state: each reader recovers it.  Before that, all refuse it.
        if n >= first_chunk_end {
            assert_eq!(codes, [0, 0, 0], "cut at {n}");
            partial += 1;
            let out = f.with_extension("out.mcap");
            let rec = std::fs::read(&out).unwrap();
            let s = mcap::Summary::read(&rec).unwrap().expect("recovered file has a summary");
            assert!(s.stats.unwrap().message_count > 0);
            let (code, text, _) = cli(&["inspect"], &out);
            assert_eq!(code, Some(0));
            assert!(text.contains("outcome: ") && text.contains("archive recovered"), "{text}");
            assert!(
                !text.contains("recovered: the archive is unfinished"),
                "the recovered file is finished: {text}"
            );
            recovered.push(out);
        }
        if n >= data_end {
            // The data section is whole: every step is read.
            let (_, text, _) = cli(&["inspect"], &f);
            assert!(text.contains("steps 2500;"), "cut at {n}: {text}");
        }
    }
    eprintln!("{} truncations, {partial} partial recoveries, {resumed} resumed to the end", offsets.len());
    assert!(resumed >= 3, "{resumed} resumed cuts");
    // The PyPI reader accepts what recover wrote (a sample: first, middle, last).
    let sample = [&recovered[0], &recovered[recovered.len() / 2], recovered.last().unwrap()];
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/check_recovered.py");
    let out = Command::new(venv_bin().join("python")).arg(script).args(sample).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(text.matches("ok:").count(), 3, "{text}");
}

#[test]
fn random_byte_flips_end_in_an_error_or_a_documented_partial_recovery() {
    let dir = tempdir("hostile-flip");
    let good = real_archive(&dir);
    let buf = std::fs::read(&good).unwrap();
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let (mut ok, mut refused) = (0, 0);
    for k in 0..48 {
        let mut b = buf.clone();
        // One to three flipped bytes; half the cases hit the first 4 KiB (header, schemas,
        // metadata, the start of the first chunk), where a flip is most likely to reach a
        // length field.
        for _ in 0..1 + rng.next() % 3 {
            let span = if k % 2 == 0 { 4096.min(b.len()) } else { b.len() };
            let at = (rng.next() % span as u64) as usize;
            b[at] ^= 1 + (rng.next() % 255) as u8;
        }
        let f = dir.join(format!("flip-{k}.mcap"));
        std::fs::write(&f, &b).unwrap();
        let (codes, _) = all_readers_and(&f, &format!("flip case {k}"), false, k % 4 == 0);
        if codes[0] == 0 {
            ok += 1;
        } else {
            refused += 1;
        }
    }
    eprintln!("48 flip cases: inspect read {ok}, refused {refused}");
}

#[test]
fn crafted_empty_foreign_and_inconsistent_files_are_refused_with_exit_1() {
    let dir = tempdir("hostile-crafted");
    // MCAP magic, an opcode, a record length near 2^64: 17 bytes.
    let mut b = b"\x89MCAP0\r\n".to_vec();
    b.push(0x01);
    b.extend_from_slice(&(u64::MAX - 7).to_le_bytes());
    let huge = dir.join("huge.mcap");
    std::fs::write(&huge, &b).unwrap();
    assert_eq!(all_readers(&huge, "17-byte huge length", true), [1, 1, 1]);
    let (_, _, err) = cli(&["inspect"], &huge);
    assert!(
        err.contains("unreadable before its cablesim.run metadata record") && err.contains("record limit"),
        "{err}"
    );

    // An empty file (this passed `inspect` with exit 0 before).
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert_eq!(all_readers(&empty, "empty", true), [1, 1, 1]);
    let (_, _, err) = cli(&["inspect"], &empty);
    assert!(err.contains("the file is empty"), "{err}");

    // Not an MCAP at all.
    let text = dir.join("text.mcap");
    std::fs::write(&text, b"hello, this is not an archive\n").unwrap();
    assert_eq!(all_readers(&text, "text", true), [1, 1, 1]);

    // A valid foreign MCAP (no cablesim schemas, no run metadata), uncompressed.
    let foreign = dir.join("foreign.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(std::io::BufWriter::new(std::fs::File::create(&foreign).unwrap()))
            .unwrap();
        let s = w.add_schema("other.Thing", "jsonschema", b"{}").unwrap();
        let ch = w.add_channel(s, "/other", "json", &Default::default()).unwrap();
        for i in 0..100u32 {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i,
                log_time: i as u64,
                publish_time: 0,
            };
            w.write_to_known_channel(&h, b"{\"a\": 1}").unwrap();
        }
        w.finish().unwrap();
    }
    assert_eq!(all_readers(&foreign, "foreign", false), [1, 1, 1]);
    let (_, _, err) = cli(&["replay", "--no-rrd"], &foreign);
    assert!(err.contains("no cablesim.run metadata"), "{err}");

    // cablesim archives whose states contradict the archive's own configuration: one node
    // missing from x, all arrays empty, loop ranges beyond the cable, a cablesim topic with
    // a foreign schema.
    let dir2 = tempdir("hostile-inconsistent");
    let good = real_archive(&dir2);
    type Edit = fn(&mut cablesim::output::proto::CableState);
    let edits: [(&str, Edit, &str); 3] = [
        (
            "short-x",
            |s| {
                s.x.pop();
            },
            "inconsistent archive: the state of step 0 has arrays x 500",
        ),
        (
            "empty-state",
            |s| {
                s.x.clear();
                s.y.clear();
                s.vx.clear();
                s.vy.clear();
                s.stretch.clear();
            },
            "has arrays x 0",
        ),
        ("loop-range", |s| s.loop_ranges = vec![3, 100_000], "loop ranges [3, 100000]"),
    ];
    for (name, edit, needle) in edits {
        let f = dir2.join(format!("{name}.mcap"));
        rewrite(
            &good,
            &f,
            |topic, data| {
                use prost::Message as _;
                if topic != "/cable/state" {
                    return None;
                }
                let mut s = cablesim::output::proto::CableState::decode(data).unwrap();
                edit(&mut s);
                Some(s.encode_to_vec())
            },
            None,
        );
        assert_eq!(all_readers(&f, name, false), [1, 1, 1], "{name}");
        for cmd in [&["inspect"][..], &["replay", "--no-rrd"]] {
            let (_, _, err) = cli(cmd, &f);
            assert!(err.contains(needle), "{name} {cmd:?}: {err}");
        }
    }
    let f = dir2.join("wrong-schema.mcap");
    rewrite(&good, &f, |_, _| None, Some(("cablesim.CableState", "cablesim.Other")));
    assert_eq!(all_readers(&f, "wrong schema", false), [1, 1, 1]);
    let (_, _, err) = cli(&["inspect"], &f);
    assert!(err.contains("expected cablesim.CableState"), "{err}");
}

#[test]
fn checkpoints_whose_restart_state_does_not_fit_the_run_are_refused_by_resume_with_exit_1() {
    use prost::Message as _;
    let dir = tempdir("hostile-restart");
    let good = real_archive(&dir);
    type Edit = fn(&mut cablesim::output::proto::RestartState);
    let edits: [(&str, Edit, &str); 4] = [
        (
            "accelerations-for-the-paper-scheme",
            |r| {
                r.generalized_alpha = true;
                r.acceleration = vec![0.0; 4];
            },
            "accelerations for the paper's scheme",
        ),
        (
            "live-loop-off-the-cable",
            |r| {
                r.next_loop_id = r.loops.len() as u32;
                r.live_loops.push(cablesim::output::proto::LiveLoop {
                    id: 0,
                    seg_a: 3,
                    seg_b: 90_000,
                    s_start: Some(0.1),
                    s_end: Some(0.2),
                    x: Some(0.0),
                    y: Some(0.0),
                });
            },
            "live loop 0",
        ),
        ("no-energies", |r| r.energy = None, "the restart state has no energies"),
        ("loop-records-missing", |r| r.next_loop_id += 5, "loop records for next id"),
    ];
    for (name, edit, needle) in edits {
        let f = dir.join(format!("{name}.mcap"));
        rewrite(
            &good,
            &f,
            |topic, data| match topic {
                "/cable/checkpoint" => {
                    let mut c = cablesim::output::proto::CableState::decode(data).unwrap();
                    if let Some(r) = c.restart.as_mut() {
                        if c.step > 0 {
                            edit(r);
                        }
                    }
                    Some(c.encode_to_vec())
                }
                // The run's end entry says interrupted: the archive asks to be resumed.
                "/events" => {
                    let mut l = cablesim::output::proto::Log::decode(data).unwrap();
                    if l.name == "cablesim" {
                        l.level = 3;
                        l.message = "run interrupted after 2500 steps".into();
                    }
                    Some(l.encode_to_vec())
                }
                _ => None,
            },
            None,
        );
        let (code, _, err) = cli(&["resume", "--quiet", "--no-rrd"], &f);
        assert_eq!(code, Some(1), "{name}: {err}");
        assert!(err.starts_with("error: ") && err.contains(needle), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert!(!f.with_extension("mcap.resuming").exists(), "{name}: nothing written");
    }
}

/// Copies an archive with the mcap crate's reader and writer, changing message payloads
/// (`edit` returns the new bytes) or renaming a schema.
fn rewrite(
    from: &Path,
    to: &Path,
    edit: impl Fn(&str, &[u8]) -> Option<Vec<u8>>,
    rename: Option<(&str, &str)>,
) {
    let buf = std::fs::read(from).unwrap();
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(to).unwrap()))
        .unwrap();
    let mut ids = std::collections::BTreeMap::new();
    let md = cablesim::output::archive::run_metadata(from).unwrap();
    w.write_metadata(&mcap::records::Metadata { name: "cablesim.run".into(), metadata: md }).unwrap();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let ch = ids.entry(m.channel.id).or_insert_with(|| {
            let s = m.channel.schema.as_ref().unwrap();
            let name = match rename {
                Some((a, b)) if s.name == a => b.to_string(),
                _ => s.name.clone(),
            };
            let sid = w.add_schema(&name, &s.encoding, &s.data).unwrap();
            w.add_channel(sid, &m.channel.topic, &m.channel.message_encoding, &m.channel.metadata).unwrap()
        });
        let data = edit(&m.channel.topic, &m.data).unwrap_or_else(|| m.data.to_vec());
        let h = mcap::records::MessageHeader {
            channel_id: *ch,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&h, &data).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn a_directory_a_missing_file_and_recovering_onto_the_input_are_bad_arguments() {
    let dir = tempdir("hostile-args");
    for (file, needle) in
        [(dir.clone(), "found a directory"), (dir.join("missing.mcap"), "expected a readable MCAP file")]
    {
        for args in [&["inspect"][..], &["replay", "--no-rrd"], &["recover"]] {
            let (code, _, err) = cli(args, &file);
            assert_eq!(code, Some(2), "{args:?} {}: {err}", file.display());
            assert!(err.contains("invalid FILE = ") && err.contains(needle), "{err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    let f = dir.join("x.mcap");
    std::fs::write(&f, b"").unwrap();
    let (code, _, err) = cli(&["recover", "-o", f.to_str().unwrap()], &f);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("invalid output = "), "{err}");
}

#[test]
fn a_complete_archive_needs_no_recovery_and_reads_without_a_warning() {
    let dir = tempdir("hostile-complete");
    let good = real_archive(&dir);
    let (code, out, err) = cli(&["recover"], &good);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("is complete") && !dir.join("good.recovered.mcap").exists(), "{out}");
    let (code, _, err) = cli(&["inspect"], &good);
    assert_eq!(code, Some(0));
    assert!(!err.contains("warning"), "{err}");
}

#[test]
fn validate_with_two_comparison_times_on_one_step_does_not_panic() {
    // dt = 2/8 = 0.25: the comparison times 0.4 and 0.6 both round to step 2 (this indexed
    // past the error table before).
    let dir = tempdir("hostile-validate");
    let out = cablesim()
        .args(["validate", "--cells", "8", "--courant", "2", "--speeds", "0.5", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!err.contains("panicked"), "{err}");
    assert!([Some(0), Some(1)].contains(&out.status.code()), "{err}");
    // One L1 column per comparison time, the shared step's error in both of its columns.
    let row = text.lines().find(|l| l.trim_start().starts_with("8 ")).unwrap_or_else(|| panic!("{text}"));
    let cols: Vec<&str> = row.split_whitespace().collect();
    assert!(cols.len() >= 9, "{row}");
    assert_eq!(cols[6], cols[7], "L1@0.4 and L1@0.6 are the state of step 2: {row}");
}

#[test]
fn a_pressure_half_width_that_would_overflow_is_refused_with_its_range() {
    let dir = tempdir("hostile-width");
    for k in ["9223372036854775808", "18446744073709551615", "250"] {
        let out = cablesim()
            .args(["run", "pressure-impact", "--steps", "5", "--quiet", "--pressure-half-width", k, "--out"])
            .arg(&dir)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{k}: {err}");
        assert!(
            err.contains(&format!("invalid loads.pressure[0].half_width_cells = {k}"))
                && err.contains("k <= 249"),
            "{err}"
        );
    }
}

#[test]
fn a_slow_run_killed_with_sigkill_keeps_what_it_flushed_on_the_wall_time_cadence() {
    // 8000 cells, shapes only at the ends: ~250 bytes per step, so a chunk fills (1 MiB
    // uncompressed) only after ~4,000 steps, several seconds (measured without the cadence,
    // `--flush-every 3600`: 0 steps recovered after a kill at 3 s, 4,155 at 6 s); the 0.25 s
    // cadence closes chunks anyway.
    let dir = tempdir("hostile-kill");
    let mut child = cablesim()
        .args([
            "run",
            "pressure-impact",
            "--cells",
            "8000",
            "--log-every",
            "1000000",
            "--flush-every",
            "0.25",
        ])
        .args(["--quiet", "--no-rrd", "--name", "slow", "--out"])
        .arg(&dir)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(3000));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert_eq!(status.code(), None, "killed by the signal, not finished");
    let (code, out, err) = cli(&["recover"], &dir.join("slow.mcap"));
    assert_eq!(code, Some(0), "{err}");
    let steps: u64 = out
        .split_once(" messages, ")
        .and_then(|(_, r)| r.split_once(" steps"))
        .and_then(|(n, _)| n.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    // Without the cadence no chunk of steps is complete yet at 3 s (0 steps recovered); with
    // it, 148 to 377 steps in the runs made so far at 2.5 s (the start-up of an 8000-cell run
    // takes most of that on a loaded machine).
    assert!(steps > 0, "{steps} steps recovered: {out}");
    eprintln!("killed after 3 s: {out}");
}
