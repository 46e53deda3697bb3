//! Validation against the exact transverse-impact solution: a ladder of resolutions at fixed
//! Courant number for each law and end speed, with the errors of the stretch behind the kink,
//! the angle, the kink position and the L1 profile at several times, wall times and observed
//! orders.  Used by `cablesim validate`, by the tests and by the benchmarks.

use std::time::Instant;

use serde::Serialize;

use crate::RunFailure;
use cablesim_core::inner::InnerOptions;
use cablesim_core::model::{Law, PAPER_MOONEY_RIVLIN_BETA};
use cablesim_run::{Recorder, Sink};
use cablesim_scenes::exact::{ImpactErrors, TransverseImpact};
use cablesim_scenes::Scene;

/// One rung of a ladder.
#[derive(Debug, Clone, Serialize)]
pub struct Rung {
    /// Law.
    pub law: Law,
    /// End speed.
    pub speed: f64,
    /// Cells.
    pub cells: usize,
    /// Time step.
    pub dt: f64,
    /// Viscosity.
    pub mu: f64,
    /// Errors at each comparison time.
    pub errors: Vec<ImpactErrors>,
    /// Wall time of the run, seconds.
    pub wall_seconds: f64,
    /// Set when the run failed.
    pub failure: Option<RunFailure>,
}

/// A ladder definition.
#[derive(Debug, Clone)]
pub struct Ladder {
    /// Law.
    pub law: Law,
    /// End speed.
    pub speed: f64,
    /// Viscosity on the first rung's grid, or the viscosity of every rung.
    pub mu: f64,
    /// Scale the viscosity with the cell length, `mu_N = mu * cells[0] / N`: the damping per
    /// step of the highest grid mode, `4 mu Courant / dS`, is then the same on every rung
    /// (the paper's 0.125 for mu = 2.5e-4 at 500 cells), and the viscous smoothing of the
    /// kink, which does not shrink with the grid at fixed mu, vanishes with it.
    pub scale_mu_with_grid: bool,
    /// Courant number dt/dS.
    pub courant: f64,
    /// Cells of each rung.
    pub cells: Vec<usize>,
    /// Comparison times (must be increasing, before the front reaches S = 1).
    pub times: Vec<f64>,
    /// Inner solver.
    pub inner: InnerOptions,
    /// Time integrator.
    pub scheme: cablesim_core::scheme::TimeScheme,
}

/// Runs one rung.
pub fn run_rung(l: &Ladder, cells: usize) -> Rung {
    let dt = l.courant / cells as f64;
    let mu = if l.scale_mu_with_grid { l.mu * l.cells[0] as f64 / cells as f64 } else { l.mu };
    let mut cfg = Scene::paper("transverse-impact");
    cfg.cable.law = l.law;
    cfg.set_end_speed(l.speed);
    cfg.cable.mu = mu;
    cfg.cable.cells = cells;
    cfg.numerics.dt = dt;
    cfg.numerics.inner = l.inner;
    cfg.numerics.scheme = l.scheme;
    cfg.outputs.loops = false;
    let last = *l.times.last().expect("times");
    cfg.numerics.steps = (last / dt).round() as u64;
    let mut rung = Rung {
        law: l.law,
        speed: l.speed,
        cells,
        dt,
        mu,
        errors: Vec::new(),
        wall_seconds: 0.0,
        failure: None,
    };
    let exact = match cablesim_scenes::build(&cfg) {
        Ok(sc) => TransverseImpact::of(&sc)
            .copied()
            .expect("the transverse impact's reference is its exact solution"),
        Err(e) => {
            rung.failure = Some(e.into());
            return rung;
        }
    };
    // The step of each comparison time (at least step 1); on a coarse grid two times can
    // round to one step, so the recorder gets each step once and the errors are indexed by
    // time (one per entry of `l.times`, the same state for times sharing a step).
    let marks: Vec<u64> = l.times.iter().map(|t| ((t / dt).round() as u64).max(1)).collect();
    let mut steps = marks.clone();
    steps.sort_unstable();
    steps.dedup();
    let t0 = Instant::now();
    let mut rec = Recorder::new().states_at(steps);
    let finished = match crate::run(&cfg, &mut [&mut rec as &mut dyn Sink]) {
        Ok(f) => f,
        Err(e) => {
            rung.failure = Some(e.into());
            return rung;
        }
    };
    rung.failure = crate::failure(&finished);
    for m in &marks {
        match rec.states.iter().find(|s| s.step == *m) {
            Some(s) => rung.errors.push(exact.errors(&s.positions, &s.stretch, s.time)),
            // The run stopped before this time (its failure says why).
            None => break,
        }
    }
    rung.wall_seconds = t0.elapsed().as_secs_f64();
    rung
}

/// Runs every rung of every ladder, on all available cores.
pub fn run_ladders(ladders: &[Ladder]) -> Vec<Vec<Rung>> {
    let jobs: Vec<(usize, usize)> =
        ladders.iter().enumerate().flat_map(|(i, l)| l.cells.iter().map(move |&c| (i, c))).collect();
    let rungs = crate::parallel::map(&jobs, |&(i, c)| (i, run_rung(&ladders[i], c)));
    let mut out: Vec<Vec<Rung>> = vec![Vec::new(); ladders.len()];
    for (i, r) in rungs {
        out[i].push(r);
    }
    for v in &mut out {
        v.sort_by_key(|r| r.cells);
    }
    out
}

/// Observed orders between successive rungs of a quantity.
pub fn observed_orders(values: &[f64]) -> Vec<f64> {
    values.windows(2).map(|w| (w[0].abs() / w[1].abs()).log2()).collect()
}

/// A text table of one ladder.
pub fn table(l: &Ladder, rungs: &[Rung]) -> String {
    use std::fmt::Write as _;
    let exact = TransverseImpact::new(l.law, l.speed, 1.0).expect("admissible");
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:?}, V = {}, {:?}, mu = {:e}{}, Courant {}: exact lam1 = {:.6}, theta = {:.4} deg, U = {:.6}",
        l.law,
        l.speed,
        l.scheme,
        l.mu,
        if l.scale_mu_with_grid { format!(" x {}/N", l.cells[0]) } else { String::new() },
        l.courant,
        exact.lam1,
        exact.theta.to_degrees(),
        exact.kink_speed
    );
    let mut head =
        format!("{:>6} {:>9} {:>10} {:>10} {:>10}", "cells", "wall s", "lam1 err", "theta err", "kink err");
    for t in &l.times {
        head += &format!(" {:>10}", format!("L1@{t}"));
    }
    head += &format!(" {:>7}", "order");
    let _ = writeln!(s, "{head}");
    let last: Vec<f64> = rungs.iter().map(|r| r.errors.last().map(|e| e.l1).unwrap_or(f64::NAN)).collect();
    let ord = observed_orders(&last);
    for (k, r) in rungs.iter().enumerate() {
        if let Some(f) = &r.failure {
            let _ = writeln!(s, "{:>6} failed: {f}", r.cells);
            continue;
        }
        let Some(e) = r.errors.last() else {
            let _ = writeln!(s, "{:>6} no state at the comparison times", r.cells);
            continue;
        };
        let mut line = format!(
            "{:>6} {:>9.3} {:>+9.3}% {:>+9.3}% {:>+9.3}%",
            r.cells,
            r.wall_seconds,
            100.0 * e.lam1_rel,
            100.0 * e.theta_rel,
            100.0 * e.kink_rel
        );
        for e in &r.errors {
            line += &format!(" {:>10.3e}", e.l1);
        }
        line += &if k == 0 { format!(" {:>7}", "") } else { format!(" {:>7.3}", ord[k - 1]) };
        let _ = writeln!(s, "{line}");
    }
    s
}

/// The default study: both laws (Hooke, Mooney–Rivlin beta 0.6), end speeds 0.25, 0.5, 1,
/// 125 to 2000 cells at Courant 0.25, viscosity 2.5e-4 on the paper's 500-cell grid scaled
/// with dS (`mu_N = 0.125 / N`), comparisons at t = 0.2, 0.4, 0.6, 0.8.
pub fn default_ladders(inner: InnerOptions) -> Vec<Ladder> {
    let mut v = Vec::new();
    for law in [Law::MooneyRivlin { beta: PAPER_MOONEY_RIVLIN_BETA }, Law::Hooke] {
        for speed in [0.25, 0.5, 1.0] {
            v.push(Ladder {
                law,
                speed,
                mu: 1e-3,
                scale_mu_with_grid: true,
                courant: 0.25,
                cells: vec![125, 250, 500, 1000, 2000],
                times: vec![0.2, 0.4, 0.6, 0.8],
                inner,
                scheme: cablesim_core::scheme::TimeScheme::Paper,
            });
        }
    }
    v
}

/// One stated acceptance check of a validation study.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// What is checked, with its tolerance.
    pub name: String,
    /// Whether it holds.
    pub passed: bool,
    /// The measured value(s).
    pub detail: String,
}

/// The acceptance checks:
/// * every rung ran;
/// * along each ladder, the L1 error at every comparison time and the absolute errors of the
///   stretch, the angle and the kink position fall monotonically with refinement;
/// * at the paper's resolution (500 cells) the angle error is below 2 % (the paper's claim)
///   on every ladder, and below 0.2 % for Mooney–Rivlin beta 0.6 at V = 1 (ten times better).
pub fn checks(ladders: &[Ladder], results: &[Vec<Rung>]) -> Vec<Check> {
    let mut out = Vec::new();
    for (l, rungs) in ladders.iter().zip(results) {
        let tag = format!("{} V={}", l.law.name(), l.speed);
        let failed: Vec<String> =
            rungs.iter().filter_map(|r| r.failure.as_ref().map(|f| f.to_string())).collect();
        out.push(Check {
            name: format!("{tag}: every rung runs"),
            passed: failed.is_empty(),
            detail: failed.join("; "),
        });
        if !failed.is_empty() {
            continue;
        }
        let mut worst = String::new();
        let mut ok = true;
        for k in 0..l.times.len() {
            let e: Vec<f64> = rungs.iter().map(|r| r.errors.get(k).map_or(f64::NAN, |e| e.l1)).collect();
            if !e.windows(2).all(|w| w[1] < w[0]) {
                ok = false;
                worst += &format!("L1@{}: {e:?} ", l.times[k]);
            }
        }
        for (name, f) in [
            ("lam1", (|e: &ImpactErrors| e.lam1_rel) as fn(&ImpactErrors) -> f64),
            ("theta", |e: &ImpactErrors| e.theta_rel),
            ("kink", |e: &ImpactErrors| e.kink_rel),
        ] {
            let e: Vec<f64> =
                rungs.iter().map(|r| r.errors.last().map_or(f64::NAN, |e| f(e).abs())).collect();
            // Errors below 1e-5 relative are at the resolution of the measurement (the
            // median/fit over cells), so a non-decrease there is not a failure.
            if !e.windows(2).all(|w| w[1] < w[0] || w[1] < 1e-5) {
                ok = false;
                worst += &format!("{name}: {e:?} ");
            }
        }
        out.push(Check {
            name: format!("{tag}: errors fall monotonically with refinement"),
            passed: ok,
            detail: worst,
        });
        if let Some(e) = rungs.iter().find(|r| r.cells == 500).and_then(|r| r.errors.last()) {
            let th = 100.0 * e.theta_rel.abs();
            out.push(Check {
                name: format!("{tag}: angle error at 500 cells < 2 % (the paper's)"),
                passed: th < 2.0,
                detail: format!("{th:.4} %"),
            });
            if l.law == (Law::MooneyRivlin { beta: PAPER_MOONEY_RIVLIN_BETA }) && l.speed == 1.0 {
                out.push(Check {
                    name: format!("{tag}: angle error at 500 cells < 0.2 %"),
                    passed: th < 0.2,
                    detail: format!(
                        "theta {th:.4} %, lam1 {:.4} %, kink {:.4} %",
                        100.0 * e.lam1_rel.abs(),
                        100.0 * e.kink_rel.abs()
                    ),
                });
            }
        }
    }
    out
}

/// Everything `validate` writes as JSON.
#[derive(Debug, Serialize)]
pub struct Report<'a> {
    /// Ladders with their rungs.
    pub ladders: Vec<LadderReport<'a>>,
    /// Acceptance checks.
    pub checks: Vec<Check>,
}

/// One ladder in the JSON report.
#[derive(Debug, Serialize)]
pub struct LadderReport<'a> {
    /// Law.
    pub law: Law,
    /// End speed.
    pub speed: f64,
    /// Courant number.
    pub courant: f64,
    /// Exact stretch behind the kink.
    pub exact_lam1: f64,
    /// Exact angle, degrees.
    pub exact_theta_deg: f64,
    /// Exact kink speed.
    pub exact_kink_speed: f64,
    /// Rungs.
    pub rungs: &'a [Rung],
    /// Observed orders of the L1 error at the last time.
    pub l1_orders: Vec<f64>,
}

/// Writes the JSON report and the PNG of L1 error (last time) against cells.
pub fn write_outputs(
    dir: &std::path::Path,
    ladders: &[Ladder],
    results: &[Vec<Rung>],
    checks: Vec<Check>,
) -> Result<(std::path::PathBuf, std::path::PathBuf), cablesim_output::plot::PlotError> {
    let report = Report {
        ladders: ladders
            .iter()
            .zip(results)
            .map(|(l, r)| {
                let e = TransverseImpact::new(l.law, l.speed, 1.0).expect("admissible");
                LadderReport {
                    law: l.law,
                    speed: l.speed,
                    courant: l.courant,
                    exact_lam1: e.lam1,
                    exact_theta_deg: e.theta.to_degrees(),
                    exact_kink_speed: e.kink_speed,
                    rungs: r,
                    l1_orders: observed_orders(
                        &r.iter()
                            .map(|x| x.errors.last().map(|e| e.l1).unwrap_or(f64::NAN))
                            .collect::<Vec<_>>(),
                    ),
                }
            })
            .collect(),
        checks,
    };
    let json = dir.join("validate.json");
    let perr = |m: String| cablesim_output::plot::PlotError { path: json.display().to_string(), message: m };
    std::fs::write(&json, serde_json::to_string_pretty(&report).map_err(|e| perr(e.to_string()))?)
        .map_err(|e| perr(e.to_string()))?;
    let png = dir.join("validate.png");
    let series: Vec<cablesim_output::plot::Series> = ladders
        .iter()
        .zip(results)
        .map(|(l, r)| {
            cablesim_output::plot::marked(
                format!("{} V={}", l.law.name(), l.speed),
                r.iter().filter_map(|x| x.errors.last().map(|e| (x.cells as f64, e.l1))).collect(),
            )
        })
        .collect();
    let t = ladders.first().and_then(|l| l.times.last()).copied().unwrap_or(0.0);
    cablesim_output::plot::draw(
        &png,
        &cablesim_output::plot::Chart::new(
            format!("Transverse impact: L1 profile error at t = {t} (Courant 0.25, mu ~ dS)"),
            "cells N",
            "L1 error of r(S)",
        )
        .log_log(),
        &series,
        (900, 600),
    )?;
    Ok((json, png))
}
