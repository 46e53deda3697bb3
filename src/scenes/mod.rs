//! The scene catalogue: each scene is one file; this module lists them, documents their
//! parameters and turns a validated [`RunConfig`] into a [`Scenario`].

use std::sync::Arc;

use crate::config::{ConfigError, RunConfig, SceneKind};
use crate::model::V2;
use crate::stepper::Problem;

pub mod mms;
pub mod pressure_impact;
pub mod transverse_impact;

/// A solution to compare against (exact or manufactured).
pub trait Reference: Send + Sync {
    /// Position of material point `s` at time `t`.
    fn position(&self, s: f64, t: f64) -> V2;
    /// Short description for logs and summaries.
    fn describe(&self) -> String;
    /// A label for viewers.
    fn describe_short(&self) -> String {
        "reference".to_string()
    }
}

/// A ready-to-run scene.
#[derive(Clone)]
pub struct Scenario {
    /// The discrete problem.
    pub problem: Problem,
    /// Steps to take.
    pub steps: u64,
    /// Reference solution, where the scene has one.
    pub reference: Option<Arc<dyn Reference>>,
}

/// One documented parameter of a scene.
#[derive(Debug, Clone)]
pub struct ParamInfo {
    /// CLI flag.
    pub flag: &'static str,
    /// Default value, printed.
    pub default: String,
    /// Meaning and valid range.
    pub help: &'static str,
}

/// A catalogue entry.
#[derive(Debug, Clone)]
pub struct SceneInfo {
    /// The scene.
    pub kind: SceneKind,
    /// One-line summary.
    pub summary: &'static str,
    /// Parameters the scene uses, with defaults.
    pub params: Vec<ParamInfo>,
}

fn p(flag: &'static str, default: impl ToString, help: &'static str) -> ParamInfo {
    ParamInfo { flag, default: default.to_string(), help }
}

/// The catalogue, for `cablesim scenes`.
pub fn catalogue() -> Vec<SceneInfo> {
    SceneKind::ALL
        .into_iter()
        .map(|kind| {
            let d = RunConfig::defaults(kind);
            let mut params = vec![
                p("--cells", d.cells, "cells N, 4..=1000000"),
                p("--dt", d.dt, "time step, 0 < dt <= 1"),
                p("--steps", d.steps, "steps, 1..=1e9 (or --t-end T)"),
                p("--law", d.law.name(), "hooke | mooney-rivlin"),
            ];
            if let crate::model::Law::MooneyRivlin { beta } = d.law {
                params.push(p("--beta", beta, "Mooney-Rivlin beta = C1/(C1+C2), 0..=1"));
            }
            params.push(p("--mu", d.mu, "Voigt loss coefficient, 0..=10"));
            let summary = match kind {
                SceneKind::PressureImpact => {
                    params.push(p("--pressure", d.pressure, "follower pressure |p|, -1e6..=1e6"));
                    params.push(p(
                        "--pressure-half-width",
                        d.pressure_half_width,
                        "patch half-width k in cells (2k+1 nodes)",
                    ));
                    params.push(p("--pressure-steps", d.pressure_steps, "load duration n in steps"));
                    "paper Sec. V: top-hat follower pressure on a Hooke cable, ends fixed at (0,0) and (1,0); loops form where waves interact"
                }
                SceneKind::TransverseImpact => {
                    params.push(p("--speed", d.speed, "end speed V (pulled along -y), 0 < V < admissibility limit"));
                    "paper Sec. IV: end S=0 pulled transversely at constant speed, end S=1 fixed; exact self-similar solution until t = 1"
                }
                SceneKind::Mms => {
                    params.push(p("--pressure", d.pressure, "amplitude of the smooth pressure, -100..=100"));
                    "manufactured smooth solution with its source term (all terms active): observed orders 3 in time, 2 in space"
                }
            };
            params.push(p("--inner", d.inner.solver.name(), "newton | rk4"));
            params.push(p("--tol", d.inner.tol, "inner tolerance on the position-equivalent residual, 1e-15..=1e-3"));
            params.push(p("--max-inner", d.inner.max_iter, "inner iteration cap, 1..=100000"));
            params.push(p("--dt-star", "auto", "pin the RK pseudo-time step (paper: 1.25e-7)"));
            SceneInfo { kind, summary, params }
        })
        .collect()
}

/// Builds the scene of a configuration (validated here first).
pub fn build(cfg: &RunConfig) -> Result<Scenario, ConfigError> {
    cfg.validate()?;
    Ok(match cfg.scene {
        SceneKind::PressureImpact => pressure_impact::build(cfg),
        SceneKind::TransverseImpact => transverse_impact::build(cfg),
        SceneKind::Mms => mms::build(cfg),
    })
}

/// A straight, unstretched cable from (0,0) to (1,0) at rest.
pub fn straight_at_rest(cells: usize) -> Vec<V2> {
    (0..=cells).map(|i| V2::new(i as f64 / cells as f64, 0.0)).collect()
}

/// A straight, unstretched cable from (-1/2, 0) to (1/2, 0) at rest, written so that node
/// `N - i` is the exact floating-point mirror `x -> -x` of node `i`.
pub fn straight_at_rest_centred(cells: usize) -> Vec<V2> {
    let half = cells as f64 / 2.0;
    (0..=cells).map(|i| V2::new((i as f64 - half) / cells as f64, 0.0)).collect()
}
