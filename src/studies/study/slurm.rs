//! Slurm job arrays for a study folder (`study slurm`): a batch script whose array tasks
//! each run `cablesim study run DIR --index $SLURM_ARRAY_TASK_ID` (or, for a manifest longer
//! than the array may be, a shard each), a merge script, and their submission with `sbatch
//! --parsable`, the merge job depending on the array (`--dependency=afterany:ID`: it merges
//! whatever finished, and lists the rest as failures).

use std::path::{Path, PathBuf};
use std::process::Command;

/// What the scripts ask of Slurm.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (Slurm's syntax, e.g. `00:10:00`).
    pub time: Option<String>,
    /// `--mem` (e.g. `1G`).
    pub mem: Option<String>,
    /// The array's `%K`: tasks running at once.
    pub max_parallel: Option<usize>,
    /// Array tasks: one run each when it equals the runs, else shards.
    pub tasks: usize,
    /// The cablesim binary the tasks run (absolute).
    pub cablesim: PathBuf,
}

/// Why submitting failed.
#[derive(Debug, thiserror::Error)]
pub enum SlurmError {
    /// A file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// sbatch could not be started or refused the script.
    #[error("sbatch {script}: {message}")]
    Sbatch {
        /// The script.
        script: String,
        /// What it said.
        message: String,
    },
}

fn sh_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

fn header(o: &SlurmOptions, job: &str, log: &str) -> String {
    let mut s =
        format!("#!/bin/bash\n#SBATCH --job-name={job}\n#SBATCH --output={log}\n#SBATCH --cpus-per-task=1\n");
    if let Some(p) = &o.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &o.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    if let Some(m) = &o.mem {
        s += &format!("#SBATCH --mem={m}\n");
    }
    s
}

/// The array script of a study of `runs` runs in `dir` (absolute).
pub fn array_script(dir: &Path, runs: usize, o: &SlurmOptions) -> String {
    let d = sh_quote(&dir.display().to_string());
    let bin = sh_quote(&o.cablesim.display().to_string());
    let logs = dir.join("slurm").join("logs");
    let mut s = header(o, "cablesim-study", &format!("{}/%A_%a.out", logs.display()));
    let tasks = o.tasks.clamp(1, runs.max(1));
    let limit = o.max_parallel.map(|k| format!("%{k}")).unwrap_or_default();
    s += &format!("#SBATCH --array=0-{}{limit}\n", tasks - 1);
    s += "set -euo pipefail\n";
    if tasks == runs {
        s += &format!("exec {bin} study run {d} --jobs 1 --index \"$SLURM_ARRAY_TASK_ID\"\n");
    } else {
        s += &format!("exec {bin} study run {d} --jobs 1 --shard \"$SLURM_ARRAY_TASK_ID/{tasks}\"\n");
    }
    s
}

/// The merge script.
pub fn merge_script(dir: &Path, o: &SlurmOptions) -> String {
    let d = sh_quote(&dir.display().to_string());
    let bin = sh_quote(&o.cablesim.display().to_string());
    let logs = dir.join("slurm").join("logs");
    let mut s = header(o, "cablesim-merge", &format!("{}/merge_%j.out", logs.display()));
    s += "set -euo pipefail\n";
    s += &format!("exec {bin} study merge {d}\n");
    s
}

/// Writes both scripts into `dir/slurm/` (and the logs folder); returns their paths.
pub fn write_scripts(dir: &Path, runs: usize, o: &SlurmOptions) -> Result<(PathBuf, PathBuf), SlurmError> {
    let io = |p: &Path| {
        let path = p.display().to_string();
        move |source| SlurmError::Io { path, source }
    };
    let sdir = dir.join("slurm");
    let logs = sdir.join("logs");
    std::fs::create_dir_all(&logs).map_err(io(&logs))?;
    let a = sdir.join("array.sh");
    let m = sdir.join("merge.sh");
    std::fs::write(&a, array_script(dir, runs, o)).map_err(io(&a))?;
    std::fs::write(&m, merge_script(dir, o)).map_err(io(&m))?;
    Ok((a, m))
}

/// `sbatch --parsable [extra] script`: the job id.
fn sbatch(script: &Path, extra: &[String]) -> Result<String, SlurmError> {
    let shown = script.display().to_string();
    let out = Command::new("sbatch").arg("--parsable").args(extra).arg(script).output().map_err(|e| {
        SlurmError::Sbatch { script: shown.clone(), message: format!("cannot start sbatch: {e}") }
    })?;
    if !out.status.success() {
        return Err(SlurmError::Sbatch {
            script: shown,
            message: format!("{}: {}", out.status, String::from_utf8_lossy(&out.stderr).trim()),
        });
    }
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError::Sbatch { script: shown, message: format!("unexpected output {text:?}") });
    }
    Ok(id)
}

/// Submits the array, then the merge job depending on it: (array id, merge id).
pub fn submit(array: &Path, merge: &Path) -> Result<(String, String), SlurmError> {
    let a = sbatch(array, &[])?;
    let m = sbatch(merge, &[format!("--dependency=afterany:{a}")])?;
    Ok((a, m))
}
