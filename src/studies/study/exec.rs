//! Running a study's runs: each run's outputs are written into `runs/<id>.partial/` and
//! published by renaming that folder to `runs/<id>/` once every file is complete and synced
//! (a rename within a folder is atomic), so a published run is always whole and a killed
//! study leaves at most unpublished `.partial` folders.  A killed run's `.partial` folder whose
//! archive holds a checkpoint is resumed from it (see [`Takeover::Resumed`]), else restarted.  A run is claimed with an advisory
//! lock (`flock`) on `runs/<id>.lock`: the lock dies with its process, so a `.partial`
//! folder whose lock is free is the leftover of a killed run, and two `study run` processes
//! on one folder (two Slurm tasks, a local run next to a cluster's) never run the same run.
//!
//! What a run writes: `scene.toml` (the resolved scene), `summary.json`, `qoi.json` and, as
//! the scene's `outputs` table says (on by default), `<id>.rrd` (the study's application id,
//! the run's parameters as recording properties) and `<id>.mcap`.  A run that completed or
//! diverged is published (a divergence is a deterministic result, recorded with its
//! diagnosis); an interrupted run or one whose outputs failed is not.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::study::plan::PlannedRun;
use crate::study::qoi::{QoiSink, RunQoi};
use crate::study::spec::StudyFile;
use cablesim_output::resume::{continue_run, resume_point, resuming_name, Ended, ResumeOutputs, ResumePoint};
use cablesim_output::{McapSink, RerunSink, RerunTargets, StudyRecording, SummarySink};
use cablesim_run::sink::error_chain;
use cablesim_run::{RunOptions, Sink, SinkError, Status};

/// The folder of the published runs.
pub const RUNS: &str = "runs";

/// Why a run could not be run or published.
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// A file operation.
    #[error("run {id}: {path}: {source}")]
    Io {
        /// The run.
        id: String,
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The scene was refused (a manifest edited by hand).
    #[error("run {id}: {message}")]
    Refused {
        /// The run.
        id: String,
        /// Why.
        message: String,
    },
}

/// What became of one run.
#[derive(Debug, Clone, PartialEq)]
pub enum RunResult {
    /// Already published (by this or an earlier `study run`).
    AlreadyDone,
    /// Another process holds its lock.
    Busy,
    /// Run now and published; `wall_seconds` covers the whole run (outputs, publishing).
    Published {
        /// Its quantities.
        qoi: Box<RunQoi>,
        /// Seconds from claiming to published.
        wall_seconds: f64,
        /// How it started: fresh, restarted, or resumed from a killed run's checkpoint.
        takeover: Takeover,
    },
    /// Run now and not published (interrupted, or an output failed): its `.partial` folder
    /// is restarted by the next `study run`.
    Unpublished {
        /// How it ended.
        status: Status,
        /// The diagnosis.
        message: String,
    },
}

/// The published folder of a run.
pub fn run_dir(dir: &Path, id: &str) -> PathBuf {
    dir.join(RUNS).join(id)
}

fn partial_dir(dir: &Path, id: &str) -> PathBuf {
    dir.join(RUNS).join(format!("{id}.partial"))
}

/// An exclusive advisory lock held while the file is open.
struct Lock {
    _file: File,
    path: PathBuf,
}

impl Lock {
    /// Takes the lock without waiting; `None` if another process holds it.
    fn try_take(path: PathBuf) -> std::io::Result<Option<Lock>> {
        use std::os::fd::AsRawFd as _;
        let file = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path)?;
        // SAFETY: flock on a file descriptor this function owns; no memory is shared.
        let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if r == 0 {
            return Ok(Some(Lock { _file: file, path }));
        }
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            Ok(None)
        } else {
            Err(e)
        }
    }
}

/// How a run found half-done is taken up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Takeover {
    /// Nothing was there: a fresh start.
    Fresh,
    /// A killed run's `.partial` folder held nothing to continue from: removed, a fresh
    /// start.
    Restarted,
    /// A killed run's archive: continued from its last checkpoint (`cablesim resume`'s
    /// machinery), bit for bit what the run would have computed.
    Resumed,
}

/// A killed run's archive in its `.partial` folder that can be continued: its run is this
/// run (the same resolved scene) and it stopped without finishing (killed, interrupted,
/// or its outputs failed).
fn resumable(mcap: &Path, r: &PlannedRun) -> Option<ResumePoint> {
    let p = resume_point(mcap).ok()?;
    let same = serde_json::to_value(&p.config).ok()? == serde_json::to_value(&r.scene).ok()?;
    (same && matches!(p.ended, Ended::Cut | Ended::Stopped(_))).then_some(p)
}

/// Clears a killed run's `.partial` folder for a fresh start (when it cannot be resumed).
fn take_over_partial(partial: &Path) -> std::io::Result<Takeover> {
    match std::fs::remove_dir_all(partial) {
        Ok(()) => Ok(Takeover::Restarted),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Takeover::Fresh),
        Err(e) => Err(e),
    }
}

/// A study run's sinks: summary and quantities always, recording and archive as its scene
/// says.
struct RunSinks {
    summary: SummarySink,
    qoi: QoiSink,
    rerun: RerunSink,
    archive: McapSink,
    rrd: bool,
    mcap: bool,
}

impl ResumeOutputs for RunSinks {
    fn sinks(&mut self, _reemitting: bool) -> Vec<&mut dyn Sink> {
        let mut sinks: Vec<&mut dyn Sink> = vec![&mut self.summary, &mut self.qoi];
        if self.rrd {
            sinks.push(&mut self.rerun);
        }
        if self.mcap {
            sinks.push(&mut self.archive);
        }
        sinks
    }

    fn sync_archive(&mut self) -> Result<(), SinkError> {
        self.archive.sync()
    }
}

fn sync_file(path: &Path) -> std::io::Result<()> {
    File::open(path)?.sync_all()
}

/// The recording properties of a study run.
fn study_recording(study: &StudyFile, r: &PlannedRun) -> StudyRecording {
    let mut properties = vec![
        ("study".to_string(), study.study.name.clone()),
        ("run_id".to_string(), r.id.clone()),
        ("index".to_string(), r.index.to_string()),
        ("point".to_string(), r.point.to_string()),
        ("replica".to_string(), r.replica.to_string()),
        ("seed".to_string(), r.seed.to_string()),
    ];
    properties.extend(r.params.iter().map(|(k, v)| (k.clone(), v.to_string())));
    properties.extend(r.perturbation.iter().map(|(k, f)| (format!("factor.{k}"), format!("{f:?}"))));
    StudyRecording { application_id: format!("cablesim-study-{}", study.study.name), properties }
}

/// Runs one run of the manifest (if not published yet) and publishes it.
pub fn run_one(
    dir: &Path,
    study: &StudyFile,
    r: &PlannedRun,
    stop: &AtomicBool,
) -> Result<RunResult, ExecError> {
    let t0 = Instant::now();
    let ioe = |path: &Path| {
        let (id, path) = (r.id.clone(), path.display().to_string());
        move |source| ExecError::Io { id, path, source }
    };
    let runs = dir.join(RUNS);
    let done = run_dir(dir, &r.id);
    if done.is_dir() {
        return Ok(RunResult::AlreadyDone);
    }
    std::fs::create_dir_all(&runs).map_err(ioe(&runs))?;
    let lock_path = runs.join(format!("{}.lock", r.id));
    let Some(lock) = Lock::try_take(lock_path.clone()).map_err(ioe(&lock_path))? else {
        return Ok(RunResult::Busy);
    };
    // Published while we waited for the lock.
    if done.is_dir() {
        return Ok(RunResult::AlreadyDone);
    }
    let partial = partial_dir(dir, &r.id);
    let rrd = partial.join(format!("{}.rrd", r.id));
    let mcap = partial.join(format!("{}.mcap", r.id));
    let point = if r.scene.outputs.mcap { resumable(&mcap, r) } else { None };
    let takeover = match &point {
        Some(_) => Takeover::Resumed,
        None => take_over_partial(&partial).map_err(ioe(&partial))?,
    };
    std::fs::create_dir_all(&partial).map_err(ioe(&partial))?;
    let scene_file = partial.join("scene.toml");
    std::fs::write(&scene_file, cablesim_scenes::load::to_toml(&r.scene)).map_err(ioe(&scene_file))?;
    let scenario = cablesim_scenes::build(&r.scene)
        .map_err(|e| ExecError::Refused { id: r.id.clone(), message: e.to_string() })?;
    let resumed = point.is_some();
    // A resumed run writes beside the killed run's files until its archive holds everything
    // up to the checkpoint, then takes their names.
    let (rrd_out, mcap_out) =
        if resumed { (resuming_name(&rrd), resuming_name(&mcap)) } else { (rrd.clone(), mcap.clone()) };
    let rerun = RerunSink::for_study(
        RerunTargets { file: Some(rrd_out.clone()), ..Default::default() },
        study_recording(study, r),
    );
    let mut archive = McapSink::new(&mcap_out);
    if let Some(p) = &point {
        let from = p.step().to_string();
        archive = archive.continuing(&mcap).with_metadata(cablesim_output::topics::key::RESUMED_FROM, from);
    }
    let mut out = RunSinks {
        summary: SummarySink::default(),
        qoi: QoiSink::new(&study.qoi),
        rerun,
        archive,
        rrd: r.scene.outputs.rrd,
        mcap: r.scene.outputs.mcap,
    };
    let opts = RunOptions { log_every: r.scene.outputs.log_every, ..RunOptions::default() };
    let finished = match &point {
        None => cablesim_run::run(&r.scene, &r.id, scenario, &opts, &mut out.sinks(false), stop),
        Some(p) => {
            let mut files = vec![(mcap_out.clone(), mcap.clone())];
            if r.scene.outputs.rrd {
                files.push((rrd_out.clone(), rrd.clone()));
            }
            continue_run(p, &r.id, scenario, &opts, &mut out, &files, stop).map_err(|e| {
                ExecError::Refused { id: r.id.clone(), message: format!("resuming: {}", error_chain(&e)) }
            })?
        }
    };
    let RunSinks { summary, qoi, rerun, archive, .. } = out;
    let outcome = finished.outcome;
    let q = qoi.finish_qoi(&r.id, &outcome);
    if !matches!(outcome.status, Status::Completed | Status::Diverged) {
        let message = outcome.error.as_ref().map(|e| e.to_string()).unwrap_or_else(|| "interrupted".into());
        return Ok(RunResult::Unpublished { status: outcome.status, message });
    }
    let mut s = summary.summary.ok_or_else(|| ExecError::Refused {
        id: r.id.clone(),
        message: "the summary was not produced".into(),
    })?;
    s.status = outcome.status;
    s.error = outcome.error.as_ref().map(|e| e.to_string());
    s.resumed_from_step = point.as_ref().map(ResumePoint::step);
    if r.scene.outputs.mcap {
        s.archive_messages = archive.counts().iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }
    // The deletions of what a resumed run replaced in the partial folder are waited for
    // before the folder is published (their paths name it).
    drop((archive, rerun));
    let sum_path = partial.join("summary.json");
    s.write_json(&sum_path).map_err(|e| ExecError::Refused { id: r.id.clone(), message: e.to_string() })?;
    let qoi_path = partial.join("qoi.json");
    {
        let mut f = File::create(&qoi_path).map_err(ioe(&qoi_path))?;
        let text = serde_json::to_string_pretty(&q).expect("quantities serialise");
        f.write_all(text.as_bytes()).map_err(ioe(&qoi_path))?;
        f.write_all(b"\n").map_err(ioe(&qoi_path))?;
        f.sync_all().map_err(ioe(&qoi_path))?;
    }
    for p in [&scene_file, &sum_path] {
        sync_file(p).map_err(ioe(p))?;
    }
    for p in [(&rrd, r.scene.outputs.rrd), (&mcap, r.scene.outputs.mcap)] {
        if p.1 {
            sync_file(p.0).map_err(ioe(p.0))?;
        }
    }
    // Publish: the rename is the commit point; syncing the folder makes it durable.
    std::fs::rename(&partial, &done).map_err(ioe(&done))?;
    File::open(&runs).and_then(|f| f.sync_all()).map_err(ioe(&runs))?;
    // Everyone checks for the published folder after taking the lock, so removing the lock
    // file now cannot let a second process run the run again.
    let _ = std::fs::remove_file(&lock.path);
    drop(lock);
    Ok(RunResult::Published { qoi: Box::new(q), wall_seconds: t0.elapsed().as_secs_f64(), takeover })
}

/// Which runs of the manifest a `study run` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// All.
    All,
    /// The one with this index.
    Index(usize),
    /// Shard `i` of `n` (0-based): the runs whose index is `i` modulo `n`.
    Shard(usize, usize),
}

impl Selection {
    /// Whether the run of this index is selected.
    pub fn takes(&self, index: usize) -> bool {
        match *self {
            Selection::All => true,
            Selection::Index(k) => index == k,
            Selection::Shard(i, n) => index % n == i,
        }
    }
}

/// A line of progress: the run, and what became of it.
pub type Report = (usize, Result<RunResult, ExecError>);

/// Runs the selected runs on `jobs` threads; `each` is called as each run ends (in the
/// order they end).
pub fn run_many(
    dir: &Path,
    study: &StudyFile,
    runs: &[PlannedRun],
    selection: Selection,
    jobs: usize,
    stop: &AtomicBool,
    each: &(dyn Fn(&PlannedRun, &Result<RunResult, ExecError>) + Sync),
) -> Vec<Report> {
    let chosen: Vec<&PlannedRun> = runs.iter().filter(|r| selection.takes(r.index)).collect();
    crate::parallel::map_on(jobs, &chosen, |r| {
        let res = if stop.load(std::sync::atomic::Ordering::Relaxed) {
            Ok(RunResult::Unpublished { status: Status::Interrupted, message: "not started".into() })
        } else {
            run_one(dir, study, r, stop)
        };
        each(r, &res);
        (r.index, res)
    })
}
