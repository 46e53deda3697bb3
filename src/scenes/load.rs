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
    #[error("{}{path}: {message}{}", culprit(origin, at, set), suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    Key {
        /// File name or built-in name.
        origin: String,
        /// The full key path (`cable.cells`).
        path: String,
        /// What is wrong, in the scene's words.
        message: String,
        /// The closest valid key or name, for an unknown one.
        suggestion: Option<Box<str>>,
        /// Where the file writes it (1-based line and column), if it does.
        at: Option<(u32, u32)>,
        /// The `--set` override that gave it, if one did.
        set: Option<Box<str>>,
    },
    /// Several of the above, all a file's mistakes at once.
    #[error("{} problems:\n{}", errors.len(), errors.iter().map(|e| format!("  {e}")).collect::<Vec<_>>().join("\n"))]
    Several {
        /// The problems, in the order of the file.
        errors: Vec<SceneError>,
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
    #[error("{}{source}", culprit(origin, at, set))]
    Invalid {
        /// File name or built-in name.
        origin: String,
        /// The check that failed (boxed: an error is the cold path, and a small one keeps
        /// every `Result` of the scene functions small).
        #[source]
        source: Box<ConfigError>,
        /// Where the file writes the key (1-based line and column), if it does.
        at: Option<(u32, u32)>,
        /// The `--set` override that gave it, if one did.
        set: Option<Box<str>>,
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

/// Who is to blame, as an error's prefix: the `--set` override, or the file and where in it.
fn culprit(origin: &str, at: &Option<(u32, u32)>, set: &Option<Box<str>>) -> String {
    match (set, at) {
        (Some(s), _) => format!("--set {s}: "),
        (None, Some((l, c))) => format!("{origin}, line {l}, column {c}: "),
        (None, None) => format!("{origin}: "),
    }
}

impl SceneError {
    /// A check that failed on a scene with no text behind it (a built-in changed by flags,
    /// a scene built in code).
    pub fn invalid(origin: &str, source: ConfigError) -> SceneError {
        SceneError::Invalid { origin: origin.to_string(), source: Box::new(source), at: None, set: None }
    }
}

/// Edit distance, for suggesting the closest valid key.
pub fn distance(a: &str, b: &str) -> usize {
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
/// the checks.  Every problem is reported at once ([`SceneError::Several`]), each with where
/// the file writes it or the override that gave it.
pub fn parse(text: &str, origin: &str, dir: Option<&Path>, sets: &[String]) -> Result<Scene, SceneError> {
    let (read, mut errors) = read_all(text, origin, dir, sets)?;
    if let Some(r) = &read {
        errors.extend(r.problems().into_iter().map(|e| invalid_at(text, origin, sets, e)));
    }
    conclude(read.map(|r| r.scene), errors)
}

/// Checks a scene read by [`parse_unchecked`] from `text` and `sets` (and changed since, by
/// flags): every problem at once, each located in the text or blamed on its override.
pub fn check(scene: &Scene, text: &str, origin: &str, sets: &[String]) -> Result<(), SceneError> {
    let errors: Vec<SceneError> =
        scene.problems().into_iter().map(|e| invalid_at(text, origin, sets, e)).collect();
    conclude(Some(()), errors)
}

/// The same without the checks (for callers that change the scene further, then check it).
pub fn parse_unchecked(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    sets: &[String],
) -> Result<Scene, SceneError> {
    let (read, errors) = read_all(text, origin, dir, sets)?;
    conclude(read.map(|r| r.scene), errors)
}

/// The scene, or its problems in the file's order (those the file does not locate last).
fn conclude<T>(scene: Option<T>, mut errors: Vec<SceneError>) -> Result<T, SceneError> {
    let line = |e: &SceneError| match e {
        SceneError::Key { at, .. } | SceneError::Invalid { at, .. } => at.map_or(u32::MAX, |a| a.0),
        _ => u32::MAX,
    };
    errors.sort_by_key(line);
    match (scene, errors.len()) {
        (Some(s), 0) => Ok(s),
        (_, 1) => Err(errors.remove(0)),
        _ => Err(SceneError::Several { errors }),
    }
}

/// A key path as the overrides write it: `loads.pressure.0.center` (serde writes the index
/// as `[0]`; its root is `.`).
fn dotted(path: &str) -> String {
    let p = path.replace('[', ".").replace(']', "");
    p.trim_matches('.').to_string()
}

/// The override that gave the key `path` (or a table holding it, or a key inside it): the
/// last one, as the last one wins.
fn set_for(sets: &[String], path: &str) -> Option<Box<str>> {
    sets.iter()
        .rev()
        .find(|s| {
            let key = s.split('=').next().unwrap_or("").trim();
            !key.is_empty()
                && (key == path
                    || path.starts_with(&format!("{key}."))
                    || key.starts_with(&format!("{path}.")))
        })
        .map(|s| s.as_str().into())
}

/// Where `text` writes `path`, as an error carries it.
fn located(text: &str, path: &str) -> Option<(u32, u32)> {
    crate::diagnose::locate(text, path)
        .map(|(l, c)| (l.min(u32::MAX as usize) as u32, c.min(u32::MAX as usize) as u32))
}

/// A failed check, with where the file writes its key or the override that gave it.
fn invalid_at(text: &str, origin: &str, sets: &[String], source: ConfigError) -> SceneError {
    let key = dotted(&source.parameter);
    let set = set_for(sets, &key);
    let at = if set.is_some() { None } else { located(text, &key) };
    SceneError::Invalid { origin: origin.to_string(), source: Box::new(source), at, set }
}

/// A value of the kind a deserializer's message expects, to stand in for a bad or missing
/// key so the rest of the file is read (its own checks are not reported): the first name of
/// an enum's list, a number, a table, ...; for a missing key, the value a built-in scene
/// gives it.
fn placeholder(raw: &str, path: &str) -> Option<toml::Value> {
    use toml::Value as V;
    // The first built-in scene's value where one gives the key (the stand-in then fits the
    // rest of a scene like it: 500 cells, not 4, for a load 4 cells wide).
    let builtin = crate::CATALOGUE.iter().find_map(|b| {
        let root = toml::Value::Table(b.text.parse::<toml::Table>().ok()?);
        path.split('.').try_fold(&root, |v, k| v.get(k)).cloned()
    });
    if builtin.is_some() || raw.starts_with("missing field") {
        return builtin;
    }
    if raw.starts_with("unknown variant") {
        return crate::diagnose::listed(raw).first().map(|n| V::String(n.clone()));
    }
    let expected = raw.rsplit("expected ").next().unwrap_or("").trim();
    Some(match expected {
        "usize" | "u64" | "u32" | "u16" | "u8" | "i64" | "i32" => V::Integer(4),
        "f64" | "f32" => V::Float(1.0),
        "a boolean" | "bool" => V::Boolean(false),
        "a string" | "a borrowed string" => V::String(String::new()),
        "a sequence" => V::Array(Vec::new()),
        e if e.starts_with("struct") || e == "a map" => V::Table(Default::default()),
        _ => return None,
    })
}

/// The node holding the dotted `path`'s last key, and that key (its parents must exist).
fn parent_of<'a, 'p>(root: &'a mut toml::Value, path: &'p str) -> Option<(&'a mut toml::Value, &'p str)> {
    let (parents, last) = match path.rsplit_once('.') {
        Some((p, l)) => (Some(p), l),
        None => (None, path),
    };
    let mut cur = root;
    for k in parents.into_iter().flat_map(|p| p.split('.')) {
        cur = match cur {
            toml::Value::Table(t) => t.get_mut(k)?,
            toml::Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some((cur, last))
}

/// Puts `v` at the dotted `path` (its parents must exist); `false` if they do not.
fn put_at(root: &mut toml::Value, path: &str, v: toml::Value) -> bool {
    match parent_of(root, path) {
        Some((toml::Value::Table(t), last)) => {
            t.insert(last.to_string(), v);
            true
        }
        Some((toml::Value::Array(a), last)) => match last.parse::<usize>().ok().and_then(|i| a.get_mut(i)) {
            Some(slot) => {
                *slot = v;
                true
            }
            None => false,
        },
        _ => false,
    }
}

/// Removes the node at the dotted `path`; `false` if there is none.
fn remove_at(root: &mut toml::Value, path: &str) -> bool {
    match parent_of(root, path) {
        Some((toml::Value::Table(t), last)) => t.remove(last).is_some(),
        Some((toml::Value::Array(a), last)) => match last.parse::<usize>() {
            Ok(i) if i < a.len() => {
                a.remove(i);
                true
            }
            _ => false,
        },
        _ => false,
    }
}

/// A scene as read: with the keys that stand in for bad or missing ones (their problems are
/// noted; the checks of their values are not reported).
struct Read {
    scene: Scene,
    stand_ins: Vec<String>,
}

impl Read {
    /// The scene's check problems but those of a stand-in (or of a key inside one).
    fn problems(&self) -> Vec<ConfigError> {
        let mine = |p: &str| self.stand_ins.iter().any(|s| p == s || p.starts_with(&format!("{s}.")));
        self.scene.problems().into_iter().filter(|e| !mine(&e.parameter)).collect()
    }
}

/// The problems but a missing key that a misspelt one beside it stands for (`cels` for
/// `cells`: one mistake, told once, as the unknown key with its suggestion).
fn without_echoes(errors: Vec<SceneError>) -> Vec<SceneError> {
    let parent = |p: &str| p.rsplit_once('.').map_or(String::new(), |(a, _)| a.to_string());
    let typos: Vec<(String, String)> = errors
        .iter()
        .filter_map(|e| match e {
            SceneError::Key { path, suggestion: Some(s), message, .. }
                if message.starts_with("unknown key") =>
            {
                Some((parent(path), s.to_string()))
            }
            _ => None,
        })
        .collect();
    errors
        .into_iter()
        .filter(|e| match e {
            SceneError::Key { path, message, .. } if message.starts_with("missing key") => {
                let (p, k) = (parent(path), path.rsplit('.').next().unwrap_or("").to_string());
                !typos.contains(&(p, k))
            }
            _ => true,
        })
        .collect()
}

/// Problems read before a key is removed to read on: at most this many.
const MAX_KEY_PROBLEMS: usize = 32;

/// The scene's TOML read into a [`Scene`], reading past each bad key: its problem is noted,
/// the key removed, and the rest read again, until the scene reads (its problems are then
/// the bad keys; the scene, with their defaults, is also checked) or a removed key was
/// needed (`None`: the checks would only repeat it).  A syntax error, a malformed override
/// or an unreadable CSV file ends the reading at once.
fn read_all(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    sets: &[String],
) -> Result<(Option<Read>, Vec<SceneError>), SceneError> {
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
    let mut errors = Vec::new();
    let mut stand_ins: Vec<String> = Vec::new();
    let read = loop {
        if errors.len() >= MAX_KEY_PROBLEMS {
            break None;
        }
        let e = match serde_path_to_error::deserialize::<_, Scene>(root.clone()) {
            Ok(mut scene) => {
                resolve_files(&mut scene, dir)?;
                break Some(Read { scene, stand_ins });
            }
            Err(e) => e,
        };
        let parent = dotted(&e.path().to_string());
        let raw = e.inner().message().trim().to_string();
        let named =
            |prefix: &str| raw.strip_prefix(prefix).and_then(|r| r.split('`').next()).map(str::to_string);
        let (unknown, missing) = (named("unknown field `"), named("missing field `"));
        // serde names an unknown key in its path, a missing one by its table.
        let path = match unknown.as_ref().or(missing.as_ref()) {
            Some(k) if parent == *k || parent.ends_with(&format!(".{k}")) => parent,
            Some(k) if !parent.is_empty() => format!("{parent}.{k}"),
            Some(k) => k.clone(),
            None => parent,
        };
        if stand_ins.contains(&path) {
            // Its stand-in did not read either: its problem is already noted.
            break None;
        }
        let wrong = unknown.clone().or_else(|| named("unknown variant `"));
        let suggestion = wrong.as_deref().and_then(|u| closest(u, &raw)).map(String::into_boxed_str);
        let set = set_for(sets, &path);
        let at = if set.is_some() { None } else { located(text, &path) };
        let message = crate::diagnose::scene_words(&raw);
        errors.push(SceneError::Key {
            origin: origin.to_string(),
            path: path.clone(),
            message,
            suggestion,
            at,
            set,
        });
        // Read on: an unknown key without it, a bad or missing one with a stand-in.
        let read_on = match (&unknown, placeholder(&raw, &path)) {
            (Some(_), _) => remove_at(&mut root, &path),
            (None, Some(v)) => {
                stand_ins.push(path.clone());
                put_at(&mut root, &path, v)
            }
            (None, None) => false,
        };
        if !read_on {
            break None;
        }
    };
    Ok((read, without_echoes(errors)))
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
            return Err(SceneError::invalid(
                &scene.name,
                crate::config::bad("initial.csv", &csv, "give initial.points or initial.csv, not both"),
            ));
        }
        scene.initial.points = Some(read_pairs(&at(&csv))?);
    }
    if let Some(csv) = scene.initial.velocity_csv.take() {
        if scene.initial.velocities.is_some() || scene.initial.velocity.is_some() {
            return Err(SceneError::invalid(
                &scene.name,
                crate::config::bad(
                    "initial.velocity_csv",
                    &csv,
                    "give one of initial.velocity, initial.velocities, initial.velocity_csv",
                ),
            ));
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
