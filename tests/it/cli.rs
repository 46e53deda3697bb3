//! The command line: bad input is rejected with the parameter and its range (exit 2), and a
//! run writes its summary.

use std::process::Command;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

#[test]
fn bad_input_is_rejected_with_the_parameter_name_and_exit_code_2() {
    let out_dir = tempdir("bad-input");
    let cases: &[(&[&str], &str)] = &[
        // A shorthand flag's value is checked where it lands in the scene: the error names
        // the scene key (a flag the scene has no place for names the flag).
        (&["--dt", "0"], "numerics.dt"),
        (&["--dt=-1"], "numerics.dt"),
        (&["--dt", "nan"], "numerics.dt"),
        (&["--cells", "1"], "cable.cells"),
        (&["--mu=-0.1"], "cable.mu"),
        (&["--law", "hooke", "--beta", "0.5"], "beta"),
        (&["--law", "mooney-rivlin", "--beta", "2"], "cable.beta"),
        (&["--pressure", "inf"], "loads.pressure[0].magnitude"),
        (&["--pressure-half-width", "400"], "loads.pressure[0].half_width_cells"),
        (&["--pressure-half-width", "9223372036854775808"], "loads.pressure[0].half_width_cells"),
        (&["--tol", "0"], "numerics.tol"),
        (&["--max-inner", "0"], "numerics.max_iter"),
        (&["--dt-star", "1e-7"], "dt-star"),
        (&["--inner", "rk4", "--dt-star=-3"], "numerics.dt_star"),
        (&["--t-end=-1"], "t-end"),
        (&["--speed", "1"], "speed"),
        (&["--scheme", "generalized-alpha", "--rho-inf", "2"], "numerics.rho_inf"),
        (&["--rho-inf", "0.5"], "rho-inf"),
        (&["--log-every", "0"], "log-every"),
        (&["--pressure-steps", "200000"], "loads.pressure[0].last_step"),
        (&["--cells", "3"], "cable.cells"),
        (&["--steps", "0"], "numerics.steps"),
        (&["--inner", "rk4", "--rk-alpha", "0.25,0.5,2,1"], "numerics.rk_alpha"),
        (&["--inner", "rk4", "--jacobian-age", "5"], "jacobian-age"),
        (&["--jacobian-age", "100001"], "numerics.jacobian_age"),
    ];
    for (args, name) in cases {
        let out =
            cablesim().args(["run", "pressure-impact", "--out"]).arg(&out_dir).args(*args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} =")), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // The growth-rate measurement's.
    for (args, name) in [
        (&["--cells", "2"][..], "cells"),
        (&["--lambda0", "1"][..], "lambda0"),
        (&["--lambda0", "nan"][..], "lambda0"),
    ] {
        let out = cablesim().args(["growth", "--out"]).arg(&out_dir).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} =")), "{args:?}: {err}");
        assert!(!out_dir.join("growth.json").exists());
    }
    // The Lyapunov measurement's (its run's flags are the run command's, checked above).
    for (args, name) in [
        (&["--eps", "0"][..], "eps"),
        (&["--tangent-eps", "0.5"][..], "tangent-eps"),
        (&["--horizon-of", "1e-13"][..], "horizon-of"),
        (&["--every", "0"][..], "every"),
    ] {
        let out = cablesim()
            .args(["lyapunov", "pressure-impact", "--steps", "20", "--out"])
            .arg(&out_dir)
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} =")), "{args:?}: {err}");
        assert!(!out_dir.join("pressure-impact.lyapunov.json").exists());
    }
    // The peer benchmark's own settings.
    for (args, name) in [
        (&["--tol", "0"][..], "tol"),
        (&["--cells", "25,3"][..], "cells"),
        (&["--t-end", "1.5"][..], "t-end"),
        (&["--speed=-1"][..], "speed"),
    ] {
        let out = cablesim().args(["bench", "peer"]).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} =")), "{args:?}: {err}");
    }
    // clap's own rejections (unknown scene, malformed numbers) also exit with 2.
    for args in [&["run", "no-such-scene"][..], &["run", "mms", "--cells", "x"]] {
        let out = cablesim().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn a_short_run_writes_a_summary_with_the_run_figures() {
    let dir = tempdir("short-run");
    let json = dir.join("s.json");
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "50", "--quiet", "--out"])
        .arg(&dir)
        .arg("--summary")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["steps"], 50);
    assert_eq!(v["status"], "completed");
    for key in [
        "wall_seconds",
        "lambda_min",
        "lambda_max",
        "final_energy",
        "energy_budget_error",
        "inner_iterations_mean",
        "inner_iterations_max",
        "final_residual_max",
    ] {
        assert!(v[key].is_number(), "{key} missing: {v}");
    }
    assert!(v["loops"].is_array());
    assert!(v["lambda_max"].as_f64().unwrap() > 1.5, "the load stretches the patch");
    assert_eq!(stems(&dir).len(), 1, "one run, one set of files: {:?}", stems(&dir));
    // A summary path that is not a regular file is written through, not replaced (the
    // summary file itself is renamed into place whole): here a pipe.
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "20", "--quiet", "--no-rrd", "--no-mcap"])
        .args(["--summary", "/dev/stdout", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 20);
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert!(left.iter().all(|f| !f.to_string_lossy().contains("partial")), "{left:?}");
}

/// The stems of the run summaries in `dir` (each names one run's set of files).
fn stems(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            e.unwrap().file_name().to_string_lossy().strip_suffix(".summary.json").map(str::to_string)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn runs_whose_scenes_differ_never_share_files_and_the_same_scene_replaces_its_own() {
    let dir = tempdir("names");
    let run = |args: &[&str]| {
        let out = cablesim().arg("run").args(args).args(["--quiet", "--out"]).arg(&dir).output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    };
    // Two schemes, then flags the old names ignored (--courant, --tol, --no-loops).
    let variants: [&[&str]; 5] = [
        &["pressure-impact", "--steps", "40"],
        &["pressure-impact", "--steps", "40", "--scheme", "leapfrog"],
        &["pressure-impact", "--steps", "40", "--scheme", "leapfrog", "--courant", "0.5"],
        &["pressure-impact", "--steps", "40", "--tol", "1e-9"],
        &["pressure-impact", "--steps", "40", "--no-loops"],
    ];
    for (k, v) in variants.iter().enumerate() {
        run(v);
        assert_eq!(stems(&dir).len(), k + 1, "{v:?} replaced another run's files: {:?}", stems(&dir));
    }
    // Every run's set is whole: archive, recording and summary under one stem, the stem the
    // scene's name and 8 hex digits.
    for s in stems(&dir) {
        let hash = s.strip_prefix("pressure-impact-").unwrap_or_else(|| panic!("{s}"));
        assert!(hash.len() == 8 && hash.chars().all(|c| c.is_ascii_hexdigit()), "{s}");
        for ext in ["rrd", "mcap"] {
            assert!(dir.join(format!("{s}.{ext}")).is_file(), "{s}.{ext} missing");
        }
    }
    // The same scene again, and the printed scene of the first run as a file: the first
    // run's own files are replaced, nothing is added.
    let before = stems(&dir);
    run(variants[0]);
    let printed =
        cablesim().args(["run", "pressure-impact", "--steps", "40", "--print-scene"]).output().unwrap();
    let file = dir.join("printed.toml");
    std::fs::write(&file, &printed.stdout).unwrap();
    run(&[file.to_str().unwrap()]);
    assert_eq!(stems(&dir), before, "rerunning a scene made new files");
    // A name given twice is one set: the second run writes no archive and no recording, so
    // the first run's are removed rather than left beside the second run's summary.
    run(&["pressure-impact", "--steps", "30", "--name", "mine"]);
    run(&["pressure-impact", "--steps", "20", "--name", "mine", "--no-rrd", "--no-mcap"]);
    assert!(!dir.join("mine.rrd").exists() && !dir.join("mine.mcap").exists());
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("mine.summary.json")).unwrap()).unwrap();
    assert_eq!(v["steps"], 20);
}

#[test]
fn scenes_lists_every_scene_with_its_defaults() {
    let out = cablesim().arg("scenes").output().unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    for name in [
        "pressure-impact",
        "transverse-impact",
        "mms",
        "hanging-cable",
        "whip",
        "examples/scenes/pressure-impact.toml",
        "500 cells",
        "mu 0.00025",
    ] {
        assert!(s.contains(name), "{name} missing:\n{s}");
    }
}

/// A fresh folder under the target directory's tmp (cleaned by `cargo clean`).
pub fn tempdir(tag: &str) -> std::path::PathBuf {
    static SWEEP: std::sync::Once = std::sync::Once::new();
    SWEEP.call_once(remove_stale_tempdirs);
    let d =
        std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Removes the folders earlier test processes left in `CARGO_TARGET_TMPDIR` (named
/// `cli-<tag>-<pid>`; the build cache lives outside the clone, so without this every run
/// of the suite would leave its ~1 GB of test files there for good).  Only folders of
/// processes that are no longer running are removed: a suite running beside this one on
/// the same cache keeps its own.
fn remove_stale_tempdirs() {
    // Liveness is read from /proc: without it (not Linux), nothing is removed.
    if !std::path::Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(env!("CARGO_TARGET_TMPDIR")) else { return };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix("cli-").and_then(|r| r.rsplit('-').next()?.parse::<u32>().ok())
        else {
            continue;
        };
        let alive = std::path::Path::new(&format!("/proc/{pid}")).exists();
        if pid != std::process::id() && !alive {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// A disk that fills up (the archive's path is a link to `/dev/full`) is an output error:
/// exit 1 naming the archive and the cause, no panic (mcap 0.25's writer panics if dropped
/// after a failed write; the sink must not drop it), and the summary is still written
/// without message counts for the unfinished archive.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_reported_as_an_output_error_without_a_panic() {
    let dir = tempdir("full-disk");
    std::os::unix::fs::symlink("/dev/full", dir.join("full.mcap")).unwrap();
    let out = cablesim()
        .args(["run", "pressure-impact", "--steps", "300", "--quiet", "--no-rrd", "--name", "full", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("output failed: mcap") && err.contains("No space left"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // The summary is written, and claims no archived messages for the unfinished archive.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("full.summary.json")).unwrap()).unwrap();
    assert_eq!(v["archive_messages"], serde_json::json!({}), "{v}");
    // And the run is not "completed": its archive is incomplete.
    assert_eq!(v["status"], "output-failed", "{v}");
}

/// Every subcommand with numeric flags refuses a bad value the same way: exit 2, the
/// parameter's name, the value and the valid range, nothing written.
#[test]
fn every_subcommand_names_the_parameter_and_its_range_for_a_bad_flag() {
    let out_dir = tempdir("bad-flags-all");
    let o = out_dir.to_str().unwrap();
    let cases: &[(&[&str], &str, &str)] = &[
        (&["run", "transverse-impact", "--speed", "9"], "ends.left.velocity", "expected 0 < speed <"),
        (&["run", "mms", "--pressure", "1e3"], "manufactured.p0", "[-100, 100]"),
        (&["run", "mms", "--speed", "0.5"], "speed", "no end moving at [0, -V]"),
        (&["run", "pressure-impact", "--set", "cable.mu=-1"], "cable.mu", "[0, 10]"),
        (&["run", "pressure-impact", "--name", "a/b"], "name", "without path separators"),
        (&["validate", "--cells", "4"], "cells", "[8, 1000000]"),
        (&["validate", "--courant", "0"], "courant", "0 < courant <= 16"),
        (&["validate", "--mu=-1"], "mu", "0 <= mu <= 10"),
        (&["validate", "--scheme", "generalized-alpha", "--rho-inf", "3"], "rho-inf", "[0, 1]"),
        (&["validate", "--speeds", "3"], "speeds", "admissib"),
        (&["sweep", "--mu", "0.1,nan"], "mu", "[0, 10]"),
        (&["sweep", "--steps", "0"], "steps", "[1, 1000000000]"),
        (&["sweep", "--steps", "5"], "loads.pressure[0].last_step", "the run's 5 steps"),
        (&["stability", "--dt", "2"], "dt", "0 < dt <= 1"),
        (&["stability", "--cells", "2"], "cells", "4..=1000000"),
        (&["stability", "--mu", "11"], "mu", "0 <= mu <= 10"),
        (&["stability", "--dt-star", "0"], "dt-star", "dt-star > 0"),
        (&["bench", "throughput", "--steps", "5"], "steps", "[10, 10000000]"),
        (&["bench", "throughput", "--repeats", "0"], "repeats", "[1, 100]"),
        (&["bench", "kernels", "--steps-before", "2000000"], "steps-before", "[0, 1000000]"),
        (&["bench", "peer", "--repeats", "0"], "repeats", "[1, 100]"),
        (&["bench", "peer", "--tol", "1"], "tol", "0.001]"),
    ];
    for (args, name, range) in cases {
        let out = cablesim().args(*args).args(["--out", o]).output();
        // `bench kernels` and `bench peer` have no --out: run them without it.
        let out = match out {
            Ok(x) if String::from_utf8_lossy(&x.stderr).contains("unexpected argument '--out'") => {
                cablesim().args(*args).output().unwrap()
            }
            x => x.unwrap(),
        };
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(&format!("invalid {name} =")), "{args:?}: {err}");
        assert!(err.contains(range), "{args:?}: range {range:?} missing from: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // Nothing was written for any refused command.
    let left: Vec<_> = std::fs::read_dir(&out_dir).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A reader that stops early (`cablesim scenes --schema | head -1`) ends the process like any
/// Unix filter's, without a panic message.
#[cfg(unix)]
#[test]
fn a_closed_output_pipe_ends_the_process_without_a_panic() {
    use std::process::Stdio;
    let mut child = cablesim()
        .args(["scenes", "--schema"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Closed before the process (2 ms to start) writes its first line: the write fails with
    // EPIPE, which used to panic in println!.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

/// A rerun into the same folder writes new files instead of truncating the old ones in
/// place: a reader holding the earlier archive open still reads all of it, the new files
/// are what a run into an empty folder writes, and nothing else is left in the folder (not
/// even what a killed run left between replacing a file and deleting it).
#[test]
fn a_rerun_into_the_same_folder_replaces_its_files_and_leaves_nothing_behind() {
    use std::io::Read;
    use std::os::unix::fs::MetadataExt;
    let (dir, fresh) = (tempdir("rerun-same-folder"), tempdir("rerun-fresh-folder"));
    let run = |out: &std::path::Path, steps: &str| {
        let o = cablesim()
            // One start time and no wall-time flushes: two runs write equal archives.
            .env("SOURCE_DATE_EPOCH", "1765670400")
            .args(["run", "pressure-impact", "--steps", steps, "--quiet", "--flush-every", "3600"])
            .args(["--name", "r", "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let inode = |f: &str| std::fs::metadata(dir.join(f)).unwrap().ino();
    run(&dir, "300");
    let old = std::fs::read(dir.join("r.mcap")).unwrap();
    let mut held = std::fs::File::open(dir.join("r.mcap")).unwrap();
    // (Held open too, so that its inode is not freed and given to the new file.)
    let _held_rrd = std::fs::File::open(dir.join("r.rrd")).unwrap();
    let old_inodes = [inode("r.mcap"), inode("r.rrd")];
    std::fs::write(dir.join(".r.mcap.replaced-4000000"), "left by a killed run").unwrap();
    run(&dir, "200");
    run(&fresh, "200");
    let mut still = Vec::new();
    held.read_to_end(&mut still).unwrap();
    assert!(
        still == old,
        "the reader of the earlier archive read {} of its {} bytes",
        still.len(),
        old.len()
    );
    assert!(
        old_inodes[0] != inode("r.mcap") && old_inodes[1] != inode("r.rrd"),
        "new files, not truncated ones"
    );
    // (Messages, not bytes: the run's metadata holds its wall time.)
    let new = crate::resume::messages(&dir.join("r.mcap"));
    assert!(new.len() > 200 && new == crate::resume::messages(&fresh.join("r.mcap")), "the rerun's archive");
    let cmp = Command::new(crate::archive::venv_bin().join("rerun"))
        .args(["rrd", "compare", "--unordered"])
        .arg(dir.join("r.rrd"))
        .arg(fresh.join("r.rrd"))
        .output()
        .unwrap();
    assert!(cmp.status.success(), "the rerun's recording: {}", String::from_utf8_lossy(&cmp.stderr));
    let mut left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["r.mcap", "r.rrd", "r.summary.json"]);
}

/// A run whose disk fills up: the output fails, and so does the summary; the message names
/// the archive and recording on disk, the step the archive is readable to and the checkpoint
/// `resume` continues from.  While the disk is still full, `resume`, `recover` and `replay`
/// fail and leave the run's files as they were; once there is room, the resume completes the
/// run and its archive holds every message of an uninterrupted run's, its summary the same
/// figures.  The disk is a 40 MB tmpfs (the main job writes about 75 MB); mounting needs
/// root, which CI has.
#[test]
fn a_full_disk_names_what_is_on_disk_and_resume_continues_once_there_is_room() {
    let dir = tempdir("disk-full");
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mount = |opts: &str| {
        Command::new("mount").args(["-t", "tmpfs", "-o", opts, "tmpfs"]).arg(&mnt).status().unwrap().success()
    };
    let run = |out: &std::path::Path| {
        cablesim()
            .env("SOURCE_DATE_EPOCH", "1765670400")
            .args(["run", "pressure-impact", "--name", "full", "--out"])
            .arg(out)
            .output()
            .unwrap()
    };
    let whole = dir.join("whole");
    assert!(run(&whole).status.success(), "the uninterrupted run");
    assert!(mount("size=40m"), "mounting a tmpfs (the test needs root)");
    let out = run(&mnt);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    // The disk still full: each command fails and changes nothing of what is there.
    let (archive, rrd) = (mnt.join("full.mcap"), mnt.join("full.rrd"));
    let before = |p: &std::path::Path| std::fs::read(p).unwrap_or_default();
    let (a0, r0) = (before(&archive), before(&rrd));
    let mut refused = Vec::new();
    for args in [
        vec!["resume".to_string(), archive.display().to_string(), "--quiet".into()],
        vec!["recover".into(), archive.display().to_string()],
        vec!["replay".into(), archive.display().to_string()],
    ] {
        let o = cablesim().args(&args).output().unwrap();
        let same = before(&archive) == a0 && before(&rrd) == r0;
        refused.push((
            args[0].clone(),
            o.status.code(),
            same,
            String::from_utf8_lossy(&o.stderr).into_owned(),
        ));
    }
    let left: Vec<String> = std::fs::read_dir(&mnt)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let remount =
        Command::new("mount").args(["-o", "remount,size=200m"]).arg(&mnt).status().unwrap().success();
    let resumed = cablesim().arg("resume").arg(&archive).arg("--quiet").output().unwrap();
    let summary = std::fs::read_to_string(mnt.join("full.summary.json"));
    let equal = crate::resume::messages(&archive) == crate::resume::messages(&whole.join("full.mcap"));
    let _ = Command::new("umount").arg(&mnt).status();
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device") && !err.contains("panicked"), "{err}");
    assert!(err.contains("full.mcap is readable up to step") && err.contains("cablesim resume"), "{err}");
    assert!(
        err.contains("continues the run from its checkpoint of step") && err.contains("full.rrd"),
        "{err}"
    );
    for (cmd, code, same, e) in &refused {
        assert!(*code != Some(0) && !e.contains("panicked"), "{cmd} on a full disk: {code:?} {e}");
        assert!(*same, "{cmd} on a full disk changed the run's files: {e}");
    }
    assert!(!left.iter().any(|f| f.contains(".resuming") || f.contains(".tmp")), "left behind: {left:?}");
    assert!(remount);
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let v: serde_json::Value = serde_json::from_str(&summary.unwrap()).unwrap();
    assert_eq!((v["status"].as_str(), v["steps"].as_u64()), (Some("completed"), Some(100_000)), "{v}");
    let w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("full.summary.json")).unwrap()).unwrap();
    for k in ["final_energy", "loops", "pressure_work", "energy_budget_error_max", "archive_messages"] {
        assert_eq!(v[k], w[k], "{k}: resumed after the full disk against the uninterrupted run");
    }
    assert!(equal, "the resumed archive's messages differ from the uninterrupted run's");
}

/// Two `cablesim run` processes of one name in one folder: the second is refused (exit 2,
/// naming the lock), writes nothing, and the first completes with its files whole; a run
/// of another name in the same folder is not held up.
#[test]
fn a_second_run_of_the_same_name_is_refused_while_the_first_writes() {
    let dir = tempdir("same-name");
    let slow = [
        "run",
        "pressure-impact",
        "--cells",
        "4000",
        "--steps",
        "20000",
        "--quiet",
        "--name",
        "twin",
        "--out",
    ];
    let mut first = cablesim().args(slow).arg(&dir).spawn().unwrap();
    // The first holds the lock once its archive exists (the lock is taken before it).
    let t0 = std::time::Instant::now();
    while !dir.join("twin.mcap").exists() {
        assert!(t0.elapsed().as_secs() < 60, "the first run wrote no archive");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let second = cablesim()
        .args(["run", "pressure-impact", "--steps", "100", "--quiet", "--name", "twin", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let other = cablesim()
        .args(["run", "pressure-impact", "--steps", "100", "--quiet", "--name", "other", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let status = first.wait().unwrap();
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{err}");
    assert!(
        err.contains("another cablesim process is writing the run \"twin\"") && err.contains(".twin.lock"),
        "{err}"
    );
    assert!(other.status.success(), "{}", String::from_utf8_lossy(&other.stderr));
    assert!(status.success());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("twin.summary.json")).unwrap()).unwrap();
    assert_eq!((v["status"].as_str(), v["steps"].as_u64()), (Some("completed"), Some(20000)), "{v}");
}

/// A step the leapfrog's guard refuses is reported as refused, not as a divergence, and a
/// run whose energies are all round-off (no step taken) prints them as zero; exit 1 with the
/// limit and the step that would satisfy it.
#[test]
fn a_refused_first_step_says_refused_and_prints_no_round_off() {
    let dir = tempdir("refused");
    let out = cablesim()
        .args([
            "run",
            "pressure-impact",
            "--scheme",
            "leapfrog",
            "--courant",
            "2",
            "--no-rrd",
            "--no-mcap",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stdout.contains("Refused step 1 (above the leapfrog's stability limit) after 0 steps"),
        "{stdout}"
    );
    assert!(stdout.contains("E_T 0.000000e0 -> 0.000000e0"), "{stdout}");
    assert!(
        stderr.contains("exceeds the leapfrog's stability limit") && stderr.contains("--courant below 1"),
        "{stderr}"
    );
}

/// The binary keeps the address randomisation of its own image: it parses files from
/// anywhere through C libraries (zstd, lz4), so it is linked position-independent (ELF type
/// ET_DYN, 3; a `-no-pie` link is ET_EXEC, 2), its relocations packed (`build.rs`).
#[cfg(target_os = "linux")]
#[test]
fn the_binary_is_position_independent() {
    let elf = std::fs::read(env!("CARGO_BIN_EXE_cablesim")).unwrap();
    assert_eq!(&elf[..4], b"\x7fELF");
    assert_eq!(u16::from_le_bytes([elf[16], elf[17]]), 3, "not a PIE (ET_DYN)");
}

/// The listening TCP sockets on `port` (IPv4 and IPv6): each one's local address and the
/// inode of its socket, read from /proc/net (what `ss -ltn` prints).
fn listening_on(port: u16) -> Vec<(String, String)> {
    let mut found = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let text = std::fs::read_to_string(table).unwrap_or_default();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split_whitespace().collect();
            // local_address is ADDR:PORT in hex; state 0A is LISTEN; the inode is field 9.
            let Some((addr, p)) = f.get(1).and_then(|a| a.split_once(':')) else { continue };
            if f.get(3) == Some(&"0A") && u16::from_str_radix(p, 16) == Ok(port) {
                let shown = match addr.len() {
                    8 => {
                        let b = u32::from_str_radix(addr, 16).unwrap().to_le_bytes();
                        std::net::Ipv4Addr::from(b).to_string()
                    }
                    _ => format!("ipv6 {addr}"),
                };
                found.push((shown, f[9].to_string()));
            }
        }
    }
    found
}

/// Kills the processes that hold the socket of `inode`.
fn kill_holders(inode: &str) {
    let target = format!("socket:[{inode}]");
    for p in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = p.file_name().to_string_lossy().parse::<i32>() else { continue };
        let fds = std::fs::read_dir(p.path().join("fd")).into_iter().flatten().flatten();
        if fds
            .into_iter()
            .any(|fd| std::fs::read_link(fd.path()).is_ok_and(|l| l.to_string_lossy() == target))
        {
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
}

/// `run --spawn` starts the viewer bound to 127.0.0.1 (the Rerun CLI's own default is every
/// interface, and its gRPC proxy hands the run to any viewer that connects); `--bind` shares
/// it on purpose.  The spawned `rerun` is the real CLI serving gRPC without a window (a
/// wrapper first on PATH adds `--serve-grpc`: there is no display here).
#[test]
fn a_spawned_viewer_listens_on_loopback_unless_told_otherwise() {
    const PORT: u16 = 9876; // the SDK's spawn port
    assert!(listening_on(PORT).is_empty(), "something already listens on {PORT}: {:?}", listening_on(PORT));
    let dir = tempdir("spawn-bind");
    let real = crate::archive::venv_bin().join("rerun");
    let wrapper = dir.join("bin/rerun");
    std::fs::create_dir_all(wrapper.parent().unwrap()).unwrap();
    std::fs::write(&wrapper, format!("#!/bin/sh\nexec {} \"$@\" --serve-grpc\n", real.display())).unwrap();
    Command::new("chmod").arg("755").arg(&wrapper).status().unwrap();
    let path =
        format!("{}:{}", wrapper.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
    for (bind, expected) in [(None, "127.0.0.1"), (Some("0.0.0.0"), "0.0.0.0")] {
        let mut c = cablesim();
        c.env("PATH", &path).args(["run", "pressure-impact", "--steps", "300", "--spawn", "--quiet"]);
        if let Some(b) = bind {
            c.args(["--bind", b]);
        }
        // The detached viewer inherits the run's stdout and stderr: to files, not pipes
        // (a pipe would stay open as long as the viewer lives).
        let log = dir.join("run.log");
        c.args(["--no-rrd", "--no-mcap", "--out"]).arg(dir.join("out"));
        c.stdout(std::process::Stdio::null()).stderr(std::fs::File::create(&log).unwrap());
        let status = c.status().unwrap();
        // The viewer is detached: it outlives the run, still listening.
        let mut socks = listening_on(PORT);
        for _ in 0..100 {
            if !socks.is_empty() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
            socks = listening_on(PORT);
        }
        for (_, inode) in &socks {
            kill_holders(inode);
        }
        assert!(status.success(), "{bind:?}: {}", std::fs::read_to_string(&log).unwrap_or_default());
        let addrs: Vec<&str> = socks.iter().map(|(a, _)| a.as_str()).collect();
        assert_eq!(addrs, [expected], "--bind {bind:?}: the viewer listens on {addrs:?}");
        for _ in 0..100 {
            if listening_on(PORT).is_empty() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    }
    // --bind is for a spawned viewer only, and takes an address.
    for args in [&["--bind", "127.0.0.1"][..], &["--spawn", "--bind", "localhost"]] {
        let out = cablesim().args(["run", "pressure-impact", "--steps", "5"]).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

/// `study merge` on a full disk fails and leaves the earlier merge as it was (every file of
/// `merged/` byte for byte, no part of the new one); with room again, it merges.  A tmpfs, as
/// the run's disk-full test (root).
#[test]
fn a_study_merge_on_a_full_disk_leaves_the_earlier_merge_whole() {
    let dir = tempdir("merge-full");
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let ok =
        Command::new("mount").args(["-t", "tmpfs", "-o", "size=16m", "tmpfs"]).arg(&mnt).status().unwrap();
    assert!(ok.success(), "mounting a tmpfs (the test needs root)");
    // The short looping study without its runs' files: only the merge writes much.
    let text = include_str!("../../examples/studies/looping-short.toml").replace(
        "\"outputs.log_every=200\"]",
        "\"outputs.log_every=200\", \"outputs.rrd=false\", \"outputs.mcap=false\"]",
    );
    let spec = dir.join("study.toml");
    std::fs::write(&spec, text).unwrap();
    let study = mnt.join("study");
    let cli = |args: &[&str]| cablesim().args(args).output().unwrap();
    let s = study.to_str().unwrap();
    for args in [
        &["study", "plan", spec.to_str().unwrap(), "--out", s][..],
        &["study", "run", s, "--quiet"],
        &["study", "merge", s],
    ] {
        let o = cli(args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let merged = study.join("merged");
    let snapshot = || -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = walk(&merged)
            .into_iter()
            .map(|p| (p.display().to_string(), std::fs::read(&p).unwrap()))
            .collect();
        v.sort();
        v
    };
    let before = snapshot();
    assert!(before.len() >= 5, "{:?}", before.iter().map(|(p, _)| p).collect::<Vec<_>>());
    // Fill the disk, then merge again.
    let filler = mnt.join("filler");
    let _ =
        Command::new("dd").args(["if=/dev/zero", "bs=64k"]).arg(format!("of={}", filler.display())).output();
    let full = cli(&["study", "merge", s]);
    let after = snapshot();
    let partial = study.join("merged.partial").exists();
    std::fs::remove_file(&filler).unwrap();
    let again = cli(&["study", "merge", s]);
    let _ = Command::new("umount").arg(&mnt).status();
    let err = String::from_utf8_lossy(&full.stderr);
    assert!(!full.status.success() && !err.contains("panicked"), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    assert!(after == before, "the earlier merge changed");
    assert!(!partial, "a part of the failed merge was left");
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
}

/// Every file under `dir`.
fn walk(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}
