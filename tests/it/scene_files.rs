//! Scenes as files: the built-in scenes are files that reproduce the compiled-in runs, a
//! printed scene reproduces its run, malformed files are refused with the key path, and the
//! new scenes written only as files show what they are for.

use std::process::Command;
use std::sync::atomic::AtomicBool;

use cablesim::run::{self as runner, Recorder, RunOptions, Sink};
use cablesim::scenes::{load, reference::max_error, Scene};

use crate::cli::tempdir;

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

fn summary(dir: &std::path::Path, name: &str) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(format!("{name}.summary.json"))).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("wall_seconds");
    v
}

#[test]
fn a_built_in_name_and_its_file_run_the_same_and_a_printed_scene_reproduces_its_run() {
    let dir = tempdir("scene-files");
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/scenes/pressure-impact.toml");
    for (scene, name) in [("pressure-impact", "by-name"), (file, "by-file")] {
        let out = cablesim()
            .args([
                "run",
                scene,
                "--steps",
                "400",
                "--set",
                "cable.mu=5e-4",
                "--quiet",
                "--no-rrd",
                "--name",
                name,
                "--out",
            ])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let (a, b) = (summary(&dir, "by-name"), summary(&dir, "by-file"));
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("name");
        v
    };
    assert_eq!(strip(a.clone()), strip(b), "the built-in name and its file differ");
    assert_eq!(a["config"]["cable"]["mu"], 5e-4);
    assert_eq!(a["steps"], 400);
    // --print-scene: the resolved scene, itself a scene file that reproduces the run.
    let printed = cablesim()
        .args(["run", "pressure-impact", "--steps", "400", "--set", "cable.mu=5e-4", "--print-scene"])
        .output()
        .unwrap();
    assert!(printed.status.success());
    let path = dir.join("printed.toml");
    std::fs::write(&path, &printed.stdout).unwrap();
    let out = cablesim()
        .args(["run"])
        .arg(&path)
        .args(["--quiet", "--no-rrd", "--name", "printed", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(strip(summary(&dir, "printed")), strip(a), "the printed scene does not reproduce the run");
}

/// Malformed scene files: each refused with exit 2, a message naming the key path (line and
/// column for a syntax error), nothing written, no panic.
#[test]
fn malformed_scene_files_are_refused_with_the_key_path() {
    let dir = tempdir("bad-scenes");
    let good = include_str!("../../examples/scenes/pressure-impact.toml");
    let with = |from: &str, to: &str| {
        assert!(good.contains(from), "{from}");
        good.replacen(from, to, 1)
    };
    let cases: Vec<(&str, String, &[&str])> = vec![
        ("syntax", with("cells = 500", "cells = = 500"), &["TOML syntax error at line 12, column 9"]),
        ("unclosed", with("to = [0.5, 0.0]", "to = [0.5, 0.0"), &["TOML syntax error at line"]),
        (
            "unknown key",
            with("cells = 500", "cels = 500"),
            &["cable", "unknown key `cels`", "did you mean `cells`"],
        ),
        ("unknown table", good.to_string() + "\n[solver]\ntol = 1\n", &["unknown key `solver`"]),
        ("missing key", with("cells = 500\n", ""), &["cable", "missing key `cells`"]),
        ("wrong type", with("cells = 500", "cells = \"many\""), &["cable.cells", "expected a whole number (0 or more), got \"many\""]),
        (
            "cells out of range",
            with("cells = 500", "cells = 2"),
            &["invalid cable.cells = 2", "[4, 1000000]"],
        ),
        ("negative mu", with("mu = 2.5e-4", "mu = -1.0"), &["invalid cable.mu = -1", "[0, 10]"]),
        (
            "beta with hooke",
            with("mu = 2.5e-4", "mu = 2.5e-4\nbeta = 0.5"),
            &["cable", "beta = 0.5 applies only to law"],
        ),
        (
            "unknown law",
            with("law = \"hooke\"", "law = \"rubber\""),
            &["cable.law", "\"rubber\" is not one of"],
        ),
        (
            "dt zero",
            with("[numerics]\ndt = 5e-4", "[numerics]\ndt = 0.0"),
            &["invalid numerics.dt = 0", "(0, 1]"],
        ),
        (
            "steps and t_end",
            with("steps = 100000", "steps = 100000\nt_end = 1.0"),
            &["numerics", "steps or t_end, not both"],
        ),
        (
            "rho_inf with paper",
            with("scheme = \"paper\"", "scheme = \"paper\"\nrho_inf = 0.5"),
            &["numerics", "rho_inf = 0.5 applies only"],
        ),
        (
            "patch outside",
            with("center = 0.5", "center = 1.5"),
            &["invalid loads.pressure[0].center = 1.5", "[0, 1]"],
        ),
        (
            "patch too wide",
            with("half_width_cells = 4", "half_width_cells = 300"),
            &["loads.pressure[0].half_width_cells = 300"],
        ),
        (
            "patch in cells and in length",
            with("half_width_cells = 4", "half_width_cells = 4\nhalf_width = 0.009"),
            &["loads.pressure[0].half_width", "not both"],
        ),
        (
            "patch without a width",
            with("half_width_cells = 4\n", ""),
            &["loads.pressure[0].half_width_cells", "(material length, the same load on every grid)"],
        ),
        (
            "patch length too wide",
            with("half_width_cells = 4", "half_width = 0.6"),
            &["invalid loads.pressure[0].half_width = 0.6", "(0, 0.5]"],
        ),
        (
            "patch length zero",
            with("half_width_cells = 4", "half_width = 0.0"),
            &["invalid loads.pressure[0].half_width = 0", "(0, 0.5]"],
        ),
        (
            "load past the run",
            with("last_step = 10", "last_step = 200000"),
            &["loads.pressure[0].last_step = 200000"],
        ),
        (
            "profile key mismatch",
            with("first_step = 1", "first_step = 1\nstart = 0.0"),
            &["loads.pressure[0].start", "does not apply"],
        ),
        (
            "velocity on a fixed end",
            with("[ends.left]\nkind = \"fixed\"", "[ends.left]\nkind = \"fixed\"\nvelocity = [0.0, 1.0]"),
            &["ends.left.velocity", "does not apply"],
        ),
        (
            "velocity end without velocity",
            with("[ends.left]\nkind = \"fixed\"", "[ends.left]\nkind = \"velocity\""),
            &["ends.left.velocity", "needs"],
        ),
        (
            "path end with one row",
            with("[ends.left]\nkind = \"fixed\"", "[ends.left]\nkind = \"path\"\ntable = [[0.0, -0.5, 0.0]]"),
            &["ends.left.table", "at least 2 rows"],
        ),
        ("arc without bulge", with("shape = \"straight\"", "shape = \"arc\""), &["initial.bulge", "needs"]),
        (
            "polyline csv missing",
            with(
                "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]",
                "shape = \"polyline\"\ncsv = \"nowhere.csv\"",
            ),
            &["nowhere.csv"],
        ),
        (
            "polyline csv too short",
            with(
                "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]",
                "shape = \"polyline\"\ncsv = \"one.csv\"",
            ),
            &["invalid initial.points = 1", "at least 2 points"],
        ),
        (
            "polyline csv non-finite",
            with(
                "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]",
                "shape = \"polyline\"\ncsv = \"nan.csv\"",
            ),
            &["nan.csv, line 2", "non-finite"],
        ),
        (
            "reference contradicts",
            with(
                "name = \"pressure-impact\"",
                "name = \"pressure-impact\"\nreference = \"transverse-impact\"",
            ),
            &["reference", "straight from [0, 0] to [1, 0]"],
        ),
        (
            "free end with nothing to move it",
            good.replace(
                "[[loads.pressure]]\nmagnitude = 3000.0\ncenter = 0.5\nhalf_width_cells = 4\nprofile = \"steps\"\nfirst_step = 1\nlast_step = 10\n",
                "",
            )
            .replace("[ends.right]\nkind = \"fixed\"", "[ends.right]\nkind = \"free\""),
            &["ends.right.kind", "would stay at rest"],
        ),
        (
            "two motions on one end",
            with(
                "[ends.left]\nkind = \"fixed\"",
                "[ends.left]\nkind = \"velocity\"\nvelocity = [0.0, 1.0]\ntable = [[0.0, -0.5, 0.0], [1.0, -0.5, 1.0]]",
            ),
            &["ends.left.table", "does not apply"],
        ),
        (
            "path off the end",
            with(
                "[ends.left]\nkind = \"fixed\"",
                "[ends.left]\nkind = \"path\"\ntable = [[0.0, 0.3, 0.3], [1.0, 0.3, 0.3]]",
            ),
            &["ends.left.table", "the end's initial position (-0.5, 0)"],
        ),
        (
            "patch loading nothing",
            with("center = 0.5\nhalf_width_cells = 4", "center = 0.0\nhalf_width_cells = 0"),
            &["loads.pressure[0].half_width_cells", "loads no interior node"],
        ),
        (
            "arc too flat",
            with("shape = \"straight\"", "shape = \"arc\"\nbulge = 1e-310"),
            &["initial.bulge", "1e-6 <= |bulge| / chord <= 1e6"],
        ),
        (
            "huge coordinates",
            with("from = [-0.5, 0.0]\nto = [0.5, 0.0]", "from = [-1e308, 0.0]\nto = [1e308, 0.0]"),
            &["initial.from", "magnitude at most 1e6"],
        ),
        (
            "catenary without a span",
            good.replace("[[loads.pressure]]\nmagnitude = 3000.0\ncenter = 0.5\nhalf_width_cells = 4\nprofile = \"steps\"\nfirst_step = 1\nlast_step = 10\n", "[loads]\ngravity = [-0.05, 0.0]\n")
                .replace("name = \"pressure-impact\"", "name = \"pressure-impact\"\nreference = \"catenary\""),
            &["reference", "the supports must be apart across gravity"],
        ),
        (
            "unknown archive compression",
            good.to_string() + "\n[outputs]\nmcap_compression = \"gzip\"\n",
            &["outputs.mcap_compression", "\"gzip\" is not one of \"lz4\", \"zstd\""],
        ),
        (
            "gravity not finite",
            good.replace("[[loads.pressure]]", "[loads]\ngravity = [0.0, nan]\n\n[[loads.pressure]]"),
            &["loads.gravity", "finite"],
        ),
    ];
    std::fs::write(dir.join("one.csv"), "x,y\n0.0,0.0\n").unwrap();
    std::fs::write(dir.join("nan.csv"), "x,y\n0.0,nan\n1.0,0.0\n").unwrap();
    assert!(cases.len() >= 15);
    let out_dir = dir.join("out");
    for (what, text, needles) in &cases {
        let path = dir.join(format!("{}.toml", what.replace(' ', "-")));
        std::fs::write(&path, text).unwrap();
        let out = cablesim().arg("run").arg(&path).arg("--out").arg(&out_dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        for n in *needles {
            assert!(err.contains(n), "{what}: {n:?} missing from: {err}");
        }
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    assert!(!out_dir.exists(), "a refused scene wrote files");
    // A bad override and an unknown built-in name.
    for (args, needle) in [
        (&["run", "pressure-impact", "--set", "cable"][..], "expected key.path=value"),
        (&["run", "pressure-impact", "--set", "cable.cels=3"], "did you mean `cells`"),
        (&["run", "pressure-impact", "--set", "loads.pressure.4.center=0.3"], "past the array"),
        (&["run", "no-such-scene"], "no-such-scene"),
        (
            &["run", "pressure-impact", "--mcap-compression", "gzip"],
            "invalid value 'gzip' for '--mcap-compression",
        ),
    ] {
        let out = cablesim().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {needle:?} missing from: {err}");
    }
}

/// Runs a scene through the runner, keeping the final state.
fn final_state(scene: &Scene) -> (Vec<cablesim::core::model::V2>, cablesim::run::Finished) {
    let mut rec = Recorder::new().states_at([scene.numerics.steps]);
    let sc = cablesim::scenes::build(scene).unwrap();
    let f = runner::run(
        scene,
        "t",
        sc,
        &RunOptions::default(),
        &mut [&mut rec as &mut dyn Sink],
        &AtomicBool::new(false),
    );
    assert_eq!(f.outcome.status, runner::Status::Completed, "{:?}", f.outcome.error);
    (rec.states.pop().unwrap().positions, f)
}

/// The hanging cable (released from an arc under gravity, damped) settles to the exact
/// elastic catenary, and the settled shape converges to it at the grid's second order.
/// Measured (t = 200): max-norm errors 2.34e-4, 5.87e-5, 1.47e-5 at 25, 50, 100 cells,
/// orders 1.99, 2.00; kinetic energy at the end below 1e-12 (settled).
#[test]
fn the_hanging_cable_settles_to_the_exact_catenary_at_second_order() {
    let mut errs = Vec::new();
    for n in [25, 50, 100] {
        let mut s = Scene::paper("hanging-cable");
        s.cable.cells = n;
        let (p, f) = final_state(&s);
        let r = f.reference.clone().expect("the catenary is the scene's reference");
        errs.push(max_error(r.as_ref(), &p, 0.0));
        assert!(f.outcome.energy.kinetic < 1e-12, "not settled: kinetic {}", f.outcome.energy.kinetic);
    }
    let orders = crate::common::orders(&errs);
    let table = crate::common::table("cells", &[25.0, 50.0, 100.0], &errs);
    // Second order: the central differences of the static equilibrium; +-0.15 covers the
    // measured 2.00 with room for the remaining transient.
    for o in &orders {
        assert!((o - 2.0).abs() < 0.15, "{table}");
    }
    // The error itself: 1.47e-5 measured at 100 cells (a 30 % margin).
    assert!(errs[2] < 2e-5, "{table}");
}

/// The whip: the shaken end puts work in, and the budget E_T + D - W_b - E_T(0) closes to
/// the time discretisation (measured: 0.49 % of the work done, 2.27); off centre, the pressure
/// impact loses its mirror symmetry and its loops are still tracked.
#[test]
fn the_whip_balances_the_end_work_and_the_off_centre_impact_is_asymmetric() {
    let mut w = Scene::paper("whip");
    w.numerics.steps = 3000;
    let (_, f) = final_state(&w);
    let e = f.outcome.energy;
    assert!(e.boundary_work > 1e-3, "the end did no work: {e:?}");
    assert!(e.budget_error.abs() < 1e-2 * e.boundary_work, "{e:?}");
    let mut o = Scene::paper("off-centre-impact");
    o.numerics.steps = 3000;
    let (p, f) = final_state(&o);
    assert!(crate::common::mirror_error(&p) > 1e-3, "still symmetric");
    assert!(!f.outcome.loops.is_empty(), "no loop tracked");
}

#[test]
fn the_schema_page_names_every_key_of_the_scene_types() {
    let out = cablesim().args(["scenes", "--schema"]).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    // Every key of the fully printed built-in scenes appears in the reference page.
    for b in cablesim::scenes::CATALOGUE {
        let printed = load::to_toml(&Scene::paper(b.name));
        for line in printed.lines().filter(|l| l.contains(" = ")) {
            let key = line.split(" = ").next().unwrap().trim();
            assert!(text.contains(&format!("`{key}`")), "{key} (from {}) is not documented", b.name);
        }
    }
}

/// A free end carries no tension: the natural boundary condition of the discretisation
/// leaves the end cell's tension at O(dS) (half a cell's inertia and weight), so its ratio
/// to the largest tension halves with each refinement; and the energy budget, with the free
/// end doing no work, closes (E_T + D - W_s - E_T(0) against the work of gravity).
/// Measured at t = 2 for 50, 100, 200 cells: ratios 1.04e-2, 5.23e-3, 2.61e-3 (orders 0.995,
/// 1.002); budget error -1.6e-8 of the work of gravity (4.5e-3) on every grid.
#[test]
fn a_free_end_carries_no_tension_and_the_budget_closes() {
    let mut ratios = Vec::new();
    for n in [50, 100, 200] {
        let mut s = Scene::paper("free-end");
        s.cable.cells = n;
        s.numerics.steps = 1000;
        let mut rec = Recorder::new().states_at([1000]);
        let sc = cablesim::scenes::build(&s).unwrap();
        let f = runner::run(
            &s,
            "t",
            sc,
            &RunOptions::default(),
            &mut [&mut rec as &mut dyn Sink],
            &AtomicBool::new(false),
        );
        assert_eq!(f.outcome.status, runner::Status::Completed, "{:?}", f.outcome.error);
        let lam = &rec.states[0].stretch;
        let t_end = lam[n - 1] - 1.0;
        let t_max = lam.iter().fold(0.0f64, |m, l| m.max(l - 1.0));
        ratios.push(t_end.abs() / t_max);
        let e = f.outcome.energy;
        assert!(e.source_work > 1e-3, "gravity did no work: {e:?}");
        // -1.6e-8 of the work measured: the time discretisation's, far below 1e-6.
        assert!(e.budget_error.abs() < 1e-6 * e.source_work, "{e:?}");
        assert_eq!(e.boundary_work, 0.0, "the fixed end and the free end do no work");
        eprintln!(
            "{n} cells: budget error {:.3e} of W_s = {:.4e}",
            e.budget_error / e.source_work,
            e.source_work
        );
    }
    let orders = crate::common::orders(&ratios);
    let table = crate::common::table("cells", &[50.0, 100.0, 200.0], &ratios);
    eprintln!("free-end tension ratio:{table}");
    // First order: the end cell's tension is the half cell's inertia, O(dS).
    for o in &orders {
        assert!((o - 1.0).abs() < 0.2, "{table}");
    }
    // 2.61e-3 measured at 200 cells.
    assert!(ratios[2] < 3.5e-3, "{table}");
}

/// The archive alone says what was run: the resolved scene is attached to it as a file and
/// parses back to the scene of the run.
#[test]
fn the_archive_carries_the_resolved_scene_as_an_attachment() {
    let dir = tempdir("scene-attachment");
    let out = cablesim()
        .args([
            "run",
            "whip",
            "--steps",
            "50",
            "--set",
            "cable.mu=1e-3",
            "--quiet",
            "--no-rrd",
            "--name",
            "w",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let buf = std::fs::read(dir.join("w.mcap")).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let index =
        summary.attachment_indexes.iter().find(|a| a.name == "w.scene.toml").expect("the scene attachment");
    let att = mcap::read::attachment(&buf, index).unwrap();
    let text = std::str::from_utf8(&att.data).unwrap();
    let scene = load::parse(text, "attachment", None, &[]).unwrap();
    let mut expected = Scene::paper("whip");
    expected.cable.mu = 1e-3;
    expected.numerics.steps = 50;
    expected.outputs.rrd = false; // --no-rrd is part of the resolved scene
    assert_eq!(scene, expected);
}

/// A cable at rest whose load starts late (a ramp from t = 1): the watchdog's energy scale
/// has an absolute floor, so the round-off of a budget at rest (E_T(0) ~ 1e-28) is not taken
/// for unexplained growth.  Before the floor this run stopped at step 51 ("E_T + D - W -
/// E_T(0) = 8.6e-22 against a scale of 8.7e-30", blaming the viscosity).
#[test]
fn a_load_that_starts_late_is_not_taken_for_an_instability() {
    let dir = tempdir("late-load");
    let file = dir.join("late.toml");
    let text = include_str!("../../examples/scenes/pressure-impact.toml").replace(
        "profile = \"steps\"\nfirst_step = 1\nlast_step = 10",
        "profile = \"ramp\"\nstart = 1.0\nend = 2.0",
    );
    std::fs::write(&file, text).unwrap();
    let out = cablesim()
        .arg("run")
        .arg(&file)
        .args(["--cells", "100", "--dt", "0.01", "--steps", "300", "--mu", "0.01", "--pressure", "0.1"])
        .args(["--pressure-half-width", "1", "--quiet", "--no-rrd", "--no-mcap", "--name", "late", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = summary(&dir, "late");
    assert_eq!(v["status"], "completed");
    assert!(v["pressure_work"].as_f64().unwrap() > 0.0, "the load acted: {v}");
}

/// Shorthand flags keep what the scene says where they do not change it: `--dt` keeps a
/// horizon given as t_end, `--inner rk4` keeps an rk4 scene's settings, `--scheme
/// generalized-alpha` keeps its rho_inf.
#[test]
fn shorthand_flags_keep_the_scene_s_own_settings() {
    let dir = tempdir("shorthands");
    let print = |args: &[&str]| -> Scene {
        let out = cablesim().args(args).arg("--print-scene").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        load::parse(&String::from_utf8_lossy(&out.stdout), "printed", None, &[]).unwrap()
    };
    // free-end: t_end = 8 at dt 2e-3.
    let s = print(&["run", "free-end", "--dt", "1e-3"]);
    assert_eq!((s.numerics.steps, s.numerics.dt), (8000, 1e-3));
    let text = include_str!("../../examples/scenes/free-end.toml").replace(
        "t_end = 8.0",
        "t_end = 8.0\nscheme = \"generalized-alpha\"\nrho_inf = 0.5\ninner = \"rk4\"\ndt_star = 1e-6\nmax_iter = 5000",
    );
    let file = dir.join("rk.toml");
    std::fs::write(&file, text).unwrap();
    let f = file.to_str().unwrap();
    let s = print(&["run", f, "--inner", "rk4", "--scheme", "generalized-alpha"]);
    assert_eq!(s.numerics.scheme, cablesim::core::scheme::TimeScheme::GeneralizedAlpha { rho_inf: 0.5 });
    assert_eq!(s.numerics.inner.max_iter, 5000);
    assert!(matches!(
        s.numerics.inner.solver,
        cablesim::core::inner::InnerSolver::Rk4 { dt_star: cablesim::core::inner::PseudoStep::Fixed(d), .. } if d == 1e-6
    ));
}

/// A CSV header is a line of words; a mistyped first data row is an error, not a header,
/// and a byte-order mark or comments before the header are fine.
#[test]
fn a_csv_header_is_words_and_a_bad_first_row_is_an_error() {
    let dir = tempdir("csv-header");
    let good = include_str!("../../examples/scenes/pressure-impact.toml").replace(
        "shape = \"straight\"\nfrom = [-0.5, 0.0]\nto = [0.5, 0.0]",
        "shape = \"polyline\"\ncsv = \"shape.csv\"",
    );
    let file = dir.join("poly.toml");
    std::fs::write(&file, &good).unwrap();
    for (csv, ok) in [
        ("\u{feff}# a comment\nx,y\n-0.5,0\n0,0.1\n0.5,0\n", true),
        ("-0.5,0\n0,0.1\n0.5,0\n", true),
        ("-0.5,0;\n0,0.1\n0.5,0\n", false),
    ] {
        std::fs::write(dir.join("shape.csv"), csv).unwrap();
        let out = cablesim().arg("run").arg(&file).args(["--steps", "20", "--print-scene"]).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.success(), ok, "{csv:?}: {err}");
        if ok {
            let s = load::parse(&String::from_utf8_lossy(&out.stdout), "p", None, &[]).unwrap();
            assert_eq!(s.initial.points.as_ref().unwrap().len(), 3, "{csv:?}");
        } else {
            assert!(err.contains("shape.csv, line 1"), "{err}");
        }
    }
}

/// The hanging cable started from its static equilibrium (`[initial.equilibrium]`): Newton on
/// the static residual from the scene's arc, no time stepping.  The start is the discrete
/// equilibrium itself, so its error against the exact elastic catenary is the grid's alone,
/// second order, and the damped settling of the test above reaches the same shape: measured
/// (25, 50, 100 cells) errors 2.34e-4, 5.87e-5, 1.47e-5, as the settled runs; the settled
/// shapes within 1e-9 of it (their remaining transient).
#[test]
fn the_hanging_cable_starts_on_its_discrete_catenary_and_the_settled_run_agrees() {
    use cablesim::core::stepper::InitialHistory;
    let (mut errs, mut gaps) = (Vec::new(), Vec::new());
    for n in [25, 50, 100] {
        let mut s = Scene::paper("hanging-cable");
        s.cable.cells = n;
        let (settled, _) = final_state(&s);
        s.initial.equilibrium = Some(cablesim::scenes::spec::EquilibriumSpec { tol: 1e-12, max_iter: 50 });
        let sc = cablesim::scenes::build(&s).unwrap();
        let InitialHistory::Rest(p) = &sc.problem.initial else { panic!("a start at rest") };
        let r = sc.reference.clone().expect("the catenary is the scene's reference");
        errs.push(max_error(r.as_ref(), p, 0.0));
        gaps.push(p.iter().zip(&settled).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max));
    }
    let orders = crate::common::orders(&errs);
    let table = crate::common::table("cells", &[25.0, 50.0, 100.0], &errs);
    eprintln!("{table}\ngaps to the settled runs: {gaps:?}");
    // Second order to within 0.02: the static solve has no transient to blur it.
    for o in &orders {
        assert!((o - 2.0).abs() < 0.02, "{table}");
    }
    assert!(errs[2] < 1.5e-5, "{table}");
    for g in &gaps {
        assert!(*g < 1e-9, "settled and static shapes differ by {gaps:?}");
    }
}

/// The mistakes a new user makes, each told in the scene's words, with where it is and who
/// gave it: all of a file's mistakes at once, each with its line; a Rust type never named; a
/// mistyped scene name answered with the catalogue and the closest name; an override's bad
/// value blamed on the override, not the file; a flag a scene cannot take is bad input.
#[test]
fn a_file_s_mistakes_are_told_all_at_once_in_the_scene_s_words() {
    let dir = tempdir("all-at-once");
    let good = include_str!("../../examples/scenes/pressure-impact.toml");
    // Three mistakes in three tables: a fractional cell count, a word for a number, a
    // misspelt key, and a step out of range.
    let text = good
        .replacen("cells = 500", "cells = 200.0", 1)
        .replacen("mu = 2.5e-4", "mu = \"abc\"", 1)
        .replacen("\ndt = 5e-4", "\ndt = -1.0", 1)
        + "\n[outputs]\nlog_evry = 10\n";
    assert_ne!(text, good);
    let path = dir.join("three.toml");
    std::fs::write(&path, &text).unwrap();
    let line_of = |needle: &str| text.lines().position(|l| l.starts_with(needle)).unwrap() + 1;
    let out = cablesim().arg("run").arg(&path).arg("--out").arg(dir.join("out")).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for (needle, line) in [
        ("cable.cells: expected a whole number (0 or more), got 200.0", line_of("cells")),
        ("cable.mu: expected a number, got \"abc\"", line_of("mu =")),
        ("unknown key `log_evry` (did you mean `log_every`?)", line_of("log_evry")),
        ("invalid numerics.dt = -1: expected a finite value in (0, 1]", line_of("dt =")),
    ] {
        let at = format!("line {line}, column 1: ");
        assert!(
            err.lines().any(|l| l.contains(&at) && l.contains(needle)),
            "{at}{needle} missing from:\n{err}"
        );
    }
    assert!(err.contains("4 problems"), "{err}");
    for rust in ["usize", "f64", "invalid type", "field"] {
        assert!(!err.contains(rust), "{rust:?} in: {err}");
    }
    assert!(!dir.join("out").exists(), "a refused scene wrote files");
    let refused = |args: &[&str]| {
        let out = cablesim().args(args).arg("--out").arg(dir.join("out")).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = refused(&["run", "drag"]);
    assert!(e.contains("no scene file and no built-in scene") && e.contains("pressure-impact, "), "{e}");
    let e = refused(&["run", "pressure_impact"]);
    assert!(e.contains("did you mean `pressure-impact`?"), "{e}");
    let e = refused(&["run", "pressure-impact", "--set", "cable.mu=abc"]);
    assert!(e.starts_with("error: --set cable.mu=abc: cable.mu: expected a number"), "{e}");
    assert!(!e.contains("pressure-impact.toml"), "the file is not to blame: {e}");
    let e = refused(&["run", "pressure-impact", "--set", "numerics.dt=2"]);
    assert!(e.contains("--set numerics.dt=2: invalid numerics.dt = 2"), "{e}");
    let e = refused(&["run", "whip", "--pressure", "100"]);
    assert!(e.contains("the whip scene has no single pressure patch"), "{e}");
}
