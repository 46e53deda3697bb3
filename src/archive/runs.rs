//! A whole archived run in memory, for the readers that look at all of it (`compare`,
//! `study view`, the Python package's `read_archive`): every step's diagnostics, the logged
//! shapes, the loop events, how the run ended and, for a cut archive, where it ends.  Built on
//! [`read_steps`], the one reader of an archive's steps.

use std::path::{Path, PathBuf};

use crate::archive::{config_of, run_metadata, ArchiveError};
use crate::proto;
use crate::steps::{read_steps, Item};
use crate::topics::key;
use cablesim_core::loops::LoopEvent;
use cablesim_scenes::Scene;

/// One logged shape of a run (paper coordinates).
#[derive(Debug, Clone)]
pub struct Shape {
    /// Its step.
    pub step: u64,
    /// Its time.
    pub time: f64,
    /// Node x positions, N + 1.
    pub x: Vec<f64>,
    /// Node y positions, N + 1.
    pub y: Vec<f64>,
    /// The live loops as node ranges: first, last, first, last, ...
    pub loops: Vec<u32>,
}

/// An archived run, read whole.
#[derive(Debug, Clone)]
pub struct RunData {
    /// The archive.
    pub path: PathBuf,
    /// The run's name.
    pub name: String,
    /// Its scene (resolved, as archived).
    pub scene: Scene,
    /// Every step's diagnostics, in step order (the initial level has none).
    pub diagnostics: Vec<proto::StepDiagnostics>,
    /// The logged shapes, in time order, one per time (the initial level first).
    pub shapes: Vec<Shape>,
    /// The loop events.
    pub events: Vec<LoopEvent>,
    /// How the run ended ([`cablesim_run::Status::label`]; `interrupted` for a cut archive).
    pub status: String,
    /// The outcome's message (for a cut archive: that it has none).
    pub message: String,
    /// For an unfinished archive: where it was cut and what was read.
    pub recovery: Option<String>,
}

impl RunData {
    /// Cells of the run's grid.
    pub fn cells(&self) -> usize {
        self.scene.cable.cells
    }

    fn push_shape(&mut self, s: &proto::CableState) -> Result<(), ArchiveError> {
        let n = self.cells() + 1;
        if s.x.len() != n || s.y.len() != n {
            return Err(ArchiveError::Inconsistent(format!(
                "the shape of step {} has {} x and {} y positions, the scene's grid {n} nodes",
                s.step,
                s.x.len(),
                s.y.len()
            )));
        }
        if let Some(r) = s.loop_ranges.chunks(2).find(|r| r.len() != 2 || r[0] > r[1] || r[1] as usize >= n) {
            return Err(ArchiveError::Inconsistent(format!(
                "the shape of step {} has the loop range {r:?} outside its {n} nodes",
                s.step
            )));
        }
        let shape = Shape {
            step: s.step,
            time: s.time,
            x: s.x.clone(),
            y: s.y.clone(),
            loops: s.loop_ranges.clone(),
        };
        // The run's finish writes its last state again: one shape per time.
        match self.shapes.last_mut() {
            Some(last) if last.time == s.time => *last = shape,
            Some(last) if last.time > s.time => {
                return Err(ArchiveError::Inconsistent(format!(
                    "the shape of step {} (t = {}) comes after one at t = {}",
                    s.step, s.time, last.time
                )))
            }
            _ => self.shapes.push(shape),
        }
        Ok(())
    }
}

/// Reads an archive whole: the steps, shapes and events whose times lie in `window`
/// (inclusive; reading stops past its end).  An archive with no shape in the window, or no
/// initial state at all, is an error.
pub fn read_run(path: &Path, window: (f64, f64)) -> Result<RunData, ArchiveError> {
    let inside = |t: f64| t >= window.0 && t <= window.1;
    let md = run_metadata(path)?;
    let scene = config_of(&md)?;
    let mut run = RunData {
        path: path.to_path_buf(),
        name: md.get(key::NAME).cloned().unwrap_or_default(),
        scene,
        diagnostics: Vec::new(),
        shapes: Vec::new(),
        events: Vec::new(),
        status: String::new(),
        message: String::new(),
        recovery: None,
    };
    let read = read_steps(
        path,
        |_, _| {},
        |item| {
            match item {
                Item::Initial { state, .. } if inside(state.time) => run.push_shape(&state)?,
                Item::Initial { .. } => {}
                Item::Step(s) => {
                    if s.diag.time > window.1 {
                        return Ok(false);
                    }
                    if inside(s.diag.time) {
                        run.events.extend(s.events.iter().copied());
                        if let Some(st) = s.state.as_ref().filter(|st| inside(st.time)) {
                            run.push_shape(st)?;
                        }
                        run.diagnostics.push(s.diag);
                    }
                }
                Item::End => {}
            }
            Ok(true)
        },
    )?;
    if run.shapes.is_empty() && read.last.is_some_and(|(_, t)| t >= window.0) {
        return Err(ArchiveError::Inconsistent(format!(
            "no logged shape between t = {} and {}",
            window.0, window.1
        )));
    }
    if run.shapes.is_empty() {
        return Err(match read.ending.describe(read.size) {
            Some(why) if !read.ending.data_complete() => {
                ArchiveError::CutEarly { what: "initial state", why }
            }
            _ => ArchiveError::Inconsistent("the archive holds no initial state".into()),
        });
    }
    run.recovery = read.recovery();
    (run.status, run.message) = match &read.outcome {
        Some(o) => (o.status.label().to_string(), o.message.clone()),
        None => ("interrupted".to_string(), "the archive has no outcome entry".to_string()),
    };
    Ok(run)
}
