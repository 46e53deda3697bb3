//! Adaptive steps: the paper's scheme keeps its order under a varying step (its history
//! re-spaced at each change), the controller's runs meet their tolerance and converge as it
//! tightens, the resolved main job closes its energy budget, and bad adaptive input is
//! refused before anything is written.

use std::process::Command;

use cablesim::core::scheme::TimeScheme;
use cablesim::core::stepper::Stepper;
use cablesim::scenes::load;
use cablesim::scenes::mms::{self, Manufactured};
use cablesim::scenes::reference::Reference as _;
use cablesim::scenes::Scene;

use crate::cli::tempdir;
use crate::common::{laws, newton, orders, table};

fn scene(name: &str, sets: &[&str]) -> Scene {
    let b = cablesim::scenes::builtin(name).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load::parse(b.text, b.path, None, &sets).unwrap_or_else(|e| panic!("{e}"))
}

/// The manufactured solution's max-norm error at t = 0.4 on 1000 cells (space error ~8e-9,
/// below the time errors here) with the step varying in a cycle of eight: four steps of
/// 1.25 h, four of 0.75 h (the mean h; every cycle ends on a multiple of 8 h).
fn varying_step_error(m: Manufactured, scheme: TimeScheme, h: f64) -> f64 {
    let steps = (0.4 / h).round() as u64;
    let sc = mms::scenario_with(m, 1000, h, steps, scheme);
    let mut s = Stepper::new(sc.problem, newton(1e-12), false).unwrap();
    for k in 0..steps {
        s.set_dt(if k % 8 < 4 { 1.25 * h } else { 0.75 * h }).unwrap();
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    assert!((s.time() - 0.4).abs() < 1e-12, "the cycles end at t = 0.4 ({})", s.time());
    s.positions()
        .iter()
        .enumerate()
        .map(|(i, p)| (p - m.position(i as f64 / 1000.0, s.time())).amax())
        .fold(0.0, f64::max)
}

/// The paper's formula with its history re-spaced at every change of step keeps order 3
/// (the quartic through its five newest levels errs by O(h^5) per change, the formula's own
/// local error), both laws: the order of the fixed-step test (tests/it/orders.rs), with its
/// band.
#[test]
fn the_orders_hold_under_a_varying_step() {
    for law in laws() {
        let m = Manufactured::new(law, 1e-2, 0.5);
        // One rung finer than the fixed-step test: the 1.25 h steps of h = 1/40 are outside
        // the asymptotic range (observed 2.1 there).
        let hs = [1.0 / 80.0, 1.0 / 160.0, 1.0 / 320.0, 1.0 / 640.0];
        let errs: Vec<f64> = hs.iter().map(|&h| varying_step_error(m, TimeScheme::Paper, h)).collect();
        let o = orders(&errs);
        let t = table("h", &hs, &errs);
        assert!(o.iter().all(|p| (2.7..=3.3).contains(p)), "{law:?} orders {o:?}{t}");
    }
}

/// The manufactured scene (200 cells) to t = 0.5 with `scheme`, from a first step `dt`:
/// adaptive at `tol`, or fixed (`tol` = None): (the final positions, steps, the largest
/// accepted estimate).
fn mms_run(scheme: &str, tol: Option<f64>, dt: f64) -> (Vec<cablesim::core::model::V2>, u64, f64) {
    // Inner tolerance 1e-14: a second-order formula accumulates the per-step solve error as
    // steps^2 (8000 steps at 1e-12 would be 6e-5).
    let mut sets = vec![
        format!("numerics.scheme=\"{scheme}\""),
        format!("numerics.dt={dt:e}"),
        "numerics.t_end=0.5".to_string(),
        "numerics.tol=1e-14".to_string(),
    ];
    if let Some(t) = tol {
        sets.push(format!("numerics.adaptive.tol={t:e}"));
    }
    let cfg = scene("mms", &sets.iter().map(String::as_str).collect::<Vec<_>>());
    let sc = cablesim::scenes::build(&cfg).unwrap();
    let steps = sc.steps;
    let mut s = Stepper::new(sc.problem, cfg.numerics.inner, false).unwrap();
    let mut worst = 0.0f64;
    while if tol.is_some() { !s.at_horizon() } else { s.step_count() < steps } {
        let st = s.step().unwrap_or_else(|e| panic!("{e}"));
        worst = worst.max(st.error_estimate.unwrap_or(0.0));
    }
    assert!((s.time() - 0.5).abs() < 1e-12, "{scheme}: the run ends at t_end ({})", s.time());
    (s.positions().to_vec(), s.step_count(), worst)
}

/// Under a tolerance, every accepted step's estimate is within it, and the time error (the
/// distance to a fixed-step run on the same grid, a rung that converges at the scheme's order
/// to well below the errors measured) falls as the tolerance tightens by two decades.  The
/// steps go as tol^(-1/q) (q = 5 for the paper's estimate, 3 for the one-step schemes'):
/// x2.51 and x4.64.  The paper's formula, a multistep formula for a second-order equation,
/// accumulates its local errors as steps^2 / 2 (measured at fixed dt = 1e-3: a local error of
/// 7.8e-12 over 500 steps gives 9.7e-7), so its global error goes as tol^(3/5), x15.8; the
/// one-step schemes' between steps x tol (x21.5) and steps^2 x tol (x4.6).  Measured: paper
/// x12.7 with x2.06 the steps, generalized-alpha x12.2 and x4.62, the leapfrog x6.7 and x4.64
/// (at tolerances 100x tighter: at 1e-7 its stability limit, not the tolerance, sets its step).
/// Bands: a factor 2 around the paper's law, the one-step schemes' two laws, x1.5 the steps.
#[test]
fn adaptive_runs_meet_their_tolerance_and_converge_as_it_tightens() {
    let diff = |a: &[cablesim::core::model::V2], b: &[cablesim::core::model::V2]| {
        a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
    };
    let cases = [
        ("paper", 5.0, 1e-7, 1e-3, 2.5e-4, 100f64.powf(0.6) / 2.0..=100f64.powf(0.6) * 2.0),
        ("generalized-alpha", 3.0, 1e-7, 5e-4, 5e-4 / 16.0, 100f64.powf(1.0 / 3.0)..=100f64.powf(2.0 / 3.0)),
        ("leapfrog", 3.0, 1e-9, 5e-4, 5e-4 / 16.0, 100f64.powf(1.0 / 3.0)..=100f64.powf(2.0 / 3.0)),
    ];
    for (scheme, q, tol, dt, reference_dt, band) in cases {
        let (reference, _, _) = mms_run(scheme, None, reference_dt);
        let (coarse, n_coarse, w_coarse) = mms_run(scheme, Some(tol), dt);
        let (fine, n_fine, w_fine) = mms_run(scheme, Some(tol / 100.0), dt);
        assert!(w_coarse <= tol && w_fine <= tol / 100.0, "{scheme}: estimates {w_coarse:e}, {w_fine:e}");
        let (e_coarse, e_fine) = (diff(&coarse, &reference), diff(&fine, &reference));
        let ratio = e_coarse / e_fine;
        assert!(
            band.contains(&ratio),
            "{scheme}: error {e_coarse:e} ({n_coarse} steps) -> {e_fine:e} ({n_fine} steps): x{ratio:.1}, \
             expected {band:?}"
        );
        let steps = n_fine as f64 / n_coarse as f64;
        let want = 100f64.powf(1.0 / q);
        assert!(
            (want / 1.5..=want * 1.5).contains(&steps),
            "{scheme}: steps x{steps:.2}, expected {want:.2}"
        );
    }
}

fn cablesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cablesim"))
}

/// The resolved main job (the paper's load in time, tolerance 1e-8) closes the energy budget
/// to under 1 % of the pressure work over the whole run, which the fixed-step main job does
/// not (bench/results/resolved_main_job.json has the table).
#[test]
fn the_resolved_main_job_closes_its_energy_budget_to_one_percent() {
    let dir = tempdir("resolved");
    let out = cablesim()
        .args(["run", "pressure-impact-resolved", "--quiet", "--no-rrd", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| Some(e.ok()?.path()))
        .find(|p| p.to_string_lossy().ends_with(".summary.json"))
        .expect("a summary");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
    let wp = s["pressure_work"].as_f64().unwrap();
    let worst = s["energy_budget_error_max"].as_f64().unwrap();
    assert!(worst < 0.01 * wp, "budget error {worst} against W_p {wp}");
    assert_eq!(s["time"].as_f64(), Some(50.0));
    let z = &s["step_sizes"];
    assert!(z["min"].as_f64().unwrap() < 1e-4 && z["max"].as_f64().unwrap() > 1e-3, "{z}");
}

/// Bad adaptive input: each refused with its key and exit 2, nothing written.
#[test]
fn bad_adaptive_input_is_refused_by_name() {
    let dir = tempdir("bad-adaptive");
    // The main job's file with adaptive steps but its load still in steps; and without t_end.
    let main = cablesim::scenes::builtin("pressure-impact").unwrap().text;
    let in_steps = main.replace("steps = 100000", "t_end = 50.0") + "\n[numerics.adaptive]\ntol = 1e-7\n";
    let no_horizon = cablesim::scenes::builtin("pressure-impact-resolved")
        .unwrap()
        .text
        .replace("t_end = 50.0", "steps = 100");
    std::fs::write(dir.join("in-steps.toml"), in_steps).unwrap();
    std::fs::write(dir.join("no-horizon.toml"), no_horizon).unwrap();
    let (a, b) = (dir.join("in-steps.toml"), dir.join("no-horizon.toml"));
    let (a, b) = (a.to_str().unwrap(), b.to_str().unwrap());
    let cases: [(&[&str], &str); 6] = [
        (&["pressure-impact-resolved", "--set", "numerics.adaptive.tol=0.5"], "numerics.adaptive.tol"),
        (&["pressure-impact-resolved", "--set", "numerics.adaptive.tol=-1"], "numerics.adaptive.tol"),
        (&["pressure-impact-resolved", "--set", "numerics.adaptive.dt_min=1"], "numerics.adaptive.dt_min"),
        (&["pressure-impact-resolved", "--set", "numerics.adaptive.dt_max=1e-5"], "numerics.adaptive.dt_max"),
        (&[a], "a load defined in steps means nothing under numerics.adaptive"),
        (&[b], "numerics.adaptive needs numerics.t_end"),
    ];
    for (args, key) in cases {
        let out_dir = dir.join("out");
        let out = cablesim().arg("run").args(args).arg("--out").arg(&out_dir).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(key), "{args:?}: {err}");
        assert!(!out_dir.exists(), "{args:?} wrote files");
    }
}

/// A step that collapses below `dt_min` stops the run with the step, the time and the
/// estimate that forced it (exit 1), its files written and readable up to there.
#[test]
fn a_collapsing_step_stops_the_run_and_says_where_and_why() {
    let dir = tempdir("collapse");
    // The load needs steps near 1e-5: a minimum of 1e-4 cannot be met.
    let out = cablesim()
        .args(["run", "pressure-impact-resolved", "--set", "numerics.adaptive.dt_min=1e-4", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("the step size collapsed") && text.contains("the error estimate"), "{text}");
    assert!(text.contains("numerics.adaptive.dt_min = 1.000e-4"), "{text}");
    let name = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .find(|f| f.ends_with(".mcap"))
        .expect("an archive");
    let inspect = cablesim().arg("inspect").arg(dir.join(&name)).output().unwrap();
    assert!(inspect.status.success(), "{}", String::from_utf8_lossy(&inspect.stderr));
}

/// A stepper restored from a checkpoint of an adaptive run (through the archive's encoding:
/// the controller's state and the re-spaced levels) continues bit for bit, every scheme, at
/// a checkpoint inside the load (steps shrinking) and one after it (steps growing).
#[test]
fn an_adaptive_run_restored_from_a_checkpoint_continues_bit_for_bit() {
    for scheme in ["paper", "generalized-alpha", "leapfrog"] {
        let cfg = scene(
            "pressure-impact-resolved",
            &[&format!("numerics.scheme=\"{scheme}\""), "numerics.t_end=0.2"],
        );
        let sc = cablesim::scenes::build(&cfg).unwrap();
        for at in [6u64, 150] {
            let mut straight = Stepper::new(sc.problem.clone(), cfg.numerics.inner, true).unwrap();
            let mut first = Stepper::new(sc.problem.clone(), cfg.numerics.inner, true).unwrap();
            for _ in 0..at {
                straight.step().unwrap();
                first.step().unwrap();
            }
            let mut resumed = crate::resume::through_the_archive(&first, sc.problem.clone(), &cfg);
            assert_eq!(
                crate::resume::fingerprint(&resumed),
                crate::resume::fingerprint(&straight),
                "{scheme} at {at}"
            );
            let mut sizes = std::collections::BTreeSet::new();
            while !straight.at_horizon() {
                let a = straight.step().unwrap();
                let b = resumed.step().unwrap();
                sizes.insert(a.dt.to_bits());
                assert_eq!(format!("{a:?}"), format!("{b:?}"), "{scheme} from {at}: step {}", a.step);
            }
            assert!(resumed.at_horizon(), "{scheme}: both end at t_end");
            // The continuation crossed changes of step (the restored controller made them).
            assert!(sizes.len() > 3, "{scheme} from {at}: {} step sizes", sizes.len());
        }
    }
}
