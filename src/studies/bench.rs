//! Benchmarks as commands (`cablesim bench ...`), never timed tests:
//!
//! * `work-precision`: error against wall time for each scheme x inner solver on the
//!   transverse impact (exact solution) and the manufactured solution, sweeping cells and
//!   Courant number; wall time is the median of repeated runs;
//! * `throughput`: the paper's run (500 cells, 100,000 steps) per inner solver, logging off
//!   and with the default logging;
//! * `kernels`: micro-benchmarks of the hot kernels (residual, Jacobian + block solve, loop
//!   search) on a state of the paper's run, median of timed batches;
//! * `peer`: the Hooke transverse-impact rows the peer comparison script
//!   (`bench/peers/compare.py`) sets beside MoorDyn and a scipy method of lines.

use std::time::Instant;

use serde::Serialize;

pub use crate::kernels::{kernels, time_kernel, KernelTimes};
use crate::RunFailure;
use cablesim_core::inner::{
    InnerOptions, InnerSolver, DEFAULT_JACOBIAN_AGE, NEWTON_DEFAULT_MAX_ITER, RK4_DEFAULT_MAX_ITER,
};
use cablesim_core::model::Law;
use cablesim_core::scheme::{TimeScheme, DEFAULT_RHO_INF};
use cablesim_core::stepper::Stepper;
use cablesim_scenes::reference::{l1_error, max_error, Reference};
use cablesim_scenes::Scene;

/// One measured run.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    /// Case name.
    pub case: String,
    /// Method: scheme + inner solver (+ settings).
    pub method: String,
    /// Cells.
    pub cells: usize,
    /// Time step.
    pub dt: f64,
    /// Courant number dt/dS.
    pub courant: f64,
    /// Steps.
    pub steps: u64,
    /// Error (L1 profile error for the transverse impact, max-norm for the MMS).
    pub error: f64,
    /// Median wall time of the step loop, seconds.
    pub wall_seconds: f64,
    /// Every repeat's wall time, seconds (the peer script takes their minimum).
    pub walls: Vec<f64>,
    /// Residual evaluations.
    pub residual_evals: u64,
    /// Inner iterations.
    pub inner_iterations: u64,
    /// Wall time per node and step, nanoseconds.
    pub ns_per_node_step: f64,
    /// Set when the run failed.
    pub failure: Option<RunFailure>,
}

/// A method of the study.
#[derive(Debug, Clone, Copy)]
pub struct Method {
    /// Time scheme.
    pub scheme: TimeScheme,
    /// Inner solver.
    pub inner: InnerSolver,
}

impl Method {
    /// The inner solver at the studies' tolerance 1e-10 (RK4 with room for 2000 cycles).
    fn inner_options(&self) -> InnerOptions {
        InnerOptions {
            solver: self.inner,
            tol: 1e-10,
            max_iter: match self.inner {
                InnerSolver::Rk4 { .. } => 2000,
                InnerSolver::Newton { .. } => NEWTON_DEFAULT_MAX_ITER,
            },
        }
    }

    /// Label.
    pub fn label(&self) -> String {
        let s = match self.scheme {
            TimeScheme::Paper => "paper".to_string(),
            TimeScheme::GeneralizedAlpha { rho_inf } => format!("g-alpha {rho_inf}"),
            TimeScheme::Leapfrog => return "leapfrog".to_string(),
        };
        format!("{s} + {}", self.inner.label())
    }
}

/// The seven methods: {paper, generalized-alpha 0.8} x {newton (lagged matrix), newton-exact,
/// rk4}, and the leapfrog (which has no inner solver).
pub fn methods() -> Vec<Method> {
    let mut v = Vec::new();
    for scheme in [TimeScheme::Paper, TimeScheme::GeneralizedAlpha { rho_inf: DEFAULT_RHO_INF }] {
        for inner in [InnerSolver::NEWTON, InnerSolver::EXACT_NEWTON, Scene::rk4_default()] {
            v.push(Method { scheme, inner });
        }
    }
    v.push(Method { scheme: TimeScheme::Leapfrog, inner: InnerSolver::NEWTON });
    v
}

/// First quartile, median and third quartile of `v` (not empty).
pub(crate) fn quartiles(mut v: Vec<f64>) -> [f64; 3] {
    v.sort_by(f64::total_cmp);
    let q = |k: usize| v[(k * (v.len() - 1) + 2) / 4];
    [q(1), q(2), q(3)]
}

pub(crate) fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The error of a final state against the scene's reference: the L1 profile error for the
/// transverse impact, the max norm for the manufactured solution.
fn error_against(cfg: &Scene, reference: &dyn Reference, s: &Stepper) -> f64 {
    if cfg.manufactured.is_some() {
        max_error(reference, s.positions(), s.time())
    } else {
        l1_error(reference, s.positions(), s.time())
    }
}

/// Runs `cfg` `repeats` times; the error is that of the last state against the reference.
fn measure(case: &str, method: String, cfg: &Scene, repeats: usize) -> Sample {
    measure_with(case, method, cfg, repeats, |s, reference| {
        reference.map_or(f64::NAN, |r| error_against(cfg, r, s))
    })
}

/// [`measure`] with the error of the last state given by `error` (the stepper and the
/// scene's reference, if any).
fn measure_with(
    case: &str,
    method: String,
    cfg: &Scene,
    repeats: usize,
    error: impl Fn(&Stepper, Option<&dyn Reference>) -> f64,
) -> Sample {
    let mut walls = Vec::new();
    let mut out = Sample {
        case: case.to_string(),
        method,
        cells: cfg.cable.cells,
        dt: cfg.numerics.dt,
        courant: cfg.numerics.dt * cfg.cable.cells as f64,
        steps: cfg.numerics.steps,
        error: f64::NAN,
        wall_seconds: f64::NAN,
        walls: Vec::new(),
        residual_evals: 0,
        inner_iterations: 0,
        ns_per_node_step: f64::NAN,
        failure: None,
    };
    for _ in 0..repeats.max(1) {
        let f = match crate::run(cfg, &mut []) {
            Ok(f) => f,
            Err(e) => {
                out.failure = Some(e.into());
                return out;
            }
        };
        if let Some(e) = crate::failure(&f) {
            out.failure = Some(e);
            return out;
        }
        // The runner's own timer: the step loop alone (the scene's set-up excluded).
        walls.push(f.outcome.wall_seconds);
        let s = f.stepper;
        out.error = error(&s, f.reference.as_deref());
        out.residual_evals = s.total_residual_evals();
        out.inner_iterations = s.total_inner_iterations();
    }
    out.walls = walls.clone();
    out.wall_seconds = median(walls);
    out.ns_per_node_step = out.wall_seconds * 1e9 / (cfg.cable.cells as f64 * cfg.numerics.steps as f64);
    out
}

/// The transverse-impact configuration of the study: viscosity 0 for generalized-alpha
/// (the exact solution is inviscid); the paper's scheme needs mu > 0 and gets
/// mu = 0.125/N (the paper's 2.5e-4 at 500 cells, scaled with dS as in `validate`).
pub fn impact_config(law: Law, speed: f64, cells: usize, courant: f64, t_end: f64, m: Method) -> Scene {
    let mut c = Scene::paper("transverse-impact");
    c.cable.law = law;
    c.set_end_speed(speed);
    c.cable.cells = cells;
    c.numerics.dt = courant / cells as f64;
    c.numerics.steps = (t_end / c.numerics.dt).round() as u64;
    c.numerics.scheme = m.scheme;
    c.cable.mu = match m.scheme {
        TimeScheme::Paper => 0.125 / cells as f64,
        TimeScheme::GeneralizedAlpha { .. } | TimeScheme::Leapfrog => 0.0,
    };
    c.numerics.inner = m.inner_options();
    c.outputs.loops = false;
    c
}

/// Profiles of the work-precision study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// A few seconds: checks the command works (CI).
    Short,
    /// Minutes: the figures of bench/results/HISTORY.md.
    Full,
}

/// The work-precision study.
pub fn work_precision(profile: Profile) -> Vec<Sample> {
    let (cells, courants, repeats): (Vec<usize>, Vec<f64>, usize) = match profile {
        Profile::Short => (vec![50, 100], vec![0.25, 1.0], 1),
        Profile::Full => (vec![100, 200, 400, 800, 1600], vec![0.25, 0.5, 1.0], 3),
    };
    let mut out = Vec::new();
    let law = Law::Hooke;
    let (speed, t_end) = (0.5, 0.4);
    for m in methods() {
        for &cn in &courants {
            for &n in &cells {
                let cfg = impact_config(law, speed, n, cn, t_end, m);
                let label = format!("{} Cn {cn}", m.label());
                out.push(measure("transverse-impact hooke V=0.5 t=0.4", label, &cfg, repeats));
            }
        }
    }
    out.extend(pressure_work_precision(profile, repeats));
    // Manufactured solution (all terms active), max-norm error at t = 0.5.
    let mms_cells: Vec<usize> = match profile {
        Profile::Short => vec![25, 50],
        Profile::Full => vec![25, 50, 100, 200, 400],
    };
    for m in methods() {
        for &cn in &courants {
            for &n in &mms_cells {
                let mut c = Scene::paper("mms");
                c.cable.cells = n;
                c.numerics.dt = cn / n as f64;
                c.numerics.steps = (0.5 / c.numerics.dt).round() as u64;
                c.numerics.scheme = m.scheme;
                c.numerics.inner = InnerOptions { solver: m.inner, tol: 1e-12, max_iter: 2000 };
                let mut cn = cn;
                if m.scheme.is_explicit() {
                    // The MMS's viscosity (mu = 1e-2) puts the leapfrog's limit far below dS:
                    // its Courant number is a fraction of that limit, and at most 0.9 of it
                    // (the manufactured pressure varies in time, so the limit does too).
                    cn = cn.min(0.9);
                    if c.set_courant(cn).is_err() {
                        continue;
                    }
                }
                let label = format!("{} Cn {cn}", m.label());
                out.push(measure("mms t=0.5", label, &c, repeats));
            }
        }
    }
    out
}

/// The paper's pressure impact (500 cells, mu = 2.5e-4) with its load kept in physical time
/// (|p| = 3000 for t in (0, 5e-3], the paper's ten steps of 5e-4, at every dt), up to
/// `T_PRESSURE` = 1, before the first wave interaction (from t ~ 1.46 loops form and the
/// dynamics is chaotic: a pointwise error is then meaningless).
pub fn pressure_scene(dt: f64, m: Method) -> Scene {
    let mut c = Scene::paper("pressure-impact");
    c.numerics.dt = dt;
    c.numerics.steps = (T_PRESSURE / dt).round() as u64;
    c.numerics.scheme = m.scheme;
    c.numerics.inner = m.inner_options();
    // Every level in (0, 5e-3] loaded; the end 1e-9 relatively above 5e-3 so that rounding
    // of k dt never drops the last one.
    let p = &mut c.loads.pressure[0];
    p.profile = cablesim_scenes::spec::ProfileKind::Times;
    p.first_step = None;
    p.last_step = None;
    // From just after t = 0: the initial level carries no load (the leapfrog's first kick
    // uses its acceleration).
    p.start = Some(1e-9);
    p.end = Some(5e-3 * (1.0 + 1e-9));
    c.outputs.loops = false;
    c
}

/// Horizon of the pressure impact's work-precision case.
pub const T_PRESSURE: f64 = 1.0;

/// The pressure impact's work-precision rows: every method at dt = 1e-3 .. 6.25e-5 (the
/// paper's 5e-4 among them), the max-norm position error at t = 1 against a converged
/// reference (the leapfrog at dt = 5e-4/128; it and generalized-alpha at 5e-4/64 differ by
/// the `reference_check` row's error).
pub fn pressure_work_precision(profile: Profile, repeats: usize) -> Vec<Sample> {
    let lf = Method { scheme: TimeScheme::Leapfrog, inner: InnerSolver::NEWTON };
    let reference = |dt: f64, m: Method| -> Option<Vec<cablesim_core::model::V2>> {
        let f = crate::run(&pressure_scene(dt, m), &mut []).ok()?;
        crate::failure(&f).is_none().then(|| f.stepper.positions().to_vec())
    };
    let Some(exact) = reference(5e-4 / 128.0, lf) else { return Vec::new() };
    let max_diff = |p: &[cablesim_core::model::V2]| {
        p.iter().zip(&exact).map(|(a, b)| (a - b).amax()).fold(0.0, f64::max)
    };
    let case = "pressure-impact t=1 (vs converged reference)";
    let mut out = Vec::new();
    let ga = Method {
        scheme: TimeScheme::GeneralizedAlpha { rho_inf: DEFAULT_RHO_INF },
        inner: InnerSolver::NEWTON,
    };
    let against_reference = |s: &Stepper, _: Option<&dyn Reference>| max_diff(s.positions());
    let check = pressure_scene(5e-4 / 64.0, ga);
    out.push(measure_with(case, "reference_check g-alpha 0.8 + newton".into(), &check, 1, against_reference));
    let dts: &[f64] = match profile {
        Profile::Short => &[1e-3, 5e-4],
        Profile::Full => &[1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5],
    };
    for m in methods() {
        for &dt in dts {
            out.push(measure_with(case, m.label(), &pressure_scene(dt, m), repeats, against_reference));
        }
    }
    out
}

/// Rows for the peer comparison: the Hooke transverse impact at the given cells.
/// Rows of the peer comparison: generalized-alpha at Courant 0.25, 1 and 2 and the paper's
/// scheme at 0.25, all with Newton at tolerance `tol`.
pub fn peer(cells: &[usize], speed: f64, t_end: f64, repeats: usize, tol: f64) -> Vec<Sample> {
    let mut out = Vec::new();
    let ga = Method {
        scheme: TimeScheme::GeneralizedAlpha { rho_inf: DEFAULT_RHO_INF },
        inner: InnerSolver::NEWTON,
    };
    let paper = Method { scheme: TimeScheme::Paper, inner: InnerSolver::NEWTON };
    for (m, cn) in [(ga, 0.25), (ga, 1.0), (ga, 2.0), (paper, 0.25)] {
        for &n in cells {
            let mut cfg = impact_config(Law::Hooke, speed, n, cn, t_end, m);
            // A solve tolerance matched to the accuracy sought (the L1 errors compared are
            // 1e-5 .. 1e-3): at the default 1e-7 Newton mostly stops after one update.
            cfg.numerics.inner.tol = tol;
            let label = format!("cablesim {} Cn {cn}", m.label());
            out.push(measure("peer hooke transverse impact", label, &cfg, repeats));
        }
    }
    out
}

/// A text table of samples.
pub fn table(samples: &[Sample]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<36} {:<26} {:>6} {:>9} {:>7} {:>11} {:>10} {:>9} {:>9} {:>10}",
        "case", "method", "cells", "dt", "steps", "error", "wall s", "evals", "inner it", "ns/node-step"
    );
    for x in samples {
        match &x.failure {
            Some(f) => {
                let _ =
                    writeln!(s, "{:<36} {:<26} {:>6} {:>9.2e} FAILED: {f}", x.case, x.method, x.cells, x.dt);
            }
            None => {
                let _ = writeln!(
                    s,
                    "{:<36} {:<26} {:>6} {:>9.2e} {:>7} {:>11.4e} {:>10.4} {:>9} {:>9} {:>10.1}",
                    x.case,
                    x.method,
                    x.cells,
                    x.dt,
                    x.steps,
                    x.error,
                    x.wall_seconds,
                    x.residual_evals,
                    x.inner_iterations,
                    x.ns_per_node_step
                );
            }
        }
    }
    s
}

/// Which method is fastest at which error: per case and per error bound (decades), the
/// method and configuration with the smallest median wall time among the runs at or below
/// that error.
pub fn fastest(samples: &[Sample]) -> String {
    let mut cases: Vec<&str> = samples.iter().map(|s| s.case.as_str()).collect();
    cases.dedup();
    let mut out = String::from("\nFastest at each error (median wall of the step loop):\n");
    for case in cases {
        out += &format!("{case}\n");
        let ok: Vec<&Sample> = samples
            .iter()
            .filter(|s| {
                s.case == case
                    && s.failure.is_none()
                    && s.error.is_finite()
                    && !s.method.starts_with("reference")
            })
            .collect();
        for k in 1..=10 {
            let bound = 10f64.powi(-k);
            let best = ok
                .iter()
                .filter(|s| s.error <= bound)
                .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds));
            let Some(b) = best else { break };
            // The runner-up of another method, for the ratio.
            let family =
                |m: &str| m.split(" Cn ").next().unwrap_or(m).split(" dt ").next().unwrap_or(m).to_string();
            let second = ok
                .iter()
                .filter(|s| s.error <= bound && family(&s.method) != family(&b.method))
                .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds));
            out += &format!(
                "  error <= {bound:.0e}: {} N {} dt {:.3e} ({:.3e}, {:.3e} s){}\n",
                b.method,
                b.cells,
                b.dt,
                b.error,
                b.wall_seconds,
                second.map_or(String::new(), |s| format!(
                    "; next other method {} N {} dt {:.3e} {:.3e} s ({:.1}x)",
                    s.method,
                    s.cells,
                    s.dt,
                    s.wall_seconds,
                    s.wall_seconds / b.wall_seconds
                ))
            );
        }
    }
    out
}

/// One PNG per case: error against wall time, one line per method.
pub fn plots(
    dir: &std::path::Path,
    samples: &[Sample],
) -> Result<Vec<std::path::PathBuf>, cablesim_output::plot::PlotError> {
    let mut cases: Vec<&str> = samples.iter().map(|s| s.case.as_str()).collect();
    cases.dedup();
    let mut files = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        // The reference check is one point of another kind, not a method's line.
        let mut methods: Vec<&str> = samples
            .iter()
            .filter(|s| s.case == *case && !s.method.starts_with("reference"))
            .map(|s| s.method.as_str())
            .collect();
        methods.dedup();
        let series: Vec<cablesim_output::plot::Series> = methods
            .iter()
            .map(|m| {
                let mut line = cablesim_output::plot::marked(
                    m.to_string(),
                    samples
                        .iter()
                        .filter(|s| s.case == *case && s.method == *m && s.failure.is_none())
                        .map(|s| (s.wall_seconds, s.error))
                        .collect(),
                );
                // Pseudo-time RK dashed, Newton solid.
                line.dashed = m.contains("rk4");
                line
            })
            .collect();
        let f = dir.join(format!("work_precision_{k}.png"));
        cablesim_output::plot::draw(
            &f,
            &cablesim_output::plot::Chart::new(
                format!("Work-precision: {case}"),
                "wall time per run, s (median)",
                "error",
            )
            .log_log(),
            &series,
            (1100, 700),
        )?;
        files.push(f);
    }
    Ok(files)
}

/// One throughput measurement of the paper's run.
#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    /// Inner solver.
    pub inner: String,
    /// "off", "rrd" or "mcap" alone, or "default" (both, `--log-every` 50).
    pub logging: String,
    /// Median wall time of the run, seconds.
    pub wall_seconds: f64,
    /// Steps per second.
    pub steps_per_second: f64,
    /// Wall time per node and step, ns.
    pub ns_per_node_step: f64,
    /// Mean inner iterations per step.
    pub inner_iterations_per_step: f64,
}

/// The paper's run (500 cells, `steps` steps, loop detection on) per inner solver, logging
/// off, each file alone, and the default (both files) into `dir`, the files written on an output
/// thread as the command line writes them; wall time is the median of
/// `repeats`.  The RK rows are measured off and default only.
pub fn throughput(steps: u64, repeats: usize, dir: &std::path::Path) -> Vec<Throughput> {
    use cablesim_output::{FileSinks, McapSink, RerunSink, RerunTargets};
    use cablesim_run::{RunOptions, Sink, Threaded};
    let mut out = Vec::new();
    for inner in [InnerSolver::NEWTON, InnerSolver::EXACT_NEWTON, Scene::rk4_default()] {
        let variants: &[&str] = match inner {
            InnerSolver::Newton { jacobian_age: DEFAULT_JACOBIAN_AGE } => &["off", "rrd", "mcap", "default"],
            InnerSolver::Newton { .. } => &["off", "default"],
            InnerSolver::Rk4 { .. } => &["off", "default"],
        };
        for &logging in variants {
            let mut cfg = Scene::paper("pressure-impact");
            cfg.numerics.steps = steps;
            cfg.numerics.inner.solver = inner;
            if let InnerSolver::Rk4 { .. } = inner {
                cfg.numerics.inner.max_iter = RK4_DEFAULT_MAX_ITER;
            }
            let mut walls = Vec::new();
            let mut iters = 0.0;
            for _ in 0..repeats.max(1) {
                let sc = cablesim_scenes::build(&cfg).expect("valid");
                // As the command line writes them: both files on one output thread.
                let rr =
                    RerunSink::new(RerunTargets { file: Some(dir.join("bench.rrd")), ..Default::default() });
                let mc = McapSink::new(&dir.join("bench.mcap"));
                let files = FileSinks {
                    rerun: (logging == "default" || logging == "rrd").then_some(rr),
                    mcap: (logging == "default" || logging == "mcap").then_some(mc),
                };
                let mut threaded = files.any().then(|| Threaded::new(files));
                let mut sinks: Vec<&mut dyn Sink> = Vec::new();
                if let Some(t) = &mut threaded {
                    sinks.push(t);
                }
                let t0 = Instant::now();
                let f = cablesim_run::run(
                    &cfg,
                    "bench",
                    sc,
                    &RunOptions::default(),
                    &mut sinks,
                    &std::sync::atomic::AtomicBool::new(false),
                );
                walls.push(t0.elapsed().as_secs_f64());
                iters = f.stepper.total_inner_iterations() as f64 / f.outcome.steps.max(1) as f64;
            }
            let w = median(walls);
            out.push(Throughput {
                inner: inner.label(),
                logging: logging.to_string(),
                wall_seconds: w,
                steps_per_second: steps as f64 / w,
                ns_per_node_step: w * 1e9 / (steps as f64 * cfg.cable.cells as f64),
                inner_iterations_per_step: iters,
            });
        }
    }
    out
}

/// The rows of the peer comparison as `bench/peers/compare.py` reads them.
pub fn peer_json(rows: &[Sample]) -> serde_json::Value {
    rows.iter()
        .map(|r| {
            serde_json::json!({"method": r.method, "cells": r.cells, "dt": r.dt, "l1": r.error,
                "wall_seconds": r.wall_seconds, "walls": r.walls, "steps": r.steps, "failure": r.failure})
        })
        .collect()
}
