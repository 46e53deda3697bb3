//! The inner solvers that converge each step's implicit system (Eq. 20): the paper's
//! pseudo-time Runge–Kutta iteration ([`rk`]) and Newton on the exact Jacobian ([`newton`]),
//! sharing one stop rule ([`rule`]) and one set of options ([`options`]).

pub mod newton;
pub mod options;
pub mod rk;
pub mod rule;

pub use options::{
    InnerOptions, InnerSolver, PseudoStep, DEFAULT_JACOBIAN_AGE, MAX_JACOBIAN_AGE, NEWTON_DEFAULT_MAX_ITER,
    RK4_DEFAULT_MAX_ITER,
};
pub use rule::{InnerFailure, InnerStats, RkSpectrum, StopRule, Verdict};

use crate::model::V2;
use crate::system::ImplicitSystem;

/// The inner solvers' working arrays (allocated once per run).
#[derive(Debug, Clone, Default)]
pub(crate) struct Workspace {
    /// RK: the iterate at the start of a cycle.
    rk_base: Vec<V2>,
    /// Newton's arrays.
    pub(crate) newton: newton::NewtonWork,
}

impl Workspace {
    /// Arrays for `cells` cells of which `unknowns` nodes are unknown.
    pub(crate) fn new(cells: usize, unknowns: usize) -> Self {
        Workspace { rk_base: vec![V2::zeros(); cells + 1], newton: newton::NewtonWork::new(unknowns) }
    }

    /// No arrays yet: [`solve`] sizes them at its first call (a stepper without an inner
    /// solve, the explicit leapfrog, never allocates them).
    pub(crate) fn empty() -> Self {
        Workspace { rk_base: Vec::new(), newton: newton::NewtonWork::new(0) }
    }

    /// Sizes the arrays for `sys` where they are not (an [`Workspace::empty`] one).
    pub(crate) fn fit(&mut self, sys: &ImplicitSystem) {
        let (n, m) = (sys.disc.n, sys.disc.unknowns());
        if self.rk_base.len() != n + 1 || self.newton.delta.len() != m {
            *self = Workspace::new(n, m);
        }
    }
}

/// Converges the system `sys` of level `level` from the predictor in `w` with the solver of
/// `opts`, pushing the residual after each iteration (index 0: the predictor) onto
/// `residuals`.
pub(crate) fn solve(
    opts: &InnerOptions,
    sys: &mut ImplicitSystem,
    level: u64,
    w: &mut [V2],
    ws: &mut Workspace,
    residuals: &mut Vec<f64>,
) -> Result<InnerStats, InnerFailure> {
    ws.fit(sys);
    match opts.solver {
        InnerSolver::Rk4 { alpha, dt_star } => {
            rk::solve(opts, alpha, dt_star, sys, w, &mut ws.rk_base, residuals)
        }
        InnerSolver::Newton { jacobian_age } => {
            let solved = newton::solve(opts, jacobian_age, sys, level, w, &mut ws.newton, residuals);
            // A failed solve keeps no matrix: it may be of the failed level, past the last
            // accepted one, which a checkpoint of that state could not be restored with.
            if solved.is_err() {
                ws.newton.forget();
            }
            solved
        }
    }
}
