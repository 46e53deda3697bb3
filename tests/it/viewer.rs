//! The Rerun layout a researcher looks at (issue 15), checked on real recordings read with
//! Rerun's own reader (`tests/external/rrd_layout.py`): the layout has a view for what the
//! scene logs and none for what it does not, the per-iteration residuals stay off the `step`
//! and `time` timelines, the cable is drawn with y up while its data stays in paper
//! coordinates, and the recording starts at the run's real start time.

use std::path::Path;
use std::process::Command;

use cablesim::output::blueprint::{view_names, Layout};

use crate::archive::venv_bin;
use crate::cli::tempdir;

/// Runs `cablesim run ARGS` into a fresh folder and reads its recording's layout.
fn layout_of(tag: &str, args: &[&str]) -> serde_json::Value {
    let dir = tempdir(tag);
    let out = Command::new(env!("CARGO_BIN_EXE_cablesim"))
        .arg("run")
        .args(args)
        .args(["--quiet", "--no-mcap", "--name", "v", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    rrd_layout(&dir.join("v.rrd"))
}

/// What a recording holds, read with Rerun's own reader (`tests/external/rrd_layout.py`).
pub fn rrd_layout(rrd: &Path) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/external/rrd_layout.py");
    let out = Command::new(venv_bin().join("python")).arg(script).arg(rrd).output().unwrap();
    assert!(out.status.success(), "rrd_layout.py: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn entities(l: &serde_json::Value) -> Vec<String> {
    l["entities"].as_object().unwrap().keys().cloned().collect()
}

fn timelines(l: &serde_json::Value, path: &str) -> Vec<String> {
    let t = &l["entities"][path]["timelines"];
    t.as_array()
        .unwrap_or_else(|| panic!("no entity {path}"))
        .iter()
        .map(|v| v.as_str().unwrap().into())
        .collect()
}

fn views(l: &serde_json::Value) -> Vec<String> {
    let mut v: Vec<String> =
        l["views"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().into()).collect();
    v.sort();
    v
}

fn expected_views(layout: &Layout) -> Vec<String> {
    let mut v: Vec<String> = view_names(layout).into_iter().map(String::from).collect();
    v.sort();
    v
}

#[test]
fn a_scene_with_a_reference_shows_it_and_the_residuals_stay_on_their_timeline() {
    let l = layout_of("viewer-ti", &["transverse-impact", "--steps", "120"]);
    let e = entities(&l);
    for p in
        ["/cable/reference", "/reference/l1_error", "/loops/count", "/loops/state", "/solver/convergence"]
    {
        assert!(e.iter().any(|x| x == p), "{p} missing: {e:?}");
    }
    assert_eq!(timelines(&l, "/solver/log10_residual"), ["inner"], "per-iteration residuals on inner only");
    for p in [
        "/solver/log10_final_residual",
        "/solver/iterations",
        "/solver/convergence",
        "/stretch/profile",
        "/accuracy/log10_local_error",
    ] {
        assert_eq!(timelines(&l, p), ["step", "time"], "{p}");
    }
    // y up: a static mirror on `cable`, the positions themselves stay the paper's.
    assert_eq!(l["entities"]["/cable"]["scale"], serde_json::json!([[1.0, -1.0, 1.0]]));
    let layout = Layout::new(true, true, true, 1e-3);
    assert_eq!(views(&l), expected_views(&layout));
    assert_eq!(l["blueprints"], 1, "a file gets one layout, at the end");
    // The real start, not 1970 (2020-01-01 in ns).
    assert!(l["start_time"].as_i64().unwrap() > 1_577_836_800_000_000_000, "{}", l["start_time"]);
}

#[test]
fn a_scene_without_reference_loops_or_residuals_has_no_views_for_them() {
    let l = layout_of(
        "viewer-pi",
        &["pressure-impact", "--steps", "120", "--no-loops", "--set", "outputs.residuals=false"],
    );
    let e = entities(&l);
    for p in ["/cable/reference", "/reference/l1_error", "/loops/count", "/loops/state", "/cable/loops"] {
        assert!(!e.iter().any(|x| x == p), "{p} logged: {e:?}");
    }
    assert!(!e.iter().any(|x| x == "/solver/log10_residual"), "{e:?}");
    // The paper's load: no end work either.
    let layout = Layout { end_work: false, ..Layout::new(false, false, false, 1e-3) };
    let v = views(&l);
    assert_eq!(v, expected_views(&layout));
    assert!(!v.iter().any(|x| x.contains("reference") || x.contains("Loop")), "{v:?}");
}

/// The leapfrog has no inner solver: its recording has no solver entities and its layout no
/// solver views, not even the per-iteration tab (the scene asks for residuals; there are none).
#[test]
fn an_explicit_run_has_no_solver_views_or_entities_but_its_error_estimate() {
    let l =
        layout_of("viewer-lf", &["pressure-impact", "--steps", "120", "--no-loops", "--scheme", "leapfrog"]);
    let e = entities(&l);
    for p in [
        "/solver/iterations",
        "/solver/log10_final_residual",
        "/solver/convergence",
        "/solver/log10_residual",
    ] {
        assert!(!e.iter().any(|x| x == p), "{p} logged: {e:?}");
    }
    // Its local error estimate is logged, on both timelines, and has its own view.
    assert_eq!(timelines(&l, "/accuracy/log10_local_error"), ["step", "time"]);
    let layout = Layout { end_work: false, solver: false, ..Layout::new(false, false, false, 1e-3) };
    assert_eq!(views(&l), expected_views(&layout));
}
