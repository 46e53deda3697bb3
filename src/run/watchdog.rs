//! The runner's watchdog: after each accepted step, checks that the state is finite and that
//! the energy grew by no more than the work done explains; and the error a run stops with.

use cablesim_core::stepper::{StepError, StepStats};
use cablesim_scenes::Scene;

/// Why a run stopped early: a failed step, or a breakdown the runner's watchdog saw.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A failure as an archive recorded it (replay: the text is all there is).
    #[error("{0}")]
    Recorded(String),
    /// An output (a sink) failed: the run stopped there.
    #[error("step {step}: output failed: {message}")]
    OutputFailed {
        /// The last step handed to the outputs.
        step: u64,
        /// The sink's error with its causes.
        message: String,
    },
    /// The stepper failed (inner solve, singular Jacobian).
    #[error(transparent)]
    Step(#[from] StepError),
    /// The energy grew by more than any source explains.
    #[error(
        "step {step} (t = {time:.6}): energy growth not explained by the work done: E_T + D - W - E_T(0) = \
         {excess:.4e} against a scale of {scale:.4e} (E_T(0) and the work put in); smallest stretch \
         {stretch:.4} at cell {cell}; {hint}"
    )]
    EnergyGrowth {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// The unexplained energy.
        excess: f64,
        /// Its scale.
        scale: f64,
        /// Cell of the smallest stretch.
        cell: usize,
        /// That stretch.
        stretch: f64,
        /// Likely cause.
        hint: String,
    },
    /// The state stopped being finite.
    #[error(
        "step {step} (t = {time:.6}): non-finite state (stretch range {lo} .. {hi}, E_T {energy}); {hint}"
    )]
    NonFinite {
        /// Step.
        step: u64,
        /// Time.
        time: f64,
        /// Smallest stretch.
        lo: f64,
        /// Largest stretch.
        hi: f64,
        /// Energy.
        energy: f64,
        /// Likely cause.
        hint: String,
    },
}

/// Unexplained energy growth that stops a run, as a fraction of the energy scale
/// max(E_T(0), |W_p| + |W_b| + |W_s|).  The paper's own run never exceeds 0.16 (the transient
/// after the load switch-off, then 0.084); an unstable integration passes 0.5 within a few
/// dozen steps of taking off exponentially.
pub const ENERGY_GROWTH_LIMIT: f64 = 0.5;

/// The smallest energy scale of the check: the strain energy of a uniform stretch of
/// 4.5e-5 over the whole cable (`(4.5e-5)^2 / 2`), far above the round-off of a budget
/// (~1e-21) and far below any instability's growth (it passes 1 within dozens of steps).
pub const ENERGY_SCALE_FLOOR: f64 = 1e-9;

/// Steps before the energy check starts.
pub const WATCHDOG_WARMUP_STEPS: u64 = 50;

fn likely_cause(cfg: &Scene) -> String {
    use cablesim_core::scheme::TimeScheme;
    match cfg.numerics.scheme {
        TimeScheme::Paper if cfg.cable.mu == 0.0 => "inviscid run with the 5-level scheme: undamped modes grow \
            (amplification about 1 + (5/12)(w dt)^4 per step for w dt < 1.29); use mu > 0 or --scheme \
            generalized-alpha"
            .to_string(),
        TimeScheme::Paper => format!(
            "the viscosity mu = {} does not damp the 5-level scheme's growing modes on this grid (damping per \
             step of the shortest wave 4 mu dt / dS^2 = {:.3}); raise mu or use --scheme generalized-alpha",
            cfg.cable.mu,
            4.0 * cfg.cable.mu * cfg.numerics.dt * (cfg.cable.cells * cfg.cable.cells) as f64
        ),
        TimeScheme::GeneralizedAlpha { .. } => {
            "the step is too large for the stiffness of this state (compression?); reduce --dt".to_string()
        }
        TimeScheme::Leapfrog => "the explicit step grew a mode although it was within the stability limit \
            of the linearised, uniform state (a strongly non-uniform or compressed state is stiffer, and a \
            cell in compression grows physically); reduce --dt or use an implicit scheme"
            .to_string(),
    }
}

/// The runner's checks after each accepted step.
pub fn watchdog(cfg: &Scene, e0: f64, st: &StepStats) -> Result<(), RunError> {
    let e = st.energy;
    if !(st.lambda_min.is_finite() && st.lambda_max.is_finite() && e.total.is_finite()) {
        return Err(RunError::NonFinite {
            step: st.step,
            time: st.time,
            lo: st.lambda_min,
            hi: st.lambda_max,
            energy: e.total,
            hint: likely_cause(cfg),
        });
    }
    // An absolute floor: a cable at rest has E_T(0) ~ 1e-28 and does no work until its load
    // starts, and round-off alone moves the budget by ~1e-21; without the floor that would
    // read as unexplained growth.
    let scale = e0
        .abs()
        .max(e.pressure_work.abs() + e.boundary_work.abs() + e.source_work.abs())
        .max(ENERGY_SCALE_FLOOR);
    // After a warm-up: on the first steps of an impulsive start the work done is tiny and its
    // quadrature crude, so the ratio means nothing yet.
    if st.step > WATCHDOG_WARMUP_STEPS && scale > 0.0 && e.budget_error > ENERGY_GROWTH_LIMIT * scale {
        return Err(RunError::EnergyGrowth {
            step: st.step,
            time: st.time,
            excess: e.budget_error,
            scale,
            cell: st.lambda_min_cell,
            stretch: st.lambda_min,
            hint: likely_cause(cfg),
        });
    }
    Ok(())
}
