//! The commands: each converts its flags ([`convert`]), calls the library, prints
//! ([`report`]).

pub mod args;
pub mod convert;
pub mod report;
pub mod study;

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;

use cablesim::output::{McapSink, ProgressSink, RerunSink, SummarySink};
use cablesim::run::{self, RunOptions, Sink, Status, CHECKPOINT_EVERY};
use cablesim::studies::{bench, stability, validate};

use args::{BenchCommand, Cli, Command};

/// A rejected flag: the message, exit 2.
pub(crate) fn refused(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Scenes { schema } => {
            if schema {
                print!("{}", include_str!("../../docs/scenes.md"));
            } else {
                report::scenes();
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Run(a) => match convert::run(&a) {
            Ok(req) if req.print_scene => {
                print!("{}", cablesim::scenes::load::to_toml(&req.cfg));
                Ok(ExitCode::SUCCESS)
            }
            Ok(req) => match convert::flush_every(&a) {
                Ok(every) => run_scene(req, every),
                Err(e) => Ok(refused(e)),
            },
            Err(e) => Ok(refused(e)),
        },
        Command::Replay(a) => {
            if let Err(e) = convert::archive_file(&a.file) {
                return Ok(refused(e));
            }
            let (rrd, targets) = convert::replay(&a);
            let r = cablesim::output::archive::replay(&a.file, &targets)
                .with_context(|| format!("replaying {}", a.file.display()))?;
            if let Some(w) = &r.recovery {
                eprintln!("warning: {}: {w}", a.file.display());
            }
            let into = if a.no_rrd { String::new() } else { format!(" into {}", rrd.display()) };
            println!("replayed {} steps, {} shapes, {} loop events{into}", r.steps, r.shapes, r.loop_events);
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate(a) => {
            let ladders = match convert::validate(&a) {
                Ok(l) => l,
                Err(e) => return Ok(refused(e)),
            };
            std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
            let results = validate::run_ladders(&ladders);
            for (l, r) in ladders.iter().zip(&results) {
                println!("{}", validate::table(l, r));
            }
            let checks = validate::checks(&ladders, &results);
            let failed = report::checks(&checks);
            let (json, png) = validate::write_outputs(&a.out, &ladders, &results, checks)?;
            println!("wrote {} and {}", json.display(), png.display());
            Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::from(1) })
        }
        Command::Figures { out } => {
            for f in cablesim::studies::figures::write_all(&out.join("figures"))? {
                println!("wrote {}", f.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Study { what } => study::command(what),
        Command::Sweep { mu, steps, out } => {
            if let Err(e) = convert::sweep(&mu, steps) {
                return Ok(refused(e));
            }
            study::sweep(&mu, steps, &out)
        }
        Command::Stability { dt, cells, mu, dt_star, out } => {
            let c = match convert::stability(dt, cells, mu, dt_star) {
                Ok(c) => c,
                Err(e) => return Ok(refused(e)),
            };
            let r = stability::report(&c);
            report::stability(&c, &r);
            let (json, png) = stability::write_outputs(&out, &r)?;
            println!("wrote {} and {}", json.display(), png.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench { what } => match convert::bench(&what) {
            Ok(()) => run_bench(what),
            Err(e) => Ok(refused(e)),
        },
        Command::Inspect { file } => {
            if let Err(e) = convert::archive_file(&file) {
                return Ok(refused(e));
            }
            let report = cablesim::output::archive::inspect_archive(&file)
                .with_context(|| format!("inspecting {}", file.display()))?;
            print!("{}", report.text);
            if let Some(w) = &report.recovery {
                eprintln!("warning: {}: {w}", file.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Recover(a) => recover(&a),
    }
}

/// `cablesim recover`.
fn recover(a: &args::RecoverArgs) -> anyhow::Result<ExitCode> {
    let (input, output) = match convert::recover(a) {
        Ok(x) => x,
        Err(e) => return Ok(refused(e)),
    };
    let r = cablesim::output::recover::recover(&input, &output)
        .with_context(|| format!("recovering {}", input.display()))?;
    match (&r.out, &r.statement) {
        (Some(out), Some(s)) => {
            eprintln!("warning: {}: {s}", input.display());
            let last = r.last.map(|(s, t)| format!(", last step {s} at t = {t:.6} s")).unwrap_or_default();
            println!("recovered {} messages, {} steps{last} into {}", r.messages, r.steps, out.display());
        }
        _ => println!("{} is complete (footer read): nothing to recover, nothing written", input.display()),
    }
    Ok(ExitCode::SUCCESS)
}

/// `cablesim run`: the scene with its outputs.
fn run_scene(req: convert::RunRequest, flush_every: std::time::Duration) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(&req.out)
        .with_context(|| format!("creating output folder {}", req.out.display()))?;
    let scenario = cablesim::scenes::build(&req.cfg)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed))
            .context("installing the Ctrl-C handler")?;
    }
    let mut summary = SummarySink::default();
    let mut progress = ProgressSink::default();
    let want_rerun = req.rerun.file.is_some() || req.rerun.spawn || req.rerun.connect.is_some();
    let mut rerun_sink = RerunSink::new(req.rerun.clone());
    let mut mcap_sink = req.mcap.as_deref().map(McapSink::new);
    let mut sinks: Vec<&mut dyn Sink> = vec![&mut summary];
    if want_rerun {
        sinks.push(&mut rerun_sink);
    }
    if let Some(m) = &mut mcap_sink {
        sinks.push(m);
    }
    if !req.quiet {
        sinks.push(&mut progress);
    }
    let opts = RunOptions {
        log_every: req.log_every,
        checkpoint_every: CHECKPOINT_EVERY,
        flush_every: Some(flush_every),
    };
    let finished = run::run(&req.cfg, &req.name, scenario, &opts, &mut sinks, &stop);
    drop(sinks);
    let outcome = finished.outcome;
    let mut summary = summary.summary.context("summary was not produced")?;
    // A sink that failed while finishing changed the outcome after the summary took it.
    summary.status = outcome.status;
    summary.error = outcome.error.as_ref().map(|e| e.to_string());
    if let Some(m) = &mcap_sink {
        summary.archive_messages = m.counts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }
    let json = req.out.join(format!("{}.summary.json", req.name));
    summary.write_json(&json)?;
    if let Some(p) = &req.summary {
        summary.write_json(p)?;
    }
    if !req.quiet {
        report::run(&req, &summary, &json);
    }
    if let Some(e) = finished.sink_error {
        eprintln!("error: output failed: {:#}", anyhow::Error::from(e));
        return Ok(ExitCode::from(1));
    }
    Ok(match outcome.status {
        Status::Completed => ExitCode::SUCCESS,
        Status::Diverged | Status::OutputFailed => {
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

/// `cablesim bench ...` (flags already checked).
fn run_bench(what: BenchCommand) -> anyhow::Result<ExitCode> {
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
            std::fs::create_dir_all(&out)?;
            let tmp = std::env::temp_dir().join(format!("cablesim-bench-{}", std::process::id()));
            std::fs::create_dir_all(&tmp)?;
            let rows = bench::throughput(steps, repeats, &tmp);
            let _ = std::fs::remove_dir_all(&tmp);
            report::throughput(&rows);
            std::fs::write(out.join("throughput.json"), serde_json::to_string_pretty(&rows)?)?;
        }
        BenchCommand::Kernels { steps_before } => {
            let k = bench::kernels(steps_before)?;
            println!("{}", serde_json::to_string_pretty(&k)?);
        }
        BenchCommand::Peer { cells, speed, t_end, repeats, tol, json } => {
            let rows = bench::peer(&cells, speed, t_end, repeats, tol);
            print!("{}", bench::table(&rows));
            if let Some(p) = json {
                std::fs::write(p, serde_json::to_string_pretty(&bench::peer_json(&rows))?)?;
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
