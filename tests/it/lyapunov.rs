//! The largest finite-time Lyapunov exponent (`cablesim::studies::lyapunov`) against the
//! two cases where it is known: a uniformly compressed straight Hooke cable, whose exponent
//! is the growth rate of the discrete operator's fastest transverse mode, and a taut cable
//! at small amplitude, whose modes all oscillate (exponent 0).

use cablesim::scenes::load;
use cablesim::studies::growth;
use cablesim::studies::lyapunov::{measure, LyapunovOptions, LyapunovReport};

fn run(cells: usize, lambda0: f64, mu: f64, scheme: &str, dt: f64, steps: u64, eps: f64) -> LyapunovReport {
    let text = growth::scene_text(cells, lambda0, mu, 1, 0.0, dt, steps)
        .replace("scheme = \"paper\"", &format!("scheme = \"{scheme}\""));
    let scene = load::parse(&text, "lyapunov", None, &[]).unwrap_or_else(|e| panic!("{e}"));
    let sc = cablesim::scenes::build(&scene).unwrap();
    let o = LyapunovOptions { eps, ..Default::default() };
    measure(sc.problem, scene.numerics.inner, steps, o).unwrap_or_else(|e| panic!("{e}"))
}

/// A cable held at the chord 0.9 by fixed ends is an equilibrium whose transverse modes grow
/// at the root of sigma^2 + mu k_h^2 sigma - c^2 k_h^2 = 0; the twin, displaced by 1e-7 in a
/// random direction, is soon dominated by the fastest modes, the grid's shortest.  The rate
/// over each renormalisation interval, averaged over the second half of the run, must be
/// within 2 % of the shortest mode's rate (measured 1.5 % low: the three shortest modes grow
/// within 0.7 % of each other and have not separated by sigma t = 27), for the paper's scheme
/// and the leapfrog, inviscid and viscous.  The finite-time exponent carries the start from a
/// static displacement (cosh: ln 2 behind) and the projection on the fastest modes: between
/// 0.9 and 1 of the rate (measured 0.95).  The free twin, displaced by 1e-9 (its per-step
/// changes far above the inner tolerance 1e-14), separates to 1e-2 after
/// ln(1e-2 / 1e-9) = 16.1 e-folds and the start's lag: within 25 % of 16.1 / sigma, and the
/// exponent's predicted horizon within 10 % of the free twin's (measured 8 %).
#[test]
fn on_a_compressed_cable_the_exponent_is_the_fastest_mode_s_growth_rate() {
    for (mu, scheme) in [(0.0, "paper"), (0.0, "leapfrog"), (1e-3, "paper")] {
        let (cells, lambda0) = (40, 0.9);
        let sigma = growth::rate(growth::discrete_k2(cells, cells - 1), lambda0, mu);
        let dt = 0.01 / sigma;
        let steps = (27.0 / sigma / dt).round() as u64;
        let r = run(cells, lambda0, mu, scheme, dt, steps, 1e-9);
        let half = &r.samples[r.samples.len() / 2..];
        let local = half.iter().map(|s| s.local).sum::<f64>() / half.len() as f64;
        let h = r.horizon.expect("the free twin separates");
        let p = r.horizon_predicted.expect("the exponent predicts a horizon");
        eprintln!(
            "mu {mu}, {scheme}: sigma {sigma:.4}, interval rate {local:.4}, ftle {:.4}, horizon {h:.4}, predicted {p:.4} ({:.4})",
            r.ftle_end,
            16.12 / sigma
        );
        assert!((local / sigma - 1.0).abs() < 0.02, "{scheme}, mu {mu}: {local} against {sigma}");
        assert!(r.ftle_end < sigma && r.ftle_end > 0.9 * sigma, "{scheme}, mu {mu}: {}", r.ftle_end);
        assert!((h * sigma / 16.12 - 1.0).abs() < 0.25, "{scheme}, mu {mu}: horizon {h}");
        assert!((p / h - 1.0).abs() < 0.1, "{scheme}, mu {mu}: predicted {p}, free {h}");
    }
}

/// A cable stretched to 1.1 between fixed ends, at rest, displaced by 1e-7: every mode
/// oscillates, the separation stays within a bounded multiple of its start, so the
/// finite-time exponent falls like ln(C) / t.  With the symplectic leapfrog (no viscosity)
/// it must be below 0.03 at t = 20 (against 27 for the compressed cable's fastest mode on the
/// same grid) and below a quarter of its value at t = 5 (measured 0.117, 0.017); with the
/// Voigt viscosity (mu = 1e-3, the paper's scheme) every mode decays: negative.  (The paper's
/// scheme without viscosity shows a small positive exponent that shrinks with dt, 0.2 at
/// dt = 2.5e-3 and 0.03 at 1.25e-3 over t = 20: a weak parasitic growth of its 5-level
/// formula, which this measurement detects and the viscous runs do not have.)
#[test]
fn on_a_taut_cable_at_small_amplitude_the_exponent_tends_to_zero() {
    let dt = 2.5e-3;
    let steps = (20.0 / dt) as u64;
    let r = run(40, 1.1, 0.0, "leapfrog", dt, steps, 1e-9);
    let at = |t: f64| r.samples.iter().find(|s| s.t >= t).unwrap().ftle;
    eprintln!("taut, leapfrog: ftle at t = 5, 10, 20: {:.4} {:.4} {:.4}", at(5.0), at(10.0), r.ftle_end);
    assert!(r.ftle_end.abs() < 0.03, "{}", r.ftle_end);
    assert!(r.ftle_end < 0.25 * at(5.0), "{} {}", at(5.0), r.ftle_end);
    assert!(r.horizon.is_none() && r.horizon_predicted.is_none());
    let viscous = run(40, 1.1, 1e-3, "paper", dt, steps, 1e-9);
    eprintln!("taut, paper, mu 1e-3: ftle {:.4}", viscous.ftle_end);
    assert!(viscous.ftle_end < 0.0, "{}", viscous.ftle_end);
}

/// `cablesim lyapunov` on the main job's first steps writes the JSON (one sample per
/// renormalisation), the plot and a Rerun recording that `rerun rrd verify` accepts, with the
/// three series as entities.
#[test]
fn the_command_writes_the_report_the_plot_and_a_recording_of_the_series() {
    let dir = crate::cli::tempdir("lyapunov-cli");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cablesim"))
        .args(["lyapunov", "pressure-impact", "--steps", "400", "--name", "ly", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ly.lyapunov.json")).unwrap()).unwrap();
    assert_eq!(r["samples"].as_array().unwrap().len(), 40);
    assert!(r["ftle_end"].as_f64().unwrap().is_finite());
    assert!(dir.join("ly.lyapunov.png").metadata().unwrap().len() > 1000);
    let rrd = dir.join("ly.lyapunov.rrd");
    let rerun = crate::archive::venv_bin().join("rerun");
    let v = std::process::Command::new(&rerun).args(["rrd", "verify"]).arg(&rrd).output().unwrap();
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
    let p = std::process::Command::new(&rerun).args(["rrd", "print"]).arg(&rrd).output().unwrap();
    let text = String::from_utf8_lossy(&p.stdout).to_string() + &String::from_utf8_lossy(&p.stderr);
    for e in ["lyapunov/ftle", "lyapunov/interval_rate", "lyapunov/log10_free_separation"] {
        assert!(text.contains(e), "{e} missing from {text}");
    }
}
