//! The study file (`docs/studies.md`): a base scene, a grid and zipped lists over scene keys,
//! an ensemble of reproducibly perturbed replicas, the quantities of interest and the plots.
//! [`parse`] (and [`read`] of a file) is the one validation: every error names the study key path, and a study that
//! loads has only valid scenes in it (each point's scene is built and checked here).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use cablesim_scenes::{load as scene_load, Scene, SceneError};

/// Why a study file was refused.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The TOML does not parse.
    #[error("{origin}: TOML syntax error at line {line}, column {column}: {message}")]
    Syntax {
        /// The study file.
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A key is unknown, missing, of the wrong type, or its value is out of range.
    #[error("{origin}: {path}: {message}")]
    Key {
        /// The study file.
        origin: String,
        /// The study key path (`ensemble.replicas`, `grid."cable.mu"[2]`).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
}

/// `[study]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyHead {
    /// Name: part of the Rerun application id of every run (`cablesim-study-NAME`).
    pub name: String,
    /// The base scene: a built-in scene's name or a scene file (relative to the study file).
    pub scene: String,
    /// Overrides of the base scene, in the `--set key.path=value` syntax.
    #[serde(default)]
    pub set: Vec<String>,
}

/// `[ensemble]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ensemble {
    /// Replicas per point R: 1 ..= 100,000.
    pub replicas: u64,
    /// Seed of replica 0; replica r has seed `seed + r` (the same at every point).
    #[serde(default)]
    pub seed: u64,
    /// Relative amplitude of the perturbation: 0 ..= 0.1.
    #[serde(default)]
    pub epsilon: f64,
    /// The floating-point scene keys each replica multiplies by `1 + epsilon u`, u uniform in
    /// [-1, 1) (one draw per key, in this order).
    #[serde(default)]
    pub perturb: Vec<String>,
}

impl Default for Ensemble {
    fn default() -> Self {
        Ensemble { replicas: 1, seed: 0, epsilon: 0.0, perturb: Vec::new() }
    }
}

/// `[[qoi.windows]]`: a time interval `[start, end)` whose loops and stretch are reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindowSpec {
    /// Column suffix: `[a-z0-9_]+`, unique.
    pub name: String,
    /// Start time (inclusive).
    pub start: f64,
    /// End time (exclusive).
    pub end: f64,
}

impl Default for QoiSpec {
    fn default() -> Self {
        QoiSpec { windows: Vec::new(), energy_at: Vec::new(), lookback: default_lookback() }
    }
}

/// `[qoi]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QoiSpec {
    /// Interaction windows.
    #[serde(default)]
    pub windows: Vec<WindowSpec>,
    /// Times at which E_T is reported (the level nearest to each).
    #[serde(default)]
    pub energy_at: Vec<f64>,
    /// How far back before a window's first loop `lam_before` looks: (0, 1000] time units.
    #[serde(default = "default_lookback")]
    pub lookback: f64,
}

fn default_lookback() -> f64 {
    0.5
}

/// The y of a plot: one column, or several.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Columns {
    /// One.
    One(String),
    /// Several.
    Many(Vec<String>),
}

impl Columns {
    /// The names.
    pub fn names(&self) -> Vec<String> {
        match self {
            Columns::One(s) => vec![s.clone()],
            Columns::Many(v) => v.clone(),
        }
    }
}

/// `[[plots]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlotSpec {
    /// File stem of the PNG (default: built from x and y).
    #[serde(default)]
    pub name: Option<String>,
    /// `"window"` (y: a per-window family `loops`, `lam_min`, `lam_pre`, `formed`; one
    /// line per point against the windows' mid times) or a grid / zip key (y: columns).
    pub x: String,
    /// The column(s) drawn, one panel each on its own y axis: ensemble mean with its
    /// bootstrap band.
    pub y: Columns,
    /// Logarithmic x axis.
    #[serde(default)]
    pub log_x: bool,
}

/// The study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// `[study]`.
    pub study: StudyHead,
    /// Cartesian product over scene keys (keys in sorted order, the last varying fastest).
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<toml::Value>>,
    /// Zipped lists: each table's lists (of equal length) vary together; the groups form a
    /// product with each other and with the grid, inside it.
    #[serde(default)]
    pub zip: Vec<BTreeMap<String, Vec<toml::Value>>>,
    /// The ensemble (default: one unperturbed replica).
    #[serde(default)]
    pub ensemble: Ensemble,
    /// Quantities of interest.
    #[serde(default)]
    pub qoi: QoiSpec,
    /// Plots of `study merge`.
    #[serde(default)]
    pub plots: Vec<PlotSpec>,
}

/// One point of the study: a value for every grid and zip key.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// (scene key, value), in grid then zip order.
    pub values: Vec<(String, toml::Value)>,
    /// The point's scene (before the replica's perturbation), validated.
    pub scene: Scene,
}

/// A validated study.
#[derive(Debug, Clone)]
pub struct Study {
    /// The file as read.
    pub file: StudyFile,
    /// Its text (copied into the study folder).
    pub text: String,
    /// The base scene, resolved, in its file form (overrides applied).
    pub base_text: String,
    /// Every point, in order.
    pub points: Vec<Point>,
}

/// Most runs a study may plan.
pub const MAX_RUNS: u64 = 1_000_000;

/// The built-in families of per-window columns.
pub const WINDOW_FAMILIES: [&str; 10] = [
    "loops",
    "formed",
    "lam_min",
    "lam_pre",
    "t_first",
    "lam_before",
    "pre_below_half",
    "distinct",
    "loop_length",
    "loop_area",
];

/// Where the quantity columns are described, for the errors that refuse an unknown one.
pub const QUANTITY_DOCS: &str = "docs/studies.md, section \"Quantity columns\"";

/// A per-window family's unit (its plots' y axis) and whether its values are integers.
pub fn family_kind(fam: &str) -> Option<(&'static str, bool)> {
    Some(match fam {
        "loops" => ("crossings", true),
        "formed" => ("probability", true),
        "lam_min" | "lam_pre" | "lam_before" => ("stretch lambda", false),
        "t_first" => ("t", false),
        "pre_below_half" => ("fraction", true),
        "distinct" => ("distinct loops", true),
        "loop_length" => ("material length", false),
        "loop_area" => ("area", false),
        _ => return None,
    })
}

/// A quantity column's unit (its plots' y axis) and whether its values are integers (counts
/// and 0/1 flags: an Int64 column of the table); None for a name that is not a quantity
/// column of any study.
pub fn quantity_kind(col: &str) -> Option<(&'static str, bool)> {
    Some(match col {
        "steps" => ("count", true),
        "time" => ("t", false),
        "lambda_min" => ("stretch lambda", false),
        "loops_total" => ("crossings", true),
        "distinct_total" => ("distinct loops", true),
        "final_energy" => ("energy", false),
        "budget_error_relative" => ("nondimensional", false),
        "inner_iterations_mean" => ("iterations", false),
        "inner_iterations_max" => ("iterations", true),
        "wall_seconds" => ("s", false),
        _ if col.strip_prefix("E_T_at_").is_some_and(|t| !t.is_empty()) => ("energy", false),
        _ => {
            return WINDOW_FAMILIES.iter().find_map(|fam| {
                let window = col.strip_prefix(fam)?.strip_prefix('_')?;
                (!window.is_empty()).then(|| family_kind(fam)).flatten()
            })
        }
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    (before.matches('\n').count() + 1, before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1)
}

fn quoted(key: &str) -> String {
    format!("\"{key}\"")
}

/// The scene-file text of a base scene (a built-in name, or a file relative to `dir`), and
/// the folder its CSV files are read from.
fn base_scene_text(name: &str, dir: Option<&Path>) -> Result<(String, String, Option<PathBuf>), String> {
    let path = match dir {
        Some(d) if Path::new(name).is_relative() => d.join(name),
        _ => PathBuf::from(name),
    };
    match cablesim_scenes::builtin(name) {
        Some(b) if !path.exists() => Ok((b.text.to_string(), b.path.to_string(), None)),
        _ => {
            let text = std::fs::read_to_string(&path).map_err(|e| {
                format!(
                    "{}: not a built-in scene ({}) and not a readable file: {e}",
                    path.display(),
                    cablesim_scenes::CATALOGUE.iter().map(|b| b.name).collect::<Vec<_>>().join(", ")
                )
            })?;
            Ok((text, path.display().to_string(), path.parent().map(Path::to_path_buf)))
        }
    }
}

/// An override in the `--set` syntax for a TOML value.
pub fn set_of(key: &str, v: &toml::Value) -> String {
    format!("{key}={v}")
}

/// The base scene's text for its points: the resolved scene, its horizon in time where the
/// scene (or the study's `set`) gave one, so that a point changing `numerics.dt` keeps the
/// horizon and not the step count (the resolved form of a fixed-step scene gives steps).
fn with_horizon(base: &Scene) -> String {
    let text = scene_load::to_toml(base);
    let (Some(t_end), None) = (base.numerics.t_end, base.numerics.adaptive) else {
        return text;
    };
    let mut table: toml::Table = text.parse().expect("a serialised scene reads back");
    if let Some(toml::Value::Table(n)) = table.get_mut("numerics") {
        n.remove("steps");
        n.insert("t_end".into(), toml::Value::Float(t_end));
    }
    toml::to_string(&table).expect("a scene's table serialises")
}

/// Reads and validates a study file (`origin` names it in errors; `dir`: where the base
/// scene file is looked up).
pub fn parse(text: &str, origin: &str, dir: Option<&Path>) -> Result<Study, StudyError> {
    let key = |path: String, message: String| StudyError::Key { origin: origin.to_string(), path, message };
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        let (line, column) = e.span().map_or((0, 0), |s| line_col(text, s.start));
        StudyError::Syntax { origin: origin.into(), line, column, message: e.message().trim().to_string() }
    })?;
    let file: StudyFile = serde_path_to_error::deserialize(toml::Value::Table(table))
        .map_err(|e| key(e.path().to_string(), e.inner().message().trim().to_string()))?;
    let h = &file.study;
    if h.name.is_empty() || !h.name.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)) {
        return Err(key(
            "study.name".into(),
            format!("{:?}: expected a non-empty name of [A-Za-z0-9._-]", h.name),
        ));
    }
    // The base scene with its overrides, resolved (CSV files read) and checked.
    let (scene_text, scene_origin, scene_dir) =
        base_scene_text(&h.scene, dir).map_err(|m| key("study.scene".into(), m))?;
    let base = scene_load::parse(&scene_text, &scene_origin, scene_dir.as_deref(), &h.set)
        .map_err(|e: SceneError| key("study.set".into(), e.to_string()))?;
    let base_text = with_horizon(&base);
    let scene_at = |sets: &[String]| scene_load::parse(&base_text, "the base scene", None, sets);
    // Every key of the grid and of the zips, each value on its own: a key that is no scene
    // key, or a value out of its range, is named here with its study key path.
    let (seen, axes) = axes_of(&file, &key)?;
    let mut alone: BTreeMap<(String, String), (String, String)> = BTreeMap::new();
    for (k, path) in &seen {
        let vals: Vec<&toml::Value> = file
            .grid
            .get(*k)
            .map(|v| v.iter().collect())
            .unwrap_or_else(|| file.zip.iter().filter_map(|g| g.get(*k)).flatten().collect());
        for (i, v) in vals.iter().enumerate() {
            if let toml::Value::Table(_) = v {
                return Err(key(format!("{path}[{i}]"), "expected a value, not a table".into()));
            }
            // A key that is no scene key, or a malformed override, is refused here; a value the
            // scene refuses on its own may be valid together with the point's other values
            // (`numerics.inner = "rk4"` with `numerics.dt_star`), so it is only noted, and
            // named below if a point holding it is refused.
            if let Err(e) = scene_at(&[set_of(k, v)]) {
                let unknown = matches!(&e, SceneError::Key { message, .. } if message.starts_with("unknown key"))
                    || matches!(&e, SceneError::Override { .. });
                if unknown {
                    return Err(key(format!("{path}[{i}]"), scene_message(k, &e)));
                }
                alone.insert((k.to_string(), v.to_string()), (format!("{path}[{i}]"), scene_message(k, &e)));
            }
        }
        if vals.iter().enumerate().any(|(i, v)| vals[..i].contains(v)) {
            return Err(key(path.clone(), "a value is listed twice (the same run twice)".into()));
        }
    }
    // The ensemble, the quantities of interest.
    let e = &file.ensemble;
    check_ensemble(e, &base_text, &key)?;
    check_qoi(&file.qoi, &key)?;
    // The points: the product of the axes, each point's scene checked as a whole.
    let total_points: u64 = axes.iter().map(|a| a.len() as u64).product();
    let runs = total_points.saturating_mul(e.replicas);
    if runs > MAX_RUNS {
        return Err(key("grid".into(), format!("{runs} runs: at most {MAX_RUNS}")));
    }
    let mut points = Vec::with_capacity(total_points as usize);
    let mut idx = vec![0usize; axes.len()];
    for _ in 0..total_points {
        let values: Vec<(String, toml::Value)> =
            idx.iter().zip(&axes).flat_map(|(&i, a)| a[i].iter().cloned()).collect();
        let sets: Vec<String> = values.iter().map(|(k, v)| set_of(k, v)).collect();
        let scene = scene_at(&sets).map_err(|e| {
            // Name the value that is refused on its own, if one is; else the combination.
            match values.iter().find_map(|(k, v)| alone.get(&(k.clone(), v.to_string()))) {
                Some((path, message)) => key(path.clone(), message.clone()),
                None => key(format!("point {}", points.len()), format!("{} ({})", e, sets.join(", "))),
            }
        })?;
        points.push(Point { values, scene });
        for d in (0..axes.len()).rev() {
            idx[d] += 1;
            if idx[d] < axes[d].len() {
                break;
            }
            idx[d] = 0;
        }
    }
    // Plots.
    let varied: Vec<&str> = seen.keys().copied().collect();
    check_plots(&file, &varied, &key)?;
    Ok(Study { file, text: text.to_string(), base_text, points })
}

/// A study point's values: (scene key, value) pairs.
type Values = Vec<(String, toml::Value)>;

/// The varied keys with their study key paths, and the axes (see [`axes_of`]).
type Axes<'f> = (BTreeMap<&'f str, String>, Vec<Vec<Values>>);

/// The axes of the study's product: one per grid key (its values one by one), one per zip
/// group (its lists side by side); with the study key path of every varied scene key.  A
/// key varied twice, an empty list and zip lists of unequal lengths are refused.
fn axes_of<'f>(
    file: &'f StudyFile,
    key: &impl Fn(String, String) -> StudyError,
) -> Result<Axes<'f>, StudyError> {
    let mut seen: BTreeMap<&str, String> = BTreeMap::new();
    let mut axes: Vec<Vec<Values>> = Vec::new();
    for (k, vals) in &file.grid {
        let path = format!("grid.{}", quoted(k));
        if vals.is_empty() {
            return Err(key(path, "empty list: give at least one value".into()));
        }
        if let Some(first) = seen.insert(k, path.clone()) {
            return Err(key(path, format!("the key is also varied at {first}")));
        }
        axes.push(vals.iter().map(|v| vec![(k.clone(), v.clone())]).collect());
    }
    for (g, group) in file.zip.iter().enumerate() {
        if group.is_empty() {
            return Err(key(format!("zip[{g}]"), "empty table: give at least one key".into()));
        }
        let len = group.values().next().map_or(0, Vec::len);
        for (k, vals) in group {
            let path = format!("zip[{g}].{}", quoted(k));
            if vals.is_empty() {
                return Err(key(path, "empty list: give at least one value".into()));
            }
            if vals.len() != len {
                return Err(key(
                    path,
                    format!("{} values where the group's other lists have {len}", vals.len()),
                ));
            }
            if let Some(first) = seen.insert(k, path.clone()) {
                return Err(key(path, format!("the key is also varied at {first}")));
            }
        }
        axes.push((0..len).map(|i| group.iter().map(|(k, v)| (k.clone(), v[i].clone())).collect()).collect());
    }
    Ok((seen, axes))
}

/// The study's `[ensemble]`: replicas, epsilon and the keys it perturbs (each a float key of
/// the resolved base scene, listed once).
fn check_ensemble(
    e: &Ensemble,
    base_text: &str,
    key: &impl Fn(String, String) -> StudyError,
) -> Result<(), StudyError> {
    if !(1..=100_000).contains(&e.replicas) {
        return Err(key(
            "ensemble.replicas".into(),
            format!("{}: expected an integer in [1, 100000]", e.replicas),
        ));
    }
    if !(e.epsilon.is_finite() && (0.0..=0.1).contains(&e.epsilon)) {
        return Err(key(
            "ensemble.epsilon".into(),
            format!("{}: expected a finite value in [0, 0.1]", e.epsilon),
        ));
    }
    if e.epsilon > 0.0 && e.perturb.is_empty() {
        return Err(key("ensemble.perturb".into(), "epsilon > 0 needs the keys to perturb".into()));
    }
    let base_value: toml::Value = toml::from_str::<toml::Table>(base_text)
        .map(toml::Value::Table)
        .map_err(|e| key("study.scene".into(), format!("the resolved scene does not read back: {e}")))?;
    for (i, p) in e.perturb.iter().enumerate() {
        match lookup(&base_value, p) {
            Some(toml::Value::Float(_)) => {}
            Some(v) => {
                return Err(key(
                    format!("ensemble.perturb[{i}]"),
                    format!("{p:?} is {v}, not a floating-point scene key"),
                ))
            }
            None => {
                return Err(key(format!("ensemble.perturb[{i}]"), format!("{p:?} is not a key of the scene")))
            }
        }
        if e.perturb[..i].contains(p) {
            return Err(key(format!("ensemble.perturb[{i}]"), format!("{p:?} is listed twice")));
        }
    }
    Ok(())
}

/// The study's `[qoi]`: window names and times, the lookback, the energy sampling times.
fn check_qoi(q: &QoiSpec, key: &impl Fn(String, String) -> StudyError) -> Result<(), StudyError> {
    for (i, w) in q.windows.iter().enumerate() {
        let at = |f: &str| format!("qoi.windows[{i}].{f}");
        if w.name.is_empty()
            || !w.name.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        {
            return Err(key(at("name"), format!("{:?}: expected a name of [a-z0-9_]", w.name)));
        }
        if q.windows[..i].iter().any(|o| o.name == w.name) {
            return Err(key(at("name"), format!("{:?} is used twice", w.name)));
        }
        if !(w.start.is_finite() && w.start >= 0.0) {
            return Err(key(at("start"), format!("{}: expected a finite time >= 0", w.start)));
        }
        if !(w.end.is_finite() && w.end > w.start) {
            return Err(key(at("end"), format!("{}: expected a finite time > start = {}", w.end, w.start)));
        }
    }
    let lb = q.lookback;
    if !(lb.is_finite() && lb > 0.0 && lb <= 1000.0) {
        return Err(key("qoi.lookback".into(), format!("{lb}: expected a finite time in (0, 1000]")));
    }
    for (i, t) in q.energy_at.iter().enumerate() {
        if !(t.is_finite() && *t >= 0.0) {
            return Err(key(format!("qoi.energy_at[{i}]"), format!("{t}: expected a finite time >= 0")));
        }
    }
    Ok(())
}

/// The study's plots: each y column a quantity, each x a varied key or `"window"`.
fn check_plots(
    file: &StudyFile,
    varied: &[&str],
    key: &impl Fn(String, String) -> StudyError,
) -> Result<(), StudyError> {
    let columns = qoi_columns(&file.qoi);
    for (i, p) in file.plots.iter().enumerate() {
        let ys = p.y.names();
        if ys.is_empty() {
            return Err(key(format!("plots[{i}].y"), "give at least one column".into()));
        }
        if p.x == "window" {
            if file.qoi.windows.is_empty() {
                return Err(key(format!("plots[{i}].x"), "\"window\" needs qoi.windows".into()));
            }
            if let Some(y) = ys.iter().find(|y| !WINDOW_FAMILIES.contains(&y.as_str())) {
                return Err(key(
                    format!("plots[{i}].y"),
                    format!(
                        "{y:?}: with x = \"window\", expected one of {} (see {QUANTITY_DOCS})",
                        WINDOW_FAMILIES.join(", ")
                    ),
                ));
            }
        } else {
            if !varied.contains(&p.x.as_str()) {
                return Err(key(
                    format!("plots[{i}].x"),
                    format!("{:?}: expected \"window\" or a varied key ({})", p.x, varied.join(", ")),
                ));
            }
            if let Some(y) = ys.iter().find(|y| !columns.contains(y)) {
                return Err(key(
                    format!("plots[{i}].y"),
                    format!("{y:?}: not a quantity ({}; see {QUANTITY_DOCS})", columns.join(", ")),
                ));
            }
        }
        if let Some(n) = &p.name {
            if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c)) {
                return Err(key(
                    format!("plots[{i}].name"),
                    format!("{n:?}: expected a file stem of [A-Za-z0-9._-]"),
                ));
            }
        }
    }
    Ok(())
}

/// The message of a scene error for a study key: the scene's own (it names the scene key).
fn scene_message(k: &str, e: &SceneError) -> String {
    match e {
        SceneError::Key { path, message, suggestion, .. } => format!(
            "{k:?} is not a valid scene key ({path}: {message}{})",
            suggestion.as_ref().map(|s| format!("; did you mean `{s}`?")).unwrap_or_default()
        ),
        other => other.to_string(),
    }
}

/// The value at a dotted scene key path (array entries by index).
pub fn lookup<'a>(root: &'a toml::Value, path: &str) -> Option<&'a toml::Value> {
    path.split('.').try_fold(root, |cur, k| match cur {
        toml::Value::Table(t) => t.get(k),
        toml::Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => None,
    })
}

/// Reads a study file.
pub fn read(path: &Path) -> Result<Study, StudyError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| StudyError::Io { path: path.display().to_string(), source })?;
    parse(&text, &path.display().to_string(), path.parent())
}

/// A time as a column-name suffix (`1`, `2.5`).
pub fn time_label(t: f64) -> String {
    format!("{t}")
}

/// The names of the quantity-of-interest columns, in table order.
pub fn qoi_columns(q: &QoiSpec) -> Vec<String> {
    let mut c: Vec<String> = [
        "steps",
        "time",
        "lambda_min",
        "loops_total",
        "distinct_total",
        "final_energy",
        "budget_error_relative",
        "inner_iterations_mean",
        "inner_iterations_max",
        "wall_seconds",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for w in &q.windows {
        for f in WINDOW_FAMILIES {
            c.push(format!("{f}_{}", w.name));
        }
    }
    for t in &q.energy_at {
        c.push(format!("E_T_at_{}", time_label(*t)));
    }
    c
}
