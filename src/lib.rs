//! # cablesim
//!
//! Nonlinear dynamics of a 2D elastic cable: Hooke (compression allowed) or Mooney–Rivlin
//! strings with Voigt viscosity and follower pressure, integrated by the third-order
//! implicit 5-level scheme of the seed paper with an inner iteration per step
//! (pseudo-time Runge–Kutta as in the paper, or Newton on the block-tridiagonal Jacobian).
//!
//! Principal types:
//! * [`model::CableModel`]: the physics (law, viscosity, loads, end motions);
//! * [`stepper::Problem`] and [`stepper::Stepper`]: the discretisation and the scheme,
//!   driven one `step()` at a time, with no I/O;
//! * [`inner::InnerOptions`]: which inner solver and when it stops;
//! * [`config::RunConfig`]: the validated run configuration; [`scenes`]: the catalogue;
//! * [`runner::run`] and [`runner::Sink`]: the run loop and its observers ([`sinks`]).

pub mod archive;
pub mod bench;
pub mod blocktri;
pub mod config;
pub mod diagnostics;
pub mod exact;
pub mod figures;
pub mod inner;
pub mod loops;
pub mod model;
pub mod parallel;
pub mod plot;
pub mod runner;
pub mod scenes;
pub mod scheme;
pub mod sinks;
pub mod stability;
pub mod stepper;
pub mod study;
pub mod validate;
