//! Options of the inner solvers that converge each step's implicit system (Eq. 20).

use serde::{Deserialize, Serialize};

/// How the pseudo-time step of the Runge–Kutta inner iteration is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PseudoStep {
    /// Minimax-optimal for the spectral bounds of each step's operator
    /// ([`crate::inner::rk::optimal_pseudo_step`]); 1.2625e-7 on the paper's grid at rest.
    Auto,
    /// Pinned (the paper used 1.25e-7), for exact reproduction.
    Fixed(f64),
}

/// Default iteration cap of the Runge–Kutta inner solver (its contraction of about 0.28 per
/// cycle needs some 25 cycles from a predictor at 1e-3 to 1e-12; 200 leaves room for the
/// slow steps after a load switch-off).
pub const RK4_DEFAULT_MAX_ITER: u32 = 200;

/// Default iteration cap of Newton (quadratic convergence: 2-4 updates per step).
pub const NEWTON_DEFAULT_MAX_ITER: u32 = 30;

/// Which inner solver converges the implicit system of a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum InnerSolver {
    /// Pseudo-time multistage Runge–Kutta (paper Eqs. 20–23): `W_k = W_0 - alpha_k dt* R(W_{k-1})`.
    Rk4 {
        /// Stage coefficients, default Jameson's (1/4, 1/3, 1/2, 1).
        alpha: [f64; 4],
        /// Pseudo-time step.
        dt_star: PseudoStep,
    },
    /// Newton on the block-tridiagonal (2x2) Jacobian, solved in O(N); the factorised matrix
    /// is kept over steps (a lagged, "modified" Newton iteration, as CVODE's and IDA's) and
    /// made afresh when it is `jacobian_age` steps old or its last update contracted the
    /// residual too little for two more to reach the tolerance.  `jacobian_age = 0`:
    /// the exact Jacobian at every iterate (Newton's method proper).
    Newton {
        /// Steps a factorised Newton matrix is used for (0 ..= [`MAX_JACOBIAN_AGE`]).  Scene
        /// files and archives go through `NumericsFile` (absent there: the default; an
        /// archive from before the lag is read as 0, `archive::config_of`); this serde
        /// default only covers the solver deserialised on its own.
        #[serde(default)]
        jacobian_age: u32,
    },
}

/// Default of [`InnerSolver::Newton`]'s `jacobian_age`: CVODE's default for the steps between
/// Jacobian evaluations, not tuned further (on the paper's run ages 5 and 100 were not
/// faster beyond the noise in a first sweep; bench/results/HISTORY.md, "The lagged Newton matrix", measures 20
/// against the exact Jacobian).
pub const DEFAULT_JACOBIAN_AGE: u32 = 20;

/// Largest `jacobian_age` accepted.
pub const MAX_JACOBIAN_AGE: u32 = 100_000;

impl InnerSolver {
    /// Newton with the default lag of its matrix.
    pub const NEWTON: InnerSolver = InnerSolver::Newton { jacobian_age: DEFAULT_JACOBIAN_AGE };
    /// Newton's method proper: the exact Jacobian at every iterate.
    pub const EXACT_NEWTON: InnerSolver = InnerSolver::Newton { jacobian_age: 0 };

    /// Short name (`rk4` or `newton`).
    pub fn name(&self) -> &'static str {
        match self {
            InnerSolver::Rk4 { .. } => "rk4",
            InnerSolver::Newton { .. } => "newton",
        }
    }

    /// The name with the setting that tells two of a kind apart in a table (`newton`,
    /// `newton-exact`, `newton-age5`; `rk4`).
    pub fn label(&self) -> String {
        match *self {
            InnerSolver::Newton { jacobian_age: 0 } => "newton-exact".into(),
            InnerSolver::Newton { jacobian_age: DEFAULT_JACOBIAN_AGE } => "newton".into(),
            InnerSolver::Newton { jacobian_age } => format!("newton-age{jacobian_age}"),
            InnerSolver::Rk4 { .. } => "rk4".into(),
        }
    }
}

/// Stopping rule shared by both inner solvers.
///
/// The residual used everywhere is the *position-equivalent* residual
/// `rho = (dt^2/eta_1) * max_i |R_i|_inf`: the size of the correction a Jacobi step on the
/// mass term would make, in units of length (the cable has length 1).  The paper's "average
/// residual" `mean |R|` is `rho * eta_1/dt^2` up to the mean-versus-max factor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InnerOptions {
    /// The solver.
    pub solver: InnerSolver,
    /// Converged when `rho <= tol` (valid range 1e-15 ..= 1e-3).
    pub tol: f64,
    /// Iteration cap: more iterations than this is a convergence failure (1 ..= 100000).
    pub max_iter: u32,
}
