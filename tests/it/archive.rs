//! The Rerun recording and the MCAP archive: external readers accept them, a replay rebuilds
//! the recording from the archive alone, an interrupted run leaves both files finished.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

use cablesim::output::{McapSink, RerunSink, RerunTargets};
use cablesim::run::{self as runner, RunOptions, Sink, Status};
use cablesim::scenes::Scene;

use crate::cli::tempdir;

/// The bin folder of the Python environment with the external readers (created once by
/// `tests/external/ensure_venv.sh`; `.ci/run` creates it before the tests).
pub fn venv_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/ensure_venv.sh");
        let out = Command::new("bash").arg(&script).output().expect("bash runs");
        assert!(
            out.status.success(),
            "could not set up the external readers: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
}

/// The `rerun` binary itself (not the Python wrapper, so a kill reaches it).
fn rerun_cli() -> Command {
    Command::new(venv_bin().join("rerun"))
}

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

#[test]
fn external_readers_accept_the_rrd_and_mcap_of_a_real_run() {
    let dir = tempdir("external");
    // 3000 steps of the paper's run: the loaded patch, the first reflections and the first
    // interaction with its loops (so the event channels are not empty).
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "3000", "--quiet", "--name", "ext", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/check_files.py");
    let out = Command::new(venv_bin().join("python"))
        .arg(script)
        .arg(dir.join("ext.summary.json"))
        .arg(dir.join("ext.mcap"))
        .arg(dir.join("ext.rrd"))
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "external checks failed:\n{text}");
    assert_eq!(text.matches("ok:").count(), 3, "{text}");
}

#[test]
fn replay_rebuilds_the_direct_recording_and_the_final_state_bit_for_bit() {
    let dir = tempdir("replay");
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), 1500);
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let direct = dir.join("run.rrd");
    let mcap = dir.join("run.mcap");
    let mut rr = RerunSink::new(RerunTargets { file: Some(direct.clone()), ..Default::default() });
    let mut mc = McapSink::new(&mcap);
    // Flushes every 10 ms of wall time: the recording's chunks are cut at those steps, the
    // archive records them, and the replay must cut its chunks at the same steps.
    let opts = RunOptions {
        log_every: 7,
        flush_every: Some(std::time::Duration::from_millis(10)),
        ..Default::default()
    };
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut rr, &mut mc];
        runner::run(&cfg, "run", scenario, &opts, &mut sinks, &AtomicBool::new(false))
    };
    assert!(finished.sink_error.is_none(), "{:?}", finished.sink_error);
    assert_eq!(finished.outcome.status, Status::Completed);
    let stepper = finished.stepper;

    let replayed = dir.join("run.replay.rrd");
    let report = cablesim::output::replay::replay(
        &mcap,
        &RerunTargets { file: Some(replayed.clone()), ..Default::default() },
    )
    .unwrap();
    assert_eq!(report.steps, 1500);
    // Bit for bit: positions, velocities, stretch, and the older levels of the checkpoint.
    let fin = report.final_state.unwrap();
    assert_eq!(fin.step, 1500);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let p = stepper.positions();
    assert_eq!(bits(&fin.x), bits(&p.iter().map(|q| q.x).collect::<Vec<_>>()));
    assert_eq!(bits(&fin.y), bits(&p.iter().map(|q| q.y).collect::<Vec<_>>()));
    assert_eq!(bits(&fin.vx), bits(&stepper.velocities().iter().map(|q| q.x).collect::<Vec<_>>()));
    assert_eq!(bits(&fin.stretch), bits(stepper.stretch()));
    let cp = report.final_checkpoint.unwrap();
    let older: Vec<f64> =
        stepper.history()[1..].iter().flat_map(|l| l.iter().flat_map(|q| [q.x, q.y])).collect();
    assert_eq!(bits(&cp.history), bits(&older));

    // Same entities, timelines and values (chunking differs, so compare unordered).
    let out =
        rerun_cli().args(["rrd", "compare", "--unordered"]).arg(&direct).arg(&replayed).output().unwrap();
    assert!(
        out.status.success(),
        "rrd compare: {}{}",
        String::from_utf8_lossy(&out.stdout).lines().rev().take(20).collect::<Vec<_>>().join("\n"),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The channel rows of an `inspect` report: topic, schema, messages, first t, last t,
/// increasing.
fn channel_rows(report: &str) -> Vec<Vec<String>> {
    report
        .lines()
        .skip_while(|l| !l.starts_with("channels"))
        .skip(2)
        .take_while(|l| l.starts_with("  /"))
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

/// Issue 15: viewers read MCAP log times as Unix time, and showed a run at 1970-01-01 (log
/// times were the simulated ns).  Every message's log time (and publish time) is now the
/// run's start plus its simulated time, as are the timestamps of `foxglove.Log` and
/// `foxglove.SceneUpdate`; `inspect` still shows simulated seconds, and an archive written
/// the old way (log time = simulated ns, no `log_time_base_ns`) still reads the same.
#[test]
fn mcap_log_times_are_the_runs_start_plus_the_simulated_time() {
    use prost::Message as _;
    let dir = tempdir("log-time");
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), 200);
    let t_end = 200.0 * cfg.numerics.dt;
    let ns = |t: f64| (t * 1e9).round() as u64;
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let mcap = dir.join("dated.mcap");
    let mut mc = McapSink::new(&mcap);
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut mc];
        runner::run(&cfg, "dated", scenario, &RunOptions::default(), &mut sinks, &AtomicBool::new(false))
    };
    assert_eq!(finished.outcome.status, Status::Completed);
    let md = cablesim::output::archive::run_metadata(&mcap).unwrap();
    let started: u64 = md["started_unix_ns"].parse().unwrap();
    assert!(started > 1_000_000_000_000_000_000, "a real start date: {started}");

    // Read with the mcap crate itself, as a viewer sees the file.
    let buf = std::fs::read(&mcap).unwrap();
    let mut last: std::collections::BTreeMap<String, u64> = Default::default();
    let mut seen = [0u32; 3];
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.clone();
        let t = m.log_time;
        assert!(t >= started && t <= started + ns(t_end + 1.0), "{topic}: log time {t}, start {started}");
        assert_eq!(m.publish_time, t, "{topic}");
        assert!(t >= last.get(&topic).copied().unwrap_or(0), "{topic}: log time decreases at {t}");
        last.insert(topic.clone(), t);
        let unix = |s: &Option<prost_types::Timestamp>| {
            let s = s.as_ref().unwrap();
            s.seconds as u64 * 1_000_000_000 + s.nanos as u64
        };
        match topic.as_str() {
            "/diagnostics" => {
                let d = cablesim::output::proto::StepDiagnostics::decode(&m.data[..]).unwrap();
                assert_eq!(t - started, ns(d.time), "step {}", d.step);
                seen[0] += 1;
            }
            "/events" => {
                let l = cablesim::output::proto::Log::decode(&m.data[..]).unwrap();
                assert_eq!(unix(&l.timestamp), t, "{}", l.message);
                seen[1] += 1;
            }
            "/cable/scene" => {
                let s = cablesim::output::proto::SceneUpdate::decode(&m.data[..]).unwrap();
                assert_eq!(unix(&s.entities[0].timestamp), t);
                seen[2] += 1;
            }
            _ => {}
        }
    }
    assert!(seen[0] == 200 && seen[1] > 1 && seen[2] > 1, "{seen:?}");
    assert_eq!(last["/diagnostics"], started + ns(t_end));
    assert_eq!(md.get("log_time_base_ns"), Some(&md["started_unix_ns"]), "the base is archived");

    // `inspect` shows the simulated times.
    let report = cablesim::output::archive::inspect(&mcap).unwrap();
    let rows = channel_rows(&report);
    let row = |topic: &str| rows.iter().find(|r| r[0] == topic).unwrap_or_else(|| panic!("{report}"));
    assert_eq!(row("/diagnostics")[3..], ["0.000500", "0.100000", "yes"], "{report}");
    assert_eq!(row("/cable/state")[3..], ["0.000000", "0.100000", "yes"], "{report}");
    assert_eq!(row("/events")[4], "0.101000", "{report}");

    // The same archive as the previous version wrote it: log time = simulated ns, no base.
    let old = dir.join("old.mcap");
    let mut w = mcap::WriteOptions::new()
        .create(std::io::BufWriter::new(std::fs::File::create(&old).unwrap()))
        .unwrap();
    let mut md_old = md.clone();
    md_old.remove("log_time_base_ns");
    w.write_metadata(&mcap::records::Metadata { name: "cablesim.run".into(), metadata: md_old }).unwrap();
    let mut ids = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let ch = *ids.entry(m.channel.id).or_insert_with(|| {
            let s = m.channel.schema.as_ref().unwrap();
            let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
            w.add_channel(sid, &m.channel.topic, &m.channel.message_encoding, &m.channel.metadata).unwrap()
        });
        let t = m.log_time - started;
        let h = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: m.sequence,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&h, &m.data).unwrap();
    }
    w.finish().unwrap();
    let old_report = cablesim::output::archive::inspect(&old).unwrap();
    assert!(old_report.contains("channels (log time = simulated time;"), "{old_report}");
    assert_eq!(channel_rows(&old_report), rows, "{old_report}");
}

#[test]
fn the_archive_is_lz4_by_default_and_zstd_on_request_with_the_same_messages() {
    let dir = tempdir("compression");
    // 3000 steps of the paper's run (loops included); no flush by wall time, so both runs
    // archive the same steps with the same flags.
    let run = |name: &str, extra: &[&str]| {
        let out = cablesim()
            .args([
                "run",
                "pressure-impact",
                "--steps",
                "3000",
                "--quiet",
                "--no-rrd",
                "--flush-every",
                "3600",
            ])
            .args(["--name", name])
            .args(extra)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        dir.join(format!("{name}.mcap"))
    };
    let lz4 = run("lz4", &[]);
    let zstd = run("zstd", &["--mcap-compression", "zstd"]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/check_compression.py");
    let out = Command::new(venv_bin().join("python"))
        .arg(script)
        .args([lz4.as_os_str(), "lz4".as_ref(), zstd.as_os_str(), "zstd".as_ref()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(text.matches("ok:").count(), 3, "{text}");
    // cablesim's own reader: the same channel table, and the same final state to the bit.
    let (a, b) = (
        cablesim::output::archive::inspect(&lz4).unwrap(),
        cablesim::output::archive::inspect(&zstd).unwrap(),
    );
    assert_eq!(channel_rows(&a), channel_rows(&b));
    assert!(!channel_rows(&a).is_empty());
    let replay = |f: &Path| cablesim::output::replay::replay(f, &RerunTargets::default()).unwrap();
    let (ra, rb) = (replay(&lz4), replay(&zstd));
    assert_eq!(ra.steps, 3000);
    assert_eq!(ra.final_state, rb.final_state);
    assert_eq!(ra.final_checkpoint, rb.final_checkpoint);
    // What the choice is for: zstd gives the smaller file (measured: 19 % smaller here, 18 %
    // on the main job; a 10 % margin keeps the claim without tracking the codecs' versions).
    let size = |f: &Path| std::fs::metadata(f).unwrap().len() as f64;
    assert!(size(&zstd) < 0.9 * size(&lz4), "zstd {} against lz4 {} bytes", size(&zstd), size(&lz4));
}

#[test]
fn an_interrupted_run_leaves_both_files_finished_and_readable() {
    // Ctrl-C (SIGINT), a scheduler's cancel or `timeout` (SIGTERM), a closed terminal (SIGHUP).
    for signal in ["INT", "TERM", "HUP"] {
        interrupted_by(signal);
    }
}

fn interrupted_by(signal: &str) {
    let dir = tempdir(&format!("sig{signal}"));
    // The full horizon takes several seconds: interrupt it after the files are being written.
    let mut child = cablesim()
        .args(["run", "pressure-impact", "--quiet", "--name", "int", "--out"])
        .arg(&dir)
        .spawn()
        .unwrap();
    let mcap = dir.join("int.mcap");
    let t0 = std::time::Instant::now();
    while std::fs::metadata(&mcap).map(|m| m.len() < 2_000_000).unwrap_or(true) {
        assert!(t0.elapsed().as_secs() < 60, "the run never started writing");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill").args([format!("-{signal}"), child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "exit code of a run interrupted by SIG{signal}");

    // The archive is complete: summary and statistics, and the end-of-run log entry.
    let buf = std::fs::read(&mcap).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("MCAP summary written");
    let n = summary.stats.expect("statistics").message_count;
    assert!(n > 1000, "{n} messages");
    let report = cablesim::output::archive::inspect(&mcap).unwrap();
    assert!(report.contains("outcome: interrupted after"), "{report}");
    // The recording has its footer.
    let out = rerun_cli().args(["rrd", "verify"]).arg(dir.join("int.rrd")).output().unwrap();
    assert!(out.status.success(), "rrd verify: {}", String::from_utf8_lossy(&out.stderr));
    // And the summary says so.
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("int.summary.json")).unwrap()).unwrap();
    assert_eq!(v["status"], "interrupted");
}

#[test]
fn a_diverging_run_stops_with_a_diagnosis_and_leaves_valid_files() {
    let dir = tempdir("diverge");
    // A pinned pseudo-time step 8x the stable one: the RK inner iteration blows up on step 1,
    // and the message quotes the optimal step of that step (the paper grid's 1.263e-7; the
    // follower pressure's antisymmetric part, |p|/dS = 1.5e6, is too small here to move it).
    let out = cablesim()
        .args([
            "run",
            "pressure-impact",
            "--inner",
            "rk4",
            "--dt-star",
            "1e-6",
            "--quiet",
            "--name",
            "dv",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    for needle in
        ["step 1 ", "t = 0.000500", "node 2", "stretch there", "--dt-star 1.000e-6", "optimal dt* 1.263e-7"]
    {
        assert!(err.contains(needle), "{needle:?} missing from: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let report = cablesim::output::archive::inspect(&dir.join("dv.mcap")).unwrap();
    assert!(report.contains("outcome: diverged after 0 steps (t = 0.000000 s): step 1"), "{report}");
    let out = rerun_cli().args(["rrd", "verify"]).arg(dir.join("dv.rrd")).output().unwrap();
    assert!(out.status.success(), "rrd verify: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("dv.summary.json")).unwrap()).unwrap();
    assert_eq!(v["status"], "diverged");
}

/// A sink whose output breaks at one step (a disk that fills, a viewer that goes away).
struct FailAt(u64);

impl Sink for FailAt {
    fn step(&mut self, r: &cablesim::run::StepRecord) -> Result<(), cablesim::run::SinkError> {
        if r.step() == self.0 {
            return Err(cablesim::run::SinkError::Io {
                sink: "test",
                source: std::io::Error::other("disk gone"),
            });
        }
        Ok(())
    }
}

#[test]
fn a_sink_failing_mid_run_stops_it_as_output_failed_in_the_summary_and_the_archive() {
    let dir = tempdir("sink-fails");
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), 300);
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let mcap = dir.join("fail.mcap");
    let mut summary = cablesim::output::SummarySink::default();
    let mut mc = McapSink::new(&mcap);
    let mut fail = FailAt(120);
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut summary, &mut mc, &mut fail];
        runner::run(&cfg, "fail", scenario, &RunOptions::default(), &mut sinks, &AtomicBool::new(false))
    };
    // The run stopped at the failing step, and says so everywhere: not "completed".
    assert_eq!(finished.outcome.status, Status::OutputFailed);
    assert_eq!(finished.outcome.steps, 120);
    let s = summary.summary.unwrap();
    assert_eq!(s.status, Status::OutputFailed);
    assert_eq!(s.error.as_deref(), Some("step 120: output failed: test: disk gone"));
    let report = cablesim::output::archive::inspect(&mcap).unwrap();
    assert!(
        report.contains("outcome: output-failed after 120 steps (t = 0.060000 s): step 120: output failed: test: disk gone"),
        "{report}"
    );
    // The archive's typed outcome, as every reader (replay, resume, studies) takes it.
    let read = cablesim::output::archive::stream(&mcap, |_, _| {}, |_, _, _| Ok(())).unwrap();
    let o = read.outcome.unwrap();
    assert_eq!((read.format, o.status, o.typed), (2, Status::OutputFailed, true));
}

/// The output thread ([`cablesim::run::Threaded`], how the command line writes the files)
/// hands its sink the records an unwrapped sink gets, in order: every step's figures, the
/// loop events, the logged states and the outcome, through a run long enough to form loops
/// and to fill many batches: 5,000 steps are ten batches, so the batches the thread hands
/// back are refilled, their state copies with them (a shape every 50 steps falls on other
/// slots of each).
#[test]
fn a_sink_on_the_output_thread_receives_the_records_an_unwrapped_one_does() {
    use cablesim::run::{Recorder, Threaded};
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), 5_000);
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let mut direct = Recorder::new().logged_states().step_stats();
    let mut threaded = Threaded::new(Recorder::new().logged_states().step_stats());
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut direct, &mut threaded];
        runner::run(&cfg, "threaded", scenario, &RunOptions::default(), &mut sinks, &AtomicBool::new(false))
    };
    assert_eq!(finished.outcome.status, Status::Completed);
    let t = threaded.inner().expect("the sink is back after the finish");
    assert_eq!(t.stats.len(), 5_001);
    assert_eq!(t.stats, direct.stats);
    assert!(!direct.loop_events.is_empty(), "the run forms loops");
    assert_eq!(t.loop_events, direct.loop_events);
    assert_eq!(t.states.len(), 5_000 / 50 + 1);
    assert_eq!(t.states, direct.states);
    assert_eq!(t.lambda_min.to_bits(), direct.lambda_min.to_bits());
    let (a, b) = (t.outcome.as_ref().unwrap(), direct.outcome.as_ref().unwrap());
    assert_eq!((a.status, a.steps, a.loops.clone()), (b.status, b.steps, b.loops.clone()));
}

/// Slows the solver's loop: a sink on its thread that sleeps at every step.
struct Slow(std::time::Duration);

impl Sink for Slow {
    fn step(&mut self, _: &cablesim::run::StepRecord) -> Result<(), cablesim::run::SinkError> {
        std::thread::sleep(self.0);
        Ok(())
    }
}

/// When each step reached the sink.
#[derive(Default)]
struct Arrivals(Vec<(u64, std::time::Instant)>);

impl Sink for Arrivals {
    fn step(&mut self, r: &cablesim::run::StepRecord) -> Result<(), cablesim::run::SinkError> {
        self.0.push((r.step(), std::time::Instant::now()));
        Ok(())
    }
}

/// A slow run's records reach the output thread within the hand-over time, not only once a
/// batch is full: a live viewer of an RK run or a fine grid follows it.  300 steps of at
/// least 1 ms each, fewer than a batch: without the time bound all of them would arrive
/// together at the finish.
#[test]
fn a_slow_runs_records_reach_the_output_thread_without_waiting_for_a_full_batch() {
    use cablesim::run::threaded::{Threaded, BATCH, HAND_OVER_AFTER};
    let steps = 300;
    assert!(steps < BATCH as u64 && HAND_OVER_AFTER.as_millis() <= 50, "the case tests the time bound");
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), steps);
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let mut slow = Slow(std::time::Duration::from_millis(1));
    let mut arrivals = Threaded::new(Arrivals::default());
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut slow, &mut arrivals];
        runner::run(&cfg, "slow", scenario, &RunOptions::default(), &mut sinks, &AtomicBool::new(false))
    };
    assert_eq!(finished.outcome.status, Status::Completed);
    let a = &arrivals.inner().unwrap().0;
    assert_eq!(a.len(), steps as usize);
    let at = |k: u64| a.iter().find(|(s, _)| *s == k).unwrap().1;
    // Step 100 is made at >= 100 ms, handed over by step ~116 (50 ms after the batch
    // before, checked every 16 records); step 300 at >= 300 ms: at least 150 ms apart.
    let ahead = at(steps) - at(100);
    assert!(
        ahead >= std::time::Duration::from_millis(150),
        "step 100 arrived only {ahead:?} before the last"
    );
}

/// A sink failing on the output thread stops the run as a failed output, naming the
/// failure, within the queue's bound of steps after the failing one.
#[test]
fn a_sink_failing_on_the_output_thread_stops_the_run_within_the_queue_bound() {
    use cablesim::run::threaded::{Threaded, BATCH, QUEUE};
    // More steps than the bound, so that the bound is tested (a run that ended first would
    // pass it trivially).
    let cfg =
        crate::common::with_steps(Scene::paper("pressure-impact"), 120 + 2 * ((QUEUE + 2) * BATCH) as u64);
    let scenario = cablesim::scenes::build(&cfg).unwrap();
    let mut summary = cablesim::output::SummarySink::default();
    let mut fail = Threaded::new(FailAt(120));
    let finished = {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut summary, &mut fail];
        runner::run(&cfg, "fail", scenario, &RunOptions::default(), &mut sinks, &AtomicBool::new(false))
    };
    assert_eq!(finished.outcome.status, Status::OutputFailed);
    // The solver runs ahead of the thread by at most the queued batches, the batch the
    // thread works on and the one being filled.
    let bound = 120 + ((QUEUE + 2) * BATCH) as u64;
    assert!((120..=bound).contains(&finished.outcome.steps), "stopped at {}", finished.outcome.steps);
    let s = summary.summary.unwrap();
    assert_eq!(s.status, Status::OutputFailed);
    let e = s.error.unwrap();
    assert!(e.ends_with("output failed: test: disk gone"), "{e}");
}

/// An archive written before the Newton matrix was lagged has no `newton_jacobian_age` in its
/// run metadata, and its Newton runs used the exact Jacobian: read back (by `resume`, and by
/// a study taking a half-done run over), its scene says so, although a scene file without
/// `jacobian_age` now means the lagged default.  A new archive keeps its lag.
#[test]
fn an_archive_from_before_the_lagged_newton_matrix_resumes_with_the_exact_jacobian() {
    use cablesim::core::inner::InnerSolver;
    use cablesim::output::archive::config_of;
    use cablesim::output::topics::key;
    let cfg = Scene::paper("pressure-impact");
    assert_eq!(cfg.numerics.inner.solver, InnerSolver::NEWTON);
    let mut md = std::collections::BTreeMap::new();
    md.insert(key::CONFIG.to_string(), serde_json::to_string(&cfg).unwrap());
    assert_eq!(config_of(&md).unwrap().numerics.inner.solver, InnerSolver::EXACT_NEWTON, "old archive");
    md.insert(key::JACOBIAN_AGE.to_string(), "20".into());
    assert_eq!(config_of(&md).unwrap().numerics.inner.solver, InnerSolver::NEWTON, "new archive");
    // And a run writes the key.
    let dir = tempdir("jacobian-age-key");
    let out = Command::new(env!("CARGO_BIN_EXE_cablesim"))
        .args(["run", "pressure-impact", "--steps", "20", "--no-rrd", "--quiet", "--name", "jac", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = cablesim::output::archive::run_metadata(&dir.join("jac.mcap")).unwrap();
    assert_eq!(md.get(key::JACOBIAN_AGE).map(String::as_str), Some("20"));
}

/// The replay panic of issue 31 at its root: a sink handed a step (or its end) before its
/// start returns an error and writes nothing; no `expect` on the order remains.  (The record
/// stream's reader checks the order once for every consumer; the archive of a damaged order,
/// `tests/data/fuzz/archive-replay-steps-before-start.case`, is refused there.)
#[test]
fn a_record_before_the_start_is_an_error_of_the_sink_not_a_panic() {
    let dir = tempdir("before-start");
    let rec = runner::OwnedRecord::default();
    let outcome = runner::Outcome {
        status: Status::Completed,
        steps: 0,
        time: 0.0,
        wall_seconds: 0.0,
        error: None,
        energy: Default::default(),
        loops: Vec::new(),
    };
    let mut mcap = McapSink::new(&dir.join("x.mcap"));
    let mut rr = RerunSink::new(RerunTargets { file: Some(dir.join("x.rrd")), ..Default::default() });
    for (what, s) in [("mcap", &mut mcap as &mut dyn Sink), ("rerun", &mut rr)] {
        let e = s.step(&rec.view()).expect_err(what).chain();
        assert!(e.contains("before"), "{what}: {e}");
        // A sink never started has nothing to finish.
        assert!(s.finish(&outcome, &rec.view()).is_ok(), "{what}");
    }
    assert!(!dir.join("x.mcap").exists() && !dir.join("x.rrd").exists(), "nothing written");
}
