//! Resume: a run continued from a checkpoint ends bit for bit where the uninterrupted run
//! ends: in the library (every scheme x inner solver, through the archive's encoding), and
//! through the CLI after SIGKILLs at random moments (the archive's messages, the recording and
//! the summary equal the uninterrupted run's).

use std::path::Path;
use std::process::Command;

use prost::Message as _;

use cablesim::core::stepper::Stepper;
use cablesim::output::archive::{self, Record};
use cablesim::output::proto;
use cablesim::scenes::load;
use cablesim::scenes::Scene;

use crate::archive::venv_bin;
use crate::cli::tempdir;
use crate::hostile::Rng;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

/// A built-in scene with `--set` overrides.
fn scene(name: &str, sets: &[&str]) -> Scene {
    let b = cablesim::scenes::builtin(name).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load::parse(b.text, b.path, None, &sets).unwrap_or_else(|e| panic!("{e}"))
}

/// The combinations of time scheme and inner solver (the explicit leapfrog has none; its
/// inner key is ignored).
const COMBOS: [(&str, &str); 5] = [
    ("paper", "newton"),
    ("paper", "rk4"),
    ("generalized-alpha", "newton"),
    ("generalized-alpha", "rk4"),
    ("leapfrog", "newton"),
];

/// Every bit of a stepper's state that the next steps and the outputs depend on.
pub(crate) fn fingerprint(s: &Stepper) -> (Vec<u64>, String) {
    let mut bits = Vec::new();
    for level in s.history() {
        bits.extend(level.iter().flat_map(|q| [q.x.to_bits(), q.y.to_bits()]));
    }
    bits.extend(s.velocities().iter().flat_map(|q| [q.x.to_bits(), q.y.to_bits()]));
    bits.extend(s.stretch().iter().map(|l| l.to_bits()));
    // The rest (energy budget, loop records, counters, the last step's figures) through its
    // Debug form, which prints every f64 exactly (shortest round-trip representation).
    (bits, format!("{:?}", s.restart()))
}

/// Takes the checkpoint of a stepper the way the archive stores it: the restart state
/// through its protobuf encoding, the levels as the archive's flat arrays.
pub(crate) fn through_the_archive(
    s: &Stepper,
    problem: cablesim::core::stepper::Problem,
    cfg: &Scene,
) -> Stepper {
    let bytes = proto::RestartState::from(&s.restart()).encode_to_vec();
    let r = proto::RestartState::decode(&bytes[..]).unwrap().to_restart(s.step_count(), s.dt()).unwrap();
    Stepper::restore(
        problem,
        cfg.numerics.inner,
        s.history().clone(),
        s.velocities().to_vec(),
        s.stretch().to_vec(),
        r,
    )
    .unwrap()
}

#[test]
fn a_stepper_restored_from_a_checkpoint_continues_bit_for_bit_for_every_scheme_and_solver() {
    // The pressure impact through its first interactions (loops form from step ~2,900), a
    // free end, and the manufactured solution (exact levels before t = 0, a body force).
    let mut cases = Vec::new();
    for (scheme, inner) in COMBOS {
        let s = [format!("numerics.scheme=\"{scheme}\""), format!("numerics.inner=\"{inner}\"")];
        let steps = if inner == "rk4" { 3300 } else { 3600 };
        let mut sets: Vec<&str> = s.iter().map(String::as_str).collect();
        let st = format!("numerics.steps={steps}");
        sets.push(&st);
        cases.push((
            format!("pressure-impact {scheme} {inner}"),
            scene("pressure-impact", &sets),
            steps / 2 + 7,
        ));
        if inner == "newton" {
            cases.push((
                format!("free-end {scheme}"),
                scene("free-end", &s.each_ref().map(String::as_str)),
                150,
            ));
            // The leapfrog on the MMS's 200 cells needs a step within its viscous limit
            // (6.25e-4).
            let mut mms_sets: Vec<&str> = s.iter().map(String::as_str).collect();
            if scheme == "leapfrog" {
                mms_sets.push("numerics.dt=5e-4");
            }
            cases.push((format!("mms {scheme}"), scene("mms", &mms_sets), 5));
        }
    }
    // Restarts that carry a lagged Newton matrix made before their step (so the restore has
    // to make it again for the continuation to be bit for bit).
    let mut aged = 0;
    for (name, cfg, at) in cases {
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let steps = sc.steps;
        assert!(at < steps, "{name}: {at} < {steps}");
        let mut straight = Stepper::new(sc.problem.clone(), cfg.numerics.inner, cfg.outputs.loops).unwrap();
        let mut first = Stepper::new(sc.problem.clone(), cfg.numerics.inner, cfg.outputs.loops).unwrap();
        for _ in 0..at {
            straight.step().unwrap_or_else(|e| panic!("{name}: {e}"));
            first.step().unwrap();
        }
        if let Some(j) = first.restart().jacobian {
            assert!(j.level <= at, "{name}: a matrix of level {} at step {at}", j.level);
            aged += usize::from(j.level < at);
        }
        let mut resumed = through_the_archive(&first, sc.problem.clone(), &cfg);
        drop(first);
        let (fa, fb) = (fingerprint(&resumed), fingerprint(&straight));
        assert!(fa.0 == fb.0, "{name}: restored levels, velocities or stretches at step {at}");
        if fa.1 != fb.1 {
            let i = fa.1.bytes().zip(fb.1.bytes()).position(|(x, y)| x != y).unwrap_or(0);
            panic!(
                "{name}: restored state at step {at}: {} vs {}",
                &fa.1[i.saturating_sub(80)..(i + 80).min(fa.1.len())],
                &fb.1[i.saturating_sub(80)..(i + 80).min(fb.1.len())]
            );
        }
        for _ in at..steps {
            let a = straight.step().unwrap_or_else(|e| panic!("{name}: {e}"));
            let b = resumed.step().unwrap();
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name}: step {}", a.step);
        }
        assert_eq!(fingerprint(&resumed), fingerprint(&straight), "{name}: final state");
        if name.starts_with("pressure-impact") {
            let loops = straight.loop_tracker().map_or(0, |t| t.records().len());
            assert!(loops > 0, "{name}: the case crosses loop formation ({loops} loops)");
        }
    }
    assert!(aged >= 2, "only {aged} restarts carried an older Newton matrix");
}

#[test]
fn a_restart_that_does_not_fit_the_problem_is_refused_not_used() {
    let cfg = scene("pressure-impact", &["numerics.steps=50"]);
    let sc = cablesim::scenes::build(&cfg).unwrap();
    let mut s = Stepper::new(sc.problem.clone(), cfg.numerics.inner, true).unwrap();
    for _ in 0..20 {
        s.step().unwrap();
    }
    let restore = |levels: [Vec<_>; 4], r| {
        Stepper::restore(
            sc.problem.clone(),
            cfg.numerics.inner,
            levels,
            s.velocities().to_vec(),
            s.stretch().to_vec(),
            r,
        )
    };
    // Wrong node count.
    let mut short = s.history().clone();
    short[2].pop();
    assert!(restore(short, s.restart()).unwrap_err().0.contains("levels of"));
    // Accelerations for the paper's scheme.
    let mut r = s.restart();
    r.acceleration = Some((s.velocities().to_vec(), s.velocities().to_vec()));
    assert!(restore(s.history().clone(), r).unwrap_err().0.contains("paper"));
    // A live loop on cells the cable does not have, and a loop id without a record.
    let mut r = s.restart();
    let crossing = cablesim::core::loops::Crossing {
        seg_a: 10,
        seg_b: 5000,
        s_start: 0.01,
        s_end: 0.02,
        position: [0.0, 0.0],
    };
    r.loops.as_mut().unwrap().live.push((0, crossing));
    assert!(restore(s.history().clone(), r).unwrap_err().0.contains("live loop"));
    // The last step's figures of another step.
    let mut r = s.restart();
    r.step += 1;
    assert!(restore(s.history().clone(), r).is_err());
    // A Newton matrix of a later level, of the wrong node count, or for a solver that keeps
    // none (the exact Jacobian).
    let base = s.restart().jacobian.expect("the lagged matrix is kept after 20 paper steps");
    let mut r = s.restart();
    r.jacobian = Some(cablesim::core::inner::newton::JacobianBase { level: r.step + 1, ..base.clone() });
    assert!(restore(s.history().clone(), r).unwrap_err().0.contains("Newton matrix of level"));
    let mut r = s.restart();
    let mut short = base.clone();
    short.iterate.pop();
    r.jacobian = Some(short);
    assert!(restore(s.history().clone(), r).unwrap_err().0.contains("Newton matrix base"));
    let exact = cablesim::core::inner::InnerOptions {
        solver: cablesim::core::inner::InnerSolver::EXACT_NEWTON,
        ..cfg.numerics.inner
    };
    let refused = Stepper::restore(
        sc.problem.clone(),
        exact,
        s.history().clone(),
        s.velocities().to_vec(),
        s.stretch().to_vec(),
        s.restart(),
    );
    assert!(refused.unwrap_err().0.contains("newton-exact"));
    // And the right one is accepted.
    assert!(restore(s.history().clone(), s.restart()).is_ok());
}

/// Every message of an archive: topic, log time, decoded record (sequence numbers are not
/// compared: the reader does not expose them, and equal messages in equal order are what a
/// reader sees).
pub fn messages(path: &Path) -> Vec<(String, u64, Record)> {
    let mut all = Vec::new();
    archive::stream(
        path,
        |_, _| {},
        |topic, t, rec| {
            all.push((topic.to_string(), t, rec));
            Ok(())
        },
    )
    .unwrap();
    all
}

fn summary(path: &Path) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let o = v.as_object_mut().unwrap();
    // The wall time is the resumed part's.
    for k in ["wall_seconds", "resumed_from_step"] {
        o.remove(k);
    }
    v
}

/// The keys where two summaries differ (an assertion message of readable size).
fn differing(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    let (a, b) = (a.as_object().unwrap(), b.as_object().unwrap());
    a.keys().chain(b.keys()).filter(|k| a.get(*k) != b.get(*k)).cloned().collect()
}

/// A run of the pressure impact, flushed every `flush` seconds of wall time (`None`: the
/// default cadence, 1 s).
fn run(
    dir: &Path,
    name: &str,
    scheme: &str,
    inner: &str,
    steps: u64,
    flush: Option<&str>,
) -> std::process::Child {
    let mut c = cablesim();
    // One recording start time for every run (the resumed one keeps its killed run's):
    // the recordings then compare equal.
    c.env("SOURCE_DATE_EPOCH", "1765670400")
        .args(["run", "pressure-impact", "--scheme", scheme, "--inner", inner, "--steps", &steps.to_string()])
        .args(["--checkpoint-every", "2500", "--quiet", "--name", name, "--out"])
        .arg(dir);
    if let Some(f) = flush {
        c.args(["--flush-every", f]);
    }
    c.spawn().unwrap()
}

/// `cablesim resume FILE` at the default flush cadence.
fn resume(file: &Path) -> (i32, String) {
    let out = cablesim().args(["resume", "--quiet"]).arg(file).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Waits until `path` holds more than `bytes`, or the child exits.
fn wait_for_size(child: &mut std::process::Child, path: &Path, bytes: u64) {
    for _ in 0..2000 {
        if std::fs::metadata(path).is_ok_and(|m| m.len() > bytes) || child.try_wait().unwrap().is_some() {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

#[test]
fn runs_killed_with_sigkill_at_random_moments_and_resumed_equal_the_uninterrupted_runs() {
    let dir = tempdir("resume-kill");
    let mut rng = Rng(0x5eed_cab1_e000_0001);
    let mut report = Vec::new();
    let mut walls = 0;
    for (scheme, inner) in COMBOS {
        // RK4 costs ~8x Newton per step here: fewer steps, the same crossing of the first
        // interaction (loops from step ~2,900).
        let steps = if inner == "rk4" { 3200 } else { 6000 };
        let tag = format!("{}-{inner}", &scheme[..5]);
        // The same name in two folders: the recording's id and name are the run's name.
        let name = format!("run-{tag}");
        let whole = dir.join(format!("whole-{tag}"));
        // The uninterrupted run flushes every 10 ms (as a machine far slower than this one
        // would at the default cadence: a flush every few steps); the killed runs at the
        // default cadence and every 50 ms.  Where the flushes fall must not show in the files.
        let status = run(&whole, &name, scheme, inner, steps, Some("0.01")).wait().unwrap();
        assert!(status.success(), "{tag}: the uninterrupted run");
        let reference = messages(&whole.join(format!("{name}.mcap")));
        let whole_size = std::fs::metadata(whole.join(format!("{name}.mcap"))).unwrap().len();
        let reference_summary = summary(&whole.join(format!("{name}.summary.json")));
        assert!(!reference_summary["loops"].as_array().unwrap().is_empty(), "{tag}: loops formed");
        for (kill, flush) in [None, Some("0.05")].into_iter().enumerate() {
            let at = dir.join(format!("killed-{tag}-{kill}"));
            let file = at.join(format!("{name}.mcap"));
            let mut child = run(&at, &name, scheme, inner, steps, flush);
            // A random moment between a fifth and four fifths of the way (by the archive's
            // size: the same share of the run on a fast machine and a slow one).
            let share = 0.2 + 0.6 * (rng.next() % 1000) as f64 / 1000.0;
            wait_for_size(&mut child, &file, (share * whole_size as f64) as u64);
            std::thread::sleep(std::time::Duration::from_millis(rng.next() % 20));
            let _ = child.kill();
            let finished_anyway = child.wait().unwrap().success();
            let cut = messages_or_cut(&file);
            let (code, err) = resume(&file);
            let what = format!("{tag} kill {kill} (archive held {cut})");
            assert_eq!(code, 0, "{what}: {err}");
            if finished_anyway {
                // The run ended before its kill: a resume has nothing to do.
                report.push(format!("{what}: finished before the kill"));
                continue;
            }
            assert!(messages(&file) == reference, "{what}: the resumed archive's messages differ");
            let got = summary(&at.join(format!("{name}.summary.json")));
            assert!(
                got == reference_summary,
                "{what}: the summaries differ in {:?}",
                differing(&got, &reference_summary)
            );
            assert_same_recording(&whole.join(format!("{name}.rrd")), &at.join(format!("{name}.rrd")), &what);
            let md = archive::run_metadata(&file).unwrap();
            let from = md.get("resumed_from_step").unwrap_or_else(|| panic!("{what}: says it was resumed"));
            let k: u64 = from.split(' ').next().unwrap().parse().unwrap();
            // Not a multiple of the archive's cadence: the wall-time checkpoint.
            walls += usize::from(!k.is_multiple_of(2500));
            assert!(
                !cablesim::output::wall_checkpoint::path_for(&file).exists(),
                "{what}: the finished run removed its wall-time checkpoint"
            );
            report.push(format!("{what}: resumed from step {k}, equal"));
        }
    }
    eprintln!("{}", report.join("\n"));
    // Kills at 50 ms flushes fall after one in nearly every case (10 kills).
    assert!(walls >= 2, "a resume from a wall-time checkpoint among them:\n{}", report.join("\n"));
}

/// How much of an archive a reader gets (for the report): steps read.
/// A run killed after its archive was complete but before its summary was written (the
/// summary is the last file: it takes the archive's message counts): `resume` finishes it
/// again from the last checkpoint, and every file equals the uninterrupted run's.  (The
/// SIGKILL test above met this window once the leapfrog got faster; here it is made
/// deterministic by removing the summary, or, as a kill during the write of a version
/// that wrote it in place left it, by emptying it: CI met that once.)
#[test]
fn a_run_killed_after_its_archive_but_before_its_summary_is_finished_again_from_its_last_checkpoint() {
    let dir = tempdir("resume-no-summary");
    for scheme in ["leapfrog", "paper"] {
        let name = format!("done-{scheme}");
        let (whole, at) = (dir.join(format!("whole-{scheme}")), dir.join(format!("cut-{scheme}")));
        for d in [&whole, &at] {
            assert!(run(d, &name, scheme, "newton", 600, None).wait().unwrap().success(), "{scheme}");
        }
        let json = at.join(format!("{name}.summary.json"));
        if scheme == "leapfrog" {
            std::fs::remove_file(&json).unwrap();
        } else {
            std::fs::write(&json, "").unwrap();
        }
        let file = at.join(format!("{name}.mcap"));
        let (code, err) = resume(&file);
        assert_eq!(code, 0, "{scheme}: {err}");
        assert!(err.contains("is missing or incomplete"), "{scheme}: says why it rewrites: {err}");
        assert!(messages(&file) == messages(&whole.join(format!("{name}.mcap"))), "{scheme}: archive");
        let (got, want) = (summary(&json), summary(&whole.join(format!("{name}.summary.json"))));
        assert!(got == want, "{scheme}: the summaries differ in {:?}", differing(&got, &want));
        assert_same_recording(&whole.join(format!("{name}.rrd")), &at.join(format!("{name}.rrd")), scheme);
        let left: Vec<_> = std::fs::read_dir(&at).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(
            left.len(),
            3,
            "{scheme}: the archive, the recording and the summary, nothing else: {left:?}"
        );
        // With its summary back, the run is complete: a second resume leaves it alone.
        let before = std::fs::read(&file).unwrap();
        assert_eq!(resume(&file).0, 0);
        assert_eq!(std::fs::read(&file).unwrap(), before, "{scheme}: a completed run is left alone");
    }
}

/// `rerun rrd compare --unordered` finds the two recordings equal.
fn assert_same_recording(a: &Path, b: &Path, what: &str) {
    let cmp =
        Command::new(venv_bin().join("rerun")).args(["rrd", "compare", "--unordered"]).arg(a).arg(b).output();
    let cmp = cmp.unwrap();
    assert!(cmp.status.success(), "{what}: the recordings differ: {}", String::from_utf8_lossy(&cmp.stderr));
}

fn messages_or_cut(path: &Path) -> String {
    match cablesim::output::resume::resume_point(path) {
        Ok(p) => format!("{} steps, checkpoint {}", p.last_step, p.step()),
        Err(e) => format!("unreadable: {e}"),
    }
}

#[test]
fn resume_refuses_what_it_cannot_continue_and_writes_nothing() {
    let dir = tempdir("resume-refuse");
    // A completed run: nothing to resume, exit 0, nothing written.
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "40", "--quiet", "--no-rrd", "--name", "done", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    let file = dir.join("done.mcap");
    let before = std::fs::read(&file).unwrap();
    let (code, _) = resume(&file);
    assert_eq!(code, 0);
    assert_eq!(std::fs::read(&file).unwrap(), before, "a completed archive is left alone");
    assert!(!dir.join("done.rrd").exists());
    // A diverged run (one Newton update cannot reach 1e-15: step 1 fails): the same steps
    // would fail again; exit 2 naming why, nothing written.
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "40", "--max-inner", "1", "--tol", "1e-15"])
        .args(["--quiet", "--no-rrd", "--name", "bad", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    let bad = dir.join("bad.mcap");
    let before = std::fs::read(&bad).unwrap();
    let (code, err) = resume(&bad);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("a resume would take the same steps"), "{err}");
    assert_eq!(std::fs::read(&bad).unwrap(), before);
    // Bad arguments: a missing file, a directory, another extension: exit 2.
    for f in [dir.join("missing.mcap"), dir.clone(), dir.join("done.summary.json")] {
        let (code, err) = resume(&f);
        assert_eq!(code, 2, "{}: {err}", f.display());
        assert!(err.starts_with("error: "), "{err}");
    }
}

/// `resume` continues from the wall-time checkpoint beside a cut archive where it is later
/// than the archive's last checkpoint, and sets aside one that is damaged, another run's, or
/// of a step the cut archive does not hold (with a warning), continuing from the archive's.
#[test]
fn resume_takes_the_wall_time_checkpoint_where_it_is_the_runs_and_sets_aside_any_other() {
    use cablesim::output::wall_checkpoint;
    let dir = tempdir("resume-wall");
    let run_to = |d: &Path, every: &str| {
        let out = cablesim()
            .env("SOURCE_DATE_EPOCH", "1765670400")
            .args(["run", "pressure-impact", "--steps", "3000", "--checkpoint-every", every, "--quiet"])
            .args(["--no-rrd", "--name", "w", "--out"])
            .arg(d)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        d.join("w.mcap")
    };
    // The run's archive (checkpoints at 0, 1000, 2000 and the end), and the same run
    // checkpointed every 700 steps: its step-2100 checkpoint is the state a wall-time
    // checkpoint of step 2100 would hold.
    let whole = run_to(&dir.join("whole"), "1000");
    let fine = run_to(&dir.join("fine"), "700");
    let checkpoint_at = |file: &Path, step: u64| {
        messages(file)
            .into_iter()
            .find_map(|(_, _, r)| match r {
                Record::Checkpoint(c) if c.step == step => Some(c),
                _ => None,
            })
            .unwrap()
    };
    let md = archive::run_metadata(&whole).unwrap();
    let id = wall_checkpoint::identity_of(&md);
    // A cut of the archive that holds steps past 2100 but not 2800 (its chunks hold ~700
    // steps each).
    let bytes = std::fs::read(&whole).unwrap();
    let cut_dir = dir.join("cut");
    std::fs::create_dir_all(&cut_dir).unwrap();
    let cut = cut_dir.join("w.mcap");
    let mut found = None;
    for k in 1..60 {
        std::fs::write(&cut, &bytes[..bytes.len() * k / 60]).unwrap();
        let p = cablesim::output::resume::resume_point(&cut);
        if let Some(p) = p.ok().filter(|p| p.last_step > 2100 && p.last_step < 2800) {
            found = Some((k, p.last_step));
            break;
        }
    }
    let (k, held) = found.expect("a cut between steps 2100 and 2800");
    let side = wall_checkpoint::path_for(&cut);
    let reference = messages(&whole);
    let resume_loud = |file: &Path| {
        let out = cablesim().args(["resume"]).arg(file).output().unwrap();
        (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let cases: [(&str, Vec<u8>, &str); 4] = [
        ("the run's", wall_checkpoint::encode(id, &checkpoint_at(&fine, 2100)), "the wall-time checkpoint"),
        ("damaged", b"CSWCKPT1 not really".to_vec(), "set aside: not a cablesim wall-time checkpoint"),
        ("another run's", wall_checkpoint::encode(id ^ 1, &checkpoint_at(&fine, 2100)), "another run"),
        ("past the cut", wall_checkpoint::encode(id, &checkpoint_at(&fine, 2800)), "holds no step 2800"),
    ];
    for (what, side_bytes, says) in cases {
        std::fs::write(&cut, &bytes[..bytes.len() * k / 60]).unwrap();
        std::fs::write(&side, &side_bytes).unwrap();
        let (code, err) = resume_loud(&cut);
        assert_eq!(code, 0, "{what}: {err}");
        assert!(err.contains(says), "{what} (cut holding {held} steps): {err}");
        let from = if what == "the run's" { "2100" } else { "2000" };
        assert!(err.contains(&format!("at step {from} of 3000")), "{what}: {err}");
        assert!(messages(&cut) == reference, "{what}: the resumed archive's messages differ");
        assert!(!side.exists(), "{what}: the finished run removed its wall-time checkpoint");
    }
}
