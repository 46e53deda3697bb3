//! `cablesim`: the command line.  Parse, convert the flags once into a validated
//! [`RunConfig`], run, report.  Exit codes: 0 completed, 1 diverged or failed, 2 bad input,
//! 130 interrupted.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::{Args, Parser, Subcommand, ValueEnum};

use cablesim::config::{ConfigError, RunConfig, SceneKind};
use cablesim::inner::{InnerSolver, PseudoStep};
use cablesim::model::Law;
use cablesim::runner::{self, Sink, Status};
use cablesim::scenes;
use cablesim::scheme::JAMESON_RK4;
use cablesim::sinks::{McapSink, ProgressSink, RerunSink, RerunTargets, SummarySink};

#[derive(Parser, Debug)]
#[command(
    name = "cablesim",
    version,
    about = "Nonlinear dynamics of a 2D elastic cable (implicit 5-level scheme)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the scenes with their parameters and defaults.
    Scenes,
    /// Run a scene.
    Run(Box<RunArgs>),
    /// Rebuild the Rerun recording of a run from its MCAP archive alone.
    Replay(ReplayArgs),
    /// Validate against the exact transverse-impact solution on a ladder of grids.
    Validate(ValidateArgs),
    /// Write the paper's figures (PNG) into OUT/figures.
    Figures {
        /// Output folder (figures go to OUT/figures).
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Looping study of the pressure impact against viscosity, in parallel.
    Sweep {
        /// Viscosities.
        #[arg(long, value_delimiter = ',', default_value = "1e-4,1.5e-4,2.5e-4,5e-4,1e-3")]
        mu: Vec<f64>,
        /// Steps of each run (default: the paper's horizon).
        #[arg(long, default_value_t = 100_000)]
        steps: u64,
        /// Output folder for sweep.json and sweep.png.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Amplification factors of the integrators and the inner-iteration contraction.
    Stability {
        /// Time step of the inner-iteration report.
        #[arg(long, default_value_t = 5e-4)]
        dt: f64,
        /// Cells of the inner-iteration report.
        #[arg(long, default_value_t = 500)]
        cells: usize,
        /// Viscosity (the table uses mu/dt).
        #[arg(long, default_value_t = 2.5e-4)]
        mu: f64,
        /// Pinned pseudo-time step to examine (the paper's).
        #[arg(long, default_value_t = 1.25e-7)]
        dt_star: f64,
        /// Output folder for stability.json and stability.png.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Benchmarks: work-precision study, throughput, kernel micro-benchmarks, peer rows.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// Print what an MCAP archive holds and a residual-convergence report.
    Inspect {
        /// The archive.
        file: PathBuf,
    },
}

#[derive(Args, Debug)]
struct ValidateArgs {
    /// Cells of the rungs.
    #[arg(long, value_delimiter = ',', default_value = "125,250,500,1000,2000")]
    cells: Vec<usize>,
    /// End speeds.
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.5,1")]
    speeds: Vec<f64>,
    /// Courant number dt/dS.
    #[arg(long, default_value_t = 0.25)]
    courant: f64,
    /// Viscosity on the first rung (scaled with dS unless --fixed-mu).
    #[arg(long, default_value_t = 1e-3)]
    mu: f64,
    /// Keep mu fixed on every rung (the errors then stall at the viscous model error).
    #[arg(long)]
    fixed_mu: bool,
    /// Time integrator.
    #[arg(long, value_enum, default_value = "paper")]
    scheme: SchemeArg,
    /// Generalized-alpha spectral radius at infinity.
    #[arg(long, default_value_t = 0.8)]
    rho_inf: f64,
    /// Output folder for validate.json and validate.png.
    #[arg(long, default_value = "recordings")]
    out: PathBuf,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Error against wall time for every scheme x inner solver (transverse impact, MMS).
    WorkPrecision {
        /// The full profile (minutes) instead of the short one (seconds, for CI).
        #[arg(long)]
        full: bool,
        /// Output folder for work_precision.json and the PNGs.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// The paper's run per inner solver, logging off and default.
    Throughput {
        /// Steps (the paper's 100,000 by default).
        #[arg(long, default_value_t = 100_000)]
        steps: u64,
        /// Repeats (median).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Output folder (the logged runs' files go to a temporary folder).
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
    },
    /// Micro-benchmarks of the hot kernels on a state of the paper's run.
    Kernels {
        /// Steps of the paper's run before timing (4093: second interaction, loops alive).
        #[arg(long, default_value_t = 4093)]
        steps_before: u64,
    },
    /// Hooke transverse-impact rows for the peer comparison (bench/peers/compare.py).
    Peer {
        /// Cells.
        #[arg(long, value_delimiter = ',', default_value = "25,50,100,200,400,800,1600")]
        cells: Vec<usize>,
        /// End speed.
        #[arg(long, default_value_t = 0.5)]
        speed: f64,
        /// Comparison time.
        #[arg(long, default_value_t = 0.4)]
        t_end: f64,
        /// Repeats (median).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Newton tolerance (position-equivalent residual; 1e-15 ..= 1e-3).  The default 1e-7
        /// moves the L1 errors of the rows by at most 0.11 % against a 1e-10 solve.
        #[arg(long, default_value_t = 1e-7)]
        tol: f64,
        /// JSON output.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

#[derive(Args, Debug)]
struct ReplayArgs {
    /// The MCAP archive written by `cablesim run`.
    file: PathBuf,
    /// The recording to write (default: the archive's path with `.replay.rrd`).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Do not write a file (stream only).
    #[arg(long)]
    no_rrd: bool,
    /// Also stream to a spawned Rerun viewer.
    #[arg(long)]
    spawn: bool,
    /// Also stream to a Rerun viewer at this URL.
    #[arg(long)]
    connect: Option<String>,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum SceneArg {
    PressureImpact,
    TransverseImpact,
    Mms,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum LawArg {
    Hooke,
    MooneyRivlin,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum SchemeArg {
    Paper,
    GeneralizedAlpha,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
enum InnerArg {
    Rk4,
    Newton,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// Scene to run (see `cablesim scenes`).
    #[arg(value_enum)]
    scene: SceneArg,
    /// Number of cells N.
    #[arg(long)]
    cells: Option<usize>,
    /// Time step.
    #[arg(long)]
    dt: Option<f64>,
    /// Simulated duration (rounded to whole steps).
    #[arg(long, conflicts_with = "steps")]
    t_end: Option<f64>,
    /// Number of steps.
    #[arg(long)]
    steps: Option<u64>,
    /// Voigt loss coefficient mu.
    #[arg(long)]
    mu: Option<f64>,
    /// Constitutive law.
    #[arg(long, value_enum)]
    law: Option<LawArg>,
    /// Mooney–Rivlin beta (with --law mooney-rivlin).
    #[arg(long)]
    beta: Option<f64>,
    /// End speed of the transverse impact.
    #[arg(long)]
    speed: Option<f64>,
    /// Pressure magnitude |p| (pressure-impact) or amplitude (mms).
    #[arg(long)]
    pressure: Option<f64>,
    /// Pressure patch half-width k in cells (pressure-impact).
    #[arg(long)]
    pressure_half_width: Option<usize>,
    /// Pressure duration n in steps (pressure-impact).
    #[arg(long)]
    pressure_steps: Option<u64>,
    /// Inner solver.
    #[arg(long, value_enum)]
    inner: Option<InnerArg>,
    /// Time integrator: the paper's 5-level formula or generalized-alpha.
    #[arg(long, value_enum)]
    scheme: Option<SchemeArg>,
    /// Generalized-alpha spectral radius at infinity, 0..=1 (default 0.8).
    #[arg(long)]
    rho_inf: Option<f64>,
    /// Inner tolerance on the position-equivalent residual.
    #[arg(long)]
    tol: Option<f64>,
    /// Inner iteration cap.
    #[arg(long)]
    max_inner: Option<u32>,
    /// Pin the pseudo-time step of the RK inner solver (paper: 1.25e-7).
    #[arg(long)]
    dt_star: Option<f64>,
    /// RK stage coefficients a1,a2,a3,a4 (default Jameson's 0.25,0.3333,0.5,1).
    #[arg(long, value_delimiter = ',')]
    rk_alpha: Option<Vec<f64>>,
    /// Turn loop (self-intersection) detection off.
    #[arg(long)]
    no_loops: bool,
    /// Output folder.
    #[arg(long, default_value = "recordings")]
    out: PathBuf,
    /// Run name (file stem); derived from scene and overrides by default.
    #[arg(long)]
    name: Option<String>,
    /// Also write the summary JSON here (it is always written to OUT/NAME.summary.json).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// No human summary on standard output.
    #[arg(long)]
    quiet: bool,
    /// Do not write OUT/NAME.rrd.
    #[arg(long)]
    no_rrd: bool,
    /// Do not write OUT/NAME.mcap.
    #[arg(long)]
    no_mcap: bool,
    /// Also stream to a spawned Rerun viewer (needs `rerun` on PATH).
    #[arg(long)]
    spawn: bool,
    /// Also stream to a Rerun viewer at this URL (rerun+http://HOST:PORT/proxy).
    #[arg(long)]
    connect: Option<String>,
    /// Log the cable shape every K steps (scalar series and events are never decimated).
    #[arg(long, default_value_t = DEFAULT_LOG_EVERY)]
    log_every: u64,
}

use cablesim::sinks::DEFAULT_LOG_EVERY;

fn bad(parameter: &'static str, value: impl ToString, expected: &str) -> ConfigError {
    ConfigError { parameter, value: value.to_string(), expected: expected.to_string() }
}

/// Converts the flags into a configuration (validated by the caller).
fn to_config(a: &RunArgs) -> Result<RunConfig, ConfigError> {
    let scene = match a.scene {
        SceneArg::PressureImpact => SceneKind::PressureImpact,
        SceneArg::TransverseImpact => SceneKind::TransverseImpact,
        SceneArg::Mms => SceneKind::Mms,
    };
    let mut c = RunConfig::defaults(scene);
    if let Some(v) = a.cells {
        c.cells = v;
    }
    if let Some(v) = a.dt {
        c.dt = v;
    }
    if let Some(t) = a.t_end {
        if !(t.is_finite() && t > 0.0) {
            return Err(bad("t-end", t, "expected a finite duration > 0"));
        }
        if !(c.dt.is_finite() && c.dt > 0.0) {
            return Err(bad("dt", c.dt, "expected a finite value in (0, 1]"));
        }
        let k = (t / c.dt).round();
        if !(1.0..=1e9).contains(&k) {
            return Err(bad("t-end", t, "expected t-end / dt in [1, 1e9] steps"));
        }
        c.steps = k as u64;
    }
    if let Some(v) = a.steps {
        c.steps = v;
    }
    if let Some(v) = a.mu {
        c.mu = v;
    }
    match a.law {
        Some(LawArg::Hooke) => c.law = Law::Hooke,
        Some(LawArg::MooneyRivlin) if !matches!(c.law, Law::MooneyRivlin { .. }) => {
            c.law = Law::MooneyRivlin { beta: 0.6 };
        }
        _ => {}
    }
    if let Some(b) = a.beta {
        match &mut c.law {
            Law::MooneyRivlin { beta } => *beta = b,
            Law::Hooke => return Err(bad("beta", b, "beta applies only to --law mooney-rivlin")),
        }
    }
    if let Some(v) = a.speed {
        if scene != SceneKind::TransverseImpact {
            return Err(bad("speed", v, "only the transverse-impact scene has an end speed"));
        }
        c.speed = v;
    }
    if let Some(v) = a.pressure {
        if scene == SceneKind::TransverseImpact {
            return Err(bad("pressure", v, "the transverse-impact scene has no pressure load"));
        }
        c.pressure = v;
    }
    for (flag, given) in [
        ("pressure-half-width", a.pressure_half_width.map(|v| v as u64)),
        ("pressure-steps", a.pressure_steps),
    ] {
        if let (Some(v), true) = (given, scene != SceneKind::PressureImpact) {
            return Err(bad(flag, v, "only the pressure-impact scene has a pressure patch"));
        }
    }
    if let Some(v) = a.pressure_half_width {
        c.pressure_half_width = v;
    }
    if let Some(v) = a.pressure_steps {
        c.pressure_steps = v;
    }
    match a.inner {
        Some(InnerArg::Newton) => c.inner.solver = InnerSolver::Newton,
        Some(InnerArg::Rk4) => {
            c.inner.solver = RunConfig::rk4_default();
            if a.max_inner.is_none() {
                c.inner.max_iter = 200;
            }
        }
        None => {}
    }
    if let Some(v) = a.tol {
        c.inner.tol = v;
    }
    if let Some(v) = a.max_inner {
        c.inner.max_iter = v;
    }
    let rk_only = |flag: &'static str, v: String| bad(flag, v, "applies only to --inner rk4");
    if let Some(v) = a.dt_star {
        match &mut c.inner.solver {
            InnerSolver::Rk4 { dt_star, .. } => *dt_star = PseudoStep::Fixed(v),
            InnerSolver::Newton => return Err(rk_only("dt-star", v.to_string())),
        }
    }
    if let Some(v) = &a.rk_alpha {
        let s = format!("{v:?}");
        match &mut c.inner.solver {
            InnerSolver::Rk4 { alpha, .. } => {
                let arr: [f64; 4] = v
                    .as_slice()
                    .try_into()
                    .map_err(|_| bad("rk-alpha", &s, "expected four comma-separated coefficients"))?;
                *alpha = arr;
            }
            InnerSolver::Newton => return Err(rk_only("rk-alpha", s)),
        }
    }
    match (a.scheme, a.rho_inf) {
        (Some(SchemeArg::GeneralizedAlpha), r) => {
            c.scheme = cablesim::scheme::TimeScheme::GeneralizedAlpha { rho_inf: r.unwrap_or(0.8) }
        }
        (_, Some(r)) => return Err(bad("rho-inf", r, "applies only to --scheme generalized-alpha")),
        _ => {}
    }
    if a.no_loops {
        c.detect_loops = false;
    }
    if !(1..=1_000_000_000).contains(&a.log_every) {
        return Err(bad("log-every", a.log_every, "expected an integer in [1, 1000000000]"));
    }
    c.validate()?;
    Ok(c)
}

fn print_scenes() {
    for s in scenes::catalogue() {
        println!("{}\n  {}", s.kind.name(), s.summary);
        for p in s.params {
            println!("    {:<24} {:<14} {}", p.flag, p.default, p.help);
        }
        println!();
    }
    println!("Rk4 coefficients default to Jameson's {JAMESON_RK4:?}.");
}

fn run_scene(a: RunArgs) -> anyhow::Result<ExitCode> {
    let cfg = match to_config(&a) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let name = a.name.clone().unwrap_or_else(|| cfg.default_name());
    if name.is_empty() || name.contains(['/', '\\']) {
        eprintln!("error: invalid name = {name:?}: expected a non-empty file stem without path separators");
        return Ok(ExitCode::from(2));
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating output folder {}", a.out.display()))?;
    let scenario = scenes::build(&cfg)?;

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let mut summary = SummarySink::default();
    let mut progress = ProgressSink::default();
    let rrd = a.out.join(format!("{name}.rrd"));
    let targets =
        RerunTargets { file: (!a.no_rrd).then(|| rrd.clone()), spawn: a.spawn, connect: a.connect.clone() };
    let want_rerun = targets.file.is_some() || targets.spawn || targets.connect.is_some();
    let mut rerun_sink = RerunSink::new(targets, a.log_every, scenario.reference.clone());
    let mcap = a.out.join(format!("{name}.mcap"));
    let mut mcap_sink = McapSink::new(&mcap, a.log_every);
    let mut sinks: Vec<&mut dyn Sink> = vec![&mut summary];
    if want_rerun {
        sinks.push(&mut rerun_sink);
    }
    if !a.no_mcap {
        sinks.push(&mut mcap_sink);
    }
    if !a.quiet {
        sinks.push(&mut progress);
    }
    let finished = runner::run(&cfg, &name, scenario, &mut sinks, &stop);
    drop(sinks);
    let outcome = finished.outcome;
    let mut summary = summary.summary.context("summary was not produced")?;
    if !a.no_mcap {
        summary.archive_messages = mcap_sink.counts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }
    let json = a.out.join(format!("{name}.summary.json"));
    summary.write_json(&json)?;
    if let Some(p) = &a.summary {
        summary.write_json(p)?;
    }
    if !a.quiet {
        println!(
            "{}: {:?} after {} steps (t = {:.4}) in {:.2} s ({:.0} steps/s)",
            name,
            summary.status,
            summary.steps,
            summary.time,
            summary.wall_seconds,
            summary.steps as f64 / summary.wall_seconds.max(1e-9)
        );
        println!(
            "  stretch {:.4} (step {}) .. {:.4} (step {});  loops formed: {}",
            summary.lambda_min,
            summary.lambda_min_step,
            summary.lambda_max,
            summary.lambda_max_step,
            summary.loops.len()
        );
        println!(
            "  E_T {:.6e} -> {:.6e};  D {:.4e}  W_p {:.4e}  W_b {:.4e};  budget error {:.2e} (max {:.2e}, {:.2e} relative)",
            summary.initial_energy,
            summary.final_energy,
            summary.dissipated,
            summary.pressure_work,
            summary.boundary_work,
            summary.energy_budget_error,
            summary.energy_budget_error_max,
            summary.energy_budget_error_relative
        );
        println!(
            "  inner ({}): {:.2} iterations/step (max {}), final residual max {:.2e}",
            cfg.inner.solver.name(),
            summary.inner_iterations_mean,
            summary.inner_iterations_max,
            summary.final_residual_max
        );
        println!("  summary: {}", json.display());
        if !a.no_rrd {
            println!("  rerun:   {}", rrd.display());
        }
        if !a.no_mcap {
            println!("  mcap:    {}", mcap.display());
        }
    }
    if let Some(e) = finished.sink_error {
        eprintln!("error: output failed: {:#}", anyhow::Error::from(e));
        return Ok(ExitCode::from(1));
    }
    Ok(match outcome.status {
        Status::Completed => ExitCode::SUCCESS,
        Status::Diverged => {
            if let Some(e) = &outcome.error {
                eprintln!("error: run stopped: {e}");
            }
            ExitCode::from(1)
        }
        Status::Interrupted => {
            eprintln!("interrupted after {} steps; outputs are complete up to that step", outcome.steps);
            ExitCode::from(130)
        }
    })
}

fn run_bench(what: BenchCommand) -> anyhow::Result<ExitCode> {
    use cablesim::bench;
    match what {
        BenchCommand::WorkPrecision { full, out } => {
            std::fs::create_dir_all(&out)?;
            let samples =
                bench::work_precision(if full { bench::Profile::Full } else { bench::Profile::Short });
            print!("{}", bench::table(&samples));
            std::fs::write(out.join("work_precision.json"), serde_json::to_string_pretty(&samples)?)?;
            for f in bench::plots(&out, &samples)? {
                println!("wrote {}", f.display());
            }
            let failed = samples.iter().filter(|s| s.failure.is_some()).count();
            println!(
                "{} runs, {failed} failed (a failure is a measured outcome, not an error of the command)",
                samples.len()
            );
        }
        BenchCommand::Throughput { steps, repeats, out } => {
            if !(1..=10_000_000).contains(&steps) || !(1..=100).contains(&repeats) {
                eprintln!(
                    "error: invalid steps = {steps} or repeats = {repeats}: expected 1..=1e7 and 1..=100"
                );
                return Ok(ExitCode::from(2));
            }
            std::fs::create_dir_all(&out)?;
            let tmp = std::env::temp_dir().join(format!("cablesim-bench-{}", std::process::id()));
            std::fs::create_dir_all(&tmp)?;
            let rows = bench::throughput(steps, repeats, &tmp);
            let _ = std::fs::remove_dir_all(&tmp);
            println!(
                "{:<8} {:<8} {:>10} {:>12} {:>13} {:>10}",
                "inner", "logging", "wall s", "steps/s", "ns/node-step", "it/step"
            );
            for r in &rows {
                println!(
                    "{:<8} {:<8} {:>10.3} {:>12.0} {:>13.1} {:>10.3}",
                    r.inner,
                    r.logging,
                    r.wall_seconds,
                    r.steps_per_second,
                    r.ns_per_node_step,
                    r.inner_iterations_per_step
                );
            }
            std::fs::write(out.join("throughput.json"), serde_json::to_string_pretty(&rows)?)?;
        }
        BenchCommand::Kernels { steps_before } => {
            if steps_before > 1_000_000 {
                eprintln!("error: invalid steps-before = {steps_before}: expected at most 1000000");
                return Ok(ExitCode::from(2));
            }
            let k = bench::kernels(steps_before);
            println!("{}", serde_json::to_string_pretty(&k)?);
        }
        BenchCommand::Peer { cells, speed, t_end, repeats, tol, json } => {
            let bad = if let Some(n) = cells.iter().find(|&&n| n < 4) {
                Some(format!("invalid cells = {n}: expected integers >= 4"))
            } else if !(t_end > 0.0 && t_end < 1.0) {
                Some(format!("invalid t-end = {t_end}: expected 0 < t-end < 1 (the exact solution's range)"))
            } else if !(speed > 0.0 && speed < 5.0) {
                Some(format!("invalid speed = {speed}: expected 0 < speed < 5"))
            } else if !(1e-15..=1e-3).contains(&tol) {
                Some(format!("invalid tol = {tol}: expected a number in [1e-15, 1e-3]"))
            } else {
                None
            };
            if let Some(msg) = bad {
                eprintln!("error: {msg}");
                return Ok(ExitCode::from(2));
            }
            let rows = bench::peer(&cells, speed, t_end, repeats, tol);
            print!("{}", bench::table(&rows));
            if let Some(p) = json {
                let flat: Vec<serde_json::Value> = rows
                    .iter()
                    .map(|r| {
                        serde_json::json!({"method": r.method, "cells": r.cells, "dt": r.dt, "l1": r.error,
                            "wall_seconds": r.wall_seconds, "walls": r.walls, "steps": r.steps, "failure": r.failure})
                    })
                    .collect();
                std::fs::write(p, serde_json::to_string_pretty(&flat)?)?;
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn run_stability(
    dt: f64,
    cells: usize,
    mu: f64,
    dt_star: f64,
    out: &std::path::Path,
) -> anyhow::Result<ExitCode> {
    use cablesim::stability;
    for (ok, p, v, e) in [
        (dt.is_finite() && dt > 0.0 && dt <= 1.0, "dt", dt.to_string(), "expected 0 < dt <= 1"),
        ((4..=1_000_000).contains(&cells), "cells", cells.to_string(), "expected 4..=1000000"),
        (mu.is_finite() && (0.0..=10.0).contains(&mu), "mu", mu.to_string(), "expected 0 <= mu <= 10"),
        (dt_star.is_finite() && dt_star > 0.0, "dt-star", dt_star.to_string(), "expected dt-star > 0"),
    ] {
        if !ok {
            eprintln!("error: invalid {p} = {v}: {e}");
            return Ok(ExitCode::from(2));
        }
    }
    let nu = mu / dt;
    let cols = stability::columns(nu);
    let zs: Vec<f64> = (0..=60).map(|k| 10f64.powf(-2.0 + 4.0 * k as f64 / 60.0)).collect();
    let rows = stability::table(&zs, &cols);
    println!("spectral radius per step of W'' = -w^2 W - mu w^2 W' (z = w dt, mu/dt = {nu})");
    print!("{:>8}", "z");
    for (name, ..) in &cols {
        print!(" {name:>22}");
    }
    println!();
    for r in rows.iter().step_by(5) {
        print!("{:>8.3}", r.z);
        for v in &r.radius {
            print!(" {v:>22.8}");
        }
        println!();
    }
    let ds = 1.0 / cells as f64;
    println!("\ngrid modes: z up to 2 dt/dS = {:.3} (dt = {dt}, {cells} cells)", 2.0 * dt / ds);
    let mut inner = Vec::new();
    for scheme in
        [cablesim::scheme::TimeScheme::Paper, cablesim::scheme::TimeScheme::GeneralizedAlpha { rho_inf: 0.8 }]
    {
        let c = stability::inner_contraction(scheme, dt, ds, mu, dt_star);
        println!(
            "inner RK4 ({}): spectrum [{:.4e}, {:.4e}], automatic dt* {:.4e} contracts by {:.4} per iteration; \
             pinned dt* {:.4e}: {:.4}{}",
            c.scheme,
            c.spectrum.0,
            c.spectrum.1,
            c.dt_star_auto,
            c.contraction_auto,
            c.dt_star_pinned,
            c.contraction_pinned,
            if c.contraction_pinned >= 1.0 { " (diverges)" } else { "" }
        );
        inner.push(c);
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let json = serde_json::json!({ "mu_over_dt": nu, "columns": cols.iter().map(|c| c.0.clone()).collect::<Vec<_>>(), "rows": rows, "inner": inner });
    std::fs::write(out.join("stability.json"), serde_json::to_string_pretty(&json)?)?;
    let series: Vec<cablesim::plot::Series> = cols
        .iter()
        .enumerate()
        .map(|(k, (name, ..))| {
            cablesim::plot::line(name.clone(), rows.iter().map(|r| (r.z, r.radius[k])).collect())
        })
        .collect();
    cablesim::plot::draw(
        &out.join("stability.png"),
        &cablesim::plot::Chart {
            x_scale: cablesim::plot::Scale::Log,
            y_range: Some((0.0, 1.1)),
            ..cablesim::plot::Chart::new(
                format!("Spectral radius per step, test equation of a grid mode (mu/dt = {nu})"),
                "w dt",
                "spectral radius",
            )
        },
        &series,
        (1000, 600),
    )?;
    println!("wrote {} and {}", out.join("stability.json").display(), out.join("stability.png").display());
    Ok(ExitCode::SUCCESS)
}

fn run_validate(a: ValidateArgs) -> anyhow::Result<ExitCode> {
    use cablesim::validate;
    let newton = cablesim::inner::InnerOptions { solver: InnerSolver::Newton, tol: 1e-12, max_iter: 30 };
    let mut ladders = validate::default_ladders(newton);
    let mut cells = a.cells.clone();
    cells.sort_unstable();
    cells.dedup();
    let checks_input = [
        (cells.is_empty() || cells[0] < 8, "cells", format!("{:?}", a.cells), "expected cell counts >= 8"),
        (
            !(a.courant.is_finite() && a.courant > 0.0 && a.courant <= 16.0),
            "courant",
            a.courant.to_string(),
            "expected 0 < courant <= 16",
        ),
        (
            !(a.mu.is_finite() && (0.0..=10.0).contains(&a.mu)),
            "mu",
            a.mu.to_string(),
            "expected 0 <= mu <= 10",
        ),
    ];
    for (bad_value, p, v, e) in checks_input {
        if bad_value {
            eprintln!("error: invalid {p} = {v}: {e}");
            return Ok(ExitCode::from(2));
        }
    }
    ladders.retain(|l| a.speeds.contains(&l.speed));
    for &v in &a.speeds {
        for law in [Law::MooneyRivlin { beta: 0.6 }, Law::Hooke] {
            if let Err(e) = cablesim::exact::TransverseImpact::new(law, v, 1.0) {
                eprintln!("error: {e}");
                return Ok(ExitCode::from(2));
            }
            if !ladders.iter().any(|l| l.law == law && l.speed == v) {
                ladders.push(validate::Ladder {
                    law,
                    speed: v,
                    ..validate::default_ladders(newton)[0].clone()
                });
            }
        }
    }
    if !(a.rho_inf.is_finite() && (0.0..=1.0).contains(&a.rho_inf)) {
        eprintln!("error: invalid rho-inf = {}: expected a value in [0, 1]", a.rho_inf);
        return Ok(ExitCode::from(2));
    }
    let scheme = match a.scheme {
        SchemeArg::Paper => cablesim::scheme::TimeScheme::Paper,
        SchemeArg::GeneralizedAlpha => cablesim::scheme::TimeScheme::GeneralizedAlpha { rho_inf: a.rho_inf },
    };
    for l in &mut ladders {
        l.scheme = scheme;
        l.cells = cells.clone();
        l.courant = a.courant;
        l.mu = a.mu;
        l.scale_mu_with_grid = !a.fixed_mu;
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let results = validate::run_ladders(&ladders);
    for (l, r) in ladders.iter().zip(&results) {
        println!("{}", validate::table(l, r));
    }
    let checks = validate::checks(&ladders, &results);
    let mut failed = 0;
    for c in &checks {
        println!("{} {}: {}", if c.passed { "pass" } else { "FAIL" }, c.name, c.detail);
        failed += usize::from(!c.passed);
    }
    let (json, png) = validate::write_outputs(&a.out, &ladders, &results, checks)?;
    println!("wrote {} and {}", json.display(), png.display());
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenes => {
            print_scenes();
            Ok(ExitCode::SUCCESS)
        }
        Command::Run(a) => run_scene(*a),
        Command::Replay(a) => {
            let rrd = a.rrd.clone().unwrap_or_else(|| a.file.with_extension("replay.rrd"));
            let targets =
                RerunTargets { file: (!a.no_rrd).then(|| rrd.clone()), spawn: a.spawn, connect: a.connect };
            let r = cablesim::archive::replay(&a.file, &targets)
                .with_context(|| format!("replaying {}", a.file.display()))?;
            println!(
                "replayed {} steps, {} shapes, {} loop events{}",
                r.steps,
                r.shapes,
                r.loop_events,
                if a.no_rrd { String::new() } else { format!(" into {}", rrd.display()) }
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate(a) => run_validate(a),
        Command::Bench { what } => run_bench(what),
        Command::Stability { dt, cells, mu, dt_star, out } => run_stability(dt, cells, mu, dt_star, &out),
        Command::Sweep { mu, steps, out } => {
            for &m in &mu {
                if !(m.is_finite() && (0.0..=10.0).contains(&m)) {
                    eprintln!("error: invalid mu = {m}: expected a finite value in [0, 10]");
                    return Ok(ExitCode::from(2));
                }
            }
            if !(1..=1_000_000_000).contains(&steps) {
                eprintln!("error: invalid steps = {steps}: expected an integer in [1, 1000000000]");
                return Ok(ExitCode::from(2));
            }
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let studies = cablesim::study::sweep(&mu, steps);
            print!("{}", cablesim::study::table(&studies));
            cablesim::study::write_outputs(&out, &studies)?;
            println!("wrote {} and {}", out.join("sweep.json").display(), out.join("sweep.png").display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Figures { out } => {
            let files = cablesim::figures::write_all(&out.join("figures"))?;
            for f in files {
                println!("wrote {}", f.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Inspect { file } => {
            let report = cablesim::archive::inspect(&file)
                .with_context(|| format!("inspecting {}", file.display()))?;
            print!("{report}");
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
