//! The integration suite: one test binary, shared helpers in `common`.

mod common;

mod adaptive;
mod archive;
mod cli;
mod compare;
mod energy;
mod ensemble;
mod equilibrium;
mod error_estimate;
mod growth;
mod hard_cases;
mod hostile;
mod layers;
mod leapfrog;
mod lyapunov;
mod old_archives;
mod orders;
mod python;
mod resume;
mod scene_files;
mod solvers;
mod study;
mod symmetry;
mod validation;
mod viewer;
