//! Static equilibrium: the discrete cable at rest under the loads of its first step.
//!
//! At rest the step's residual loses its inertia and its viscosity (both act on velocities,
//! which vanish): what is left is the spatial operator of every scheme,
//!
//! ```text
//! R(x) = -L(x, 0) = -[(F_i - F_{i-1})/dS + p_i (-y_S, x_S)_i + s_i] = 0,   F_j = (T(lam_j)/lam_j) a_j
//! ```
//!
//! on the same unknown nodes as a step (ends prescribed at their t = 0 positions, a free end
//! an unknown), with the same exact block-tridiagonal Jacobian (the stiffness alone: the
//! mass term is zero).  Newton's method with a backtracking line search solves it from the
//! scene's initial shape; where a full-load solve fails, the load is applied by
//! continuation (fractions of it, each solve starting from the last converged shape, the
//! increment halved after a failure).  A solve stops when a full Newton update moves no node
//! by more than `tol` (in units of the cable's length).
//!
//! The solution is the discrete equilibrium: its error against an exact static solution is
//! the grid's alone (second order for the elastic catenary), reached in a few Newton updates
//! where damping a release needs many thousands of steps.

// Node loops over the iterate and the update (offset by the first unknown).
#![allow(clippy::needless_range_loop)]

use crate::blocktri::Factorization;
use crate::model::{Law, V2};
use crate::stepper::{InitialHistory, Problem};
use crate::system::{ImplicitSystem, Loads, Want};

/// How the equilibrium is solved for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EquilibriumOptions {
    /// A solve has converged when a full Newton update moves no node by more than this
    /// (positions in units of the cable's unstretched length).
    pub tol: f64,
    /// Newton updates per load fraction before it counts as failed.
    pub max_iter: u32,
    /// Halvings of the load increment before the continuation gives up.
    pub max_halvings: u32,
}

impl Default for EquilibriumOptions {
    fn default() -> Self {
        EquilibriumOptions { tol: 1e-12, max_iter: 50, max_halvings: 20 }
    }
}

/// A static equilibrium and how it was reached.
#[derive(Debug, Clone)]
pub struct Equilibrium {
    /// Node positions (N+1), the ends where the problem puts them at t = 0.
    pub positions: Vec<V2>,
    /// Newton updates over all load fractions.
    pub iterations: u32,
    /// Load fractions solved (1: the full load at once).
    pub load_steps: u32,
    /// The last full update's largest node move (below `tol`).
    pub last_update: f64,
    /// Smallest and largest cell stretch of the equilibrium.
    pub stretch_range: (f64, f64),
}

/// Why no equilibrium was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EquilibriumError {
    /// The load continuation could not reach the full load.
    #[error(
        "no static equilibrium: Newton did not converge at load fraction {fraction:.6} ({reason}); \
         the continuation reached fraction {reached:.6} with its smallest increment {increment:.3e}: \
         the cable may not carry this load from this shape (a slack cable, a load beyond what its \
         tension can balance)"
    )]
    NotConverged {
        /// The load fraction that failed last.
        fraction: f64,
        /// The largest fraction solved (0: none; the initial shape is the start).
        reached: f64,
        /// The increment when the continuation gave up.
        increment: f64,
        /// Why the last solve failed.
        reason: String,
    },
    /// The equilibrium found is compressed, which Hooke's law allows but cannot hold.
    #[error(
        "the static equilibrium found is compressed (stretch {stretch:.6} < 1 at cell {cell}): \
         with Hooke's law allowing compression it is unstable (the transverse wave speed squared \
         T/lam is negative there), so no run can start from it; give the cable tension (ends \
         further apart, a load that stretches it) or start from its given shape"
    )]
    Compressed {
        /// The smallest stretch.
        stretch: f64,
        /// Its cell.
        cell: usize,
    },
}

/// The static equilibrium of `problem` under the loads of its first step, from its initial
/// shape (see the module's documentation).
pub fn static_equilibrium(
    problem: &Problem,
    opts: &EquilibriumOptions,
) -> Result<Equilibrium, EquilibriumError> {
    let mut d = crate::stepper::disc(problem);
    // At rest: no inertia, no viscous flux; residuals measured as positions by the stiffness
    // scale of a node (EA / dS^2 with EA = 1).
    d.mass = 0.0;
    d.kb = 0.0;
    d.rho_scale = d.ds * d.ds;
    let mut sys = ImplicitSystem::new(d, problem.model.forcing.is_some());
    sys.set_loads(&problem.model, 1, problem.dt);
    let full = sys.loads.clone();
    let mut x = match &problem.initial {
        InitialHistory::Rest(p) => p.clone(),
        InitialHistory::Levels(l) => l[0].clone(),
    };
    let mut solver = Newton::new(d.unknowns());
    let hooke = matches!(problem.model.law, Law::Hooke);
    // Without a load there is nothing to continue in: the first failure is the answer.
    let loaded = full.any();
    let (mut reached, mut increment) = (0.0f64, 1.0f64);
    let (mut iterations, mut load_steps, mut halvings) = (0u32, 0u32, 0u32);
    let mut last_update = 0.0;
    while reached < 1.0 {
        let fraction = (reached + increment).min(1.0);
        scale_loads(&full, fraction, &mut sys.loads);
        let mut trial = x.clone();
        // A root in compression (Hooke) is not one a run can start from: the fraction counts
        // as failed, and a smaller one may lead to the tensioned root.
        let outcome = solver.solve(&mut sys, &mut trial, opts).and_then(|(its, update)| {
            let (lo, cell, _) = stretch_range(&d, &trial);
            if hooke && lo < 1.0 - COMPRESSION_SLACK {
                Err(Failure::Compressed { stretch: lo, cell })
            } else {
                Ok((its, update))
            }
        });
        match outcome {
            Ok((its, update)) => {
                iterations += its;
                load_steps += 1;
                last_update = update;
                x = trial;
                reached = fraction;
                // A converged fraction lets the next increment grow back, and the halvings
                // count again from zero (they bound consecutive failures).
                increment = (increment * 2.0).min(1.0);
                halvings = 0;
            }
            Err(failure) => {
                halvings += 1;
                if !loaded || halvings > opts.max_halvings {
                    return Err(match failure {
                        Failure::Compressed { stretch, cell } => {
                            EquilibriumError::Compressed { stretch, cell }
                        }
                        Failure::Other(reason) => {
                            EquilibriumError::NotConverged { fraction, reached, increment, reason }
                        }
                    });
                }
                increment *= 0.5;
            }
        }
    }
    let (lo, _, hi) = stretch_range(&d, &x);
    Ok(Equilibrium { positions: x, iterations, load_steps, last_update, stretch_range: (lo, hi) })
}

/// Below 1 by more than this, a Hooke cell is compressed (a free end's last cell carries no
/// tension: its stretch is 1 to round-off).
const COMPRESSION_SLACK: f64 = 1e-9;

/// Smallest stretch, its cell, and the largest stretch of positions `x`.
fn stretch_range(d: &crate::system::Disc, x: &[V2]) -> (f64, usize, f64) {
    let mut lam = vec![0.0; d.n];
    crate::system::stretches(d, x, &mut lam);
    let (cell, lo) =
        lam.iter()
            .copied()
            .enumerate()
            .fold((0, f64::INFINITY), |m, (j, l)| if l < m.1 { (j, l) } else { m });
    (lo, cell, lam.iter().copied().fold(f64::NEG_INFINITY, f64::max))
}

/// Why one load fraction failed.
enum Failure {
    /// Newton converged, to a compressed root.
    Compressed { stretch: f64, cell: usize },
    /// Newton did not converge: why.
    Other(String),
}

/// `full` scaled by `s` into `to` (pressure, body force and gravity; the ranges kept).
fn scale_loads(full: &Loads, s: f64, to: &mut Loads) {
    to.pressure = full.pressure;
    for (t, f) in to.p.iter_mut().zip(&full.p) {
        *t = f * s;
    }
    if let (Some(t), Some(f)) = (to.body.as_mut(), full.body.as_ref()) {
        for (t, f) in t.iter_mut().zip(f) {
            *t = *f * s;
        }
    }
    to.gravity = full.gravity.map(|g| g * s);
}

/// Newton's method on the static residual, with its work arrays.
struct Newton {
    delta: Vec<V2>,
    bt: Factorization,
}

impl Newton {
    fn new(unknowns: usize) -> Self {
        Newton { delta: vec![V2::zeros(); unknowns], bt: Factorization::default() }
    }

    /// Solves from `x` in place: the updates taken and the last one's largest node move, or
    /// why it failed.  Converged at an exact equilibrium (a zero residual, or one at `tol` in
    /// position units where the matrix is singular, needs no update), or when a full update
    /// moves no node by more than `tol`: after `max_iter` updates, one more solve measures
    /// the last one.
    fn solve(
        &mut self,
        sys: &mut ImplicitSystem,
        x: &mut [V2],
        opts: &EquilibriumOptions,
    ) -> Result<(u32, f64), Failure> {
        let (lo, hi) = (sys.disc.lo, sys.disc.hi);
        let mut rho = sys.residual(x, Want::Residual);
        for it in 0..=opts.max_iter {
            if rho == 0.0 {
                return Ok((it, 0.0));
            }
            if !rho.is_finite() {
                return Err(Failure::Other(format!("the residual is not finite after {it} updates")));
            }
            sys.assemble(x);
            self.delta.copy_from_slice(&sys.eval.res[lo..hi + 1]);
            if let Err(e) =
                self.bt.factor_solve(&sys.jac.diag, &sys.jac.lower, &sys.jac.upper, &mut self.delta)
            {
                // A singular matrix at a shape whose residual is already at the tolerance (in
                // position units) is an equilibrium there: a cable at rest at its natural
                // length, unloaded, has no transverse stiffness and needs no update.
                if rho <= opts.tol {
                    return Ok((it, 0.0));
                }
                return Err(Failure::Other(format!(
                    "the stiffness matrix is singular at node {}: no transverse stiffness where the \
                     cells carry no tension",
                    e.row + lo
                )));
            }
            let update = self.delta.iter().fold(0.0f64, |m, d| m.max(d.x.abs()).max(d.y.abs()));
            if !update.is_finite() {
                return Err(Failure::Other("the Newton update is not finite".into()));
            }
            if update <= opts.tol {
                for i in lo..hi + 1 {
                    x[i] -= self.delta[i - lo];
                }
                return Ok((it + 1, update));
            }
            if it == opts.max_iter {
                break;
            }
            for i in lo..hi + 1 {
                x[i] -= self.delta[i - lo];
            }
            // Backtracking: halve the update (up to 10 times) while the residual grows.
            let rho_old = rho;
            rho = sys.residual(x, Want::Residual);
            let mut frac = 1.0;
            while rho.partial_cmp(&rho_old) != Some(std::cmp::Ordering::Less) && frac > 1.0 / 1024.0 {
                frac *= 0.5;
                for i in lo..hi + 1 {
                    x[i] += self.delta[i - lo] * frac;
                }
                rho = sys.residual(x, Want::Residual);
            }
        }
        Err(Failure::Other(format!(
            "no convergence in {} updates (position-equivalent residual {rho:.3e})",
            opts.max_iter
        )))
    }
}
