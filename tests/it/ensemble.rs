//! `cablesim study view` (issue 32): an ensemble's spread against linear response, the
//! recording's entities and views read with Rerun's own reader, and its errors.

use std::path::{Path, PathBuf};
use std::process::Command;

use cablesim::output::ensemble::{self, ViewOptions};

use crate::cli::tempdir;

fn cablesim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cablesim")).args(args).output().unwrap()
}

/// Plans and runs a study of the pressure impact, one point of `replicas` replicas whose
/// pressure is perturbed by `epsilon` (relative), into `dir/name`.
fn study(dir: &Path, name: &str, epsilon: f64, replicas: u64, extra: &str) -> PathBuf {
    let text = format!(
        r#"[study]
name = "{name}"
scene = "pressure-impact"
set = ["numerics.steps=1000", "outputs.log_every=100", "outputs.residuals=false"{extra}]

[grid]
"cable.mu" = [2.5e-4]

[ensemble]
replicas = {replicas}
seed = 3
epsilon = {epsilon:e}
perturb = ["loads.pressure.0.magnitude"]

[qoi]
energy_at = [0.5]

[[qoi.windows]]
name = "load"
start = 0.0
end = 0.1

[[qoi.windows]]
name = "after"
start = 0.1
end = 0.5
"#
    );
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(name);
    for args in [
        vec!["study", "plan", file.to_str().unwrap(), "--out", out.to_str().unwrap()],
        vec!["study", "run", out.to_str().unwrap(), "--quiet"],
        vec!["study", "merge", out.to_str().unwrap()],
    ] {
        let o = cablesim(&args);
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    out
}

/// Before the waves meet (t < 1) the cable responds linearly to the load: replicas whose
/// pressure factors are 1 + eps u_r (the same u_r for one seed) spread in proportion to eps.
/// With eps = 1e-6 and 1e-7 the spread at t = 0.5 (the largest standard deviation of a node's
/// position, 3.1e-7 and 3.1e-8 cable lengths) is in the ratio 10 within 1e-3 (measured
/// 6e-6: the sums are of deviations from one replica, free of cancellation; the quadratic
/// response is eps smaller).
#[test]
fn the_ensemble_spread_is_proportional_to_the_perturbation_before_the_first_interaction() {
    let dir = tempdir("ensemble-linear");
    let o = ViewOptions { max_nodes: 64, every: 1 };
    let mut at_half = Vec::new();
    for (name, eps) in [("e6", 1e-6), ("e7", 1e-7)] {
        let s = study(&dir, name, eps, 4, "");
        let (study_name, points, merged) = cablesim::studies::study::view::points(&s).unwrap();
        assert!(merged.is_ok(), "{merged:?}");
        assert_eq!(points.len(), 1);
        assert_eq!(points[0].replicas.len(), 4);
        let fams: Vec<&str> = points[0].windows.iter().map(|w| w.0.as_str()).collect();
        assert_eq!(fams, ["formed", "loops"]);
        let reports = ensemble::write(&dir.join(format!("{name}.rrd")), &study_name, &points, &o).unwrap();
        assert_eq!(
            (reports[0].drawn, reports[0].shapes, reports[0].skipped.len()),
            (4, 11, 0),
            "{:?}",
            reports[0]
        );
        let spread = &reports[0].spread;
        at_half.push(spread.iter().find(|x| (x.0 - 0.5).abs() < 1e-9).unwrap().1);
        // Identical initial shapes: no spread at t = 0.
        assert_eq!(spread[0], (0.0, 0.0));
    }
    let ratio = at_half[0] / at_half[1];
    assert!((ratio / 10.0 - 1.0).abs() < 1e-3, "spreads {at_half:?}, ratio {ratio}");
}

/// The command writes one recording with a tab per point: the fan of every replica, the mean
/// shape, the loops formed per replica, the intervals and the merged window bands, on `time`;
/// a folder that is not a study is refused (exit 2), one whose runs kept no archive is an
/// error naming why (exit 1), and neither writes a file.
#[test]
fn study_view_draws_every_replica_and_refuses_what_it_cannot_read() {
    let dir = tempdir("ensemble-view");
    let s = study(&dir, "v", 1e-6, 3, "");
    let rrd = dir.join("v.rrd");
    let o = cablesim(&["study", "view", s.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("cable.mu = 0.00025: 3 replicas drawn"));
    let l = crate::viewer::rrd_layout(&rrd);
    let ents = l["entities"].as_object().unwrap();
    for e in [
        "/p0/fan/r0",
        "/p0/fan/r2/loops",
        "/p0/mean",
        "/p0/loops_formed",
        "/p0/ensemble/log10_spread",
        "/p0/ensemble/lam_min/ci_low",
        "/p0/ensemble/E_T/ci_high",
        "/p0/windows/formed/mean",
        "/p0/windows/loops/ci_high",
    ] {
        let t = &ents.get(e).unwrap_or_else(|| panic!("no entity {e} in {:?}", ents.keys()))["timelines"];
        assert_eq!(t, &serde_json::json!(["time"]), "{e}");
    }
    let views = l["views"].as_array().unwrap();
    assert_eq!(views.len(), 8, "{views:?}");

    let bad = [
        (vec!["study", "view", dir.to_str().unwrap()], 2, "not a planned study folder"),
        (vec!["study", "view", s.to_str().unwrap(), "--max-nodes", "1"], 2, "--max-nodes"),
        (vec!["study", "view", s.to_str().unwrap(), "--rrd", dir.to_str().unwrap()], 2, "--rrd"),
    ];
    for (args, code, says) in bad {
        let o = cablesim(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let none = study(&dir, "none", 1e-6, 2, ", \"outputs.mcap=false\"");
    let rrd = dir.join("none.rrd");
    let o = cablesim(&["study", "view", none.to_str().unwrap(), "--rrd", rrd.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no replica's archive could be read") && err.contains(".mcap"), "{err}");
    assert!(!rrd.exists() && !dir.join("none.rrd.part").exists());
}
