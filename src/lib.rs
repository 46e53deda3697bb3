//! # cablesim
//!
//! Nonlinear dynamics of a 2D elastic cable: Hooke (compression allowed) or Mooney–Rivlin
//! strings with Voigt viscosity and follower pressure, integrated by the third-order
//! implicit 5-level scheme of the seed paper with an inner iteration per step
//! (pseudo-time Runge–Kutta as in the paper, or Newton on the block-tridiagonal Jacobian).
//!
//! The folders are layers; each uses only the layers below it (checked by the test
//! `layers::dependencies_point_one_way`, see `ARCHITECTURE.md`):
//!
//! * [`studies`] and [`output`]: many-run studies (validation, sweeps, figures, benchmarks,
//!   stability) and the run's observers (Rerun, MCAP, summary, progress, plots, archive reading);
//! * [`run`]: the run loop, its per-step record and the sink trait every output implements;
//! * [`scenes`]: the catalogue of scenes, the validated run configuration and the reference
//!   solutions with their error norms;
//! * [`core`]: the model, the implicit system, the time schemes, the inner solvers and the
//!   stepper that composes them.  No I/O.

pub mod core;
pub mod output;
pub mod run;
pub mod scenes;
pub mod studies;
