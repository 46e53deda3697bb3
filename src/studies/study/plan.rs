//! Planning a study: every point times every replica becomes one run of the manifest
//! (`DIR/manifest.jsonl`, one JSON line per run): its id, its point's values, its seed and
//! perturbation, and the fully resolved scene it runs.  The manifest is the study's single
//! source of truth: `study run` runs its scenes as they are written there.
//!
//! The run id is the first 16 hex digits (64 bits) of the SHA-256 of the scene's canonical
//! serialisation (`serde_json` of the resolved scene: fields in declaration order, floats in
//! their shortest round-trip form) followed by a newline and the seed in decimal.  SHA-256
//! rather than Rust's `DefaultHasher` because the latter is allowed to change between Rust
//! releases and machines; a fixed, standard algorithm gives the same id everywhere.  64 bits
//! leave a collision probability below 3e-8 for a million runs, and planning refuses one.
//!
//! The perturbation of replica r (seed `s = ensemble.seed + r`): for the i-th key of
//! `ensemble.perturb`, the i-th draw u of SplitMix64 seeded with s, `u = (x >> 11) 2^-53`
//! mapped to [-1, 1), multiplies the key's value by `1 + epsilon (2u - 1)`.  Every replica is
//! perturbed, replica 0 too, so the replicas are an independent sample; the same replica
//! index gets the same factors at every point (common random numbers across the grid).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::study::spec::{lookup, Study, StudyError};
use cablesim_scenes::{load as scene_load, Scene};

/// One run of the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedRun {
    /// Position in the manifest (0-based): the `--index` of `study run`.
    pub index: usize,
    /// The run id (see the module header).
    pub id: String,
    /// The point (0-based).
    pub point: usize,
    /// The replica (0-based).
    pub replica: u64,
    /// The replica's seed.
    pub seed: u64,
    /// The point's values of the varied keys.
    pub params: BTreeMap<String, serde_json::Value>,
    /// The factor each perturbed key was multiplied by.
    pub perturbation: BTreeMap<String, f64>,
    /// The resolved scene.
    pub scene: Scene,
}

pub use cablesim_core::rng::SplitMix64;

/// The SHA-256 of a resolved scene's canonical serialisation (the one run ids hash), in
/// hex: the same scene gives the same digest on every machine and version of Rust.  The
/// command line names a run's files by its first digits.
pub fn scene_digest(scene: &Scene) -> String {
    let json = serde_json::to_string(scene).unwrap_or_default();
    Sha256::digest(json.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// The id of a scene run with a seed.
pub fn run_id(scene_json: &str, seed: u64) -> String {
    let mut h = Sha256::new();
    h.update(scene_json.as_bytes());
    h.update(format!("\n{seed}").as_bytes());
    h.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect()
}

fn json_of(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// Every run of the study, in manifest order (points outer, replicas inner).
pub fn plan(study: &Study) -> Result<Vec<PlannedRun>, StudyError> {
    let e = &study.file.ensemble;
    let key = |path: String, message: String| StudyError::Key {
        origin: study.file.study.name.clone(),
        path,
        message,
    };
    let mut runs = Vec::new();
    let mut ids: BTreeMap<String, usize> = BTreeMap::new();
    for (p, point) in study.points.iter().enumerate() {
        let point_text = scene_load::to_toml(&point.scene);
        let point_value: toml::Value = toml::from_str::<toml::Table>(&point_text)
            .map(toml::Value::Table)
            .map_err(|err| key(format!("point {p}"), format!("the scene does not read back: {err}")))?;
        for r in 0..e.replicas {
            let seed = e.seed.wrapping_add(r);
            let mut rng = SplitMix64(seed);
            let mut perturbation = BTreeMap::new();
            let mut sets = Vec::new();
            for (i, k) in e.perturb.iter().enumerate() {
                let u = rng.unit();
                let factor = 1.0 + e.epsilon * (2.0 * u - 1.0);
                let Some(toml::Value::Float(v)) = lookup(&point_value, k) else {
                    return Err(key(
                        format!("ensemble.perturb[{i}]"),
                        format!("{k:?} is not a float at point {p}"),
                    ));
                };
                // `{:?}`: the shortest text that reads back to the same f64.
                sets.push(format!("{k}={:?}", v * factor));
                perturbation.insert(k.clone(), factor);
            }
            let scene = if sets.is_empty() {
                point.scene.clone()
            } else {
                scene_load::parse(&point_text, "the point's scene", None, &sets).map_err(|err| {
                    key(format!("point {p}, replica {r}"), format!("the perturbed scene is refused: {err}"))
                })?
            };
            // The manifest's text is what runs: read it back once so the id is that of the
            // scene `study run` will read.
            let json = serde_json::to_string(&scene).map_err(|err| key("scene".into(), err.to_string()))?;
            let scene: Scene =
                serde_json::from_str(&json).map_err(|err| key("scene".into(), err.to_string()))?;
            let json = serde_json::to_string(&scene).map_err(|err| key("scene".into(), err.to_string()))?;
            let id = run_id(&json, seed);
            let index = runs.len();
            if let Some(other) = ids.insert(id.clone(), index) {
                return Err(key(
                    format!("point {p}, replica {r}"),
                    format!("the same run as manifest line {other}"),
                ));
            }
            runs.push(PlannedRun {
                index,
                id,
                point: p,
                replica: r,
                seed,
                params: point.values.iter().map(|(k, v)| (k.clone(), json_of(v))).collect(),
                perturbation,
                scene,
            });
        }
    }
    Ok(runs)
}

/// The manifest's text: one JSON object per line.
pub fn manifest_text(runs: &[PlannedRun]) -> String {
    let mut s = String::new();
    for r in runs {
        s += &serde_json::to_string(r).expect("a planned run serialises");
        s.push('\n');
    }
    s
}

/// The study file's name inside a study folder.
pub const STUDY_FILE: &str = "study.toml";
/// The manifest's name inside a study folder.
pub const MANIFEST: &str = "manifest.jsonl";

/// Why a study folder could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A file operation.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The folder holds another study.
    #[error("{path} holds another study's manifest (plan into a new folder, or remove it)")]
    Other {
        /// The folder.
        path: String,
    },
    /// A manifest line does not read.
    #[error("{path}, line {line}: {message}")]
    Manifest {
        /// The manifest.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The study file in the folder is refused.
    #[error(transparent)]
    Study(#[from] StudyError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> FolderError + '_ {
    move |source| FolderError::Io { path: path.display().to_string(), source }
}

/// Writes the manifest and a copy of the study file into `dir` (created).  Planning again
/// into the same folder writes the same bytes; a folder holding a different manifest is
/// refused (its published runs belong to that manifest).
pub fn write(dir: &Path, study: &Study, runs: &[PlannedRun]) -> Result<(), FolderError> {
    let text = manifest_text(runs);
    let m = dir.join(MANIFEST);
    if let Ok(old) = std::fs::read_to_string(&m) {
        if old != text {
            return Err(FolderError::Other { path: dir.display().to_string() });
        }
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let tmp = dir.join(".manifest.jsonl.tmp");
    std::fs::write(&tmp, &text).map_err(io(&tmp))?;
    std::fs::rename(&tmp, &m).map_err(io(&m))?;
    let s = dir.join(STUDY_FILE);
    // The copy is read for its quantities of interest and plots only: the manifest holds
    // every resolved scene, so a base scene path relative to the original need not resolve.
    std::fs::write(&s, &study.text).map_err(io(&s))?;
    Ok(())
}

/// Reads a study folder: the manifest and the study file's quantities of interest and plots.
pub fn read_folder(dir: &Path) -> Result<(crate::study::spec::StudyFile, Vec<PlannedRun>), FolderError> {
    let s = dir.join(STUDY_FILE);
    let text = std::fs::read_to_string(&s).map_err(io(&s))?;
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        FolderError::Study(StudyError::Syntax {
            origin: s.display().to_string(),
            line: 0,
            column: 0,
            message: e.message().to_string(),
        })
    })?;
    let file: crate::study::spec::StudyFile = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| {
            FolderError::Study(StudyError::Key {
                origin: s.display().to_string(),
                path: e.path().to_string(),
                message: e.inner().message().to_string(),
            })
        })?;
    let m = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&m).map_err(io(&m))?;
    let mut runs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let r: PlannedRun = serde_json::from_str(line).map_err(|e| FolderError::Manifest {
            path: m.display().to_string(),
            line: i + 1,
            message: e.to_string(),
        })?;
        if r.index != runs.len() {
            return Err(FolderError::Manifest {
                path: m.display().to_string(),
                line: i + 1,
                message: format!("index {} where {} was expected", r.index, runs.len()),
            });
        }
        runs.push(r);
    }
    Ok((file, runs))
}
