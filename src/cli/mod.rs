//! The commands: each converts its flags ([`convert`]), calls the library, prints
//! ([`report`]).

pub mod args;
mod compare;
pub mod convert;
pub mod report;
mod signals;
pub mod study;

use std::process::ExitCode;

use anyhow::Context;

use cablesim::output::{FileSinks, McapSink, ProgressSink, RerunSink, SummarySink};
use cablesim::run::{self, RunOptions, Sink, Status, Threaded};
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
            Ok(req) => match convert::cadence(a.flush_every, a.checkpoint_every) {
                Ok((flush, checkpoint)) => run_scene(req, flush, checkpoint),
                Err(e) => Ok(refused(e)),
            },
            Err(e) => Ok(refused(e)),
        },
        Command::Replay(a) => {
            if let Err(e) = convert::archive_file(&a.file) {
                return Ok(refused(e));
            }
            let (rrd, targets) = convert::replay(&a);
            // Written beside its place and renamed into it once whole: a replay that fails (a
            // full disk, a damaged archive) leaves an earlier replay as it was, and no part.
            let r = match cablesim::output::replay::replay(&a.file, &targets) {
                Ok(r) => r,
                Err(e) => {
                    if let Some(tmp) = &targets.file {
                        let _ = std::fs::remove_file(tmp);
                    }
                    return Err(anyhow::Error::new(e).context(format!("replaying {}", a.file.display())));
                }
            };
            if let Some(tmp) = &targets.file {
                std::fs::rename(tmp, &rrd).with_context(|| format!("replacing {}", rrd.display()))?;
            }
            if let Some(w) = &r.recovery {
                eprintln!("warning: {}: {w}", a.file.display());
            }
            let into = if a.no_rrd { String::new() } else { format!(" into {}", rrd.display()) };
            println!("replayed {} steps, {} shapes, {} loop events{into}", r.steps, r.shapes, r.loop_events);
            Ok(ExitCode::SUCCESS)
        }
        Command::Compare(a) => compare::command(&a),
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
        Command::Growth { cells, lambda0, out } => growth_cmd(cells, lambda0, &out),
        Command::Lyapunov(a) => lyapunov_cmd(&a),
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
        Command::Resume(a) => match convert::resume(&a) {
            Ok((flush, checkpoint)) => resume(&a, flush, checkpoint),
            Err(e) => Ok(refused(e)),
        },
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

/// The outputs of a run: the summary and the progress bar on the solver's thread (they
/// cost it nothing), the files on an output thread of their own.
struct Outputs {
    summary: SummarySink,
    progress: ProgressSink,
    files: Option<Threaded<FileSinks>>,
}

impl Outputs {
    fn new(rerun: &cablesim::output::RerunTargets, mcap: Option<McapSink>) -> Self {
        let want_rerun = rerun.file.is_some() || rerun.spawn || rerun.connect.is_some();
        let files = FileSinks { rerun: want_rerun.then(|| RerunSink::new(rerun.clone())), mcap };
        Outputs {
            summary: SummarySink::default(),
            progress: ProgressSink::default(),
            files: files.any().then(|| Threaded::new(files)),
        }
    }

    fn sinks(&mut self, quiet: bool) -> Vec<&mut dyn Sink> {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut self.summary];
        if let Some(f) = &mut self.files {
            sinks.push(f);
        }
        if !quiet {
            sinks.push(&mut self.progress);
        }
        sinks
    }

    /// The archive, once the run has finished (its message counts).
    fn mcap(&self) -> Option<&McapSink> {
        self.files.as_ref()?.inner()?.mcap.as_ref()
    }
}

/// A resumed run's outputs: the progress bar stays off while the records before the
/// checkpoint are handed over again.
struct Resuming {
    outputs: Outputs,
    quiet: bool,
}

impl cablesim::output::resume::ResumeOutputs for Resuming {
    fn sinks(&mut self, reemitting: bool) -> Vec<&mut dyn Sink> {
        self.outputs.sinks(self.quiet || reemitting)
    }

    fn sync_archive(&mut self) -> Result<(), run::SinkError> {
        match &mut self.outputs.files {
            Some(f) => f.call(|f| f.mcap.as_mut().map_or(Ok(()), McapSink::sync)),
            None => Ok(()),
        }
    }
}

/// The end of `run` and `resume`: the summary (with `extra`'s changes) to
/// `OUT/NAME.summary.json` (and `also`), the report, the exit code.
fn conclude(
    finished: run::Finished,
    outputs: Outputs,
    json: &std::path::Path,
    also: Option<&std::path::Path>,
    quiet: bool,
    extra: impl FnOnce(&mut cablesim::output::RunSummary),
    report: impl FnOnce(&cablesim::output::RunSummary),
) -> anyhow::Result<ExitCode> {
    let outcome = finished.outcome;
    let counts = outputs.mcap().map(|m| m.counts().iter().map(|(k, v)| (k.to_string(), *v)).collect());
    let mut summary = outputs.summary.summary.context("summary was not produced")?;
    // A sink that failed while finishing changed the outcome after the summary took it.
    summary.status = outcome.status;
    summary.error = outcome.error.as_ref().map(|e| e.to_string());
    if let Some(c) = counts {
        summary.archive_messages = c;
    }
    extra(&mut summary);
    // A full disk fails the outputs and then, most likely, the summary too: the diagnosis
    // below names what is on disk either way.
    let written = summary.write_json(json).and_then(|()| also.map_or(Ok(()), |p| summary.write_json(p)));
    if !quiet && written.is_ok() {
        report(&summary);
    }
    let summary_error = written.err();
    if finished.sink_error.is_some() || summary_error.is_some() {
        if let Some(e) = finished.sink_error {
            eprintln!("error: output failed: {:#}", anyhow::Error::from(e));
        } else if let (Status::OutputFailed, Some(e)) = (outcome.status, &outcome.error) {
            eprintln!("error: run stopped: {e}");
        }
        if let Some(e) = summary_error {
            eprintln!("error: {:#}", anyhow::Error::from(e));
        }
        eprint!("{}", what_is_on_disk(json));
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

/// An exclusive advisory lock on a run's files, held while the process writes them:
/// `DIR/.NAME.lock`, removed by its holder when it is done (so a run's folder holds its three
/// files and nothing else).  Two `run` or `resume` processes of one name in one folder (two
/// terminals, two jobs of a script) would write the same files; the second is refused before
/// it writes anything.  The lock dies with its process (a killed run leaves the empty file,
/// which the next run takes).  A lock is only held once the path still names the locked file
/// after locking: a process that opened the file just before its holder removed it would
/// otherwise hold a lock on a removed file beside a third process holding the new one.
struct RunLock {
    _file: std::fs::File,
    path: std::path::PathBuf,
}

impl RunLock {
    fn path(dir: &std::path::Path, name: &str) -> std::path::PathBuf {
        dir.join(format!(".{name}.lock"))
    }

    /// The lock, or `None` when another process holds it.
    fn take(dir: &std::path::Path, name: &str) -> anyhow::Result<Option<RunLock>> {
        use std::os::fd::AsRawFd as _;
        use std::os::unix::fs::MetadataExt as _;
        let path = Self::path(dir, name);
        loop {
            let file = std::fs::OpenOptions::new()
                .create(true)
                .truncate(false)
                .write(true)
                .open(&path)
                .with_context(|| format!("creating the lock {}", path.display()))?;
            // SAFETY: flock on a file descriptor this function owns; no memory is shared.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                    return Ok(None);
                }
                return Err(anyhow::Error::from(e).context(format!("locking {}", path.display())));
            }
            let held = file.metadata()?;
            match std::fs::metadata(&path) {
                Ok(m) if (m.dev(), m.ino()) == (held.dev(), held.ino()) => {
                    return Ok(Some(RunLock { _file: file, path }))
                }
                // Removed (or replaced) by the holder that just finished: lock the new file.
                _ => continue,
            }
        }
    }

    fn held(dir: &std::path::Path, name: &str) -> String {
        format!(
            "another cablesim process is writing the run {name:?} in {} (it holds {}): wait for it to end, or give \
             this run another --name; nothing written",
            dir.display(),
            Self::path(dir, name).display()
        )
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Removed while still locked, then released as the file closes.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// After an output failed (a full disk, most often): what the run's archive and recording
/// beside the summary `json` hold, and how to continue.
fn what_is_on_disk(json: &std::path::Path) -> String {
    let name = json.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix(".summary.json"));
    let Some(name) = name else { return String::new() };
    let dir = json.parent().unwrap_or(std::path::Path::new("."));
    let (mcap, rrd) = (dir.join(format!("{name}.mcap")), dir.join(format!("{name}.rrd")));
    let mut out = String::new();
    if mcap.is_file() {
        match cablesim::archive::resume::resume_point(&mcap) {
            Ok(p) => out += &format!(
                "  the archive {} is readable up to step {} (`cablesim inspect` reads it); once there is room, \
                 `cablesim resume {}` continues the run from its checkpoint of step {}\n",
                mcap.display(),
                p.last_step,
                mcap.display(),
                p.step()
            ),
            Err(e) => out += &format!(
                "  the archive {} holds nothing a resume can continue from ({e}): run the scene again once there is room\n",
                mcap.display()
            ),
        }
    }
    if rrd.is_file() {
        out += &format!(
            "  the recording {} holds the steps written before the failure (`rerun rrd verify` reads it); a resume \
             rewrites it whole\n",
            rrd.display()
        );
    }
    out
}

/// A run's files (`NAME.rrd`, `NAME.mcap`, `NAME.summary.json`) are one set, replaced
/// together: a member this run will not write (`--no-rrd`, `--no-mcap`) that an earlier run
/// of the same name left is removed before the run starts, so the folder never pairs this
/// run's summary with another run's archive or recording.  (Runs whose scenes differ get
/// different names unless `--name` gives them one: [`convert::default_name`].)
fn drop_stale_files(req: &convert::RunRequest) -> anyhow::Result<()> {
    for (written, ext) in [(req.rerun.file.is_some(), "rrd"), (req.mcap.is_some(), "mcap")] {
        let p = req.out.join(format!("{}.{ext}", req.name));
        if !written && std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_file()) {
            std::fs::remove_file(&p)
                .with_context(|| format!("removing {} (an earlier run's file of this name)", p.display()))?;
        }
    }
    Ok(())
}

/// Before a run: how much it will write at its logging settings, and a warning where the
/// output folder has less room than that.
fn say_what_it_writes(
    req: &convert::RunRequest,
    scenario: &cablesim::scenes::Scenario,
    checkpoint_every: u64,
) {
    use cablesim::output::estimate::{estimate, human};
    let steps = match &req.cfg.numerics.adaptive {
        Some(_) => (req.cfg.numerics.horizon() / req.cfg.numerics.dt).ceil() as u64,
        None => scenario.steps,
    };
    let e = estimate(&req.cfg, steps, req.log_every, checkpoint_every);
    let mut parts = Vec::new();
    if let (Some(a), Some(p)) = (e.archive, &req.mcap) {
        parts.push(format!("about {} of archive ({})", human(a), p.display()));
    }
    if let (Some(r), Some(p)) = (e.recording, &req.rerun.file) {
        parts.push(format!("about {} of recording ({})", human(r), p.display()));
    }
    if parts.is_empty() {
        return;
    }
    let adaptive =
        if req.cfg.numerics.adaptive.is_some() { " if it took its first step all the way" } else { "" };
    eprintln!("writes {} ({} steps{adaptive}, shapes every {})", parts.join(" and "), steps, req.log_every);
    let total = e.archive.unwrap_or(0) + e.recording.unwrap_or(0);
    if let Some(free) = free_bytes(&req.out).filter(|f| *f < total) {
        eprintln!(
            "warning: {} has {} free: the run may fill it (it then stops, says what is on disk, and \
             `cablesim resume` continues once there is room)",
            req.out.display(),
            human(free)
        );
    }
}

/// Bytes free to an unprivileged writer in the file system of `dir`.
fn free_bytes(dir: &std::path::Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: a NUL-terminated path and a statvfs the call fills.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return None;
    }
    Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
}

/// `cablesim run`: the scene with its outputs.
fn run_scene(
    req: convert::RunRequest,
    flush_every: std::time::Duration,
    checkpoint_every: u64,
) -> anyhow::Result<ExitCode> {
    // Built before anything is written or replaced: a scene whose static start has no
    // equilibrium is refused with its files untouched.
    let scenario = match cablesim::scenes::build(&req.cfg) {
        Ok(s) => s,
        Err(e) => return Ok(refused(e)),
    };
    if let (Some(e), false) = (&scenario.equilibrium, req.quiet) {
        println!(
            "static start: the equilibrium in {} Newton updates ({} load fraction{}), stretch {:.4} .. {:.4}",
            e.iterations,
            e.load_steps,
            if e.load_steps == 1 { "" } else { "s" },
            e.stretch_range.0,
            e.stretch_range.1
        );
    }
    std::fs::create_dir_all(&req.out)
        .with_context(|| format!("creating output folder {}", req.out.display()))?;
    let Some(_lock) = RunLock::take(&req.out, &req.name)? else {
        return Ok(refused(RunLock::held(&req.out, &req.name)));
    };
    drop_stale_files(&req)?;
    if !req.quiet {
        say_what_it_writes(&req, &scenario, checkpoint_every);
    }
    let stop = signals::stop_flag()?;
    let mut outputs = Outputs::new(&req.rerun, req.mcap.as_deref().map(McapSink::new));
    let opts = RunOptions { log_every: req.log_every, checkpoint_every, flush_every: Some(flush_every) };
    let finished = run::run(&req.cfg, &req.name, scenario, &opts, &mut outputs.sinks(req.quiet), stop);
    let json = req.out.join(format!("{}.summary.json", req.name));
    conclude(
        finished,
        outputs,
        &json,
        req.summary.as_deref(),
        req.quiet,
        |_| {},
        |s| report::run(&req, s, &json),
    )
}

/// `cablesim resume`: the run of an archive, continued from its last checkpoint.  The
/// run's files are rewritten whole: the records up to the checkpoint are re-emitted from
/// the archive into new files (written under temporary names, synced, then renamed over the
/// old ones, so a kill at any moment leaves a resumable archive), then the run goes on.
fn resume(
    a: &args::ResumeArgs,
    flush_every: std::time::Duration,
    checkpoint_every: Option<u64>,
) -> anyhow::Result<ExitCode> {
    use cablesim::output::resume::{continue_run, resume_point, resuming_name, Ended};
    let point = resume_point(&a.file).with_context(|| format!("reading {}", a.file.display()))?;
    if let Some(w) = &point.recovery {
        eprintln!("warning: {}: {w}", a.file.display());
    }
    for w in &point.warnings {
        eprintln!("warning: {w}");
    }
    let dir = a.file.parent().map(std::path::Path::to_path_buf).unwrap_or_default();
    let stem = a.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let json = dir.join(format!("{stem}.summary.json"));
    let Some(_lock) = RunLock::take(&dir, &stem)? else {
        return Ok(refused(RunLock::held(&dir, &stem)));
    };
    match &point.ended {
        // The summary is the run's last file (it takes the archive's message counts): a run
        // killed after its archive was complete but before the summary was written is
        // finished again from its last checkpoint, which rewrites every file as the
        // uninterrupted run would have.
        Ended::Completed(m) if cablesim::output::RunSummary::is_whole(&json) => {
            println!("{}: nothing to resume ({m}); nothing written", a.file.display());
            return Ok(ExitCode::SUCCESS);
        }
        Ended::Completed(_) => eprintln!(
            "note: {}: the run completed, but {} is missing or incomplete (killed while it finished): rewriting \
             its files from the last checkpoint",
            a.file.display(),
            json.display()
        ),
        Ended::Diverged(m) => {
            return Ok(refused(format!(
                "{}: the run stopped on its own ({m}); a resume would take the same steps and stop the same \
                 way (change the scene and run it again); nothing written",
                a.file.display()
            )))
        }
        Ended::Cut | Ended::Stopped(_) => {}
    }
    let scenario = cablesim::scenes::build(&point.config)?;
    let k = point.step();
    let rrd = dir.join(format!("{stem}.rrd"));
    let (mcap_tmp, rrd_tmp) = (resuming_name(&a.file), resuming_name(&rrd));
    let targets =
        cablesim::output::RerunTargets { file: (!a.no_rrd).then(|| rrd_tmp.clone()), ..Default::default() };
    let mcap = McapSink::new(&mcap_tmp)
        .continuing(&a.file)
        .with_metadata(cablesim::output::topics::key::RESUMED_FROM, format!("{k} ({})", a.file.display()));
    let outputs = Outputs::new(&targets, Some(mcap));
    let opts = RunOptions {
        log_every: point.log_every,
        checkpoint_every: checkpoint_every.unwrap_or(point.checkpoint_every),
        flush_every: Some(flush_every),
    };
    let stop = signals::stop_flag()?;
    if !a.quiet {
        eprintln!(
            "resuming {} at step {k} of {} (t = {:.6} s{}; the archive holds {} steps)",
            point.name,
            scenario.steps,
            point.time(),
            if point.from_wall_checkpoint { ", the wall-time checkpoint" } else { "" },
            point.last_step
        );
    }
    let mut files = vec![(mcap_tmp, a.file.clone())];
    if !a.no_rrd {
        files.push((rrd_tmp, rrd.clone()));
    }
    let mut resuming = Resuming { outputs, quiet: a.quiet };
    let finished = continue_run(&point, &point.name, scenario, &opts, &mut resuming, &files, stop)?;
    let outputs = resuming.outputs;
    let file = a.file.clone();
    conclude(
        finished,
        outputs,
        &json,
        None,
        a.quiet,
        |s| s.resumed_from_step = Some(k),
        |s| report::resumed(&file, (!a.no_rrd).then_some(rrd.as_path()), k, s, &json),
    )
}

/// `cablesim bench ...` (flags already checked).
fn run_bench(what: BenchCommand) -> anyhow::Result<ExitCode> {
    match what {
        BenchCommand::WorkPrecision { full, out } => {
            std::fs::create_dir_all(&out)?;
            let samples =
                bench::work_precision(if full { bench::Profile::Full } else { bench::Profile::Short });
            print!("{}", bench::table(&samples));
            print!("{}", bench::fastest(&samples));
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

/// `cablesim growth`: the compressed cable's growth rates against linear theory.
fn growth_cmd(cells: usize, lambda0: f64, out: &std::path::Path) -> anyhow::Result<ExitCode> {
    if !(4..=2000).contains(&cells) {
        return Ok(refused(format!("invalid cells = {cells}: expected 4 ..= 2000")));
    }
    if !(lambda0 > 0.0 && lambda0 < 1.0) {
        return Ok(refused(format!("invalid lambda0 = {lambda0}: expected a compressed chord in (0, 1)")));
    }
    // Modes from a tenth of the grid's shortest to the shortest (a longer one grows too
    // little before the round-off in the shortest has grown to its size for its rate
    // to be read to 1 %), and the viscosities of the paper, of the viscous study and one
    // that saturates within the grid.
    let modes: Vec<usize> = [10, 20, 30, 50, 70, 90, 99]
        .iter()
        .map(|f| (f * cells / 100).clamp(1, cells - 1))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let r = match cablesim::studies::growth::report(cells, lambda0, &[0.0, 2.5e-4, 1e-3, 1e-2], &modes) {
        Ok(r) => r,
        Err(e) => anyhow::bail!("growth: {e}"),
    };
    for c in &r.curves {
        let rates: Vec<String> = c.modes.iter().map(|m| format!("{:.1}", m.measured)).collect();
        println!("mu = {:e}: modes {modes:?}: rates {}", c.mu, rates.join(" "));
    }
    println!("largest difference from the discrete linear theory: {:.2e}", r.worst_relative_error);
    let (json, png) = cablesim::studies::growth::write_outputs(out, &r)?;
    println!("wrote {} and {}", json.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `cablesim lyapunov`: the exponent and the horizon of the run the flags describe.
fn lyapunov_cmd(a: &args::LyapunovArgs) -> anyhow::Result<ExitCode> {
    let req = match convert::run(&a.run) {
        Ok(r) => r,
        Err(e) => return Ok(refused(e)),
    };
    if !(a.eps > 0.0 && a.eps.is_finite()) {
        return Ok(refused(format!("invalid eps = {}: expected a finite displacement > 0", a.eps)));
    }
    if !(a.tangent_eps > 0.0 && a.tangent_eps < 1e-2) {
        return Ok(refused(format!(
            "invalid tangent-eps = {}: expected a displacement in (0, 1e-2)",
            a.tangent_eps
        )));
    }
    if !(a.horizon_of > a.eps && a.horizon_of.is_finite()) {
        return Ok(refused(format!(
            "invalid horizon-of = {}: expected a finite separation above eps",
            a.horizon_of
        )));
    }
    if a.every == 0 {
        return Ok(refused(
            "invalid every = 0: expected at least one step between renormalisations".to_string(),
        ));
    }
    if req.cfg.numerics.adaptive.is_some() {
        return Ok(refused("numerics.adaptive: the twins need the run's own fixed steps".to_string()));
    }
    let scenario = cablesim::scenes::build(&req.cfg)?;
    let o = cablesim::studies::lyapunov::LyapunovOptions {
        eps: a.eps,
        tangent_eps: a.tangent_eps,
        every: a.every,
        horizon_of: a.horizon_of,
        seed: 1,
    };
    let r = match cablesim::studies::lyapunov::measure(
        scenario.problem,
        req.cfg.numerics.inner,
        scenario.steps,
        o,
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: lyapunov: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let horizon = r.horizon.map_or("not reached".to_string(), |h| format!("t = {h:.4}"));
    println!(
        "{}: largest finite-time Lyapunov exponent {:.4} at t = {:.4} (twin at {:e}, renormalised every {} steps)",
        req.name,
        r.ftle_end,
        r.samples.last().map_or(0.0, |s| s.t),
        r.tangent_eps,
        r.every
    );
    let predicted = r.horizon_predicted.map_or("not reached".to_string(), |h| format!("t = {h:.4}"));
    println!(
        "predictability horizon (separation {:e} -> {:e}): free twin {horizon}, from the exponent {predicted}",
        r.eps, r.horizon_of
    );
    let (json, png) = cablesim::studies::lyapunov::write_outputs(&req.out, &req.name, &r)?;
    let rrd = req.out.join(format!("{}.lyapunov.rrd", req.name));
    cablesim::studies::lyapunov::write_recording(&rrd, &req.name, &r).map_err(anyhow::Error::msg)?;
    println!("wrote {}, {} and {}", json.display(), png.display(), rrd.display());
    Ok(ExitCode::SUCCESS)
}
