//! The looping study of the pressure impact: which interactions produce loops, how many,
//! how large, their smallest stretch, and how that changes with the viscosity
//! (`cablesim sweep`).
//!
//! Loops are binned by formation time: the load phase (t < 0.1), then the window
//! `[k - 1/2, k + 1/2)` around the k-th interaction at the middle (t = k for Hooke's
//! longitudinal speed 1, see [`crate::studies::figures`]).

use serde::Serialize;

use crate::core::loops::LoopRecord;
use crate::run::{Recorder, Sink};
use crate::scenes::Scene;
use crate::studies::RunFailure;

/// Loops of one time window.
#[derive(Debug, Clone, Serialize)]
pub struct Window {
    /// "load" or "interaction k".
    pub label: String,
    /// Window start.
    pub t_start: f64,
    /// Window end.
    pub t_end: f64,
    /// Loops that formed in it.
    pub loops: usize,
    /// Largest material length of those loops.
    pub max_s_length: f64,
    /// Largest enclosed area.
    pub max_area: f64,
    /// Smallest stretch inside any of them.
    pub min_stretch: f64,
    /// Longest life, in time units.
    pub max_lifetime: f64,
}

/// The study of one run.
#[derive(Debug, Clone, Serialize)]
pub struct LoopStudy {
    /// Viscosity.
    pub mu: f64,
    /// Steps run (fewer than asked if the run stopped).
    pub steps: u64,
    /// Failure message, if the run stopped.
    pub failure: Option<RunFailure>,
    /// Smallest stretch over the run.
    pub lambda_min: f64,
    /// Final E_T.
    pub final_energy: f64,
    /// Loops in all.
    pub loops_total: usize,
    /// Windows with at least one loop.
    pub windows: Vec<Window>,
    /// Every loop.
    pub loops: Vec<LoopRecord>,
    /// Wall time, seconds.
    pub wall_seconds: f64,
}

/// Bins loop records into windows.
pub fn windows(loops: &[LoopRecord], t_end: f64) -> Vec<Window> {
    let mut out: Vec<Window> = Vec::new();
    for l in loops {
        let (label, a, b) = if l.formed_time < 0.1 {
            ("load".to_string(), 0.0, 0.1)
        } else {
            let k = l.formed_time.round().max(1.0);
            (format!("interaction {k}"), k - 0.5, k + 0.5)
        };
        let life = l.closed_time.unwrap_or(t_end) - l.formed_time;
        match out.iter_mut().find(|w| w.label == label) {
            Some(w) => {
                w.loops += 1;
                w.max_s_length = w.max_s_length.max(l.max_s_length);
                w.max_area = w.max_area.max(l.max_area);
                w.min_stretch = w.min_stretch.min(l.min_stretch);
                w.max_lifetime = w.max_lifetime.max(life);
            }
            None => out.push(Window {
                label,
                t_start: a,
                t_end: b,
                loops: 1,
                max_s_length: l.max_s_length,
                max_area: l.max_area,
                min_stretch: l.min_stretch,
                max_lifetime: life,
            }),
        }
    }
    out.sort_by(|p, q| p.t_start.total_cmp(&q.t_start));
    out
}

/// Runs the pressure impact with viscosity `mu` for `steps` steps and studies its loops.
pub fn study(mu: f64, steps: u64) -> LoopStudy {
    let mut cfg = Scene::paper("pressure-impact");
    cfg.cable.mu = mu;
    cfg.numerics.steps = steps;
    let t0 = std::time::Instant::now();
    let mut out = LoopStudy {
        mu,
        steps: 0,
        failure: None,
        lambda_min: f64::INFINITY,
        final_energy: f64::NAN,
        loops_total: 0,
        windows: Vec::new(),
        loops: Vec::new(),
        wall_seconds: 0.0,
    };
    let mut rec = Recorder::new();
    let finished = match crate::studies::run(&cfg, &mut [&mut rec as &mut dyn Sink]) {
        Ok(f) => f,
        Err(e) => {
            out.failure = Some(e.into());
            return out;
        }
    };
    out.failure = crate::studies::failure(&finished);
    let o = &finished.outcome;
    out.lambda_min = rec.lambda_min;
    out.steps = o.steps;
    out.final_energy = o.energy.total;
    out.loops = o.loops.clone();
    out.loops_total = out.loops.len();
    out.windows = windows(&out.loops, o.time);
    out.wall_seconds = t0.elapsed().as_secs_f64();
    out
}

/// Runs [`study`] for every viscosity, in parallel on the available cores.
pub fn sweep(mus: &[f64], steps: u64) -> Vec<LoopStudy> {
    crate::studies::parallel::map(mus, |&mu| study(mu, steps))
}

/// A text table of a sweep.
pub fn table(studies: &[LoopStudy]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    for st in studies {
        let _ = writeln!(
            s,
            "mu = {:e}: {} steps, {} loops, min stretch {:.4}, final E_T {:.4e}, {:.1} s{}",
            st.mu,
            st.steps,
            st.loops_total,
            st.lambda_min,
            st.final_energy,
            st.wall_seconds,
            st.failure.as_ref().map(|f| format!("  STOPPED: {f}")).unwrap_or_default()
        );
        let _ = writeln!(
            s,
            "  {:<18} {:>6} {:>12} {:>12} {:>12} {:>10}",
            "window", "loops", "max S-length", "max area", "min stretch", "max life"
        );
        for w in &st.windows {
            let _ = writeln!(
                s,
                "  {:<18} {:>6} {:>12.4} {:>12.3e} {:>12.4} {:>10.4}",
                w.label, w.loops, w.max_s_length, w.max_area, w.min_stretch, w.max_lifetime
            );
        }
    }
    s
}

/// Writes `sweep.json` and `sweep.png` (loops per window against time, one line per mu).
pub fn write_outputs(
    dir: &std::path::Path,
    studies: &[LoopStudy],
) -> Result<(), crate::output::plot::PlotError> {
    let json = dir.join("sweep.json");
    let perr = |m: String| crate::output::plot::PlotError { path: json.display().to_string(), message: m };
    std::fs::write(&json, serde_json::to_string_pretty(studies).map_err(|e| perr(e.to_string()))?)
        .map_err(|e| perr(e.to_string()))?;
    let series: Vec<crate::output::plot::Series> = studies
        .iter()
        .map(|st| {
            crate::output::plot::marked(
                format!("mu = {:e}", st.mu),
                st.windows
                    .iter()
                    .filter(|w| w.label != "load")
                    .map(|w| (0.5 * (w.t_start + w.t_end), w.loops as f64))
                    .collect(),
            )
        })
        .collect();
    crate::output::plot::draw(
        &dir.join("sweep.png"),
        &crate::output::plot::Chart::new(
            "Pressure impact: loops formed per interaction window against viscosity",
            "interaction (t)",
            "loops formed",
        ),
        &series,
        (1000, 600),
    )
}
