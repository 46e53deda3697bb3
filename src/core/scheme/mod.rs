//! The time schemes: the paper's 5-level formula ([`paper`]), generalized-alpha
//! ([`alpha`]) and the explicit leapfrog ([`leapfrog`]), one [`TimeScheme`] value naming the choice.  The pseudo-time iteration of
//! Eqs. 20–23 is an inner solver: [`crate::inner::rk`].
//!
//! The paper's scheme (Eq. 19):
//!
//! * Inertia: the 5-level backward second derivative
//!   `(35 W^{n+1} - 104 W^n + 114 W^{n-1} - 56 W^{n-2} + 11 W^{n-3}) / (12 dt^2)`,
//!   third order, truncation error `-(5/6) dt^3 W'''''` (NOTES Sec. 4).
//! * Velocity at level n+1 (the Voigt term `r_St`, the kinetic energy and the powers): the
//!   third-order backward difference on the newest four of the same levels,
//!   `(11 W^{n+1} - 18 W^n + 9 W^{n-1} - 2 W^{n-2}) / (6 dt)`.  The paper is silent on this
//!   choice.  BDF3 matches the order of the inertia term; with the paper's mu = 2.5e-4 on the
//!   paper's grid every linear grid mode is then damped (largest spectral radius 1 - 2e-8,
//!   the k -> 0 mode), as it also is with BDF2 or BDF4; see `cablesim stability`.
//! * Start-up: the history `W^0, W^{-1}, W^{-2}, W^{-3}` is supplied by the scene.  From
//!   rest the constant history is exact (the solution for t <= 0 is rest); the
//!   manufactured solution supplies its exact past levels.  No lower-order start is needed
//!   for the scenes shipped.

pub mod alpha;
pub mod leapfrog;
pub mod paper;

pub use alpha::AlphaCoefficients;
pub use paper::{BDF3, ETA};

/// Generalized-alpha's default spectral radius at infinity: mild high-frequency damping
/// (the value of every generalized-alpha figure in docs/hard-cases.md and bench/results/HISTORY.md).
pub const DEFAULT_RHO_INF: f64 = 0.8;

/// The time integrator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "scheme", rename_all = "kebab-case")]
pub enum TimeScheme {
    /// The paper's 5-level third-order implicit formula (Eq. 19) with the BDF3 velocity.
    Paper,
    /// Generalized-alpha (Chung & Hulbert 1993): second order, unconditionally stable for
    /// linear problems, high-frequency dissipation set by the spectral radius at infinity
    /// `rho_inf` in [0, 1] (1: no numerical dissipation, the trapezoidal rule; 0:
    /// asymptotic annihilation).
    GeneralizedAlpha {
        /// Spectral radius at infinite frequency.
        rho_inf: f64,
    },
    /// The explicit symplectic leapfrog (Störmer–Verlet, kick-drift-kick) with the Voigt
    /// term on a predicted velocity: second order, one force evaluation per step, no inner
    /// solve; stable for `dt` up to [`leapfrog::stable_dt`], which the stepper checks every
    /// step.
    Leapfrog,
}

impl TimeScheme {
    /// Slopes of the implicit residual `mass w + ... - L(w, kb w + ...)` in its unknown
    /// (W^{n+1} for the paper's scheme, x_{n+1-alpha_f} for generalized-alpha) at step `dt`.
    pub fn residual_slopes(&self, dt: f64) -> (f64, f64) {
        match *self {
            TimeScheme::Paper => (ETA[0] / (dt * dt), BDF3[0] / dt),
            TimeScheme::GeneralizedAlpha { rho_inf } => {
                let c = AlphaCoefficients::new(rho_inf);
                ((1.0 - c.alpha_m) / ((1.0 - c.alpha_f) * c.beta * dt * dt), c.gamma / (c.beta * dt))
            }
            // No implicit system: the central difference's slopes, so that a residual's
            // position-equivalent scale (dt^2) means the same as for the other schemes.
            TimeScheme::Leapfrog => (1.0 / (dt * dt), 1.0 / dt),
        }
    }

    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            TimeScheme::Paper => "paper",
            TimeScheme::GeneralizedAlpha { .. } => "generalized-alpha",
            TimeScheme::Leapfrog => "leapfrog",
        }
    }

    /// Whether the scheme is explicit (no inner solver, a stability limit on `dt`).
    pub fn is_explicit(&self) -> bool {
        matches!(self, TimeScheme::Leapfrog)
    }
}
