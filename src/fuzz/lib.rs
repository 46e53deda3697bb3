//! # cablesim-fuzz
//!
//! A fuzzer that runs on stable Rust.  Five classes of generated input, each built from
//! real inputs by structure-aware mutation ([`toml_mut`], [`mcap_mut`]), go through the
//! entry points the command line uses, in process:
//!
//! | class | input | entry points |
//! |---|---|---|
//! | `scene` | a built-in scene file, mutated | `load::parse`, `build`, two steps of the stepper, the printed scene parsed again |
//! | `set` | a built-in scene and 1-4 `--set` overrides (half of them plausible: a key with its own value or a number near it) | the same |
//! | `study` | a study file, mutated | `study::spec::parse`, `study::plan::plan` |
//! | `csv` | a scene naming `initial.csv` / `initial.velocity_csv`, and the CSV | `load::parse` with the file in the scratch folder, `build` |
//! | `archive` | a real archive (written at start), damaged | `inspect`, `resume_point` with the stepper restored, its records re-emitted and two steps taken; one case in 4 `recover`, one in 64 `replay` |
//!
//! A case is a function of the seed and its index ([`generate`]), so a failure is
//! reproduced from those two numbers; every case that ever failed is kept in
//! `tests/data/fuzz/` ([`Case::encode`]) and replayed by the test suite.  A failure is a
//! panic (caught and reported with the case), an abort or a hang (seen by the supervising
//! process, `main.rs`).  Errors are not failures: refusing bad input is the point.

pub mod mcap_mut;
pub mod toml_mut;

use std::path::{Path, PathBuf};

use cablesim_archive::{archive::inspect, recover, resume};
use cablesim_scenes::{load, CATALOGUE};

/// The cases' generator: the core's SplitMix64 (the same on every machine), with the
/// draws the mutators use.
#[derive(Debug, Clone)]
pub struct Rng(pub cablesim_core::rng::SplitMix64);

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(cablesim_core::rng::SplitMix64(seed))
    }
    /// Uniform in `0..n` (0 for `n` = 0).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            0
        } else {
            self.0.next_u64() % n
        }
    }
    /// A random element.
    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> Option<&'a T> {
        xs.get(self.below(xs.len() as u64) as usize)
    }
}

/// What a case feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// A scene file.
    Scene,
    /// A built-in scene with `--set` overrides.
    Set,
    /// A study file.
    Study,
    /// A scene naming CSV files.
    Csv,
    /// An archive.
    Archive,
}

impl Class {
    /// Every class, in the order `--classes` names them.
    pub const ALL: [Class; 5] = [Class::Scene, Class::Set, Class::Study, Class::Csv, Class::Archive];

    /// Its name on the command line and in corpus files.
    pub fn name(self) -> &'static str {
        match self {
            Class::Scene => "scene",
            Class::Set => "set",
            Class::Study => "study",
            Class::Csv => "csv",
            Class::Archive => "archive",
        }
    }

    /// The class of this name.
    pub fn parse(s: &str) -> Option<Class> {
        Class::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// One generated input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Case {
    /// What it feeds.
    pub class: Class,
    /// The scene or study text, or the archive's bytes.
    pub data: Vec<u8>,
    /// `--set` overrides (class `set`; the scene's built-in name first).
    pub sets: Vec<String>,
    /// The CSV file's bytes (class `csv`).
    pub csv: Vec<u8>,
}

const CORPUS_MAGIC: &[u8; 8] = b"CSFUZZ1\n";

impl Case {
    /// The case as a corpus file: magic, class name, the overrides, the data and the CSV
    /// (each length-prefixed).
    pub fn encode(&self) -> Vec<u8> {
        let mut out = CORPUS_MAGIC.to_vec();
        let mut put = |b: &[u8]| {
            out.extend_from_slice(&(b.len() as u32).to_le_bytes());
            out.extend_from_slice(b);
        };
        put(self.class.name().as_bytes());
        put(&(self.sets.len() as u32).to_le_bytes());
        for s in &self.sets {
            put(s.as_bytes());
        }
        put(&self.data);
        put(&self.csv);
        out
    }

    /// A corpus file read back.
    pub fn decode(bytes: &[u8]) -> Result<Case, String> {
        let body = bytes.strip_prefix(CORPUS_MAGIC).ok_or("not a cablesim-fuzz case")?;
        let mut at = 0;
        let mut take = || -> Result<&[u8], String> {
            let len = body.get(at..at + 4).ok_or("cut")?;
            let len = u32::from_le_bytes(len.try_into().map_err(|_| "cut")?) as usize;
            let b = body.get(at + 4..at + 4 + len).ok_or("cut")?;
            at += 4 + len;
            Ok(b)
        };
        let class = std::str::from_utf8(take()?).ok().and_then(Class::parse).ok_or("unknown class")?;
        let n = u32::from_le_bytes(take()?.try_into().map_err(|_| "bad count")?) as usize;
        let mut sets = Vec::new();
        for _ in 0..n.min(64) {
            sets.push(String::from_utf8_lossy(take()?).into_owned());
        }
        let data = take()?.to_vec();
        let csv = take()?.to_vec();
        Ok(Case { class, data, sets, csv })
    }
}

/// The real inputs the cases are made from: the built-in scenes, the example studies and
/// archives written by this build (and two of the old-archive corpus).
pub struct Seeds {
    scenes: Vec<(&'static str, &'static str)>,
    scene_paths: Vec<Vec<String>>,
    scene_roots: Vec<toml::Value>,
    studies: Vec<&'static str>,
    archives: Vec<Vec<u8>>,
}

/// The archives the `archive` class damages: short runs of four scenes written into
/// `scratch` (a completed run with loops, an adaptive run, a free end with the leapfrog, a
/// diverged run), and two archives of earlier builds.
fn seed_archives(scratch: &Path) -> anyhow::Result<Vec<Vec<u8>>> {
    let runs: [(&str, &[&str]); 4] = [
        ("pressure-impact", &["numerics.steps=40", "outputs.log_every=5"]),
        ("pressure-impact-resolved", &["numerics.t_end=0.004", "outputs.log_every=3"]),
        ("free-end", &["numerics.scheme=\"leapfrog\"", "numerics.steps=30", "outputs.log_every=4"]),
        ("pressure-impact", &["numerics.steps=30", "numerics.max_iter=1", "numerics.tol=1e-15"]),
    ];
    let mut out = Vec::new();
    for (k, (name, sets)) in runs.iter().enumerate() {
        let b = cablesim_scenes::builtin(name).ok_or_else(|| anyhow::anyhow!("no scene {name}"))?;
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let scene = load::parse(b.text, b.path, None, &sets)?;
        let scenario = cablesim_scenes::build(&scene)?;
        let path = scratch.join(format!("seed-{k}.mcap"));
        let mut sink = cablesim_archive::McapSink::new(&path);
        let opts = cablesim_run::RunOptions { checkpoint_every: 10, flush_every: None, ..Default::default() };
        let stop = std::sync::atomic::AtomicBool::new(false);
        let _ = cablesim_run::run(&scene, &format!("seed-{k}"), scenario, &opts, &mut [&mut sink], &stop);
        out.push(std::fs::read(&path)?);
    }
    out.push(include_bytes!("../../tests/data/archives/e29d1d9-diverged.mcap").to_vec());
    out.push(include_bytes!("../../tests/data/archives/fc6b7f1-diverged.mcap").to_vec());
    Ok(out)
}

impl Seeds {
    /// The seeds, with the archives written into `scratch`.
    pub fn new(scratch: &Path) -> anyhow::Result<Seeds> {
        let scenes: Vec<_> = CATALOGUE.iter().map(|b| (b.name, b.text)).collect();
        let scene_paths = scenes
            .iter()
            .map(|(_, t)| {
                let mut p = Vec::new();
                if let Ok(v) = t.parse::<toml::Table>() {
                    toml_mut::paths(&toml::Value::Table(v), "", &mut p);
                }
                p
            })
            .collect();
        let scene_roots = scenes
            .iter()
            .map(|(_, t)| {
                t.parse::<toml::Table>().map(toml::Value::Table).unwrap_or(toml::Value::Boolean(false))
            })
            .collect();
        let studies = vec![
            include_str!("../../examples/studies/looping-short.toml"),
            include_str!("../../examples/studies/looping.toml"),
        ];
        Ok(Seeds { scenes, scene_paths, scene_roots, studies, archives: seed_archives(scratch)? })
    }
}

/// The case of `index` in the run of `seed`, of `class`.
pub fn generate(seeds: &Seeds, class: Class, seed: u64, index: u64) -> Case {
    let mut rng = Rng::new(seed ^ index.wrapping_mul(0xA076_1D64_78BD_642F));
    rng.0.next_u64();
    let k = rng.below(seeds.scenes.len() as u64) as usize;
    let (name, text) = seeds.scenes[k];
    let empty = Case { class, data: Vec::new(), sets: Vec::new(), csv: Vec::new() };
    match class {
        Class::Scene => Case { data: toml_mut::mutate(&mut rng, text).into_bytes(), ..empty },
        Class::Set => {
            let mut sets = vec![name.to_string()];
            for _ in 0..=rng.below(4) {
                sets.push(toml_mut::override_for(&mut rng, &seeds.scene_roots[k], &seeds.scene_paths[k]));
            }
            Case { sets, ..empty }
        }
        Class::Study => {
            let t = seeds.studies[rng.below(seeds.studies.len() as u64) as usize];
            Case { data: toml_mut::mutate(&mut rng, t).into_bytes(), ..empty }
        }
        Class::Csv => {
            let (scene, csv) = csv_case(&mut rng, seeds.scenes[0].1);
            Case { data: scene.into_bytes(), csv, ..empty }
        }
        Class::Archive => {
            let a = &seeds.archives[rng.below(seeds.archives.len() as u64) as usize];
            let mut d = mcap_mut::mutate(&mut rng, a);
            if rng.below(3) == 0 {
                d = mcap_mut::mutate(&mut rng, &d);
            }
            Case { data: d, ..empty }
        }
    }
}

/// A scene reading its initial shape (or velocities) from `fuzz.csv`, and that file: rows
/// of 0-3 fields (numbers, non-finite, words, nothing), headers, comments, a BOM, CRLF.
fn csv_case(rng: &mut Rng, base: &str) -> (String, Vec<u8>) {
    let mut scene = base.to_string();
    let key = if rng.below(3) == 0 { "velocity_csv" } else { "csv" };
    let shape =
        if key == "csv" { "shape = \"polyline\"\ncsv = \"fuzz.csv\"" } else { "velocity_csv = \"fuzz.csv\"" };
    if let Some(i) = scene.find("[initial]") {
        let end = scene[i..].find("\n[").map_or(scene.len(), |e| i + e);
        let keep = if key == "csv" { String::new() } else { scene[i + 9..end].to_string() };
        scene.replace_range(i..end, &format!("[initial]\n{shape}\n{keep}"));
    }
    let mut csv = String::new();
    if rng.below(4) == 0 {
        csv.push('\u{feff}');
    }
    if rng.below(2) == 0 {
        csv.push_str(rng.pick(&["x,y", "vx,vy", "# comment", "x;y", "1x,2y", ""]).unwrap_or(&""));
        csv.push('\n');
    }
    // Half the files are clean (every row two numbers; the velocities one row per node of
    // the base scene's 500 cells), so the scene behind them is reached too.
    let dirty = rng.below(2) == 0;
    let rows = match (dirty, key) {
        (false, "velocity_csv") => 501,
        _ => rng.below(40),
    };
    let eol = if rng.below(5) == 0 { "\r\n" } else { "\n" };
    for r in 0..rows {
        let fields = if dirty && rng.below(8) == 0 { rng.below(4) } else { 2 };
        let row: Vec<String> = (0..fields)
            .map(|_| match rng.below(if dirty { 10 } else { 1000 }) {
                0 => rng
                    .pick(&["nan", "inf", "-inf", "", "abc", "1e400", "0x1", " 1 ", "1,5"])
                    .unwrap_or(&"")
                    .to_string(),
                _ => format!("{}", r as f64 / rows.max(1) as f64 + (rng.below(1000) as f64 - 500.0) * 1e-4),
            })
            .collect();
        csv.push_str(&row.join(","));
        csv.push_str(eol);
    }
    if dirty && rng.below(3) == 0 {
        csv = toml_mut::damage_text(rng, &csv);
    }
    (scene, csv.into_bytes())
}

/// Cells above which a generated scene is parsed and checked but not built (building a
/// million-cell scene is a benchmark, not a fuzz case).
const BUILD_CELLS: usize = 20_000;

/// A scene that parsed: printed and parsed again (the printed scene reproduces the run),
/// built, and two steps taken.
fn exercise_scene(scene: &cablesim_scenes::Scene) -> Result<(), String> {
    let printed = load::to_toml(scene);
    let again = load::parse(&printed, "printed", None, &[])
        .map_err(|e| format!("FINDING: the printed scene does not parse again: {e}\n{printed}"))?;
    // Compared as text: a NaN the scene does not use (a manufactured scene's `initial`)
    // is not equal to itself.
    if load::to_toml(&again) != printed {
        return Err(format!("FINDING: the printed scene parses to another scene\n{printed}"));
    }
    if scene.cable.cells > BUILD_CELLS {
        return Ok(());
    }
    let scenario = cablesim_scenes::build(scene).map_err(|e| e.to_string())?;
    let mut s =
        cablesim_core::stepper::Stepper::new(scenario.problem, scene.numerics.inner, scene.outputs.loops)
            .map_err(|e| e.to_string())?;
    for _ in 0..2 {
        s.step().map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Runs `case` through its entry points; `scratch` is the only folder written.  `Ok` or the
/// input's refusal are both fine; `Err` starting with `FINDING:` is a broken property.
pub fn execute(case: &Case, scratch: &Path, index: u64) -> Result<(), String> {
    match case.class {
        Class::Scene => {
            let text = String::from_utf8_lossy(&case.data);
            let scene = load::parse(&text, "fuzz.toml", Some(scratch), &[]).map_err(|e| e.to_string())?;
            exercise_scene(&scene)
        }
        Class::Set => {
            let Some((name, sets)) = case.sets.split_first() else { return Ok(()) };
            let b = cablesim_scenes::builtin(name).ok_or("no such scene")?;
            let scene = load::parse(b.text, b.path, None, sets).map_err(|e| e.to_string())?;
            exercise_scene(&scene)
        }
        Class::Study => {
            let text = String::from_utf8_lossy(&case.data);
            let study = cablesim_studies::study::spec::parse(&text, "fuzz.study.toml", Some(scratch))
                .map_err(|e| e.to_string())?;
            cablesim_studies::study::plan::plan(&study).map_err(|e| e.to_string())?;
            Ok(())
        }
        Class::Csv => {
            std::fs::write(scratch.join("fuzz.csv"), &case.csv).map_err(|e| e.to_string())?;
            let text = String::from_utf8_lossy(&case.data);
            let scene = load::parse(&text, "fuzz.toml", Some(scratch), &[]).map_err(|e| e.to_string())?;
            if scene.cable.cells <= BUILD_CELLS {
                cablesim_scenes::build(&scene).map_err(|e| e.to_string())?;
            }
            Ok(())
        }
        Class::Archive => archive_case(&case.data, scratch, index),
    }
}

fn archive_case(data: &[u8], scratch: &Path, index: u64) -> Result<(), String> {
    let path = scratch.join("fuzz.mcap");
    std::fs::write(&path, data).map_err(|e| e.to_string())?;
    let _ = std::fs::remove_file(cablesim_archive::wall_checkpoint::path_for(&path));
    let _ = inspect(&path);
    if index.is_multiple_of(4) {
        let out = scratch.join("fuzz.recovered.mcap");
        let _ = std::fs::remove_file(&out);
        let _ = recover::recover(&path, &out);
    }
    // Replay one case in 64: each layout the Rerun SDK 0.36.3 sends keeps a recording
    // stream of its own alive (two threads) for the life of the process
    // (`Blueprint::to_log_msgs`), so a worker that replays often runs out of threads
    // (docs/tests.md, "Fuzzing").
    if index.is_multiple_of(64) {
        let rrd: PathBuf = scratch.join("fuzz.rrd");
        let targets = cablesim_output::RerunTargets { file: Some(rrd), ..Default::default() };
        let _ = cablesim_output::replay::replay(&path, &targets);
    }
    let point = resume::resume_point(&path).map_err(|e| e.to_string())?;
    let scenario = cablesim_scenes::build(&point.config).map_err(|e| e.to_string())?;
    let mut stepper = point.stepper(&scenario).map_err(|e| e.to_string())?;
    let ctx = point.context(&point.name, &scenario);
    point.reemit(&ctx, &stepper, &mut []).map_err(|e| e.to_string())?;
    for _ in 0..2 {
        stepper.step().map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_case_reads_back_from_its_corpus_file_and_a_damaged_one_is_refused() {
        let c = Case {
            class: Class::Set,
            data: vec![1, 2],
            sets: vec!["whip".into(), "cable.mu=3".into()],
            csv: vec![7],
        };
        let b = c.encode();
        assert_eq!(Case::decode(&b).unwrap(), c);
        for cut in 0..b.len() {
            assert!(Case::decode(&b[..cut]).is_err(), "cut at {cut}");
        }
    }
}

#[cfg(test)]
mod corpus {
    use super::*;

    fn scratch(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("cablesim-fuzz-test-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Runs `case`: a panic or a broken property fails the test with the case's name.
    fn run(case: &Case, dir: &Path, i: u64, what: &str) {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| execute(case, dir, i)));
        match r {
            Err(_) => panic!("{what}: panicked"),
            Ok(Err(e)) if e.starts_with("FINDING:") => panic!("{what}: {e}"),
            Ok(_) => {}
        }
    }

    #[test]
    fn every_case_that_ever_failed_now_runs_without_a_panic() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/fuzz");
        let s = scratch("corpus");
        let mut n = 0;
        for f in std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|f| f.path().extension().is_some_and(|e| e == "case"))
        {
            let case = Case::decode(&std::fs::read(f.path()).unwrap()).unwrap();
            // Index 0: every entry point of the class, replay and recover included.
            run(&case, &s, 0, &f.path().display().to_string());
            n += 1;
        }
        assert!(n >= 3, "the corpus holds {n} cases");
        let _ = std::fs::remove_dir_all(&s);
    }

    #[test]
    fn a_short_run_of_every_class_finds_nothing() {
        // 2,000 cases (400 per class): the generators and the harness work; the long runs
        // are `cablesim-fuzz` in .ci/run.
        let s = scratch("short");
        let seeds = Seeds::new(&s).unwrap();
        for i in 0..2000u64 {
            let class = Class::ALL[(i % 5) as usize];
            let case = generate(&seeds, class, 99, i);
            run(&case, &s, i, &format!("case {i} ({})", class.name()));
        }
        let _ = std::fs::remove_dir_all(&s);
    }
}
