//! The numerical core: the physics ([`model`]), the implicit system of a step and its exact
//! Jacobian ([`system`]), the time schemes ([`scheme`]), the inner solvers ([`inner`]), the
//! block-tridiagonal solver ([`blocktri`]), the energy budget ([`energy`]), loop detection
//! ([`loops`]), the [`stepper::Stepper`] that composes them, and the static equilibrium a run
//! can start from ([`equilibrium`]).  No I/O in this layer.

#![deny(missing_docs)]

pub mod blocktri;
pub mod energy;
pub mod equilibrium;
pub mod inner;
pub mod loops;
pub mod model;
pub mod rng;
pub mod scheme;
pub mod stepper;
pub mod system;

/// What a program that steps a cable needs, in one import: `use cablesim_core::prelude::*;`.
pub mod prelude {
    pub use crate::energy::EnergySnapshot;
    pub use crate::equilibrium::{static_equilibrium, Equilibrium, EquilibriumError, EquilibriumOptions};
    pub use crate::inner::{InnerOptions, InnerSolver};
    pub use crate::loops::{LoopEvent, LoopEventKind, LoopRecord};
    pub use crate::model::{CableModel, Law, V2};
    pub use crate::scheme::TimeScheme;
    pub use crate::stepper::{Problem, ProblemError, Restart, StepError, StepStats, Stepper};
}
