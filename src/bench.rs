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

use crate::config::{RunConfig, SceneKind};
use crate::exact::TransverseImpact;
use crate::inner::{InnerOptions, InnerSolver};
use crate::model::Law;
use crate::scenes::Reference;
use crate::scheme::TimeScheme;
use crate::stepper::Stepper;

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
    pub failure: Option<String>,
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
    /// Label.
    pub fn label(&self) -> String {
        let s = match self.scheme {
            TimeScheme::Paper => "paper".to_string(),
            TimeScheme::GeneralizedAlpha { rho_inf } => format!("g-alpha {rho_inf}"),
        };
        format!("{s} + {}", self.inner.name())
    }
}

/// The four methods: {paper, generalized-alpha 0.8} x {newton, rk4}.
pub fn methods() -> Vec<Method> {
    let mut v = Vec::new();
    for scheme in [TimeScheme::Paper, TimeScheme::GeneralizedAlpha { rho_inf: 0.8 }] {
        for inner in [InnerSolver::Newton, RunConfig::rk4_default()] {
            v.push(Method { scheme, inner });
        }
    }
    v
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `cfg` `repeats` times; the error comes from `error(stepper)` after the last step.
fn measure(
    case: &str,
    method: String,
    cfg: &RunConfig,
    repeats: usize,
    error: impl Fn(&Stepper) -> f64,
) -> Sample {
    let mut walls = Vec::new();
    let mut out = Sample {
        case: case.to_string(),
        method,
        cells: cfg.cells,
        dt: cfg.dt,
        courant: cfg.dt * cfg.cells as f64,
        steps: cfg.steps,
        error: f64::NAN,
        wall_seconds: f64::NAN,
        walls: Vec::new(),
        residual_evals: 0,
        inner_iterations: 0,
        ns_per_node_step: f64::NAN,
        failure: None,
    };
    for _ in 0..repeats.max(1) {
        let sc = match crate::scenes::build(cfg) {
            Ok(s) => s,
            Err(e) => {
                out.failure = Some(e.to_string());
                return out;
            }
        };
        let mut s = Stepper::new(sc.problem, cfg.inner, false);
        let t0 = Instant::now();
        for _ in 0..cfg.steps {
            if let Err(e) = s.step() {
                out.failure = Some(e.to_string());
                return out;
            }
        }
        walls.push(t0.elapsed().as_secs_f64());
        out.error = error(&s);
        out.residual_evals = s.total_residual_evals();
        out.inner_iterations = s.total_inner_iterations();
    }
    out.walls = walls.clone();
    out.wall_seconds = median(walls);
    out.ns_per_node_step = out.wall_seconds * 1e9 / (cfg.cells as f64 * cfg.steps as f64);
    out
}

/// L1 profile error of a transverse-impact state against the exact solution.
pub fn l1_error(exact: &TransverseImpact, s: &Stepper) -> f64 {
    exact.errors(s.positions(), s.stretch(), s.time()).l1
}

/// The transverse-impact configuration of the study: viscosity 0 for generalized-alpha
/// (the exact solution is inviscid); the paper's scheme needs mu > 0 and gets
/// mu = 0.125/N (the paper's 2.5e-4 at 500 cells, scaled with dS as in `validate`).
pub fn impact_config(law: Law, speed: f64, cells: usize, courant: f64, t_end: f64, m: Method) -> RunConfig {
    let mut c = RunConfig::defaults(SceneKind::TransverseImpact);
    c.law = law;
    c.speed = speed;
    c.cells = cells;
    c.dt = courant / cells as f64;
    c.steps = (t_end / c.dt).round() as u64;
    c.scheme = m.scheme;
    c.mu = match m.scheme {
        TimeScheme::Paper => 0.125 / cells as f64,
        TimeScheme::GeneralizedAlpha { .. } => 0.0,
    };
    c.inner = InnerOptions {
        solver: m.inner,
        tol: 1e-10,
        max_iter: if m.inner.name() == "rk4" { 2000 } else { 30 },
    };
    c.detect_loops = false;
    c
}

/// Profiles of the work-precision study.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// A few seconds: checks the command works (CI).
    Short,
    /// Minutes: the README's figures.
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
    let exact = TransverseImpact::new(law, speed, 1.0).expect("admissible");
    for m in methods() {
        for &cn in &courants {
            for &n in &cells {
                let cfg = impact_config(law, speed, n, cn, t_end, m);
                let label = format!("{} Cn {cn}", m.label());
                out.push(measure("transverse-impact hooke V=0.5 t=0.4", label, &cfg, repeats, |s| {
                    l1_error(&exact, s)
                }));
            }
        }
    }
    // Manufactured solution (all terms active), max-norm error at t = 0.5.
    let mms_cells: Vec<usize> = match profile {
        Profile::Short => vec![25, 50],
        Profile::Full => vec![25, 50, 100, 200, 400],
    };
    for m in methods() {
        for &cn in &courants {
            for &n in &mms_cells {
                let mut c = RunConfig::defaults(SceneKind::Mms);
                c.cells = n;
                c.dt = cn / n as f64;
                c.steps = (0.5 / c.dt).round() as u64;
                c.scheme = m.scheme;
                c.inner = InnerOptions { solver: m.inner, tol: 1e-12, max_iter: 2000 };
                let sol = crate::scenes::mms::Manufactured::new(c.law, c.mu, c.pressure);
                let label = format!("{} Cn {cn}", m.label());
                out.push(measure("mms t=0.5", label, &c, repeats, |s| {
                    let n = s.cells();
                    s.positions()
                        .iter()
                        .enumerate()
                        .map(|(i, p)| (p - sol.position(i as f64 / n as f64, s.time())).amax())
                        .fold(0.0, f64::max)
                }));
            }
        }
    }
    out
}

/// Rows for the peer comparison: the Hooke transverse impact at the given cells.
/// Rows of the peer comparison: generalized-alpha at Courant 0.25, 1 and 2 and the paper's
/// scheme at 0.25, all with Newton at tolerance `tol`.
pub fn peer(cells: &[usize], speed: f64, t_end: f64, repeats: usize, tol: f64) -> Vec<Sample> {
    let exact = TransverseImpact::new(Law::Hooke, speed, 1.0).expect("admissible");
    let mut out = Vec::new();
    let ga = Method { scheme: TimeScheme::GeneralizedAlpha { rho_inf: 0.8 }, inner: InnerSolver::Newton };
    let paper = Method { scheme: TimeScheme::Paper, inner: InnerSolver::Newton };
    for (m, cn) in [(ga, 0.25), (ga, 1.0), (ga, 2.0), (paper, 0.25)] {
        for &n in cells {
            let mut cfg = impact_config(Law::Hooke, speed, n, cn, t_end, m);
            // A solve tolerance matched to the accuracy sought (the L1 errors compared are
            // 1e-5 .. 1e-3): at the default 1e-7 Newton mostly stops after one update.
            cfg.inner.tol = tol;
            let label = format!("cablesim {} Cn {cn}", m.label());
            out.push(measure("peer hooke transverse impact", label, &cfg, repeats, |s| l1_error(&exact, s)));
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

/// One PNG per case: error against wall time, one line per method.
pub fn plots(
    dir: &std::path::Path,
    samples: &[Sample],
) -> Result<Vec<std::path::PathBuf>, crate::plot::PlotError> {
    let mut cases: Vec<&str> = samples.iter().map(|s| s.case.as_str()).collect();
    cases.dedup();
    let mut files = Vec::new();
    for (k, case) in cases.iter().enumerate() {
        let mut methods: Vec<&str> =
            samples.iter().filter(|s| s.case == *case).map(|s| s.method.as_str()).collect();
        methods.dedup();
        let series: Vec<crate::plot::Series> = methods
            .iter()
            .map(|m| {
                let mut line = crate::plot::marked(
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
        crate::plot::draw(
            &f,
            &crate::plot::Chart::new(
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

/// Median time of `f` over `batches` batches of `reps` calls, nanoseconds per call.
pub fn time_kernel(batches: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    let mut v = Vec::with_capacity(batches);
    for _ in 0..batches {
        let t0 = Instant::now();
        for _ in 0..reps {
            f();
        }
        v.push(t0.elapsed().as_nanos() as f64 / reps as f64);
    }
    median(v)
}

/// Kernel timings on a state of the paper's run (500 cells, after `steps_before` steps).
#[derive(Debug, Clone, Serialize)]
pub struct KernelTimes {
    /// Cells.
    pub cells: usize,
    /// Residual evaluation, ns.
    pub residual_ns: f64,
    /// Assembly of the block-tridiagonal Newton matrix (cell stiffnesses included), ns.
    pub jacobian_ns: f64,
    /// Twisted block factorisation, ns.
    pub factor_ns: f64,
    /// Forward and back substitution with an existing factorisation, ns.
    pub substitute_ns: f64,
    /// Loop search (x-monotone chains), ns.
    pub loop_search_ns: f64,
    /// Loop search forced onto the uniform grid, ns.
    pub loop_search_grid_ns: f64,
    /// One whole Newton step (all of the above plus bookkeeping), ns.
    pub step_ns: f64,
}

/// Times the kernels.
pub fn kernels(steps_before: u64) -> KernelTimes {
    let cfg = RunConfig::defaults(SceneKind::PressureImpact);
    let sc = crate::scenes::build(&cfg).expect("defaults valid");
    let mut s = Stepper::new(sc.problem, cfg.inner, true);
    for _ in 0..steps_before {
        s.step().expect("the paper's run steps");
    }
    let (b, r) = (31, 200);
    s.bench_prepare();
    let residual_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_residual());
    });
    let jacobian_ns = time_kernel(b, r, || s.bench_assemble());
    let factor_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_factor());
    });
    let substitute_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_substitute());
    });
    let pts = s.positions().to_vec();
    let ds = s.ds();
    let mut f = crate::loops::CrossingFinder::default();
    let loop_search_ns = time_kernel(b, r, || {
        std::hint::black_box(f.find_with(&pts, ds, crate::loops::Strategy::Auto).len());
    });
    let loop_search_grid_ns = time_kernel(b, r, || {
        std::hint::black_box(f.find_with(&pts, ds, crate::loops::Strategy::Grid).len());
    });
    let clone = s.clone();
    // A whole step from the same state each time (cloning it costs a few copies of 500
    // nodes, subtracted).
    let step_ns = time_kernel(b, 20, || {
        let mut c = clone.clone();
        std::hint::black_box(c.step().is_ok());
    }) - time_kernel(b, 20, || {
        std::hint::black_box(clone.clone());
    });
    KernelTimes {
        cells: cfg.cells,
        residual_ns,
        jacobian_ns,
        factor_ns,
        substitute_ns,
        loop_search_ns,
        loop_search_grid_ns,
        step_ns,
    }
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
/// off, each file alone, and the default (both files) into `dir`; wall time is the median of
/// `repeats`.  The RK rows are measured off and default only.
pub fn throughput(steps: u64, repeats: usize, dir: &std::path::Path) -> Vec<Throughput> {
    use crate::runner::Sink;
    use crate::sinks::{McapSink, RerunSink, RerunTargets, DEFAULT_LOG_EVERY};
    let mut out = Vec::new();
    for inner in [InnerSolver::Newton, RunConfig::rk4_default()] {
        let variants: &[&str] =
            if inner.name() == "newton" { &["off", "rrd", "mcap", "default"] } else { &["off", "default"] };
        for &logging in variants {
            let mut cfg = RunConfig::defaults(SceneKind::PressureImpact);
            cfg.steps = steps;
            cfg.inner.solver = inner;
            if inner.name() == "rk4" {
                cfg.inner.max_iter = 200;
            }
            let mut walls = Vec::new();
            let mut iters = 0.0;
            for _ in 0..repeats.max(1) {
                let sc = crate::scenes::build(&cfg).expect("valid");
                let reference = sc.reference.clone();
                let mut rr = RerunSink::new(
                    RerunTargets { file: Some(dir.join("bench.rrd")), ..Default::default() },
                    DEFAULT_LOG_EVERY,
                    reference,
                );
                let mut mc = McapSink::new(&dir.join("bench.mcap"), DEFAULT_LOG_EVERY);
                let mut sinks: Vec<&mut dyn Sink> = Vec::new();
                if logging == "default" || logging == "rrd" {
                    sinks.push(&mut rr);
                }
                if logging == "default" || logging == "mcap" {
                    sinks.push(&mut mc);
                }
                let t0 = Instant::now();
                let f = crate::runner::run(
                    &cfg,
                    "bench",
                    sc,
                    &mut sinks,
                    &std::sync::atomic::AtomicBool::new(false),
                );
                walls.push(t0.elapsed().as_secs_f64());
                iters = f.stepper.total_inner_iterations() as f64 / f.outcome.steps.max(1) as f64;
            }
            let w = median(walls);
            out.push(Throughput {
                inner: inner.name().to_string(),
                logging: logging.to_string(),
                wall_seconds: w,
                steps_per_second: steps as f64 / w,
                ns_per_node_step: w * 1e9 / (steps as f64 * cfg.cells as f64),
                inner_iterations_per_step: iters,
            });
        }
    }
    out
}
