//! `cablesim._cablesim`: the extension module under the Python package `cablesim`
//! (`python/cablesim/__init__.py` wraps it; the API is documented there and in
//! `docs/python.md`).
//!
//! * `load_scene`: a built-in scene or a scene file with `--set`-style overrides, checked
//!   as the command line checks it (a bad key raises `SceneError` naming its path);
//! * `run`: a whole run with the command line's sinks (the summary, and the archive when
//!   asked), on a worker thread so that the interpreter can take Ctrl-C (the
//!   run stops at the next step and finishes its files) and call a progress callback;
//! * [`Stepper`]: the core stepper, stepped from Python, with copies of its state as numpy
//!   arrays and checkpoints that continue bit for bit;
//! * `read_archive`: an MCAP archive read back with the bounded, damage-tolerant reader.
//!
//! Arrays handed to Python are copies (the stepper's buffers change at every step).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use cablesim_archive::summary::SummarySink;
use cablesim_archive::McapSink;
use cablesim_core::model::V2;
use cablesim_core::stepper::{StepStats, Stepper as CoreStepper};
use cablesim_run::{Recorder, RunOptions, Sink, SinkError, StepRecord};
use cablesim_scenes::{load, Scene as CoreScene, SceneError as CoreSceneError};

create_exception!(
    _cablesim,
    SceneError,
    PyValueError,
    "A scene that does not load or build: the message names what is wrong; `.key` is the key path when one key is."
);
create_exception!(
    _cablesim,
    RunError,
    PyRuntimeError,
    "A step or a run that failed (a diverged or refused step)."
);

/// The key path an error names: an unknown or mistyped key's, a value's that is out of
/// range, the first of several.
fn key_of(e: &CoreSceneError) -> Option<String> {
    match e {
        CoreSceneError::Key { path, .. } => Some(path.clone()),
        CoreSceneError::Invalid { source, .. } => Some(source.parameter.clone()),
        CoreSceneError::Several { errors } => errors.iter().find_map(key_of),
        _ => None,
    }
}

/// A `SceneError` with `.key` set (None when no one key is to blame).
fn keyed(py: Python<'_>, message: String, key: Option<String>) -> PyErr {
    let err = SceneError::new_err(message);
    let _ = err.value(py).setattr("key", key);
    err
}

fn scene_error(py: Python<'_>, e: &CoreSceneError) -> PyErr {
    keyed(py, e.to_string(), key_of(e))
}

/// A scene that loaded but does not build (a check across keys, a static start without an
/// equilibrium).
fn build_error(py: Python<'_>, e: &cablesim_scenes::config::ConfigError) -> PyErr {
    keyed(py, e.to_string(), Some(e.parameter.clone()))
}

/// A resolved scene (every default filled in, every override applied, checked).
#[pyclass(module = "cablesim._cablesim", frozen, name = "_Scene")]
#[derive(Clone)]
pub struct Scene {
    inner: CoreScene,
}

#[pymethods]
impl Scene {
    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The resolved scene as TOML: a scene file that reproduces it.
    #[getter]
    fn toml(&self) -> String {
        load::to_toml(&self.inner)
    }

    /// The resolved scene as JSON (the archive's `config` metadata).
    #[getter]
    fn json(&self) -> String {
        serde_json::to_string(&self.inner).unwrap_or_default()
    }
}

/// Loads a built-in scene (by name) or a scene file, with `KEY.PATH=VALUE` overrides.
#[pyfunction]
#[pyo3(signature = (which, sets = Vec::new()))]
fn load_scene(py: Python<'_>, which: &str, sets: Vec<String>) -> PyResult<Scene> {
    let path = Path::new(which);
    let (text, origin, dir) = match cablesim_scenes::builtin(which) {
        Some(b) if !path.exists() => (b.text.to_string(), b.path.to_string(), None),
        None if !path.exists() && !which.contains(['/', '.']) => {
            return Err(scene_error(py, &cablesim_scenes::unknown_scene(which)))
        }
        _ => {
            let text = std::fs::read_to_string(path)
                .map_err(|source| scene_error(py, &CoreSceneError::Io { path: which.to_string(), source }))?;
            (text, which.to_string(), path.parent().map(Path::to_path_buf))
        }
    };
    load::parse(&text, &origin, dir.as_deref(), &sets)
        .map(|inner| Scene { inner })
        .map_err(|e| scene_error(py, &e))
}

/// Node coordinates as an (n, 2) array (a copy).
fn xy<'py>(py: Python<'py>, v: &[V2]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y]).collect();
    Ok(PyArray1::from_vec(py, flat).reshape([v.len(), 2])?.into_any())
}

/// A step's figures as a dict.
fn stats_dict<'py>(py: Python<'py>, s: &StepStats) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", s.step)?;
    d.set_item("time", s.time)?;
    d.set_item("dt", s.dt)?;
    d.set_item("lambda_min", s.lambda_min)?;
    d.set_item("lambda_max", s.lambda_max)?;
    d.set_item("E_T", s.energy.total)?;
    d.set_item("kinetic", s.energy.kinetic)?;
    d.set_item("elastic", s.energy.elastic)?;
    d.set_item("D", s.energy.dissipated)?;
    d.set_item("W_p", s.energy.pressure_work)?;
    d.set_item("W_b", s.energy.boundary_work)?;
    d.set_item("budget_error", s.energy.budget_error)?;
    d.set_item("inner_iterations", s.inner_iterations)?;
    d.set_item("final_residual", s.final_residual)?;
    d.set_item("loops", s.loops)?;
    d.set_item("error_estimate", s.error_estimate)?;
    Ok(d)
}

/// The per-step series of `run` and `read_archive`, in this order.
const SERIES: [&str; 11] = [
    "time",
    "lambda_min",
    "lambda_max",
    "E_T",
    "D",
    "W_p",
    "W_b",
    "budget_error",
    "inner_iterations",
    "final_residual",
    "loops",
];

fn series_row(s: &StepStats) -> [f64; 11] {
    let e = &s.energy;
    [
        s.time,
        s.lambda_min,
        s.lambda_max,
        e.total,
        e.dissipated,
        e.pressure_work,
        e.boundary_work,
        e.budget_error,
        f64::from(s.inner_iterations),
        s.final_residual,
        s.loops as f64,
    ]
}

/// The result dict both `run` and `read_archive` hand the Python wrapper.
struct Collected {
    rows: Vec<[f64; 11]>,
    steps: Vec<u64>,
    shape_steps: Vec<u64>,
    shape_times: Vec<f64>,
    /// Flat x y per node, per shape.
    shapes: Vec<f64>,
    nodes: usize,
    loop_events: String,
}

impl Collected {
    fn into_dict<'py>(self, py: Python<'py>, d: &Bound<'py, PyDict>) -> PyResult<()> {
        let series = PyDict::new(py);
        series.set_item("step", PyArray1::from_vec(py, self.steps))?;
        for (k, name) in SERIES.iter().enumerate() {
            let col: Vec<f64> = self.rows.iter().map(|r| r[k]).collect();
            series.set_item(*name, PyArray1::from_vec(py, col))?;
        }
        d.set_item("series", series)?;
        let k = self.shape_times.len();
        d.set_item("shape_steps", PyArray1::from_vec(py, self.shape_steps))?;
        d.set_item("shape_times", PyArray1::from_vec(py, self.shape_times))?;
        d.set_item("shapes", PyArray1::from_vec(py, self.shapes).reshape([k, self.nodes, 2])?)?;
        d.set_item("loop_events", self.loop_events)?;
        Ok(())
    }
}

/// A sink that tells the waiting interpreter how far the run is.
struct Progress {
    tx: mpsc::Sender<(u64, f64)>,
    every: u64,
}

impl Sink for Progress {
    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        if r.step().is_multiple_of(self.every) {
            let _ = self.tx.send((r.step(), r.time()));
        }
        Ok(())
    }

    fn reads_states(&self) -> bool {
        false
    }
}

/// What the worker thread hands back.
type Worked = (cablesim_run::Finished, Recorder, SummarySink, Option<McapSink>);

/// Runs `scene` (see the package's `run`): returns a dict with `summary` (JSON text),
/// `series`, `shape_steps`, `shape_times`, `shapes`, `loop_events` (JSON text), `files`.
#[pyfunction]
#[pyo3(signature = (scene, out = None, name = None, mcap = true, log_every = None, progress = None, progress_every = 1000))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    scene: &Scene,
    out: Option<PathBuf>,
    name: Option<String>,
    mcap: bool,
    log_every: Option<u64>,
    progress: Option<Py<PyAny>>,
    progress_every: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let cfg = scene.inner.clone();
    let scenario = cablesim_scenes::build(&cfg).map_err(|e| build_error(py, &e))?;
    let total = scenario.steps;
    let name = name.unwrap_or_else(|| cfg.name.clone());
    let files = match &out {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .map_err(|e| PyOSError::new_err(format!("creating {}: {e}", dir.display())))?;
            let f = |ext: &str| dir.join(format!("{name}.{ext}"));
            (mcap.then(|| f("mcap")), Some(f("summary.json")))
        }
        None => (None, None),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = mpsc::channel();
    let opts =
        RunOptions { log_every: log_every.unwrap_or(cfg.outputs.log_every).max(1), ..Default::default() };
    let mcap_path = files.0.clone();
    let worker_stop = stop.clone();
    let worker = std::thread::spawn(move || -> Worked {
        let mut recorder = Recorder::new().step_stats().logged_states();
        let mut summary = SummarySink::default();
        let mut archive = mcap_path.as_deref().map(McapSink::new);
        let mut progress = Progress { tx, every: progress_every.max(1) };
        let finished = {
            let mut sinks: Vec<&mut dyn Sink> = vec![&mut recorder, &mut summary, &mut progress];
            if let Some(a) = archive.as_mut() {
                sinks.push(a);
            }
            cablesim_run::run(&cfg, &name, scenario, &opts, &mut sinks, &worker_stop)
        };
        (finished, recorder, summary, archive)
    });
    // Wait with the interpreter free, taking Ctrl-C and calling the progress callback.
    let mut interrupted = None;
    let mut rx = rx;
    loop {
        // The receiver is moved through the detached closure (it is Send, not Sync).
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(50)), rx));
        rx = back;
        match got {
            Ok((k, t)) => {
                if let Some(cb) = &progress {
                    if let Err(e) = cb.call1(py, (k, t, total)) {
                        stop.store(true, Ordering::Relaxed);
                        interrupted.get_or_insert(e);
                    }
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if let Err(e) = py.check_signals() {
            stop.store(true, Ordering::Relaxed);
            interrupted.get_or_insert(e);
        }
    }
    let (finished, recorder, summary, archive) =
        py.detach(|| worker.join()).map_err(|_| RunError::new_err("the run's thread panicked"))?;
    let outcome = &finished.outcome;
    let mut summary = summary.summary.ok_or_else(|| RunError::new_err("the run produced no summary"))?;
    summary.status = outcome.status;
    summary.error = outcome.error.as_ref().map(|e| e.to_string());
    if let Some(m) = &archive {
        summary.archive_messages = m.counts().iter().map(|(k, v)| (k.to_string(), *v)).collect();
    }
    if let Some(json) = &files.1 {
        summary.write_json(json).map_err(|e| PyOSError::new_err(format!("{}: {e}", json.display())))?;
    }
    if let Some(e) = finished.sink_error {
        return Err(PyOSError::new_err(format!("output failed: {}", e.chain())));
    }
    if let Some(e) = interrupted {
        // The run stopped at a step and finished its files: they are readable (and the
        // archive resumable with `cablesim resume`).
        return Err(e);
    }
    let nodes = finished.stepper.cells() + 1;
    let collected = Collected {
        rows: recorder.stats.iter().skip(1).map(series_row).collect(),
        steps: recorder.stats.iter().skip(1).map(|s| s.step).collect(),
        shape_steps: recorder.states.iter().map(|s| s.step).collect(),
        shape_times: recorder.states.iter().map(|s| s.time).collect(),
        shapes: recorder.states.iter().flat_map(|s| s.positions.iter().flat_map(|p| [p.x, p.y])).collect(),
        nodes,
        loop_events: serde_json::to_string(&recorder.loop_events).unwrap_or_default(),
    };
    let d = PyDict::new(py);
    d.set_item("summary", serde_json::to_string(&summary).unwrap_or_default())?;
    collected.into_dict(py, &d)?;
    let f = PyDict::new(py);
    for (k, p) in [("mcap", &files.0), ("summary", &files.1)] {
        if let Some(p) = p {
            f.set_item(k, p.display().to_string())?;
        }
    }
    d.set_item("files", f)?;
    Ok(d)
}

/// Reads an archive (see the package's `read_archive`): the same keys as `run`'s dict, with
/// `summary` the archive's own figures (name, status, message, steps, time, config) and
/// `recovery` saying where a cut archive ends (None for a whole one).
#[pyfunction]
fn read_archive<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let run = py
        .detach(|| cablesim_archive::runs::read_run(&path, (0.0, f64::INFINITY)))
        .map_err(|e| RunError::new_err(format!("{}: {e}", path.display())))?;
    let row = |d: &cablesim_archive::proto::StepDiagnostics| {
        [
            d.time,
            d.lambda_min,
            d.lambda_max,
            d.total_energy,
            d.dissipated,
            d.pressure_work,
            d.boundary_work,
            d.budget_error,
            f64::from(d.inner_iterations),
            d.final_residual,
            f64::from(d.loops),
        ]
    };
    let c = Collected {
        rows: run.diagnostics.iter().map(row).collect(),
        steps: run.diagnostics.iter().map(|d| d.step).collect(),
        shape_steps: run.shapes.iter().map(|s| s.step).collect(),
        shape_times: run.shapes.iter().map(|s| s.time).collect(),
        shapes: run.shapes.iter().flat_map(|s| s.x.iter().zip(&s.y).flat_map(|(x, y)| [*x, *y])).collect(),
        nodes: run.cells() + 1,
        loop_events: serde_json::to_string(&run.events).unwrap_or_default(),
    };
    let summary = serde_json::json!({
        "name": run.name,
        "status": run.status,
        "message": run.message,
        "steps": run.diagnostics.last().map_or(0, |d| d.step),
        "time": run.diagnostics.last().map_or(0.0, |d| d.time),
        "config": run.scene,
    });
    let d = PyDict::new(py);
    d.set_item("summary", summary.to_string())?;
    d.set_item("recovery", run.recovery)?;
    c.into_dict(py, &d)?;
    let f = PyDict::new(py);
    f.set_item("mcap", path.display().to_string())?;
    d.set_item("files", f)?;
    Ok(d)
}

/// A driven end's path: the positions the caller set, linear in time between them, held
/// before the first and after the last.
#[derive(Debug, Clone, Default)]
struct DrivenPath {
    points: Vec<(f64, V2)>,
}

impl DrivenPath {
    fn at(&self, t: f64) -> V2 {
        let p = &self.points;
        match p.iter().position(|r| r.0 > t) {
            None => p[p.len() - 1].1,
            Some(0) => p[0].1,
            Some(k) => {
                let (a, b) = (p[k - 1], p[k]);
                a.1 + (b.1 - a.1) * ((t - a.0) / (b.0 - a.0))
            }
        }
    }
}

/// A driven end: its side (0 left, 1 right) and its path, shared with the motion the model
/// asks for positions (and velocities, by a central difference of the path).
struct Driven {
    side: usize,
    path: Arc<Mutex<DrivenPath>>,
}

fn locked(p: &Mutex<DrivenPath>) -> std::sync::MutexGuard<'_, DrivenPath> {
    p.lock().unwrap_or_else(|e| e.into_inner())
}

/// The core stepper of a scene, stepped from Python.
#[pyclass(module = "cablesim._cablesim", subclass, name = "_Stepper")]
pub struct Stepper {
    st: CoreStepper,
    reference: Option<std::sync::Arc<dyn cablesim_scenes::Reference>>,
    driven: Vec<Driven>,
}

/// A copy of a stepper's whole state: `Stepper.restore` continues from it bit for bit.
#[pyclass(module = "cablesim._cablesim", frozen)]
pub struct Checkpoint {
    st: CoreStepper,
    /// The driven ends' paths (side, path).
    driven: Vec<(usize, DrivenPath)>,
}

#[pymethods]
impl Checkpoint {
    /// The step it was taken at.
    #[getter]
    fn step(&self) -> u64 {
        self.st.step_count()
    }

    /// Its time.
    #[getter]
    fn time(&self) -> f64 {
        self.st.time()
    }
}

/// Steps between checks for Ctrl-C in `step_to` and `steps`.
const SIGNAL_EVERY: u64 = 256;

impl Stepper {
    fn one(&mut self) -> PyResult<StepStats> {
        self.st.step().map_err(|e| RunError::new_err(format!("step {}: {e}", self.st.step_count() + 1)))
    }
}

#[pymethods]
impl Stepper {
    /// `drive`: the ends ("left", "right") whose positions the caller sets
    /// (`set_end_position`) instead of the scene's motion.
    #[new]
    #[pyo3(signature = (scene, drive = Vec::new()))]
    fn new(py: Python<'_>, scene: &Scene, drive: Vec<String>) -> PyResult<Self> {
        let mut sc = cablesim_scenes::build(&scene.inner).map_err(|e| build_error(py, &e))?;
        let mut driven = Vec::new();
        for d in &drive {
            let side = match d.as_str() {
                "left" => 0,
                "right" => 1,
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "drive: {d:?} is not an end (\"left\" or \"right\")"
                    )))
                }
            };
            if driven.iter().any(|x: &Driven| x.side == side) {
                continue;
            }
            let m = &mut sc.problem.model;
            let end = if side == 0 { &mut m.left } else { &mut m.right };
            if end.is_free() {
                return Err(PyValueError::new_err(format!(
                    "drive: the {d} end is free (its position is an unknown); give it a motion in the scene"
                )));
            }
            let path = Arc::new(Mutex::new(DrivenPath { points: vec![(0.0, end.position(0.0))] }));
            let shared = path.clone();
            *end = cablesim_core::model::EndMotion::Path(Arc::new(move |t| locked(&shared).at(t)));
            driven.push(Driven { side, path });
        }
        let st = CoreStepper::new(sc.problem, scene.inner.numerics.inner, scene.inner.outputs.loops)
            .map_err(|e| keyed(py, e.to_string(), None))?;
        Ok(Stepper { st, reference: sc.reference, driven })
    }

    /// Sets where a driven end is at time `t` (default: the end of the next step); it moves
    /// there linearly from where it was set before.  `t` must lie after the current time;
    /// positions set for later times are dropped.
    #[pyo3(signature = (side, x, y, t = None))]
    fn set_end_position(&mut self, side: &str, x: f64, y: f64, t: Option<f64>) -> PyResult<()> {
        let k = match side {
            "left" => 0,
            "right" => 1,
            _ => {
                return Err(PyValueError::new_err(format!("{side:?} is not an end (\"left\" or \"right\")")))
            }
        };
        let Some(d) = self.driven.iter().find(|d| d.side == k) else {
            return Err(PyValueError::new_err(format!(
                "the {side} end is not driven (Stepper(scene, drive=[\"{side}\"]))"
            )));
        };
        let (now, dt) = (self.st.time(), self.st.dt());
        let t = t.unwrap_or(now + dt);
        let after = t.is_finite() && t > now + 1e-9 * dt;
        if !after || !x.is_finite() || !y.is_finite() {
            return Err(PyValueError::new_err(format!(
                "set_end_position({side}, {x}, {y}, t = {t}): expected finite coordinates at a time after t = {now}"
            )));
        }
        let mut p = locked(&d.path);
        p.points.retain(|q| q.0 < t);
        // The levels the schemes read reach back three steps (the velocity's difference a
        // hair further): older points are not needed.
        let keep = now - 8.0 * dt;
        while p.points.len() > 2 && p.points[1].0 < keep {
            p.points.remove(0);
        }
        p.points.push((t, V2::new(x, y)));
        Ok(())
    }

    /// One step: its figures as a dict.
    fn step<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.one()?;
        stats_dict(py, &s)
    }

    /// `n` steps (Ctrl-C stops between two); the last step's figures, or None for n = 0.
    fn steps<'py>(&mut self, py: Python<'py>, n: u64) -> PyResult<Option<Bound<'py, PyDict>>> {
        let mut last = None;
        for k in 0..n {
            last = Some(self.one()?);
            if k % SIGNAL_EVERY == SIGNAL_EVERY - 1 {
                py.check_signals()?;
            }
        }
        last.map(|s| stats_dict(py, &s)).transpose()
    }

    /// Steps until the time reaches `t` (to a millionth of a step); returns the steps taken.
    fn step_to(&mut self, py: Python<'_>, t: f64) -> PyResult<u64> {
        let mut taken = 0;
        while self.st.time() < t - 1e-6 * self.st.dt() {
            self.one()?;
            taken += 1;
            if taken % SIGNAL_EVERY == 0 {
                py.check_signals()?;
            }
        }
        Ok(taken)
    }

    /// Steps taken.
    #[getter]
    fn step_count(&self) -> u64 {
        self.st.step_count()
    }

    /// Simulated time.
    #[getter]
    fn time(&self) -> f64 {
        self.st.time()
    }

    /// The step size.
    #[getter]
    fn dt(&self) -> f64 {
        self.st.dt()
    }

    /// Cells N.
    #[getter]
    fn cells(&self) -> usize {
        self.st.cells()
    }

    /// Node positions, an (N + 1, 2) array (a copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        xy(py, self.st.positions())
    }

    /// Node velocities, an (N + 1, 2) array (a copy).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        xy(py, self.st.velocities())
    }

    /// Cell stretches, an (N,) array (a copy).
    #[getter]
    fn stretch<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.st.stretch())
    }

    /// The scene's exact solution at the nodes now, an (N + 1, 2) array; None for a scene
    /// without one (the transverse impact has one).
    fn reference_positions<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let Some(r) = &self.reference else { return Ok(None) };
        let n = self.st.cells();
        let t = self.st.time();
        let pts: Vec<V2> = (0..=n).map(|i| r.position(i as f64 / n as f64, t)).collect();
        xy(py, &pts).map(Some)
    }

    /// Live loops.
    #[getter]
    fn loops(&self) -> usize {
        self.st.loop_tracker().map_or(0, |t| t.count())
    }

    /// The energy budget now: E_T, kinetic, elastic, D, W_p, W_b, budget_error.
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.st.energy();
        let d = PyDict::new(py);
        for (k, v) in [
            ("E_T", e.total),
            ("kinetic", e.kinetic),
            ("elastic", e.elastic),
            ("D", e.dissipated),
            ("W_p", e.pressure_work),
            ("W_b", e.boundary_work),
            ("budget_error", e.budget_error),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// A copy of the whole state (levels, velocities, solver and loop state).
    fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            st: self.st.clone(),
            driven: self.driven.iter().map(|d| (d.side, locked(&d.path).clone())).collect(),
        }
    }

    /// Back to a checkpoint of this scene's stepper: the steps that follow are bit for bit
    /// those taken after the checkpoint the first time.
    fn restore(&mut self, cp: &Checkpoint) -> PyResult<()> {
        if cp.st.cells() != self.st.cells()
            || cp.st.dt() != self.st.dt()
            || cp.st.scheme() != self.st.scheme()
        {
            return Err(PyValueError::new_err(format!(
                "a checkpoint of {} cells at dt = {} does not fit this stepper ({} cells, dt = {})",
                cp.st.cells(),
                cp.st.dt(),
                self.st.cells(),
                self.st.dt()
            )));
        }
        let sides = |v: &mut dyn Iterator<Item = usize>| v.collect::<Vec<_>>();
        if sides(&mut cp.driven.iter().map(|d| d.0)) != sides(&mut self.driven.iter().map(|d| d.side)) {
            return Err(PyValueError::new_err("a checkpoint of a stepper with other driven ends"));
        }
        // The clone shares the driven paths with this stepper: their points go back too.
        self.st = cp.st.clone();
        for (d, (_, path)) in self.driven.iter().zip(&cp.driven) {
            *locked(&d.path) = path.clone();
        }
        Ok(())
    }
}

/// The extension module.
#[pymodule]
fn _cablesim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_class::<Stepper>()?;
    m.add_class::<Checkpoint>()?;
    m.add_function(wrap_pyfunction!(load_scene, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(read_archive, m)?)?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add("SERIES", SERIES.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
