//! `cablesim compare` (issue 32): the distance between archived runs against what is known
//! about it (the exact transverse impact bounds it from both sides; a twin perturbed by eps
//! separates in proportion to eps while the dynamics is linear), the recording's entities
//! and views read with Rerun's own reader, and its errors on input that does not fit.

use std::path::{Path, PathBuf};
use std::process::Command;

use cablesim::output::compare::{compare, read_run, ArchivedRun, CompareOptions};

use crate::cli::tempdir;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

/// `cablesim run SCENE ARGS --name NAME` into `dir`: the archive's path.
fn archived(dir: &Path, name: &str, scene: &str, args: &[&str]) -> PathBuf {
    let out = cablesim()
        .args(["run", scene])
        .args(args)
        .args(["--quiet", "--no-rrd", "--name", name, "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    dir.join(format!("{name}.mcap"))
}

const ALL: (f64, f64) = (0.0, f64::INFINITY);

fn read(path: &Path, i: usize) -> ArchivedRun {
    read_run(path, &cablesim::output::compare::label(i), ALL).unwrap_or_else(|e| panic!("{e}"))
}

/// The largest nodal error of a run's shape against its exact solution, over the nodes of a
/// grid of `cells` (a coarser grid whose nodes are nodes of the run's).
fn exact_error(run: &ArchivedRun, k: usize, cells: usize) -> f64 {
    let sc = cablesim::scenes::build(&run.scene).unwrap();
    let r = sc.reference.expect("the transverse impact has its exact solution");
    let s = &run.shapes[k];
    let n = run.cells();
    (0..=cells)
        .map(|i| {
            let p = r.position(i as f64 / cells as f64, s.time);
            let j = i * n / cells;
            (s.x[j] - p.x).hypot(s.y[j] - p.y)
        })
        .fold(0.0, f64::max)
}

/// The transverse impact on 50, 100 and 200 cells at one step: the distance of N from 2N at
/// every common time lies between the triangle inequality's bounds, |e_N - e_2N| <= d <=
/// e_N + e_2N, where e is the largest nodal error against the exact solution on the coarse
/// nodes (exact relations: the tolerance is round-off on positions of order 1).  And the
/// grids converge: the distance at the end halves at least by 1.6 from (50, 100) to
/// (100, 200) (the solution has kinks: first order in the max norm; measured 2.35).  A run
/// against its own archive is at distance 0 at every time.
#[test]
fn grid_distances_lie_between_the_exact_solution_s_bounds_and_converge() {
    let dir = tempdir("compare-grids");
    let common = ["--dt", "5e-4", "--steps", "800", "--log-every", "100"];
    let runs: Vec<ArchivedRun> = [50, 100, 200]
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let cells = n.to_string();
            let mut args = common.to_vec();
            args.extend(["--cells", &cells]);
            read(&archived(&dir, &format!("n{n}"), "transverse-impact", &args), i)
        })
        .collect();
    let o = CompareOptions { threshold: 1e-2, any_scene: false };
    let mut last = Vec::new();
    for w in runs.windows(2) {
        let (report, d) = compare(w, &o).unwrap_or_else(|e| panic!("{e}"));
        let p = &report.pairs[0];
        assert_eq!((p.common_times, p.grid, p.interpolated), (9, w[0].cells(), false), "{p:?}");
        assert!(report.differences.iter().any(|x| x.key == "cable.cells" && x.kind == "numerics"));
        for (k, x) in d[0].iter().enumerate() {
            let (ea, eb) = (exact_error(&w[0], k, w[0].cells()), exact_error(&w[1], k, w[0].cells()));
            assert!(
                x.max <= ea + eb + 1e-14 && x.max >= (ea - eb).abs() - 1e-14,
                "t = {}: d = {:e}, e = {ea:e}, {eb:e}",
                x.t,
                x.max
            );
            assert!(x.l2 <= x.max, "{x:?}");
        }
        last.push(d[0].last().unwrap().max);
    }
    assert!(last[0] / last[1] >= 1.6, "distances at the end {last:?}");
    let same = [runs[1].clone(), runs[1].clone()];
    let (report, d) = compare(&same, &o).unwrap();
    assert!(d[0].iter().all(|x| x.max == 0.0 && x.l2 == 0.0), "{:?}", d[0]);
    assert_eq!(report.pairs[0].threshold_time, None);
}

/// Before the waves from the pressure patch meet (t < 1) the cable's response is smooth in
/// the load: twins whose pressure is larger by eps = 1e-8 and 1e-9 (relative) separate from
/// the run in proportion to eps.  At t = 0.5 the distance ratio is 10 within 1e-3 (measured
/// 2.7e-5: the quadratic term is of relative size eps, the Newton solves' tolerance, 1e-12
/// against distances of 6e-10 and more, a few 1e-4 at worst).
#[test]
fn a_twin_s_distance_is_proportional_to_its_perturbation_before_the_first_interaction() {
    let dir = tempdir("compare-twins");
    let base = ["--steps", "1000", "--log-every", "100"];
    let run = |name: &str, m: Option<&str>| {
        let mut args = base.to_vec();
        let set;
        if let Some(m) = m {
            set = format!("loads.pressure.0.magnitude={m}");
            args.extend(["--set", &set]);
        }
        archived(&dir, name, "pressure-impact", &args)
    };
    let a = read(&run("base", None), 0);
    let o = CompareOptions { threshold: 1e-2, any_scene: false };
    let mut at_half = Vec::new();
    for (i, m) in ["3000.00003", "3000.000003"].iter().enumerate() {
        let b = read(&run(&format!("twin{i}"), Some(m)), 1);
        let (report, d) = compare(&[a.clone(), b], &o).unwrap_or_else(|e| panic!("{e}"));
        let diff = &report.differences;
        assert_eq!(diff.len(), 1, "{diff:?}");
        assert_eq!((diff[0].key.as_str(), diff[0].kind), ("loads.pressure.0.magnitude", "parameter"));
        at_half.push(d[0].iter().find(|x| (x.t - 0.5).abs() < 1e-9).unwrap().max);
    }
    let ratio = at_half[0] / at_half[1];
    assert!((ratio / 10.0 - 1.0).abs() < 1e-3, "distances {at_half:?}, ratio {ratio}");
}

/// What a user sees: the recording has a cable per run with its loops, each run's series, the
/// distances and the threshold, the events, on `time` only, and the layout's views; the JSON
/// report and the CSV of distances sit beside it.
#[test]
fn the_comparison_recording_has_every_view_populated() {
    let dir = tempdir("compare-recording");
    let args = ["--steps", "2200", "--log-every", "50"];
    let a = archived(&dir, "paper", "pressure-impact", &args);
    let mut lf = args.to_vec();
    lf.extend(["--scheme", "leapfrog"]);
    let b = archived(&dir, "leapfrog", "pressure-impact", &lf);
    let rrd = dir.join("c.compare.rrd");
    let out = cablesim().arg("compare").arg(&a).arg(&b).arg("--rrd").arg(&rrd).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("differs (numerics): numerics.scheme = \"paper\" / \"leapfrog\""), "{text}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("c.compare.json")).unwrap()).unwrap();
    assert_eq!(report["pairs"][0]["common_times"], 45, "{report}");
    let csv = std::fs::read_to_string(dir.join("c.compare.csv")).unwrap();
    assert_eq!(csv.lines().count(), 46, "{csv}");
    let l = crate::viewer::rrd_layout(&rrd);
    let ents = l["entities"].as_object().unwrap();
    for e in [
        "/cable/A",
        "/cable/B",
        "/cable/A/loops",
        "/cable/B/loops",
        "/runs/A/lam_min",
        "/runs/B/lam_max",
        "/runs/A/E_T",
        "/runs/B/loops",
        "/looping/A",
        "/distance/B/log10_max",
        "/distance/B/log10_l2",
        "/distance/threshold",
        "/events",
    ] {
        let t = &ents.get(e).unwrap_or_else(|| panic!("no entity {e} in {:?}", ents.keys()))["timelines"];
        assert_eq!(t, &serde_json::json!(["time"]), "{e}");
    }
    let views: Vec<&str> = l["views"].as_array().unwrap().iter().filter_map(|v| v.as_str()).collect();
    assert_eq!(views.len(), 8, "{views:?}");
    assert!(views.iter().any(|v| v.starts_with("log10 distance to A")), "{views:?}");
    assert!(views.iter().any(|v| v.starts_with("Cables (y up): A blue, B red")), "{views:?}");
}

/// Input that does not fit is refused with what is wrong and nothing written: one archive,
/// archives of different problems, no common time, a bad threshold or window (exit 2); a
/// file that is not an archive (exit 1).
#[test]
fn archives_that_cannot_be_compared_are_refused_and_nothing_is_written() {
    let dir = tempdir("compare-refused");
    let p = archived(&dir, "p", "pressure-impact", &["--steps", "40", "--log-every", "10"]);
    let t = archived(&dir, "t", "transverse-impact", &["--steps", "40", "--log-every", "10"]);
    let odd =
        archived(&dir, "odd", "pressure-impact", &["--steps", "40", "--log-every", "7", "--dt", "3e-4"]);
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"not an archive").unwrap();
    let rrd = dir.join("x.compare.rrd");
    let missing = dir.join("missing.mcap");
    let from = ["--from".as_ref(), "1e-3".as_ref()];
    let cases: Vec<(Vec<&std::ffi::OsStr>, i32, &str)> = vec![
        (vec![p.as_os_str()], 2, "required"),
        (vec![p.as_os_str(), t.as_os_str()], 2, "different problems"),
        (vec![p.as_os_str(), odd.as_os_str(), from[0], from[1]], 2, "no common time"),
        (vec![p.as_os_str(), p.as_os_str(), "--threshold=-1".as_ref()], 2, "--threshold"),
        (
            vec![
                p.as_os_str(),
                p.as_os_str(),
                "--from".as_ref(),
                "2".as_ref(),
                "--until".as_ref(),
                "1".as_ref(),
            ],
            2,
            "--from",
        ),
        (vec![p.as_os_str(), junk.as_os_str()], 1, "junk.mcap"),
        (vec![p.as_os_str(), missing.as_os_str()], 2, "missing.mcap"),
    ];
    for (args, code, says) in cases {
        let out = cablesim().arg("compare").args(&args).arg("--rrd").arg(&rrd).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.starts_with("x.compare"))
            .collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
    // The message names the keys and how to compare anyway.
    let out = cablesim().arg("compare").arg(&p).arg(&t).arg("--rrd").arg(&rrd).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--any-scene") && err.contains(" is "), "{err}");
}
