//! Newton's method on the block-tridiagonal Jacobian of the implicit system, with
//! backtracking, solved in O(N) by the twisted block factorisation; the factorised matrix is
//! kept over steps and made afresh by age or by a slow contraction (a lagged, "modified"
//! Newton iteration).
//!
//! Why the lag pays here: the mass term `eta_1/dt^2 I` dominates the matrix (NOTES Sec. 4)
//! and the stiffness changes by O(dt) per step, so a matrix a few steps old still contracts
//! the residual by orders of magnitude per update, and an update with a stored factorisation
//! ([`Factorization::solve`]) costs a fraction of an assembly and factorisation.  The
//! residual, the stop rule and so the tolerance are those of the exact iteration: only the
//! path to the converged level differs.

// Node loops over the iterate and the update (offset by one node).
#![allow(clippy::needless_range_loop)]

use crate::blocktri::Factorization;
use crate::inner::options::InnerOptions;
use crate::inner::rule::{InnerFailure, InnerStats, StopRule};
use crate::model::V2;
use crate::system::{stretches, ImplicitSystem, Want};

/// Whether a matrix whose last update took the residual from `rho_old` to `rho` is worth
/// keeping: converged, or two more updates at the same contraction `q = rho/rho_old` reach
/// the tolerance (`rho q^2 <= tol`).  Otherwise the matrix is made afresh at the new
/// iterate.  An update with a stored factorisation costs about half of one with a fresh
/// matrix (`bench kernels`: a residual evaluation plus the substitutions, against an
/// evaluation, an assembly and a factorisation), and Newton's quadratic convergence from a
/// fresh matrix needs one or two updates where a slow lagged one needs many: on the
/// transverse impact at Courant 2 a rule "keep while q < 0.1" took 5.0 updates per step
/// against exact Newton's 2.2.
#[inline]
fn worth_keeping(rho: f64, rho_old: f64, tol: f64) -> bool {
    let q = rho / rho_old;
    rho <= tol || rho * q * q <= tol
}

/// Where the stored factorisation was made: the level whose solve assembled it and the
/// iterate it was assembled at.  The matrix depends on nothing else (the grid's constants,
/// the stretches of the iterate, the loads of the level), so a restart that carries this
/// rebuilds it bit for bit (`NewtonWork::rebuild`).
#[derive(Debug, Clone, PartialEq)]
pub struct JacobianBase {
    /// Level whose solve assembled the matrix.
    pub level: u64,
    /// The time its loads were taken at (NaN: not recorded, an archive written before
    /// adaptive steps; then the level's time at the run's fixed step).
    pub time: f64,
    /// The iterate (all N+1 nodes) it was assembled at.
    pub iterate: Vec<V2>,
}

/// Newton's working arrays.
#[derive(Debug, Clone, Default)]
pub(crate) struct NewtonWork {
    /// The update.
    pub(crate) delta: Vec<V2>,
    /// The factorisation of the matrix in `sys.jac`.
    pub(crate) bt: Factorization,
    /// Where the factorisation was made, when it is usable by the next solve.
    base: Option<JacobianBase>,
}

impl NewtonWork {
    /// Arrays for `unknowns` unknown nodes, no factorisation.
    pub(crate) fn new(unknowns: usize) -> Self {
        NewtonWork { delta: vec![V2::zeros(); unknowns], bt: Factorization::default(), base: None }
    }

    /// Where the usable factorisation was made, if there is one.
    pub(crate) fn base(&self) -> Option<&JacobianBase> {
        self.base.as_ref()
    }

    /// Forgets the factorisation (the inner options changed, or something else wrote the
    /// matrix).
    pub(crate) fn forget(&mut self) {
        self.base = None;
    }

    /// The factorisation a restart names, made again: the loads of `base.level` at the time
    /// `t` its system took them, the stretches of the iterate, the assembly and the
    /// factorisation, the same operations as the solve that made it.  The caller sets the
    /// loads of the next level before its solve (every step does).
    pub(crate) fn rebuild(
        &mut self,
        sys: &mut ImplicitSystem,
        model: &crate::model::CableModel,
        t: f64,
        base: JacobianBase,
    ) -> Result<(), String> {
        let n = sys.disc.n;
        if base.iterate.len() != n + 1 || base.iterate.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(format!(
                "a Newton matrix base of {} nodes (or not finite) for {n} cells",
                base.iterate.len()
            ));
        }
        sys.set_loads(model, base.level, t);
        let base = JacobianBase { time: t, ..base };
        stretches(&sys.disc, &base.iterate, &mut sys.eval.lam[..n]);
        sys.assemble(&base.iterate);
        self.bt
            .factor(&sys.jac.diag, &sys.jac.lower, &sys.jac.upper)
            .map_err(|e| format!("the restart's Newton matrix is singular at row {}", e.row))?;
        self.base = Some(base);
        Ok(())
    }

    /// Assembles and factorises the matrix at `w` and solves for the update in `delta`.
    fn refresh(
        &mut self,
        sys: &mut ImplicitSystem,
        level: u64,
        w: &[V2],
        keep: bool,
    ) -> Result<(), InnerFailure> {
        sys.assemble(w);
        if let Err(e) = self.bt.factor_solve(&sys.jac.diag, &sys.jac.lower, &sys.jac.upper, &mut self.delta) {
            self.base = None;
            return Err(InnerFailure::Singular { node: e.row + sys.disc.lo });
        }
        self.base = keep.then(|| match self.base.take() {
            Some(mut b) => {
                b.level = level;
                b.time = sys.loads.time;
                b.iterate.copy_from_slice(w);
                b
            }
            None => JacobianBase { level, time: sys.loads.time, iterate: w.to_vec() },
        });
        Ok(())
    }
}

/// One step's inner solve (level `level`) by Newton's method, the factorised matrix kept for
/// up to `max_age` steps (0: the exact Jacobian at every iterate).
pub(crate) fn solve(
    opts: &InnerOptions,
    max_age: u32,
    sys: &mut ImplicitSystem,
    level: u64,
    w: &mut [V2],
    ws: &mut NewtonWork,
    residuals: &mut Vec<f64>,
) -> Result<InnerStats, InnerFailure> {
    // Exclusive ranges: an inclusive one costs the loops their vectorisation.
    let (lo, hi) = (sys.disc.lo, sys.disc.hi);
    let lagged = max_age > 0;
    if ws.base.as_ref().is_some_and(|b| level.saturating_sub(b.level) > max_age as u64 || b.level >= level) {
        ws.base = None;
    }
    let mut rho = sys.residual(w, Want::Residual);
    let mut evals = 1u32;
    residuals.push(rho);
    let rule = StopRule::new(opts, rho);
    let mut it = 0u32;
    loop {
        if let Some(end) = rule.end(rho, it, evals, None, sys, || None) {
            return end;
        }
        ws.delta.copy_from_slice(&sys.eval.res[lo..hi + 1]);
        // A stored matrix (from an earlier step or iterate), or a fresh one at `w`.
        let stale = ws.base.is_some();
        if stale {
            ws.bt.solve(&sys.jac.lower, &sys.jac.upper, &mut ws.delta);
            // A non-finite update from an old matrix is not applied (it could not be
            // undone): a fresh matrix at this iterate instead.  (`x * 0` is 0 for finite x,
            // NaN otherwise: one branch-free pass of independent compares, which vectorises;
            // a running sum of them was a chain of dependent additions, 8 cycles a node.)
            let finite = ws.delta.iter().fold(true, |ok, d| ok & (d.x * 0.0 + d.y * 0.0 == 0.0));
            if !finite {
                ws.base = None;
                continue;
            }
        } else {
            ws.refresh(sys, level, w, lagged)?;
        }
        for i in lo..hi + 1 {
            w[i] -= ws.delta[i - lo];
        }
        it += 1;
        let rho_old = rho;
        rho = sys.residual(w, Want::Residual);
        evals += 1;
        if stale {
            if rho.partial_cmp(&rho_old) != Some(std::cmp::Ordering::Less) {
                // The old matrix no longer contracts (or the residual is not finite): back
                // to the iterate before it (the update is finite, checked above), and a
                // fresh matrix there.  The update is undone,
                // not counted as an iteration (its two evaluations are).
                for i in lo..hi + 1 {
                    w[i] += ws.delta[i - lo];
                }
                it -= 1;
                rho = sys.residual(w, Want::Residual);
                evals += 1;
                ws.base = None;
                continue;
            }
            if !worth_keeping(rho, rho_old, opts.tol) {
                // Slow: keep the progress, make the matrix afresh at the new iterate.
                ws.base = None;
            }
            residuals.push(rho);
            continue;
        }
        // Backtracking: far from the solution (large steps, strong nonlinearity) a full Newton
        // step can increase the residual; halve it (up to 6 times) until it does not.  (NaN
        // counts as not smaller: a non-finite trial step is also backed off.)
        let mut frac = 1.0;
        while rho.partial_cmp(&rho_old) != Some(std::cmp::Ordering::Less) && frac > 1.0 / 64.0 {
            frac *= 0.5;
            for i in lo..hi + 1 {
                w[i] += ws.delta[i - lo] * frac;
            }
            rho = sys.residual(w, Want::Residual);
            evals += 1;
        }
        // The fresh matrix is kept for the updates that follow only when its own update
        // says it is worth it: far from the solution (backtracked, or slow), the next
        // iterate needs its own.
        if !worth_keeping(rho, rho_old, opts.tol) {
            ws.base = None;
        }
        residuals.push(rho);
    }
}
