//! The stepper's vocabulary: the problem it is built for, what a step reports, how a step
//! or a problem fails, and the restart state that continues a run bit for bit.

use crate::energy::{EnergyBudget, EnergySnapshot};
use crate::inner::newton::JacobianBase;
use crate::loops::LoopState;
use crate::model::{CableModel, V2};
use crate::scheme::TimeScheme;

/// How the levels before t = 0 are supplied (the 5-level scheme needs W^0 .. W^{-3}).
#[derive(Debug, Clone)]
pub enum InitialHistory {
    /// At rest in these positions for all t <= 0: the constant history is exact.
    Rest(Vec<V2>),
    /// The exact levels `[W^0, W^{-1}, W^{-2}, W^{-3}]` (manufactured solution).
    Levels([Vec<V2>; 4]),
}

/// Everything that defines one discrete initial-boundary-value problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The physics.
    pub model: CableModel,
    /// Number of cells N (nodes N+1).
    pub cells: usize,
    /// Time step.
    pub dt: f64,
    /// Start-up history.
    pub initial: InitialHistory,
    /// Time integrator.
    pub scheme: TimeScheme,
    /// Steps chosen from a tolerance (`None`: every step is `dt`).
    pub adaptive: Option<AdaptiveOptions>,
}

/// Steps chosen by a controller from a tolerance on the local error estimate
/// ([`StepStats::error_estimate`]): `dt` of the problem is the first step's size.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptiveOptions {
    /// The largest local position error a step may make, cable lengths (the error estimate's
    /// units): a step above it is rejected and retried smaller.
    pub tol: f64,
    /// Below this step the run stops with [`StepError::StepCollapsed`].
    pub dt_min: f64,
    /// No step is longer than this (the leapfrog's stability limit caps it further).
    pub dt_max: f64,
    /// The run's horizon: the last step lands on it exactly.
    pub t_end: f64,
    /// Times a step lands on exactly (where a load switches on or off, or bends), besides
    /// `t_end`; ascending.
    pub breakpoints: Vec<f64>,
}

/// The step controller's state (a checkpoint carries it: a resumed adaptive run continues
/// bit for bit).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ControllerState {
    /// Time of the newest level (the sum of the steps, breakpoints landed on exactly).
    pub time: f64,
    /// The step the controller proposes next (before a breakpoint or the horizon clip it).
    pub dt_next: f64,
    /// Length of the last accepted step (0 before the first): the energy quadrature's ratio.
    pub dt_last: f64,
    /// The last accepted step's estimate over the tolerance (0 before the first): the
    /// controller's proportional term.
    pub ratio_last: f64,
    /// The paper's scheme: steps to take before the next change of step size.
    pub hold: u32,
    /// Steps rejected so far (estimate above the tolerance, an inner solve that failed, a
    /// step above the leapfrog's stability limit).
    pub rejected: u64,
}

/// Why a step failed.  Every variant carries where and when, so a run can stop with a
/// diagnosis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// The inner solver hit its iteration cap above the tolerance.
    #[error(
        "step {step} (t = {time:.6}): {solver} inner solve did not converge in {iterations} \
         iterations: residual {residual:.3e} > tol {tol:.1e}, worst at node {node} \
         (stretch there {stretch:.4})"
    )]
    NotConverged {
        /// The step that failed (1-based).
        step: u64,
        /// Its time t.
        time: f64,
        /// The inner solver (`newton` or `rk4`).
        solver: &'static str,
        /// Iterations taken.
        iterations: u32,
        /// The last residual norm.
        residual: f64,
        /// The inner tolerance.
        tol: f64,
        /// The node of the largest residual (or of the singular block).
        node: usize,
        /// The stretch lambda there.
        stretch: f64,
    },
    /// The inner iteration blew up (residual grew by orders of magnitude or became NaN).
    #[error(
        "step {step} (t = {time:.6}): {solver} inner iteration diverged at iteration \
         {iteration}: residual {residual:.3e}, worst at node {node} (stretch there at the last \
         accepted step {stretch:.4}); {hint}"
    )]
    Diverged {
        /// The step that failed (1-based).
        step: u64,
        /// Its time t.
        time: f64,
        /// The inner solver (`newton` or `rk4`).
        solver: &'static str,
        /// The iteration at which it blew up.
        iteration: u32,
        /// The last residual norm.
        residual: f64,
        /// The node of the largest residual (or of the singular block).
        node: usize,
        /// The stretch lambda there.
        stretch: f64,
        /// What to try instead.
        hint: String,
    },
    /// The Newton matrix was singular.
    #[error(
        "step {step} (t = {time:.6}): singular Jacobian block at node {node} (stretch there \
         {stretch:.4}): the tension direction is undefined where a cell collapses"
    )]
    SingularJacobian {
        /// The step that failed (1-based).
        step: u64,
        /// Its time t.
        time: f64,
        /// The node of the singular block.
        node: usize,
        /// The stretch lambda there.
        stretch: f64,
    },
    /// An adaptive run's step fell below its minimum: the estimate would not come under
    /// the tolerance at any allowed step.
    #[error(
        "step {step} (t = {time:.6}): the step size collapsed to dt = {dt:.3e}, below \
         numerics.adaptive.dt_min = {dt_min:.3e}: {reason}"
    )]
    StepCollapsed {
        /// The step that failed (1-based).
        step: u64,
        /// The time of the level it started from.
        time: f64,
        /// The step the controller asked for.
        dt: f64,
        /// The minimum.
        dt_min: f64,
        /// What forced it down (the estimate against the tolerance, or the failure).
        reason: String,
    },
    /// The explicit step exceeds its stability limit (see [`crate::scheme::leapfrog::stable_dt`]).
    #[error(
        "step {step} (t = {time:.6}): dt = {dt:.4e} exceeds the leapfrog's stability limit \
         {limit:.4e} here: largest wave speed {c_max:.4} at cell {cell} (stretch {stretch:.4}), \
         elastic limit dS/c_max = {elastic_limit:.4e}, viscous limit dS^2/(4 mu) = {viscous_limit:.4e}, \
         pressure |p| = {p_max:.4e}; take a smaller --dt (or --courant below 1) or an implicit scheme"
    )]
    Unstable {
        /// The step that failed (1-based).
        step: u64,
        /// Its time t.
        time: f64,
        /// The step size.
        dt: f64,
        /// The stability limit here.
        limit: f64,
        /// The largest wave speed.
        c_max: f64,
        /// The cell of the largest wave speed.
        cell: usize,
        /// The stretch lambda there.
        stretch: f64,
        /// The elastic limit dS / c_max.
        elastic_limit: f64,
        /// The viscous limit dS^2 / (4 mu).
        viscous_limit: f64,
        /// The largest pressure magnitude.
        p_max: f64,
    },
}

/// Figures of one accepted step.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StepStats {
    /// Step number (1 for the first step).
    pub step: u64,
    /// Simulation time of the new level.
    pub time: f64,
    /// The step's size (the level's `dt` for a level no step produced).
    pub dt: f64,
    /// Attempts of this step rejected before it was accepted (adaptive steps; 0 otherwise).
    pub rejected: u32,
    /// Inner iterations (RK cycles or Newton updates) taken.
    pub inner_iterations: u32,
    /// Residual evaluations taken (RK: 4 per cycle plus the check).
    pub residual_evals: u32,
    /// Position-equivalent residual of the accepted state.
    pub final_residual: f64,
    /// Pseudo-time step used (RK only).
    pub dt_star: Option<f64>,
    /// Smallest cell stretch.
    pub lambda_min: f64,
    /// Cell where it occurs.
    pub lambda_min_cell: usize,
    /// Largest cell stretch.
    pub lambda_max: f64,
    /// Energies and budget.
    pub energy: EnergySnapshot,
    /// Loops present after the step.
    pub loops: usize,
    /// An estimate of the step's local error in the positions, the largest over the nodes
    /// (cable lengths): see [`Stepper::local_error_estimate`](crate::stepper::Stepper::local_error_estimate).
    pub error_estimate: Option<f64>,
}

/// Everything a stepper carries besides its four levels, the newest level's velocities and
/// its stretches: with them, enough to continue a run bit for bit (a restart checkpoint
/// archives all of it; see [`Stepper::restart`](crate::stepper::Stepper::restart) and [`Stepper::restore`](crate::stepper::Stepper::restore)).
#[derive(Debug, Clone, PartialEq)]
pub struct Restart {
    /// Steps taken.
    pub step: u64,
    /// Generalized-alpha: the accelerations of the newest level and of the level before.
    pub acceleration: Option<(Vec<V2>, Vec<V2>)>,
    /// The energy budget's quadrature state.
    pub budget: EnergyBudget,
    /// The energies of the initial level (what a summary reports as `E_T(0)`).
    pub initial_energy: EnergySnapshot,
    /// The loop tracker's state, when loop detection is on.
    pub loops: Option<LoopState>,
    /// The last step's figures (`None` at the initial level).
    pub last: Option<StepStats>,
    /// Smallest stretch, its cell, and the largest stretch of the newest level.
    pub stretch_range: (f64, usize, f64),
    /// Residual evaluations so far.
    pub total_residual_evals: u64,
    /// Inner iterations so far.
    pub total_inner_iterations: u64,
    /// Where Newton's stored matrix was made, when a lagged Newton iteration keeps one.
    pub jacobian: Option<JacobianBase>,
    /// The paper's scheme: the fourth backward difference of the newest level (what its
    /// next step's error estimate differences), once known.
    pub fourth_difference: Option<Vec<V2>>,
    /// An adaptive run's step controller.
    pub controller: Option<ControllerState>,
}

/// A problem the stepper cannot be built for (a scene file's check refuses each of these
/// first, naming its key; this is the library's guard for problems built by hand).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProblemError {
    /// Fewer than two cells.
    #[error("{0} cells: a cable needs at least 2")]
    Cells(usize),
    /// A step that is not finite and positive.
    #[error("dt = {0:e}: expected a finite step > 0")]
    Step(f64),
    /// An initial level with the wrong number of nodes.
    #[error("initial level {level} has {nodes} nodes, expected {expected} (cells + 1)")]
    Nodes {
        /// The level (0 the newest).
        level: usize,
        /// Its nodes.
        nodes: usize,
        /// Cells + 1.
        expected: usize,
    },
    /// A node of an initial level that is not finite.
    #[error("initial level {level}, node {node}: position {x}, {y} is not finite")]
    NotFinite {
        /// The level (0 the newest).
        level: usize,
        /// The node.
        node: usize,
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
    },
}

/// A restart that does not fit the problem it is restored into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the restart state does not fit this run: {0}")]
pub struct RestartMismatch(pub String);

/// The smallest stretch, its (first) cell and the largest stretch of a level.
pub fn stretch_range(stretch: &[f64]) -> (f64, usize, f64) {
    let (mut lo, mut hi, mut at) = (f64::INFINITY, f64::NEG_INFINITY, 0);
    for (j, &l) in stretch.iter().enumerate() {
        if l < lo {
            lo = l;
            at = j;
        }
        hi = hi.max(l);
    }
    (lo, at, hi)
}

impl StepStats {
    /// The figures of a level that no step produced (the initial level, or a level read
    /// back): no inner iterations, the stretch range of `stretch`.
    pub fn of_level(
        step: u64,
        time: f64,
        dt: f64,
        stretch: &[f64],
        energy: EnergySnapshot,
        loops: usize,
    ) -> Self {
        let (lambda_min, lambda_min_cell, lambda_max) = stretch_range(stretch);
        StepStats {
            step,
            time,
            dt,
            rejected: 0,
            inner_iterations: 0,
            residual_evals: 0,
            final_residual: 0.0,
            dt_star: None,
            lambda_min,
            lambda_min_cell,
            lambda_max,
            energy,
            loops,
            error_estimate: None,
        }
    }
}
