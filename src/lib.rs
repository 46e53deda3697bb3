//! # cablesim
//!
//! Nonlinear dynamics of a 2D elastic cable: Hooke (compression allowed) or Mooney–Rivlin
//! strings with Voigt viscosity and follower pressure, integrated by the third-order
//! implicit 5-level scheme of the seed paper with an inner iteration per step
//! (pseudo-time Runge–Kutta as in the paper, or Newton on the block-tridiagonal Jacobian).
//!
//! Each layer is a crate of the workspace; cargo's dependency graph keeps them one way
//! (see `ARCHITECTURE.md`).  This crate is the command line and a facade that re-exports
//! the layers under one name:
//!
//! * [`studies`] (`cablesim-studies`): many-run studies (validation, sweeps, figures,
//!   benchmarks, stability, studies at scale);
//! * [`output`] (`cablesim-output`): the Rerun recording and its layout, replay, the
//!   summary, progress and plots (and the archive crate's modules, re-exported);
//! * [`archive`] (`cablesim-archive`): the MCAP archive's writer and readers (the steps read
//!   back as records, inspect, recover, resume), without Rerun;
//! * [`run`] (`cablesim-run`): the run loop, its per-step record and the sink trait every
//!   output implements;
//! * [`scenes`] (`cablesim-scenes`): the catalogue of scenes, the validated run
//!   configuration and the reference solutions with their error norms;
//! * [`core`] (`cablesim-core`): the model, the implicit system, the time schemes, the inner
//!   solvers and the stepper that composes them.  No I/O: it depends on nalgebra, serde and
//!   thiserror only.

pub use cablesim_archive as archive;
pub use cablesim_core as core;
pub use cablesim_output as output;
pub use cablesim_run as run;
pub use cablesim_scenes as scenes;
pub use cablesim_studies as studies;
