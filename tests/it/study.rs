//! Studies at scale: a bad study file is refused with its key path and writes nothing;
//! planning is deterministic and its ids are stable; shards partition the manifest and give
//! the table a whole run gives; a `study run` killed mid-study resumes without re-running a
//! finished run or publishing a half-written one; the Parquet table reads back (here and in
//! pyarrow); the Slurm script is the job array the issue describes.

use std::collections::BTreeMap;
use std::os::unix::fs::MetadataExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use cablesim::studies::study::merge::{Column, Table};

use crate::cli::tempdir;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

fn run(args: &[&str]) -> Output {
    cablesim().args(args).output().unwrap()
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr)
}

/// A small study: the pressure impact for `steps` steps, mu x replicas.
fn small_study(steps: u64, mus: &str, replicas: u64) -> String {
    format!(
        r#"[study]
name = "small"
scene = "pressure-impact"
set = ["numerics.steps={steps}", "outputs.log_every=100"]

[grid]
"cable.mu" = [{mus}]

[ensemble]
replicas = {replicas}
seed = 7
epsilon = 1e-6
perturb = ["loads.pressure.0.magnitude"]

[qoi]
energy_at = [0.05, 0.1]

[[qoi.windows]]
name = "load"
start = 0.0
end = 0.1

[[qoi.windows]]
name = "after"
start = 0.1
end = 100.0

[[plots]]
x = "window"
y = "loops"
"#
    )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn plan(file: &Path, out: &Path) {
    ok(run(&["study", "plan", file.to_str().unwrap(), "--out", out.to_str().unwrap()]));
}

/// The merged table without the wall-time column (the only one that may differ between two
/// executions of the same manifest).
fn merged_without_wall_time(dir: &Path) -> Table {
    ok(run(&["study", "merge", dir.to_str().unwrap()]));
    let mut t = Table::read_parquet(&dir.join("merged/table.parquet")).unwrap();
    let k = t.names.iter().position(|n| n == "wall_seconds").unwrap();
    t.names.remove(k);
    t.columns.remove(k);
    t
}

#[test]
fn bad_study_files_exit_2_with_the_key_path_and_write_nothing() {
    let d = tempdir("study-bad");
    let good = small_study(50, "2.5e-4", 2);
    let cases: Vec<(String, &str)> = vec![
        (good.replace("[ensemble]", "[ensemble]\nreplica = 3"), "replica"),
        (good.clone() + "\n[extra]\nx = 1\n", "extra"),
        (good.replace("\"cable.mu\" = [2.5e-4]", "\"cable.mu\" = []"), "grid.\"cable.mu\""),
        (good.replace("\"cable.mu\" = [2.5e-4]", "\"cable.muu\" = [1e-3]"), "grid.\"cable.muu\"[0]"),
        (good.replace("\"cable.mu\" = [2.5e-4]", "\"viscosity\" = [1e-3]"), "grid.\"viscosity\"[0]"),
        (good.replace("\"cable.mu\" = [2.5e-4]", "\"cable.mu\" = [1e-3, -1.0]"), "grid.\"cable.mu\"[1]"),
        (good.replace("\"cable.mu\" = [2.5e-4]", "\"cable.mu\" = [1e-3, 1e-3]"), "grid.\"cable.mu\""),
        (good.replace("replicas = 2", "replicas = 0"), "ensemble.replicas"),
        (good.replace("epsilon = 1e-6", "epsilon = 2.0"), "ensemble.epsilon"),
        (good.replace("loads.pressure.0.magnitude\"]", "cable.cells\"]"), "ensemble.perturb[0]"),
        (
            good.replace("loads.pressure.0.magnitude\"]", "loads.pressure.3.magnitude\"]"),
            "ensemble.perturb[0]",
        ),
        (good.replace("end = 0.1\n", "end = -0.1\n"), "qoi.windows[0].end"),
        (good.replace("name = \"after\"", "name = \"load\""), "qoi.windows[1].name"),
        (good.replace("y = \"loops\"", "y = \"loopz\""), "plots[0].y"),
        (good.replace("scene = \"pressure-impact\"", "scene = \"no-such-scene\""), "study.scene"),
        (
            good.clone() + "\n[[zip]]\n\"numerics.dt\" = [1e-3, 5e-4]\n\"cable.cells\" = [250]\n",
            "zip[0].\"numerics.dt\"",
        ),
        (good.clone() + "\n[[zip]]\n\"cable.mu\" = [1e-3]\n", "zip[0].\"cable.mu\""),
        (good.replace("[grid]", "[grid\n"), "line 6"),
    ];
    for (k, (text, path)) in cases.iter().enumerate() {
        let f = write(&d, &format!("bad{k}.toml"), text);
        let out_dir = d.join(format!("out{k}"));
        let out = run(&["study", "plan", f.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {k} ({path}): {err}");
        assert!(err.contains(path), "case {k}: expected {path:?} in {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out_dir.exists(), "case {k} wrote {}", out_dir.display());
    }
    // The good one plans.
    plan(&write(&d, "good.toml", &good), &d.join("good"));
}

#[test]
fn planning_is_deterministic_and_the_ids_are_stable() {
    let d = tempdir("study-plan");
    let f = write(&d, "s.toml", &small_study(50, "1e-4, 2.5e-4, 1e-3", 3));
    plan(&f, &d.join("a"));
    plan(&f, &d.join("b"));
    let a = std::fs::read(d.join("a/manifest.jsonl")).unwrap();
    assert_eq!(a, std::fs::read(d.join("b/manifest.jsonl")).unwrap());
    // Planning again into the same folder: the same bytes, accepted.
    plan(&f, &d.join("a"));
    assert_eq!(a, std::fs::read(d.join("a/manifest.jsonl")).unwrap());
    assert_eq!(std::fs::read(d.join("a/study.toml")).unwrap(), std::fs::read(&f).unwrap());
    let lines: Vec<serde_json::Value> =
        String::from_utf8(a).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 9);
    // Points outer, replicas inner; seeds seed + r; common factors across points.
    assert_eq!(lines[4]["point"], 1);
    assert_eq!(lines[4]["replica"], 1);
    assert_eq!(lines[4]["seed"], 8);
    assert_eq!(lines[1]["perturbation"], lines[4]["perturbation"]);
    assert_ne!(lines[0]["perturbation"], lines[1]["perturbation"]);
    // The id is SHA-256 of the scene's canonical JSON and the seed: recomputed here from the
    // manifest line's scene, and pinned (a change of the serialisation would re-id every run).
    use sha2::Digest as _;
    let scene = serde_json::to_string(&lines[0]["scene"]).unwrap();
    let re_serialised: cablesim::scenes::Scene = serde_json::from_str(&scene).unwrap();
    let canonical = serde_json::to_string(&re_serialised).unwrap();
    let h = sha2::Sha256::digest(format!("{canonical}\n7").as_bytes());
    let id: String = h.iter().take(8).map(|b| format!("{b:02x}")).collect();
    assert_eq!(lines[0]["id"], id);
    assert_eq!(id, "068956c8cc568d0d", "the id of this run changed");
    // A folder holding another study's manifest is refused.
    let g = write(&d, "g.toml", &small_study(60, "1e-4", 1));
    let out = run(&["study", "plan", g.to_str().unwrap(), "--out", d.join("a").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn shards_cover_the_manifest_once_and_merge_to_the_table_of_a_whole_run() {
    let d = tempdir("study-shards");
    let f = write(&d, "s.toml", &small_study(300, "2.5e-4, 1e-3", 3));
    let (whole, sharded) = (d.join("whole"), d.join("sharded"));
    plan(&f, &whole);
    plan(&f, &sharded);
    ok(run(&["study", "run", whole.to_str().unwrap(), "--jobs", "2"]));
    let mut published = 0;
    for i in 0..4 {
        let shard = format!("{i}/4");
        ok(run(&["study", "run", sharded.to_str().unwrap(), "--shard", &shard, "--jobs", "1"]));
        let dirs: Vec<String> = std::fs::read_dir(sharded.join("runs"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .filter(|n| !n.contains('.'))
            .collect();
        // Shard i of 4 of 6 runs: indices i and i + 4 (when < 6).
        let size = (0..6).filter(|k| k % 4 == i).count();
        published += size;
        assert_eq!(dirs.len(), published, "after shard {shard}: {dirs:?}");
    }
    // Running a shard again runs nothing.
    let again = ok(run(&["study", "run", sharded.to_str().unwrap(), "--shard", "0/4"]));
    assert!(again.contains("2 already published"), "{again}");
    let (a, b) = (merged_without_wall_time(&whole), merged_without_wall_time(&sharded));
    assert_eq!(a.rows(), 6);
    assert_eq!(a, b, "the same manifest gave different tables");
    // One run by index, into a third folder: its row equals the whole run's.
    let one = d.join("one");
    plan(&f, &one);
    ok(run(&["study", "run", one.to_str().unwrap(), "--index", "4"]));
    let t = merged_without_wall_time(&one);
    assert_eq!(t.rows(), 1);
    let row = |t: &Table, r: usize| -> Vec<String> {
        t.columns
            .iter()
            .map(|c| match c {
                Column::F64(v) => format!("{:?}", v[r]),
                Column::I64(v) => format!("{:?}", v[r]),
                Column::U64(v) => format!("{:?}", v[r]),
                Column::Str(v) => format!("{:?}", v[r]),
            })
            .collect()
    };
    assert_eq!(row(&t, 0), row(&a, 4));
    // The failures list names the five runs the third folder did not run.
    let failures: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("merged/failures.json")).unwrap()).unwrap();
    assert_eq!(failures.as_array().unwrap().len(), 5);
    assert!(failures.as_array().unwrap().iter().all(|f| f["status"] == "not run"));
    // Bad selections: exit 2 with the flag.
    for (args, flag) in
        [(vec!["--index", "6"], "index"), (vec!["--shard", "4/4"], "shard"), (vec!["--jobs", "0"], "jobs")]
    {
        let mut a = vec!["study", "run", one.to_str().unwrap()];
        a.extend(args);
        let out = run(&a);
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains(flag));
    }
}

/// (inode, mtime in ns) of every file of every published run.
fn published_files(dir: &Path) -> BTreeMap<PathBuf, (u64, i64)> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir.join("runs")).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() && !p.to_string_lossy().ends_with(".partial") {
            for f in std::fs::read_dir(&p).unwrap() {
                let f = f.unwrap().path();
                let md = std::fs::metadata(&f).unwrap();
                m.insert(f, (md.ino(), md.mtime() * 1_000_000_000 + md.mtime_nsec()));
            }
        }
    }
    m
}

fn count(dir: &Path, partial: bool) -> usize {
    std::fs::read_dir(dir.join("runs")).map_or(0, |r| {
        r.filter(|e| {
            let n = e.as_ref().unwrap().file_name().to_string_lossy().to_string();
            if partial {
                n.ends_with(".partial")
            } else {
                !n.contains('.')
            }
        })
        .count()
    })
}

#[test]
fn a_study_run_killed_mid_study_resumes_without_rerunning_or_publishing_half_runs() {
    let d = tempdir("study-kill");
    // 8 runs of 6000 steps, one at a time: about 0.3 s each with the files here, so the
    // kill lands with runs published and one being written.
    let f = write(&d, "s.toml", &small_study(6000, "2.5e-4, 1e-3", 4));
    let s = d.join("s");
    plan(&f, &s);
    let mut child =
        cablesim().args(["study", "run", s.to_str().unwrap(), "--jobs", "1", "--quiet"]).spawn().unwrap();
    let t0 = Instant::now();
    while !(count(&s, false) >= 2 && count(&s, true) == 1) {
        assert!(t0.elapsed() < Duration::from_secs(120), "no run published in 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the study ended before it could be killed");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = published_files(&s);
    let n_before = count(&s, false);
    assert!(count(&s, true) == 1, "a half-written run is left as .partial");
    // Every published run is whole: its quantities, summary, scene and both files.
    for e in std::fs::read_dir(s.join("runs")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if p.is_dir() && !name.contains('.') {
            for file in
                ["qoi.json", "summary.json", "scene.toml", &format!("{name}.rrd"), &format!("{name}.mcap")]
            {
                assert!(p.join(file).metadata().is_ok_and(|m| m.len() > 0), "{}/{file}", p.display());
            }
        }
    }
    let out = ok(run(&["study", "run", s.to_str().unwrap(), "--jobs", "2"]));
    assert!(out.contains(&format!("{n_before} already published")), "{out}");
    // The killed run is taken over: resumed from its archive's checkpoint, or restarted
    // when the kill came before its first chunk was on disk.
    assert!(
        out.contains("(resumed from the killed run's checkpoint)") || out.contains("(restarted"),
        "{out}"
    );
    assert!(out.contains(&format!("{} completed", 8 - n_before)), "{out}");
    assert_eq!(count(&s, false), 8);
    assert_eq!(count(&s, true), 0, "the killed run's folder was taken over");
    let after = published_files(&s);
    for (f, id) in &before {
        assert_eq!(after.get(f), Some(id), "{} was rewritten", f.display());
    }
    // The restarted run equals an uninterrupted one: the same table as a fresh folder's.
    let fresh = d.join("fresh");
    plan(&f, &fresh);
    ok(run(&["study", "run", fresh.to_str().unwrap(), "--jobs", "2"]));
    assert_eq!(merged_without_wall_time(&s), merged_without_wall_time(&fresh));
}

#[test]
fn a_killed_run_of_a_study_is_resumed_from_its_checkpoint_and_publishes_what_an_uninterrupted_run_does() {
    let d = tempdir("study-resume");
    // One run long enough to be killed with a complete first chunk on disk (it holds the
    // step-0 checkpoint at least; every flushed step, once a second, adds one).
    let f = write(&d, "s.toml", &small_study(30_000, "2.5e-4", 1));
    let s = d.join("s");
    plan(&f, &s);
    let mut child =
        cablesim().args(["study", "run", s.to_str().unwrap(), "--jobs", "1", "--quiet"]).spawn().unwrap();
    let t0 = Instant::now();
    let archive = || {
        std::fs::read_dir(s.join("runs")).ok()?.find_map(|e| {
            let p = e.ok()?.path();
            let id = p.file_name()?.to_str()?.strip_suffix(".partial")?.to_string();
            Some(p.join(format!("{id}.mcap")))
        })
    };
    while !archive().is_some_and(|a| a.metadata().is_ok_and(|m| m.len() > 3_000_000)) {
        assert!(t0.elapsed() < Duration::from_secs(120), "the run wrote no archive in 120 s");
        assert!(child.try_wait().unwrap().is_none(), "the study ended before it could be killed");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let out = ok(run(&["study", "run", s.to_str().unwrap(), "--jobs", "1"]));
    assert!(out.contains("resumed from the killed run's checkpoint"), "{out}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::fs::read_dir(s.join("runs"))
                .unwrap()
                .map(|e| e.unwrap().path())
                .find(|p| p.is_dir())
                .unwrap()
                .join("summary.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert!(summary["resumed_from_step"].is_u64(), "{summary}");
    // The resumed run's quantities equal an uninterrupted run's (but the wall time).
    let fresh = d.join("fresh");
    plan(&f, &fresh);
    ok(run(&["study", "run", fresh.to_str().unwrap()]));
    assert_eq!(merged_without_wall_time(&s), merged_without_wall_time(&fresh));
}

#[test]
fn the_parquet_table_reads_back_here_and_in_pyarrow_and_equals_the_csv() {
    let d = tempdir("study-parquet");
    let f = write(&d, "s.toml", &small_study(300, "2.5e-4, 1e-3", 2));
    let s = d.join("s");
    plan(&f, &s);
    ok(run(&["study", "run", s.to_str().unwrap()]));
    ok(run(&["study", "merge", s.to_str().unwrap()]));
    let t = Table::read_parquet(&s.join("merged/table.parquet")).unwrap();
    assert_eq!(t.rows(), 4);
    assert_eq!(t.csv(), std::fs::read_to_string(s.join("merged/table.csv")).unwrap());
    assert!(t.names.contains(&"loops_load".to_string()) && t.names.contains(&"E_T_at_0.05".to_string()));
    assert!(s.join("merged/plots/loops_vs_window.png").metadata().unwrap().len() > 1000);
    // pyarrow: every column, the same values as the CSV (floats compared exactly: both are
    // the same f64s, the CSV in its shortest round-trip form).
    let script = r#"
import csv, math, sys
import pyarrow.parquet as pq
t = pq.read_table(sys.argv[1]).to_pylist()
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(t) == len(rows), (len(t), len(rows))
for a, b in zip(t, rows):
    assert list(a) == list(b), (list(a), list(b))
    for k, v in a.items():
        s = b[k]
        if v is None:
            assert s == "", (k, s)
        elif isinstance(v, float):
            assert (math.isnan(v) and s == "NaN") or v == float(s), (k, v, s)
        elif isinstance(v, int):
            assert v == int(s), (k, v, s)
        else:
            assert v == s, (k, v, s)
print("pyarrow read", len(t), "rows,", len(t[0]), "columns")
"#;
    let out = Command::new(crate::archive::venv_bin().join("python"))
        .args(["-c", script])
        .arg(s.join("merged/table.parquet"))
        .arg(s.join("merged/table.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // Statistics: one entry per point, n = the replicas, the mean inside its interval.
    let st: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("merged/stats.json")).unwrap()).unwrap();
    let points = st["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    for p in points {
        let q = &p["quantities"]["E_T_at_0.1"];
        assert_eq!(q["n"], 2);
        let (m, lo, hi) =
            (q["mean"].as_f64().unwrap(), q["ci_low"].as_f64().unwrap(), q["ci_high"].as_f64().unwrap());
        assert!(lo <= m && m <= hi, "{q}");
    }
}

#[test]
fn the_slurm_script_is_a_job_array_of_one_task_per_run_with_a_merge_after_it() {
    let d = tempdir("study-slurm");
    let f = write(&d, "s.toml", &small_study(50, "2.5e-4, 1e-3", 4));
    let s = d.join("s");
    plan(&f, &s);
    ok(run(&[
        "study",
        "slurm",
        s.to_str().unwrap(),
        "--partition",
        "debug",
        "--time",
        "00:05:00",
        "--mem",
        "1G",
        "--max-parallel",
        "2",
    ]));
    let a = std::fs::read_to_string(s.join("slurm/array.sh")).unwrap();
    for want in [
        "#SBATCH --array=0-7%2",
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:05:00",
        "#SBATCH --mem=1G",
        "study run",
        "--index \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(a.contains(want), "{want:?} not in\n{a}");
    }
    assert!(std::fs::read_to_string(s.join("slurm/merge.sh")).unwrap().contains("study merge"));
    // Fewer tasks than runs: each task runs a shard.
    ok(run(&["study", "slurm", s.to_str().unwrap(), "--tasks", "3"]));
    let a = std::fs::read_to_string(s.join("slurm/array.sh")).unwrap();
    assert!(a.contains("#SBATCH --array=0-2\n") && a.contains("--shard \"$SLURM_ARRAY_TASK_ID/3\""), "{a}");
    // A value that would break the script is refused.
    let out = run(&["study", "slurm", s.to_str().unwrap(), "--partition", "a b"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("partition"));
}

#[test]
fn two_study_runs_on_one_folder_never_run_the_same_run() {
    // Two processes on one folder (two Slurm tasks, or a local run beside a cluster's): the
    // lock lets each run be run by one of them, the other skips it or finds it published.
    let d = tempdir("study-two");
    let f = write(&d, "s.toml", &small_study(1500, "2.5e-4, 1e-3", 4));
    let s = d.join("s");
    plan(&f, &s);
    let spawn = || {
        cablesim()
            .args(["study", "run", s.to_str().unwrap(), "--jobs", "1"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn(), spawn());
    let outs = [a.wait_with_output().unwrap(), b.wait_with_output().unwrap()];
    let mut completed = 0;
    for o in &outs {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stderr);
        let mine = text.lines().filter(|l| l.contains(": completed in ")).count();
        // Both ran runs side by side (8 runs of about 0.2 s each: the second process starts
        // within milliseconds of the first), so the lock was contended, not idle.
        assert!(mine >= 1, "one process ran nothing:\n{text}");
        completed += mine;
    }
    // Each of the 8 runs was run exactly once, by one process or the other.
    assert_eq!(
        completed,
        8,
        "{}\n{}",
        String::from_utf8_lossy(&outs[0].stderr),
        String::from_utf8_lossy(&outs[1].stderr)
    );
    assert_eq!(count(&s, false), 8);
    assert_eq!(count(&s, true), 0);
}

#[test]
fn grid_values_valid_only_together_are_accepted_and_a_bad_combination_names_its_point() {
    let d = tempdir("study-together");
    // dt_star applies only to the rk4 inner solver: alone it is refused, with rk4 it is valid.
    let base = small_study(20, "2.5e-4", 1);
    let ok_text = base.clone() + "\n[[zip]]\n\"numerics.inner\" = [\"rk4\"]\n\"numerics.dt_star\" = [1e-7]\n";
    plan(&write(&d, "ok.toml", &ok_text), &d.join("ok"));
    let m = std::fs::read_to_string(d.join("ok/manifest.jsonl")).unwrap();
    assert!(m.contains("\"inner\":\"rk4\"") && m.contains("\"dt_star\":1e-7"), "{m}");
    // dt_star with the Newton solver of the base scene: refused, naming the value.
    let bad =
        base.replace("\"cable.mu\" = [2.5e-4]", "\"cable.mu\" = [2.5e-4]\n\"numerics.dt_star\" = [1e-7]");
    let out = run(&[
        "study",
        "plan",
        write(&d, "bad.toml", &bad).to_str().unwrap(),
        "--out",
        d.join("bad").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("grid.\"numerics.dt_star\"[0]") && err.contains("rk4"), "{err}");
    assert!(!d.join("bad").exists());
}

/// The window quantities of the loops agree with the run's own loop records
/// (`summary.json`): `loops_W` the records formed in the window, `distinct_W` those without a
/// parent, `loop_length_W` and `loop_area_W` the first one's largest length and area; and a
/// crossing counted as not distinct overlapped, at its formation, a loop formed before it
/// and still present.
#[test]
fn the_window_s_loop_sizes_and_distinct_loops_are_the_run_s_loop_records() {
    let d = tempdir("study-loop-sizes");
    let f = write(&d, "s.toml", &small_study(600, "2.5e-4", 2));
    let s = d.join("s");
    plan(&f, &s);
    ok(run(&["study", "run", s.to_str().unwrap()]));
    let mut checked = 0;
    let mut children = 0;
    for e in std::fs::read_dir(s.join("runs")).unwrap() {
        let dir = e.unwrap().path();
        let read = |name: &str| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
        };
        let (q, summary) = (read("qoi.json"), read("summary.json"));
        let loops = summary["loops"].as_array().unwrap();
        assert!(!loops.is_empty(), "the load phase forms loops at mu = 2.5e-4");
        for w in q["windows"].as_array().unwrap() {
            let (a, b) = (w["start"].as_f64().unwrap(), w["end"].as_f64().unwrap());
            let inside: Vec<&serde_json::Value> =
                loops.iter().filter(|l| (a..b).contains(&l["formed_time"].as_f64().unwrap())).collect();
            assert_eq!(w["loops"].as_u64().unwrap() as usize, inside.len());
            let distinct = inside.iter().filter(|l| l["parent"].is_null()).count();
            assert_eq!(w["distinct"].as_u64().unwrap() as usize, distinct);
            match inside.first() {
                Some(first) => {
                    assert_eq!(w["loop_length"], first["max_s_length"]);
                    assert_eq!(w["loop_area"], first["max_area"]);
                    assert!(first["max_s_length"].as_f64().unwrap() > 0.0);
                }
                None => assert!(w["loop_length"].is_null() && w["loop_area"].is_null()),
            }
            checked += 1;
        }
        for l in loops.iter().filter(|l| !l["parent"].is_null()) {
            let p = &loops[l["parent"].as_u64().unwrap() as usize];
            let formed = l["formed_step"].as_u64().unwrap();
            assert!(p["formed_step"].as_u64().unwrap() <= formed);
            assert!(p["closed_step"].as_u64().is_none_or(|c| c >= formed), "{l} {p}");
            children += 1;
        }
        let all_distinct = loops.iter().filter(|l| l["parent"].is_null()).count();
        assert_eq!(q["distinct_total"].as_u64().unwrap() as usize, all_distinct);
    }
    assert_eq!(checked, 4);
    eprintln!("{children} crossings within another loop");
}

/// A study whose base scene gives its horizon in time (`numerics.t_end`, in the scene or the
/// study's `set`) keeps that horizon at every point that changes the step: the steps are
/// `t_end / dt` per point (a refinement study at a fixed Courant number simulates the same
/// time on every grid); a point that sets `numerics.steps` gives steps instead.
#[test]
fn a_horizon_in_time_is_kept_when_a_point_changes_the_step() {
    let d = tempdir("study-horizon");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/scenes/pressure-impact-physical.toml");
    let study = format!(
        "[study]\nname = \"h\"\nscene = {scene:?}\nset = [\"numerics.t_end=0.5\"]\n\n[[zip]]\n\
         \"cable.cells\" = [250, 500, 1000]\n\"numerics.dt\" = [1e-3, 5e-4, 2.5e-4]\n"
    );
    let f = write(&d, "s.toml", &study);
    plan(&f, &d.join("s"));
    let steps: Vec<u64> = std::fs::read_to_string(d.join("s/manifest.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["scene"]["numerics"]["steps"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(steps, [500, 1000, 2000]);
    let g = write(
        &d,
        "g.toml",
        &study.replace("\"numerics.dt\" = [1e-3, 5e-4, 2.5e-4]", "\"numerics.steps\" = [7, 8, 9]"),
    );
    plan(&g, &d.join("g"));
    let text = std::fs::read_to_string(d.join("g/manifest.jsonl")).unwrap();
    assert!(text.lines().zip([7, 8, 9]).all(|(l, n)| l.contains(&format!("\"steps\":{n}"))), "{text}");
}

/// `study converge` reads the merged statistics and writes every quantity's trend along the
/// key (levels in refinement order, the verdict of the rules in docs/studies.md); a key the
/// study does not vary, or a folder not merged yet, exits 2 naming what is wrong and writes
/// nothing.
#[test]
fn study_converge_writes_the_trends_and_refuses_what_it_cannot_read() {
    let d = tempdir("study-converge");
    let f = write(&d, "s.toml", &small_study(200, "2.5e-4, 5e-4, 1e-3", 2));
    let s = d.join("s");
    plan(&f, &s);
    let dir = s.to_str().unwrap();
    ok(run(&["study", "run", dir]));
    let early = run(&["study", "converge", dir, "--along", "cable.mu"]);
    assert_eq!(early.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&early.stderr).contains("run `cablesim study merge` first"));
    ok(run(&["study", "merge", dir]));
    let bad = run(&["study", "converge", dir, "--along", "cable.cells"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("the study does not vary it (it varies: cable.mu)"));
    assert!(!s.join("merged/convergence.json").exists());
    // A quantity to show that the statistics do not hold: refused with the list and the
    // pointer to the columns' description, nothing written.
    let unknown = run(&["study", "converge", dir, "--along", "cable.mu", "--show", "E_T_at_0.1,loopz"]);
    assert_eq!(unknown.status.code(), Some(2));
    let err = String::from_utf8_lossy(&unknown.stderr);
    assert!(err.contains("--show \"loopz\": not a quantity") && err.contains("E_T_at_0.1"), "{err}");
    assert!(err.contains(cablesim::studies::study::spec::QUANTITY_DOCS), "{err}");
    assert!(!s.join("merged/convergence.json").exists());
    let out =
        ok(run(&["study", "converge", dir, "--along", "cable.mu", "--decreasing", "--show", "E_T_at_0.1"]));
    assert!(out.contains("E_T_at_0.1"), "{out}");
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("merged/convergence.json")).unwrap()).unwrap();
    let g = &c["groups"][0];
    assert_eq!(g["values"], serde_json::json!([1e-3, 5e-4, 2.5e-4]));
    // E_T just after the load falls with the viscosity: three levels, a verdict, the levels'
    // statistics those of stats.json.
    let t = &g["quantities"]["E_T_at_0.1"];
    assert_eq!(t["levels"].as_array().unwrap().len(), 3);
    assert!(t["verdict"].is_string());
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("merged/stats.json")).unwrap()).unwrap();
    let at_low_mu =
        stats["points"].as_array().unwrap().iter().find(|p| p["params"]["cable.mu"] == 2.5e-4).unwrap();
    assert_eq!(t["levels"][2], at_low_mu["quantities"]["E_T_at_0.1"]);
}

/// Every committed study file plans: its scene, overrides, axes and quantities are valid, and
/// the refinement studies simulate the same time on every grid (their steps are t_end / dt).
#[test]
fn every_committed_study_file_plans_and_the_refinement_studies_keep_their_horizon() {
    let d = tempdir("study-examples");
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/studies");
    let mut names = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let f = e.unwrap().path();
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        plan(&f, &d.join(&name));
        if name.starts_with("convergence-mu") {
            for l in std::fs::read_to_string(d.join(&name).join("manifest.jsonl")).unwrap().lines() {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                let n = &v["scene"]["numerics"];
                let t = n["steps"].as_f64().unwrap() * n["dt"].as_f64().unwrap();
                assert!((t - 15.5).abs() < 1e-9, "{name}: {t}");
            }
        }
        names.push(name);
    }
    names.sort();
    assert_eq!(
        names,
        [
            "convergence-mu1e-3",
            "convergence-mu2.5e-4",
            "convergence-mu2.5e-4-fine-steps",
            "convergence-schemes",
            "looping",
            "looping-short"
        ]
    );
}

/// The names of the quantity columns a study's table holds as integers (counts and 0/1
/// flags), for the windows `load` and `after` of [`small_study`].
const INTEGER_COLUMNS: [&str; 12] = [
    "steps",
    "loops_total",
    "distinct_total",
    "inner_iterations_max",
    "loops_load",
    "formed_load",
    "pre_below_half_load",
    "distinct_load",
    "loops_after",
    "formed_after",
    "pre_below_half_after",
    "distinct_after",
];

/// Rows of a row-major RGB image whose middle half is mostly dark grey: the horizontal edges
/// of the panels' frames (and the x axis), counted as runs of adjacent rows.
fn frame_edges(rgb: &[u8], width: usize, height: usize) -> usize {
    let grey = |y: usize| {
        let dark = (width / 4..3 * width / 4)
            .filter(|x| {
                let p = &rgb[3 * (y * width + x)..3 * (y * width + x) + 3];
                p[0] == p[1] && p[1] == p[2] && p[0] < 160
            })
            .count();
        dark > width / 2 * 3 / 5
    };
    (0..height).filter(|&y| grey(y) && (y == 0 || !grey(y - 1))).count()
}

/// A plot of two quantities of different scales (E_T and the smallest stretch) is one PNG
/// of two panels, each on its own y axis, at the size `panels_size` gives two; the counts
/// and flags among the quantities are integer columns, Int64 in the Parquet file and
/// written without a fraction in the CSV, the others floats; and a table merged before
/// they were (the looping study's, committed, Float64) still reads, its counts whole.
#[test]
fn a_plot_of_two_quantities_draws_two_panels_and_the_counts_are_integer_columns() {
    use cablesim::output::plot::panels_size;
    let d = tempdir("study-panels");
    let text = small_study(200, "2.5e-4, 1e-3", 2)
        + "\n[[plots]]\nname = \"two\"\nx = \"cable.mu\"\ny = [\"E_T_at_0.1\", \"lambda_min\"]\nlog_x = true\n";
    let f = write(&d, "s.toml", &text);
    let s = d.join("s");
    plan(&f, &s);
    ok(run(&["study", "run", s.to_str().unwrap()]));
    ok(run(&["study", "merge", s.to_str().unwrap()]));
    // The PNGs decode at their sizes; the two-column one has the frames of two panels, the
    // one-column one (loops per window) of one.
    let decode = |name: &str| {
        let file = std::fs::File::open(s.join("merged/plots").join(name)).unwrap();
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb, "{name}");
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    };
    let (w, h, two) = decode("two.png");
    assert_eq!((w, h), panels_size(2));
    assert_ne!(panels_size(2), panels_size(1));
    assert_eq!(frame_edges(&two, w as usize, h as usize), 4, "two panels: a top and a bottom edge each");
    let (w1, h1, one) = decode("loops_vs_window.png");
    assert_eq!((w1, h1), panels_size(1));
    assert_eq!(frame_edges(&one, w1 as usize, h1 as usize), 2);
    // The table's types.
    let t = Table::read_parquet(&s.join("merged/table.parquet")).unwrap();
    for n in INTEGER_COLUMNS {
        assert!(matches!(t.column(n), Some(Column::I64(_))), "{n}: {:?}", t.column(n));
    }
    for n in
        ["time", "lambda_min", "final_energy", "E_T_at_0.1", "lam_min_load", "t_first_after", "wall_seconds"]
    {
        assert!(matches!(t.column(n), Some(Column::F64(_))), "{n}: {:?}", t.column(n));
    }
    assert_eq!(t.column("steps"), Some(&Column::I64(vec![Some(200); 4])));
    // The CSV: integers as integers (no cell of these runs holds a comma: no error text).
    let csv = std::fs::read_to_string(s.join("merged/table.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |n: &str| header.iter().position(|h| *h == n).unwrap();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{line}");
        for n in INTEGER_COLUMNS {
            let c = cells[at(n)];
            assert!(c.is_empty() || c.parse::<i64>().is_ok(), "{n} = {c:?}");
        }
        assert_eq!(cells[at("steps")], "200");
        assert!(cells[at("time")].contains('.'), "{line}");
    }
    // A table of floats, merged before: read, its counts whole numbers.
    let old = Table::read_parquet(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/bench/results/looping-study/table.parquet"
    )))
    .unwrap();
    assert!(matches!(old.column("loops_total"), Some(Column::F64(_))));
    let loops = old.column("loops_total").and_then(Column::as_f64).unwrap();
    assert_eq!(loops.len(), 96);
    assert!(loops.iter().all(|l| l.is_some_and(|l| l >= 0.0 && l.fract() == 0.0)), "{loops:?}");
    assert_eq!(t.column("steps").and_then(Column::as_f64).unwrap(), vec![Some(200.0); 4]);
}

/// The quantity columns docs/studies.md lists are the ones a study's table has, in its
/// order, each with the unit its plots label it with and its type; a plot naming another
/// column is refused with a pointer to that list.
#[test]
fn the_quantity_columns_and_their_units_are_the_ones_docs_studies_md_lists() {
    use cablesim::studies::study::spec::{qoi_columns, quantity_kind, QoiSpec, WindowSpec, QUANTITY_DOCS};
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/studies.md")).unwrap();
    let section =
        doc.split("\n## Quantity columns\n").nth(1).expect("the section").split("\n## ").next().unwrap();
    let rows: Vec<Vec<String>> = section
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| l.trim_matches(['|', ' ']).split(" | ").map(str::to_string).collect())
        .collect();
    // The placeholders: W a window, T a time.
    let spec = QoiSpec {
        windows: vec![WindowSpec { name: "w".into(), start: 0.0, end: 1.0 }],
        energy_at: vec![2.5],
        ..QoiSpec::default()
    };
    let named: Vec<String> = rows
        .iter()
        .map(|r| {
            let n = r[0].trim_matches('`');
            n.strip_suffix("_W")
                .map(|f| format!("{f}_w"))
                .unwrap_or_else(|| n.replace("E_T_at_T", "E_T_at_2.5"))
        })
        .collect();
    assert_eq!(named, qoi_columns(&spec));
    for (r, n) in rows.iter().zip(&named) {
        let (unit, integer) = quantity_kind(n).unwrap_or_else(|| panic!("{n}"));
        assert_eq!((r[2].as_str(), r[3].as_str()), (unit, if integer { "integer" } else { "float" }), "{n}");
    }
    assert_eq!(quantity_kind("loopz"), None);
    // The error for an unknown one points there.
    let d = tempdir("study-unknown-quantity");
    let f = write(&d, "s.toml", &small_study(50, "2.5e-4", 1).replace("y = \"loops\"", "y = \"loopz\""));
    let out = run(&["study", "plan", f.to_str().unwrap(), "--out", d.join("s").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("plots[0].y") && err.contains(QUANTITY_DOCS), "{err}");
    let f = write(
        &d,
        "k.toml",
        &(small_study(50, "2.5e-4, 1e-3", 1) + "\n[[plots]]\nx = \"cable.mu\"\ny = \"loopz\"\n"),
    );
    let out = run(&["study", "plan", f.to_str().unwrap(), "--out", d.join("k").to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("plots[1].y") && err.contains("not a quantity") && err.contains(QUANTITY_DOCS),
        "{err}"
    );
}
