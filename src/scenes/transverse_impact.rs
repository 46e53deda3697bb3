//! Paper Sec. IV: the transversely impacted string.  Straight, unstretched and at rest; for
//! t > 0 the end S = 0 moves with constant velocity (0, -V) (the paper pulls it downward),
//! the end S = 1 is fixed.  Until the longitudinal front reaches S = 1 (t = 1) the solution
//! is that of the semi-infinite string, which is self-similar (NOTES Sec. 3).

use std::sync::Arc;

use crate::config::RunConfig;
use crate::exact::TransverseImpact;
use crate::model::{CableModel, EndMotion, V2};
use crate::stepper::{InitialHistory, Problem};

use super::{straight_at_rest, Scenario};

/// Builds the scene.
pub fn build(cfg: &RunConfig) -> Scenario {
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
            .map(|e| Arc::new(e) as Arc<dyn super::Reference>),
    }
}
