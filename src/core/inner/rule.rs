//! The stop rule both inner solvers share, and what a solve reports: its statistics on
//! success, its failure otherwise.

use crate::inner::options::InnerOptions;
use crate::system::ImplicitSystem;

/// What the stop rule says of an iterate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// At or below the tolerance.
    Converged,
    /// Non-finite, or grown by more than six orders of magnitude over the first residual.
    Diverged,
    /// At the iteration cap above the tolerance.
    Exhausted,
    /// Iterate again.
    Continue,
}

/// The stop rule both inner solvers share.
#[derive(Debug, Clone, Copy)]
pub struct StopRule {
    tol: f64,
    max_iter: u32,
    /// The residual of the predictor.
    first: f64,
}

impl StopRule {
    /// The rule for a step whose predictor has residual `first`.
    pub fn new(opts: &InnerOptions, first: f64) -> Self {
        StopRule { tol: opts.tol, max_iter: opts.max_iter, first }
    }

    /// The verdict on residual `rho` after `iterations` iterations.
    #[inline]
    pub fn check(&self, rho: f64, iterations: u32) -> Verdict {
        if rho <= self.tol {
            Verdict::Converged
        } else if !rho.is_finite() || rho > 1e6 * self.first.max(self.tol) {
            Verdict::Diverged
        } else if iterations >= self.max_iter {
            Verdict::Exhausted
        } else {
            Verdict::Continue
        }
    }
}

/// What a converged inner solve took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerStats {
    /// Iterations (RK cycles or Newton updates).
    pub iterations: u32,
    /// Residual evaluations.
    pub residual_evals: u32,
    /// Position-equivalent residual of the accepted iterate.
    pub residual: f64,
    /// Pseudo-time step used (RK only).
    pub dt_star: Option<f64>,
}

/// The spectral data an RK divergence is explained with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RkSpectrum {
    /// Gershgorin bounds of the real spectrum.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Bound of the antisymmetric (pressure) part.
    pub im: f64,
    /// Smallest squared wave speed over the cells.
    pub c2_min: f64,
    /// The automatic pseudo-time step for this spectrum.
    pub auto_dt_star: f64,
    /// The pinned pseudo-time step, if one was pinned.
    pub pinned: Option<f64>,
}

/// Why an inner solve failed (the stepper adds where and when).
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum InnerFailure {
    /// The stop rule said [`Verdict::Diverged`].
    Diverged {
        /// Iteration.
        iteration: u32,
        /// Residual.
        residual: f64,
        /// Interior node with the largest residual.
        node: usize,
        /// RK only: the spectrum of the step's operator.
        rk: Option<RkSpectrum>,
    },
    /// The stop rule said [`Verdict::Exhausted`].
    NotConverged {
        /// Iterations.
        iterations: u32,
        /// Residual.
        residual: f64,
        /// Interior node with the largest residual.
        node: usize,
    },
    /// A pivot of the Newton matrix was singular at this node.
    Singular {
        /// Node.
        node: usize,
    },
}

impl StopRule {
    /// The end of a solve, if the rule says it has ended: its statistics when converged, its
    /// failure otherwise (`rk` explains an RK divergence; the worst node is found only then).
    #[inline]
    pub(crate) fn end(
        &self,
        rho: f64,
        iterations: u32,
        residual_evals: u32,
        dt_star: Option<f64>,
        sys: &ImplicitSystem,
        rk: impl FnOnce() -> Option<RkSpectrum>,
    ) -> Option<Result<InnerStats, InnerFailure>> {
        match self.check(rho, iterations) {
            Verdict::Continue => None,
            Verdict::Converged => Some(Ok(InnerStats { iterations, residual_evals, residual: rho, dt_star })),
            Verdict::Diverged => Some(Err(InnerFailure::Diverged {
                iteration: iterations,
                residual: rho,
                node: sys.eval.worst_node(sys.disc.lo, sys.disc.hi),
                rk: rk(),
            })),
            Verdict::Exhausted => Some(Err(InnerFailure::NotConverged {
                iterations,
                residual: rho,
                node: sys.eval.worst_node(sys.disc.lo, sys.disc.hi),
            })),
        }
    }
}
