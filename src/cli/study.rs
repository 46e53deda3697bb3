//! `cablesim study ...` and `cablesim sweep` (a study of one run per mu): plan, run, Slurm,
//! merge.  Flags are checked in [`super::convert`]; a refused study file exits 2 before
//! anything is written.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use cablesim::run::Status;
use cablesim::studies::study::exec::{self, RunResult, Selection};
use cablesim::studies::study::{converge, merge, plan, slurm, spec};

use super::args::StudyCommand;
use super::{convert, refused};

/// `cablesim study ...`.
pub fn command(what: StudyCommand) -> anyhow::Result<ExitCode> {
    match what {
        StudyCommand::Plan { file, out } => plan_cmd(&file, &out),
        StudyCommand::View { dir, rrd, max_nodes, every } => view_cmd(&dir, rrd, max_nodes, every),
        StudyCommand::Run { dir, jobs, index, shard, quiet } => {
            let (file, runs) = match plan::read_folder(&dir) {
                Ok(x) => x,
                Err(e) => return Ok(refused(format!("{}: not a planned study folder: {e}", dir.display()))),
            };
            let (sel, jobs) = match convert::study_run(jobs, index, shard.as_deref(), runs.len()) {
                Ok(x) => x,
                Err(e) => return Ok(refused(e)),
            };
            run_cmd(&dir, &file, &runs, sel, jobs, quiet)
        }
        StudyCommand::Slurm { dir, partition, time, mem, max_parallel, tasks, submit } => {
            let (_, runs) = match plan::read_folder(&dir) {
                Ok(x) => x,
                Err(e) => return Ok(refused(format!("{}: not a planned study folder: {e}", dir.display()))),
            };
            let bin = std::env::current_exe().context("locating the cablesim binary")?;
            let o = match convert::study_slurm(&partition, &time, &mem, max_parallel, tasks, runs.len(), bin)
            {
                Ok(o) => o,
                Err(e) => return Ok(refused(e)),
            };
            let dir = dir.canonicalize().with_context(|| format!("resolving {}", dir.display()))?;
            let (a, m) = slurm::write_scripts(&dir, runs.len(), &o)?;
            println!(
                "wrote {} ({} runs in {} array tasks) and {}",
                a.display(),
                runs.len(),
                o.tasks,
                m.display()
            );
            if submit {
                let (ja, jm) = slurm::submit(&a, &m)?;
                println!("submitted array job {ja}");
                println!("submitted merge job {jm} (--dependency=afterany:{ja})");
            }
            Ok(ExitCode::SUCCESS)
        }
        StudyCommand::Converge { dir, along, decreasing, show } => {
            converge_cmd(&dir, &along, decreasing, &show)
        }
        StudyCommand::Merge { dir } => {
            let (file, runs) = match plan::read_folder(&dir) {
                Ok(x) => x,
                Err(e) => return Ok(refused(format!("{}: not a planned study folder: {e}", dir.display()))),
            };
            let m = merge::merge(&dir, &file, &runs, source_commit())?;
            report_merge(&m);
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The source commit for the statistics: `CABLESIM_COMMIT`, else the working directory's
/// `git rev-parse HEAD` (None outside a repository).
fn source_commit() -> Option<String> {
    if let Ok(c) = std::env::var("CABLESIM_COMMIT") {
        return Some(c);
    }
    let out = std::process::Command::new("git").args(["rev-parse", "HEAD"]).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn report_merge(m: &merge::Merged) {
    for f in &m.files {
        println!("wrote {}", f.display());
    }
    let r = &m.stats.runs;
    println!(
        "{} runs in the manifest, {} published, {} completed; {} failures listed",
        r["manifest"],
        r["published"],
        r["completed"],
        m.failures.len()
    );
}

fn plan_cmd(file: &Path, out: &Path) -> anyhow::Result<ExitCode> {
    let study = match spec::read(file) {
        Ok(s) => s,
        Err(e) => return Ok(refused(e)),
    };
    let runs = match plan::plan(&study) {
        Ok(r) => r,
        Err(e) => return Ok(refused(e)),
    };
    match plan::write(out, &study, &runs) {
        Ok(()) => {}
        Err(e @ plan::FolderError::Other { .. }) => return Ok(refused(e)),
        Err(e) => return Err(e.into()),
    }
    println!(
        "planned {} runs ({} points x {} replicas) into {}",
        runs.len(),
        study.points.len(),
        study.file.ensemble.replicas,
        out.join(plan::MANIFEST).display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs the selected runs with a progress bar; the exit code says whether all were published.
fn run_cmd(
    dir: &Path,
    file: &spec::StudyFile,
    runs: &[plan::PlannedRun],
    sel: Selection,
    jobs: usize,
    quiet: bool,
) -> anyhow::Result<ExitCode> {
    let stop = super::signals::stop_flag()?;
    let n = runs.iter().filter(|r| sel.takes(r.index)).count();
    let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    if quiet {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta} {msg}")
            .expect("a valid template"),
    );
    let lines = Mutex::new(Vec::new());
    let each = |r: &plan::PlannedRun, res: &Result<RunResult, exec::ExecError>| {
        let line = match res {
            Ok(RunResult::Published { qoi, wall_seconds, takeover }) if qoi.status == Status::Completed => {
                let how = match takeover {
                    exec::Takeover::Resumed => " (resumed from the killed run's checkpoint)",
                    exec::Takeover::Restarted => " (restarted: the killed run left no checkpoint)",
                    exec::Takeover::Fresh => "",
                };
                format!("run {} ({}): completed in {wall_seconds:.2} s{how}", r.index, r.id)
            }
            Ok(RunResult::Published { qoi, .. }) => format!(
                "run {} ({}): {:?}, recorded: {}",
                r.index,
                r.id,
                qoi.status,
                qoi.error.clone().unwrap_or_default()
            ),
            Ok(RunResult::AlreadyDone) => format!("run {} ({}): already published", r.index, r.id),
            Ok(RunResult::Busy) => format!("run {} ({}): running in another process", r.index, r.id),
            Ok(RunResult::Unpublished { status, message }) => {
                format!("run {} ({}): {status:?}, not published: {message}", r.index, r.id)
            }
            Err(e) => format!("run {} ({}): error: {e}", r.index, r.id),
        };
        if !quiet {
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(&line);
            }
        }
        bar.inc(1);
        lines.lock().expect("no panic while locked").push(line);
    };
    let reports = exec::run_many(dir, file, runs, sel, jobs, stop, &each);
    bar.finish_and_clear();
    let mut count = std::collections::BTreeMap::<&str, usize>::new();
    let mut code = ExitCode::SUCCESS;
    for (_, r) in &reports {
        let k = match r {
            Ok(RunResult::Published { qoi, .. }) if qoi.status == Status::Completed => "completed",
            Ok(RunResult::Published { .. }) => "failed (recorded)",
            Ok(RunResult::AlreadyDone) => "already published",
            Ok(RunResult::Busy) => "busy elsewhere",
            Ok(RunResult::Unpublished { status: Status::Interrupted, .. }) => {
                code = ExitCode::from(130);
                "interrupted"
            }
            Ok(RunResult::Unpublished { .. }) | Err(_) => {
                if code == ExitCode::SUCCESS {
                    code = ExitCode::from(1);
                }
                "not published (error)"
            }
        };
        *count.entry(k).or_default() += 1;
    }
    if !quiet {
        let parts: Vec<String> = count.iter().map(|(k, v)| format!("{v} {k}")).collect();
        println!("{} runs selected: {}", reports.len(), parts.join(", "));
    }
    for (_, r) in &reports {
        if let Err(e) = r {
            eprintln!("error: {e}");
        }
    }
    Ok(code)
}

/// `cablesim sweep`: the study of one run per mu in OUT/sweep/, its plot as OUT/sweep.png.
pub fn sweep(mu: &[f64], steps: u64, out: &Path) -> anyhow::Result<ExitCode> {
    let text = cablesim::studies::sweep::study_text(mu, steps);
    let study = match spec::parse(&text, "cablesim sweep", None) {
        Ok(s) => s,
        Err(e) => return Ok(refused(e)),
    };
    let runs = plan::plan(&study)?;
    let dir: PathBuf = out.join("sweep");
    // The folder is the shorthand's own: a different sweep replaces it.
    if let Err(plan::FolderError::Other { .. }) = plan::write(&dir, &study, &runs) {
        std::fs::remove_dir_all(&dir).with_context(|| format!("replacing {}", dir.display()))?;
        plan::write(&dir, &study, &runs)?;
    }
    let code = run_cmd(&dir, &study.file, &runs, Selection::All, cablesim::studies::parallel::cores(), true)?;
    let m = merge::merge(&dir, &study.file, &runs, source_commit())?;
    print!("{}", cablesim::studies::sweep::table(&m));
    let png = out.join("sweep.png");
    std::fs::copy(dir.join("merged").join("plots").join("sweep.png"), &png)
        .with_context(|| format!("writing {}", png.display()))?;
    println!("wrote {} and {}", dir.join("merged").display(), png.display());
    Ok(code)
}

/// `cablesim study converge DIR --along KEY`: writes the trends and prints the chosen ones.
fn converge_cmd(dir: &Path, along: &str, decreasing: bool, show: &[String]) -> anyhow::Result<ExitCode> {
    let (c, path) = match converge::write(dir, along, decreasing, show) {
        Ok(x) => x,
        Err(e) => return Ok(refused(format!("{}: {e}", dir.display()))),
    };
    let fmt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for g in &c.groups {
        let fixed: Vec<String> = g.fixed.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        let values: Vec<String> = g.values.iter().map(|v| v.to_string()).collect();
        println!(
            "{} along {along} = {}",
            if fixed.is_empty() { "all".into() } else { fixed.join(", ") },
            values.join(", ")
        );
        let chosen: Vec<&String> = g
            .quantities
            .keys()
            .filter(|q| {
                if show.is_empty() {
                    q.starts_with("formed_") || q.starts_with("loops_")
                } else {
                    show.contains(q)
                }
            })
            .collect();
        for q in chosen {
            let t = &g.quantities[q];
            let means: Vec<String> = t.levels.iter().map(|s| fmt(s.mean)).collect();
            let limit = t.limit.map_or(String::new(), |l| format!(", limit {l:.4}"));
            println!("  {q:<20} {}  {}{limit}", means.join(" "), t.verdict.words());
        }
    }
    println!("wrote {}", path.display());
    Ok(ExitCode::SUCCESS)
}

/// `cablesim study view`: the ensemble's recording, written beside its place and renamed
/// into it once whole.
fn view_cmd(dir: &Path, rrd: Option<PathBuf>, max_nodes: usize, every: usize) -> anyhow::Result<ExitCode> {
    use cablesim::output::ensemble;
    if !(2..=100_000).contains(&max_nodes) {
        return Ok(refused(format!("--max-nodes {max_nodes}: expected 2 ..= 100000")));
    }
    if !(1..=100_000).contains(&every) {
        return Ok(refused(format!("--every {every}: expected 1 ..= 100000")));
    }
    if let Some(r) = &rrd {
        if r.extension().and_then(|e| e.to_str()) != Some("rrd") || r.is_dir() {
            return Ok(refused(format!("--rrd {}: expected a file path ending in .rrd", r.display())));
        }
    }
    let (name, points, merged) = match cablesim::studies::study::view::points(dir) {
        Ok(x) => x,
        Err(e) => return Ok(refused(format!("{}: not a planned study folder: {e}", dir.display()))),
    };
    if let Err(why) = &merged {
        eprintln!("warning: no per-window bands: {why}");
    }
    let rrd = rrd.unwrap_or_else(|| dir.join("merged").join("ensemble.rrd"));
    if let Some(d) = rrd.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let mut part = rrd.as_os_str().to_owned();
    part.push(".part");
    let part = PathBuf::from(part);
    let o = ensemble::ViewOptions { max_nodes, every };
    let reports = match ensemble::write(&part, &name, &points, &o) {
        Ok(r) => r,
        Err(e) => {
            let _ = std::fs::remove_file(&part);
            return Err(anyhow::Error::msg(e));
        }
    };
    let drawn: usize = reports.iter().map(|r| r.drawn).sum();
    if drawn == 0 {
        let _ = std::fs::remove_file(&part);
        let why =
            reports.iter().flat_map(|r| &r.skipped).next().map_or(String::new(), |s| format!(": {}", s.1));
        eprintln!("error: {}: no replica's archive could be read{why}", dir.display());
        return Ok(ExitCode::from(1));
    }
    std::fs::rename(&part, &rrd).with_context(|| format!("replacing {}", rrd.display()))?;
    for r in &reports {
        let reach = r
            .spread
            .iter()
            .find(|x| x.1 >= 1e-2)
            .map_or("stays below 1e-2".into(), |x| format!("reaches 1e-2 at t = {:.4}", x.0));
        let largest = r.spread.iter().map(|x| x.1).fold(0.0, f64::max);
        println!(
            "{}: {} replicas drawn, mean shape at {} times; spread {reach}, largest {largest:.3e}",
            r.label, r.drawn, r.shapes
        );
        for (rep, why) in &r.skipped {
            eprintln!("warning: replica {rep} not drawn: {why}");
        }
    }
    println!("wrote {}", rrd.display());
    Ok(ExitCode::SUCCESS)
}
