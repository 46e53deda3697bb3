//! `cablesim-fuzz`: runs the generated cases of [`cablesim_fuzz`] in worker processes, one
//! per core, and watches them: a panic is reported by the worker with its case; an abort (a
//! worker that dies) or a hang (no case finished for `--hang` seconds) is seen here, and the
//! case the worker had started is regenerated from the seed and its index.  Every failing
//! case is written to `--save` (default `tests/data/fuzz/new/`) as a corpus file, to be kept
//! in `tests/data/fuzz/` once fixed; the exit code is 1 if any case failed.
//!
//! ```text
//! cablesim-fuzz --cases 500000              # what .ci/run runs
//! cablesim-fuzz --seconds 3600 --seed 7     # as long as one likes
//! cablesim-fuzz --replay tests/data/fuzz/*  # the corpus again
//! ```

use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::Parser;

use cablesim_fuzz::{execute, generate, Case, Class, Seeds};

#[derive(Parser, Debug)]
#[command(
    name = "cablesim-fuzz",
    about = "Fuzz cablesim's readers of scenes, overrides, studies, CSV and archives"
)]
struct Args {
    /// Cases to run in all (spread over the classes and workers).
    #[arg(long, default_value_t = 100_000)]
    cases: u64,
    /// Stop after this many seconds instead (0: run all the cases).
    #[arg(long, default_value_t = 0.0)]
    seconds: f64,
    /// The run's seed: the cases are a function of it.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker processes (default: the cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// The classes to run (comma-separated: scene, set, study, csv, archive).
    #[arg(long, default_value = "scene,set,study,csv,archive")]
    classes: String,
    /// A case that has not finished after this many seconds is a hang.
    #[arg(long, default_value_t = 60.0)]
    hang: f64,
    /// Where failing cases are written.
    #[arg(long, default_value = "tests/data/fuzz/new")]
    save: PathBuf,
    /// Runs these corpus files instead of generating cases.
    #[arg(long, num_args = 1..)]
    replay: Vec<PathBuf>,
    /// Prints the case of this index (its input as text, and what the entry points said).
    #[arg(long)]
    show: Option<u64>,
    /// (internal) run as worker K of the run, reporting to stdout.
    #[arg(long, hide = true)]
    worker: Option<u64>,
}

fn classes(s: &str) -> Result<Vec<Class>, String> {
    s.split(',')
        .map(|c| {
            Class::parse(c.trim())
                .ok_or_else(|| format!("unknown class {c:?} (scene, set, study, csv, archive)"))
        })
        .collect()
}

/// The case of global index `i`: classes in turn.
fn case_of(seeds: &Seeds, classes: &[Class], seed: u64, i: u64) -> Case {
    generate(seeds, classes[(i % classes.len() as u64) as usize], seed, i)
}

fn scratch_dir(k: u64) -> PathBuf {
    std::env::temp_dir().join(format!("cablesim-fuzz-{}-{k}", std::process::id()))
}

/// A worker: cases `k, k + jobs, ...`; prints `S i` before case `i`, `P i message` for a
/// panic, `D n` at the end.
fn worker(a: &Args, k: u64, jobs: u64) -> anyhow::Result<ExitCode> {
    let classes = classes(&a.classes).map_err(anyhow::Error::msg)?;
    let scratch = scratch_dir(k);
    std::fs::create_dir_all(&scratch)?;
    let seeds = Seeds::new(&scratch)?;
    std::panic::set_hook(Box::new(|_| {}));
    let deadline = (a.seconds > 0.0).then(|| Instant::now() + Duration::from_secs_f64(a.seconds));
    let out = std::io::stdout();
    let mut done = 0u64;
    let mut accepted = [0u64; 5];
    let mut i = k;
    while (a.seconds > 0.0 || i < a.cases) && deadline.is_none_or(|d| Instant::now() < d) {
        let case = case_of(&seeds, &classes, a.seed, i);
        writeln!(out.lock(), "S {i}")?;
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(&case, &scratch, i)));
        match r {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                writeln!(out.lock(), "P {i} {}", msg.replace('\n', " | "))?;
            }
            Ok(Err(e)) if e.starts_with("FINDING:") => {
                writeln!(out.lock(), "P {i} {}", e.replace('\n', " | "))?
            }
            Ok(Ok(())) => accepted[Class::ALL.iter().position(|c| *c == case.class).unwrap_or(0)] += 1,
            Ok(Err(_)) => {}
        }
        done += 1;
        i += jobs;
    }
    let acc: Vec<String> = accepted.iter().map(u64::to_string).collect();
    writeln!(out.lock(), "D {done} {}", acc.join(" "))?;
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(ExitCode::SUCCESS)
}

/// What a worker reported.
enum Report {
    Line(u64, String),
    Gone(u64),
}

fn save(a: &Args, seeds: &Seeds, classes: &[Class], i: u64, why: &str) -> anyhow::Result<PathBuf> {
    let case = case_of(seeds, classes, a.seed, i);
    std::fs::create_dir_all(&a.save)?;
    let path = a.save.join(format!("{}-seed{}-case{i}.case", case.class.name(), a.seed));
    std::fs::write(&path, case.encode())?;
    eprintln!("FAILED case {i} ({}): {why}\n  saved as {}", case.class.name(), path.display());
    Ok(path)
}

fn supervise(a: &Args) -> anyhow::Result<ExitCode> {
    let classes = classes(&a.classes).map_err(anyhow::Error::msg)?;
    let jobs =
        a.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1) as u64;
    let exe = std::env::current_exe()?;
    let (tx, rx) = mpsc::channel();
    let mut children = Vec::new();
    for k in 0..jobs {
        let mut c = Command::new(&exe);
        c.args(["--worker", &k.to_string(), "--jobs", &jobs.to_string(), "--seed", &a.seed.to_string()])
            .args([
                "--cases",
                &a.cases.to_string(),
                "--seconds",
                &a.seconds.to_string(),
                "--classes",
                &a.classes,
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut child = c.spawn()?;
        let stdout = child.stdout.take().ok_or_else(|| anyhow::anyhow!("no worker stdout"))?;
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(Report::Line(k, line));
            }
            let _ = tx.send(Report::Gone(k));
        });
        children.push(child);
    }
    drop(tx);
    let scratch = scratch_dir(u64::MAX);
    std::fs::create_dir_all(&scratch)?;
    let seeds = Seeds::new(&scratch)?;
    let start = Instant::now();
    let (mut started, mut finished, mut done) = (vec![None; jobs as usize], vec![false; jobs as usize], 0u64);
    let mut last_seen = vec![Instant::now(); jobs as usize];
    let mut failures = 0;
    let mut accepted = [0u64; 5];
    let hang = Duration::from_secs_f64(a.hang);
    while finished.iter().any(|f| !f) {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(Report::Line(k, line)) => {
                let k = k as usize;
                last_seen[k] = Instant::now();
                let mut parts = line.splitn(3, ' ');
                match (parts.next(), parts.next().and_then(|n| n.parse::<u64>().ok())) {
                    (Some("S"), Some(i)) => started[k] = Some(i),
                    (Some("P"), Some(i)) => {
                        failures += 1;
                        save(a, &seeds, &classes, i, &format!("panicked: {}", parts.next().unwrap_or("")))?;
                    }
                    (Some("D"), Some(n)) => {
                        done += n;
                        finished[k] = true;
                        let acc = parts.next().unwrap_or("").split(' ').filter_map(|x| x.parse::<u64>().ok());
                        for (total, x) in accepted.iter_mut().zip(acc) {
                            *total += x;
                        }
                    }
                    _ => eprintln!("worker {k}: {line}"),
                }
            }
            Ok(Report::Gone(k)) => {
                let k = k as usize;
                if !finished[k] {
                    failures += 1;
                    finished[k] = true;
                    let status = children[k].wait().map(|s| s.to_string()).unwrap_or_default();
                    match started[k] {
                        Some(i) => save(a, &seeds, &classes, i, &format!("the worker died ({status})"))?,
                        None => anyhow::bail!("worker {k} died before its first case ({status})"),
                    };
                }
            }
            Err(_) => {}
        }
        for k in 0..jobs as usize {
            if !finished[k] && last_seen[k].elapsed() > hang {
                failures += 1;
                finished[k] = true;
                let _ = children[k].kill();
                if let Some(i) = started[k] {
                    save(a, &seeds, &classes, i, &format!("no case finished in {} s: a hang", a.hang))?;
                }
            }
        }
    }
    for c in &mut children {
        let _ = c.wait();
    }
    let _ = std::fs::remove_dir_all(&scratch);
    println!(
        "cablesim-fuzz: {done} cases ({} classes: {}; seed {}, {jobs} workers) in {:.1} s: {failures} failures",
        classes.len(),
        a.classes,
        a.seed,
        start.elapsed().as_secs_f64()
    );
    // How deep the cases went: accepted ones ran through every entry point of their class
    // (a scene built and stepped, an archive resumed and stepped).
    let per: Vec<String> = Class::ALL
        .iter()
        .zip(accepted)
        .filter(|(c, _)| classes.contains(c))
        .map(|(c, n)| format!("{} {n}", c.name()))
        .collect();
    println!(
        "  accepted through to the last entry point (the rest refused, as bad input is): {}",
        per.join(", ")
    );
    Ok(if failures == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

/// Prints case `i` of the run and runs it.
fn show(a: &Args, i: u64) -> anyhow::Result<ExitCode> {
    let classes = classes(&a.classes).map_err(anyhow::Error::msg)?;
    let scratch = scratch_dir(u64::MAX - 2);
    std::fs::create_dir_all(&scratch)?;
    let seeds = Seeds::new(&scratch)?;
    let case = case_of(&seeds, &classes, a.seed, i);
    println!("case {i}: {}\nsets: {:?}", case.class.name(), case.sets);
    if case.class != Class::Archive {
        println!("--- data\n{}", String::from_utf8_lossy(&case.data));
    } else {
        println!("--- data: {} bytes", case.data.len());
    }
    if !case.csv.is_empty() {
        println!("--- csv\n{}", String::from_utf8_lossy(&case.csv));
    }
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(&case, &scratch, i)));
    println!("--- verdict: {:?}", r.map_err(|_| "PANICKED"));
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(ExitCode::SUCCESS)
}

/// Runs corpus files, each in this process (a panic is reported, not caught silently).
fn replay(files: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let scratch = scratch_dir(u64::MAX - 1);
    std::fs::create_dir_all(&scratch)?;
    let mut failed = 0;
    for f in files {
        let case = Case::decode(&std::fs::read(f)?).map_err(|e| anyhow::anyhow!("{}: {e}", f.display()))?;
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(&case, &scratch, 0)));
        let verdict = match r {
            Err(_) => "PANICKED".to_string(),
            Ok(Err(e)) if e.starts_with("FINDING:") => e,
            Ok(Err(e)) => format!("refused: {}", e.lines().next().unwrap_or("")),
            Ok(Ok(())) => "accepted".into(),
        };
        if verdict == "PANICKED" || verdict.starts_with("FINDING:") {
            failed += 1;
        }
        println!("{}: {} {verdict}", f.display(), case.class.name());
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(if failed == 0 { ExitCode::SUCCESS } else { ExitCode::FAILURE })
}

fn main() -> ExitCode {
    // The seed archives (and so the archive cases) must be the same bytes in every worker
    // and in the supervisor that regenerates a failing case: one start time for all.
    std::env::set_var("SOURCE_DATE_EPOCH", "1765670400");
    let a = Args::parse();
    let r = match (a.worker, a.replay.is_empty()) {
        _ if a.show.is_some() => show(&a, a.show.unwrap_or(0)),
        (Some(k), _) => worker(&a, k, a.jobs.unwrap_or(1) as u64),
        (None, false) => replay(&a.replay),
        (None, true) => supervise(&a),
    };
    r.unwrap_or_else(|e| {
        eprintln!("error: {e:#}");
        ExitCode::from(2)
    })
}
