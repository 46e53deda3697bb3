//! Reading a scene: TOML text (a file or a built-in), `--set key.path=value` overrides, the
//! CSV files a scene names (read into the scene, so the resolved scene is self-contained),
//! and the errors a user sees: syntax errors with line and column, unknown keys with the
//! closest valid key, values out of range with their full key path.

use std::path::{Path, PathBuf};

use crate::config::ConfigError;
use crate::spec::Scene;

/// Why a scene could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The TOML does not parse.
    #[error("{origin}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// File name or built-in name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key is unknown, missing or of the wrong type.
    #[error("{origin}: {path}: {message}{}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    Key {
        /// File name or built-in name.
        origin: String,
        /// The full key path (`cable.cells`).
        path: String,
        /// What is wrong.
        message: String,
        /// The closest valid key, for an unknown one.
        suggestion: Option<String>,
    },
    /// A `--set` override is malformed.
    #[error("invalid --set {given:?}: {message}")]
    Override {
        /// The override as given.
        given: String,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range or contradicts another.
    #[error("{origin}: {source}")]
    Invalid {
        /// File name or built-in name.
        origin: String,
        /// The check that failed.
        #[source]
        source: ConfigError,
    },
    /// A file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// A CSV file named by the scene is malformed.
    #[error("{path}, line {line}: {message}")]
    Csv {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Edit distance, for suggesting the closest valid key.
fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(row[j + 1] + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The closest of the keys serde lists as expected (`expected one of `a`, `b``).
fn closest(unknown: &str, message: &str) -> Option<String> {
    let expected = message.split("expected").nth(1)?;
    expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|k| (distance(unknown, k), k))
        .min_by_key(|(d, _)| *d)
        .filter(|(d, k)| *d <= (k.len() / 2).max(2))
        .map(|(_, k)| k.to_string())
}

/// Applies `key.path=value` to the table (the value is TOML: `3`, `1e-4`, `"rk4"`, `[0, 1]`,
/// or else a bare string).  An array of tables is indexed by number: `loads.pressure.0.center`.
fn apply_override(root: &mut toml::Value, given: &str) -> Result<(), SceneError> {
    let bad = |m: &str| SceneError::Override { given: given.to_string(), message: m.to_string() };
    let (path, raw) = given.split_once('=').ok_or_else(|| bad("expected key.path=value"))?;
    let path = path.trim();
    if path.is_empty() || path.split('.').any(str::is_empty) {
        return Err(bad("expected a dotted key path such as cable.cells"));
    }
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {}", raw.trim())) {
        Ok(mut t) => t.remove("v").expect("parsed one key"),
        Err(_) => toml::Value::String(raw.trim().to_string()),
    };
    let keys: Vec<&str> = path.split('.').collect();
    let (last, parents) = keys.split_last().expect("non-empty");
    let mut cur: &mut toml::Value = root;
    for k in parents {
        cur = match cur {
            toml::Value::Table(t) => {
                t.entry(k.to_string()).or_insert_with(|| toml::Value::Table(Default::default()))
            }
            toml::Value::Array(a) => {
                let i: usize = k.parse().map_err(|_| bad(&format!("`{k}` is not an index of an array")))?;
                let n = a.len();
                a.get_mut(i).ok_or_else(|| bad(&format!("index {i} is past the array's {n} entries")))?
            }
            _ => return Err(bad(&format!("`{k}` is inside a value that is not a table"))),
        };
    }
    match cur {
        toml::Value::Table(t) => {
            // One horizon: steps or t_end.
            if *parents == ["numerics"] && (*last == "steps" || *last == "t_end") {
                t.remove(if *last == "steps" { "t_end" } else { "steps" });
            }
            t.insert(last.to_string(), value);
        }
        toml::Value::Array(a) => {
            let i: usize = last.parse().map_err(|_| bad(&format!("`{last}` is not an index of an array")))?;
            let n = a.len();
            *a.get_mut(i).ok_or_else(|| bad(&format!("index {i} is past the array's {n} entries")))? = value;
        }
        _ => return Err(bad("the key's parent is not a table")),
    }
    Ok(())
}

/// Reads a scene from TOML text and checks it.  `origin` names it in errors; `dir` is where
/// the CSV files it names are looked up; `sets` are `key.path=value` overrides applied before
/// the checks.
pub fn parse(text: &str, origin: &str, dir: Option<&Path>, sets: &[String]) -> Result<Scene, SceneError> {
    let scene = parse_unchecked(text, origin, dir, sets)?;
    scene.validate().map_err(|source| SceneError::Invalid { origin: origin.to_string(), source })?;
    Ok(scene)
}

/// The same without the checks (for callers that change the scene further, then check it).
pub fn parse_unchecked(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    sets: &[String],
) -> Result<Scene, SceneError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
        SceneError::Syntax {
            origin: origin.to_string(),
            line,
            column,
            message: e.message().trim().to_string(),
        }
    })?;
    let mut root = toml::Value::Table(table);
    for s in sets {
        apply_override(&mut root, s)?;
    }
    let mut scene: Scene = serde_path_to_error::deserialize(root).map_err(|e| {
        let path = e.path().to_string();
        let message = e.inner().message().trim().to_string();
        let unknown =
            message.strip_prefix("unknown field `").and_then(|r| r.split('`').next()).map(str::to_string);
        let suggestion = unknown.as_deref().and_then(|u| closest(u, &message));
        SceneError::Key { origin: origin.to_string(), path, message, suggestion }
    })?;
    resolve_files(&mut scene, dir)?;
    Ok(scene)
}

/// Reads a scene file.
pub fn read(path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| SceneError::Io { path: path.display().to_string(), source })?;
    parse(&text, &path.display().to_string(), path.parent(), sets)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Reads rows of two numbers (`x,y`) from a CSV file; a first line that is not numeric is a
/// header.
fn read_pairs(path: &Path) -> Result<Vec<[f64; 2]>, SceneError> {
    let shown = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|source| SceneError::Io { path: shown.clone(), source })?;
    let mut rows = Vec::new();
    let mut header_seen = false;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim_start_matches('\u{feff}').trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
        match nums {
            Ok(v) if v.len() == 2 => {
                if !(v[0].is_finite() && v[1].is_finite()) {
                    return Err(SceneError::Csv {
                        path: shown,
                        line: k + 1,
                        message: "non-finite value".into(),
                    });
                }
                rows.push([v[0], v[1]]);
            }
            Ok(v) => {
                return Err(SceneError::Csv {
                    path: shown,
                    line: k + 1,
                    message: format!("expected 2 columns, found {}", v.len()),
                })
            }
            // A header: the first non-comment line, if it holds words (not a mistyped number).
            Err(_)
                if rows.is_empty()
                    && !header_seen
                    && fields.iter().all(|f| f.chars().any(char::is_alphabetic)) =>
            {
                header_seen = true;
            }
            Err(_) => {
                return Err(SceneError::Csv {
                    path: shown,
                    line: k + 1,
                    message: format!("not numbers: {line:?}"),
                })
            }
        }
    }
    Ok(rows)
}

/// Reads the CSV files a scene names into the scene.
fn resolve_files(scene: &mut Scene, dir: Option<&Path>) -> Result<(), SceneError> {
    let at = |name: &str| -> PathBuf {
        let p = Path::new(name);
        match dir {
            Some(d) if p.is_relative() => d.join(p),
            _ => p.to_path_buf(),
        }
    };
    if let Some(csv) = scene.initial.csv.take() {
        if scene.initial.points.is_some() {
            return Err(SceneError::Invalid {
                origin: scene.name.clone(),
                source: crate::config::bad(
                    "initial.csv",
                    &csv,
                    "give initial.points or initial.csv, not both",
                ),
            });
        }
        scene.initial.points = Some(read_pairs(&at(&csv))?);
    }
    if let Some(csv) = scene.initial.velocity_csv.take() {
        if scene.initial.velocities.is_some() || scene.initial.velocity.is_some() {
            return Err(SceneError::Invalid {
                origin: scene.name.clone(),
                source: crate::config::bad(
                    "initial.velocity_csv",
                    &csv,
                    "give one of initial.velocity, initial.velocities, initial.velocity_csv",
                ),
            });
        }
        scene.initial.velocities = Some(read_pairs(&at(&csv))?);
    }
    Ok(())
}

/// The resolved scene as TOML: itself a scene file that reproduces the run.
pub fn to_toml(scene: &Scene) -> String {
    toml::to_string(scene).expect("a scene serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closest_key_is_suggested() {
        let m = "unknown field `cels`, expected one of `cells`, `law`, `beta`, `mu`";
        assert_eq!(closest("cels", m).as_deref(), Some("cells"));
        assert_eq!(closest("zzzzzzzz", m), None);
    }
}
