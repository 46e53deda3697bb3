//! Paper Sec. V: the pressure-impacted cable.  Hooke's law with compression, Voigt
//! viscosity mu = 2.5e-4, ends fixed, straight and at rest; a top-hat
//! follower pressure |p| = 3000 on the 2k+1 = 9 middle nodes for the first n = 10 steps
//! (Eq. 29).  500 cells, dt = 5e-4 (Courant 0.25), 100,000 steps.
//!
//! Frame: the cable spans x in [-1/2, 1/2] (the paper's [0, 1] shifted by -1/2, a pure
//! translation).  The mirror symmetry S <-> 1-S of the problem is then x -> -x, which is
//! exact in floating point: every operation of the residual and of the pseudo-time and
//! Newton iterations maps to its mirror image bit for bit, so the computed solution stays
//! exactly symmetric.  In the paper's frame `1 - x` rounds, and the round-off asymmetry is
//! amplified by the compressive instability (measured: 1e-2 after 4000 steps).

use crate::core::model::{CableModel, EndMotion, Law, PressurePatch, V2};
use crate::core::scheme::TimeScheme;
use crate::core::stepper::{InitialHistory, Problem};
use crate::scenes::config::{
    bad, check_range, newton_default, param, ConfigError, ParamInfo, RunConfig, SceneDef, SceneKind,
};
use crate::scenes::reference::{straight_at_rest_centred, Scenario};

/// The catalogue entry.
pub const SCENE: SceneDef = SceneDef {
    kind: SceneKind::PressureImpact,
    name: "pressure-impact",
    summary: "paper Sec. V: top-hat follower pressure on a Hooke cable, ends fixed at (0,0) and (1,0); loops form where waves interact",
    params: &["pressure", "pressure-half-width", "pressure-steps"],
    defaults,
    check,
    help,
    build,
};

/// The paper's values (Sec. V).
fn defaults() -> RunConfig {
    RunConfig {
        scene: SceneKind::PressureImpact,
        cells: 500,
        dt: 5e-4,
        steps: 100_000,
        law: Law::Hooke,
        mu: 2.5e-4,
        speed: 0.0,
        pressure: 3000.0,
        pressure_half_width: 4,
        pressure_steps: 10,
        inner: newton_default(),
        scheme: TimeScheme::Paper,
        detect_loops: true,
    }
}

fn check(cfg: &RunConfig) -> Result<(), ConfigError> {
    check_range("pressure", cfg.pressure, -1e6, 1e6, false)?;
    // Checked: a half-width near usize::MAX would wrap 2k+1 to a small patch.
    let interior = cfg.cells.saturating_sub(1);
    let Some(loaded) = cfg.pressure_half_width.checked_mul(2).and_then(|w| w.checked_add(1)) else {
        return Err(bad(
            "pressure-half-width",
            cfg.pressure_half_width,
            format!(
                "expected k in [0, {}] (2k+1 loaded nodes in the {interior} interior nodes)",
                interior.saturating_sub(1) / 2
            ),
        ));
    };
    if loaded > interior {
        return Err(bad(
            "pressure-half-width",
            cfg.pressure_half_width,
            format!(
                "expected 2k+1 = {loaded} loaded nodes to fit in the {interior} interior nodes (k in [0, {}])",
                interior.saturating_sub(1) / 2
            ),
        ));
    }
    if cfg.pressure_steps > cfg.steps {
        return Err(bad(
            "pressure-steps",
            cfg.pressure_steps,
            format!("expected at most the run's {} steps", cfg.steps),
        ));
    }
    Ok(())
}

fn help(d: &RunConfig) -> Vec<ParamInfo> {
    vec![
        param("--pressure", d.pressure, "follower pressure |p|, -1e6..=1e6"),
        param("--pressure-half-width", d.pressure_half_width, "patch half-width k in cells (2k+1 nodes)"),
        param("--pressure-steps", d.pressure_steps, "load duration n in steps"),
    ]
}

/// Builds the scene.
fn build(cfg: &RunConfig) -> Scenario {
    let pressure = (cfg.pressure != 0.0 && cfg.pressure_steps > 0).then_some(PressurePatch {
        magnitude: cfg.pressure,
        half_width_cells: cfg.pressure_half_width,
        duration_steps: cfg.pressure_steps,
    });
    let model = CableModel {
        law: cfg.law,
        mu: cfg.mu,
        pressure,
        forcing: None,
        left: EndMotion::Fixed(V2::new(-0.5, 0.0)),
        right: EndMotion::Fixed(V2::new(0.5, 0.0)),
    };
    Scenario {
        problem: Problem {
            model,
            cells: cfg.cells,
            dt: cfg.dt,
            initial: InitialHistory::Rest(straight_at_rest_centred(cfg.cells)),
            scheme: cfg.scheme,
        },
        steps: cfg.steps,
        reference: None,
    }
}
