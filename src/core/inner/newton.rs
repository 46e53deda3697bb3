//! Newton's method on the exact block-tridiagonal Jacobian of the implicit system, with
//! backtracking, solved in O(N) by the twisted block factorisation.

// Node loops over the iterate and the update (offset by one node).
#![allow(clippy::needless_range_loop)]

use crate::core::blocktri::Factorization;
use crate::core::inner::options::InnerOptions;
use crate::core::inner::rule::{InnerFailure, InnerStats, StopRule};
use crate::core::model::V2;
use crate::core::system::{ImplicitSystem, Want};

/// Newton's working arrays.
#[derive(Debug, Clone, Default)]
pub(crate) struct NewtonWork {
    /// The update.
    pub(crate) delta: Vec<V2>,
    /// The factorisation of the matrix.
    pub(crate) bt: Factorization,
}

/// One step's inner solve by Newton's method.
pub(crate) fn solve(
    opts: &InnerOptions,
    sys: &mut ImplicitSystem,
    w: &mut [V2],
    ws: &mut NewtonWork,
    residuals: &mut Vec<f64>,
) -> Result<InnerStats, InnerFailure> {
    // Exclusive ranges: an inclusive one costs the loops their vectorisation.
    let (lo, hi) = (sys.disc.lo, sys.disc.hi);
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
        sys.assemble(w);
        if let Err(e) = ws.bt.factor_solve(&sys.jac.diag, &sys.jac.lower, &sys.jac.upper, &mut ws.delta) {
            return Err(InnerFailure::Singular { node: e.row + lo });
        }
        for i in lo..hi + 1 {
            w[i] -= ws.delta[i - lo];
        }
        it += 1;
        let rho_old = rho;
        rho = sys.residual(w, Want::Residual);
        evals += 1;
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
        residuals.push(rho);
    }
}
