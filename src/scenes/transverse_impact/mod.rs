//! Paper Sec. IV: the transversely impacted string.  Straight, unstretched and at rest; for
//! t > 0 the end S = 0 moves with constant velocity (0, -V) (the paper pulls it downward),
//! the end S = 1 is fixed.  Until the longitudinal front reaches S = 1 (t = 1) the solution
//! is that of the semi-infinite string, which is self-similar (NOTES Sec. 3).

use std::sync::Arc;

use crate::core::model::{CableModel, EndMotion, Law, PAPER_MOONEY_RIVLIN_BETA, V2};
use crate::core::scheme::TimeScheme;
use crate::core::stepper::{InitialHistory, Problem};
use crate::scenes::config::{
    bad, newton_default, param, ConfigError, ParamInfo, RunConfig, SceneDef, SceneKind,
};
use crate::scenes::reference::{straight_at_rest, Reference, Scenario};

pub mod exact;

use exact::TransverseImpact;

/// The catalogue entry.
pub const SCENE: SceneDef = SceneDef {
    kind: SceneKind::TransverseImpact,
    name: "transverse-impact",
    summary: "paper Sec. IV: end S=0 pulled transversely at constant speed, end S=1 fixed; exact self-similar solution until t = 1",
    params: &["speed"],
    defaults,
    check,
    help,
    build,
};

/// The paper's values (Sec. IV: Mooney–Rivlin beta 0.6, V = 1, until t = 0.8).
fn defaults() -> RunConfig {
    RunConfig {
        scene: SceneKind::TransverseImpact,
        cells: 500,
        dt: 5e-4,
        steps: 1600,
        law: Law::MooneyRivlin { beta: PAPER_MOONEY_RIVLIN_BETA },
        mu: 2.5e-4,
        speed: 1.0,
        pressure: 0.0,
        pressure_half_width: 0,
        pressure_steps: 0,
        inner: newton_default(),
        scheme: TimeScheme::Paper,
        detect_loops: true,
    }
}

fn check(cfg: &RunConfig) -> Result<(), ConfigError> {
    // Below the admissibility limit c_T(lam1) <= c_L(lam1) (beyond it the solution has a
    // shock this scheme does not capture); Hooke has none, so cap at 5 (lam1 ~ 4).
    let limit = TransverseImpact::speed_limit(cfg.law, 1.0).min(5.0);
    if !(cfg.speed.is_finite() && cfg.speed > 0.0 && cfg.speed < limit) {
        return Err(bad(
            "speed",
            cfg.speed,
            format!("expected 0 < speed < {limit:.6} (admissibility limit for {:?})", cfg.law),
        ));
    }
    Ok(())
}

fn help(d: &RunConfig) -> Vec<ParamInfo> {
    vec![param("--speed", d.speed, "end speed V (pulled along -y), 0 < V < admissibility limit")]
}

/// The exact solution of a scenario of this scene (its reference).
pub fn exact_of(sc: &Scenario) -> Option<&TransverseImpact> {
    sc.reference.as_deref().and_then(|r| r.as_any().downcast_ref::<TransverseImpact>())
}

/// Builds the scene.
fn build(cfg: &RunConfig) -> Scenario {
    let model = CableModel {
        law: cfg.law,
        mu: cfg.mu,
        pressure: None,
        forcing: None,
        left: EndMotion::ConstantVelocity { start: V2::new(0.0, 0.0), velocity: V2::new(0.0, -cfg.speed) },
        right: EndMotion::Fixed(V2::new(1.0, 0.0)),
    };
    Scenario {
        problem: Problem {
            model,
            cells: cfg.cells,
            dt: cfg.dt,
            initial: InitialHistory::Rest(straight_at_rest(cfg.cells)),
            scheme: cfg.scheme,
        },
        steps: cfg.steps,
        // Validated config: the speed is admissible, so the exact solution exists.
        reference: TransverseImpact::new(cfg.law, cfg.speed, 1.0)
            .ok()
            .map(|e| Arc::new(e) as Arc<dyn Reference>),
    }
}
