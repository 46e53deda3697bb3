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

use crate::config::RunConfig;
use crate::model::{CableModel, EndMotion, PressurePatch, V2};
use crate::stepper::{InitialHistory, Problem};

use super::{straight_at_rest_centred, Scenario};

/// Builds the scene.
pub fn build(cfg: &RunConfig) -> Scenario {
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
