//! The pseudo-time multistage Runge–Kutta inner solver of the paper (Eqs. 20–23):
//! `W_k = W_0 - alpha_k dt* R(W_{k-1})`, with the pseudo-time step chosen minimax-optimal
//! for each step's spectral bounds, or pinned.

use crate::inner::options::{InnerOptions, PseudoStep};
use crate::inner::rule::{InnerFailure, InnerStats, RkSpectrum, StopRule};
use crate::model::V2;
use crate::scheme::{BDF3, ETA};
use crate::system::{ImplicitSystem, Want};

/// Jameson's four-stage coefficients (NOTES Sec. 4: the transcription's second 1/4 is a typo).
pub const JAMESON_RK4: [f64; 4] = [0.25, 1.0 / 3.0, 0.5, 1.0];

/// Amplification polynomial of the multistage pseudo-time scheme
/// `W_k = W_0 - alpha_k dt* R(W_{k-1})` on the linear problem `R = lambda W`, at
/// `z = -dt* lambda`: `g(z) = 1 + a4 z (1 + a3 z (1 + a2 z (1 + a1 z)))`.
#[inline]
pub fn rk_amplification(alpha: &[f64; 4], z: f64) -> f64 {
    1.0 + alpha[3] * z * (1.0 + alpha[2] * z * (1.0 + alpha[1] * z * (1.0 + alpha[0] * z)))
}

/// The pseudo-time step that minimises the worst contraction `max |g(-dt* lambda)|` over the
/// real spectrum `[lambda_lo, lambda_hi]` of the implicit operator (both > 0).
///
/// For the paper's grid (dt = 5e-4, dS = 2e-3, mu = 2.5e-4, Hooke at rest) the spectrum is
/// `[eta_1/dt^2, eta_1/dt^2 + 4/dS^2 + 4 mu (11/6)/(dt dS^2)] = [1.167e7, 1.358e7]`, and this
/// gives dt* = 1.2625e-7, contraction 0.2754 per iteration; the paper's round 1.25e-7 gives
/// 0.2766 (1 % from the optimum, where the optimum is flat).  Because `eta_1/dt^2`
/// dominates, dt* follows dt^2, and the `1/dS^2` terms shrink it on finer grids.
pub fn optimal_pseudo_step(alpha: &[f64; 4], lambda_lo: f64, lambda_hi: f64) -> (f64, f64) {
    optimal_pseudo_step_complex(alpha, lambda_lo, lambda_hi, 0.0)
}

/// Amplification polynomial at a complex point `z = (re, im)`, returned as |g(z)|.
pub fn rk_amplification_abs(alpha: &[f64; 4], re: f64, im: f64) -> f64 {
    // Horner in complex arithmetic: g = 1 + a4 z (1 + a3 z (1 + a2 z (1 + a1 z))).
    let mul = |(a, b): (f64, f64), (c, d): (f64, f64)| (a * c - b * d, a * d + b * c);
    let mut acc = (1.0, 0.0);
    for a in alpha {
        let t = mul((a * re, a * im), acc);
        acc = (1.0 + t.0, t.1);
    }
    acc.0.hypot(acc.1)
}

/// The minimax pseudo-time step when the operator also has an antisymmetric part of norm
/// up to `lambda_im` (the follower pressure: `|p|/dS`): the spectrum lies in the box
/// `[lambda_lo, lambda_hi] x [-lambda_im, lambda_im]`, whose corners and real end points are
/// the worst cases of the (convex-region) amplification polynomial.
pub fn optimal_pseudo_step_complex(
    alpha: &[f64; 4],
    lambda_lo: f64,
    lambda_hi: f64,
    lambda_im: f64,
) -> (f64, f64) {
    let worst = |a: f64| {
        let mut w = 0.0f64;
        for re in [lambda_lo, lambda_hi] {
            for im in [0.0, lambda_im] {
                w = w.max(rk_amplification_abs(alpha, -a * re, a * im));
            }
        }
        w
    };
    // Coarse scan over (0, 4/lambda_hi] (past the real-axis stability limit of any
    // four-stage scheme with coefficients <= 1), then golden-section refinement around the
    // best sample.  Deterministic, about 300 polynomial evaluations.
    let a_max = 4.0 / lambda_hi;
    let samples = 200;
    let mut best = (f64::INFINITY, a_max / samples as f64);
    for k in 1..=samples {
        let a = a_max * k as f64 / samples as f64;
        let w = worst(a);
        if w < best.0 {
            best = (w, a);
        }
    }
    let h = a_max / samples as f64;
    let (mut lo, mut hi) = ((best.1 - h).max(h * 1e-3), best.1 + h);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - phi * (hi - lo);
    let mut x2 = lo + phi * (hi - lo);
    let (mut f1, mut f2) = (worst(x1), worst(x2));
    for _ in 0..60 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - phi * (hi - lo);
            f1 = worst(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + phi * (hi - lo);
            f2 = worst(x2);
        }
    }
    let a = 0.5 * (lo + hi);
    (a, worst(a))
}

/// Spectral bounds of the Jacobian of the residual (Eq. 20) for a state whose cells have
/// squared wave speeds in `[c2_min, c2_max]` (Gershgorin on the staggered operator), for the
/// paper's scheme at time step `dt`.
pub fn spectral_bounds(dt: f64, ds: f64, mu: f64, c2_min: f64, c2_max: f64) -> (f64, f64) {
    spectral_bounds_for(ETA[0] / (dt * dt), BDF3[0] / dt, ds, mu, c2_min, c2_max)
}

/// The same for any scheme whose residual is `mass w + ... - L(w, kb w + ...)`.
pub fn spectral_bounds_for(mass: f64, kb: f64, ds: f64, mu: f64, c2_min: f64, c2_max: f64) -> (f64, f64) {
    let lo = mass + 4.0 * c2_min.min(0.0) / (ds * ds);
    let hi = mass + 4.0 * c2_max.max(0.0) / (ds * ds) + 4.0 * mu * kb / (ds * ds);
    (lo, hi)
}

/// One step's inner solve by the multistage pseudo-time iteration.
pub(crate) fn solve(
    opts: &InnerOptions,
    alpha: [f64; 4],
    dt_star: PseudoStep,
    sys: &mut ImplicitSystem,
    w: &mut [V2],
    base: &mut [V2],
    residuals: &mut Vec<f64>,
) -> Result<InnerStats, InnerFailure> {
    let d = sys.disc;
    // The wave-speed range of the predictor gives the spectral bounds: the automatic dt*
    // needs them, and a divergence message quotes them.
    let mut rho = sys.residual(w, Want::WaveSpeeds);
    let mut evals = 1u32;
    let (lo, hi) = spectral_bounds_for(d.mass, d.kb, d.ds, d.mu, sys.eval.c2_min, sys.eval.c2_max);
    // The follower pressure adds an antisymmetric part of norm <= |p|/dS.
    let im = match sys.loads.pressure {
        Some((p0, p1)) => sys.loads.p[p0..=p1].iter().fold(0.0f64, |m, p| m.max(p.abs())) * d.inv_ds,
        None => 0.0,
    };
    // A compressed state can push the Gershgorin lower bound below zero; the bound is
    // pessimistic, so keep a positive floor and let the iteration report divergence if the
    // operator really is indefinite.
    let auto = || optimal_pseudo_step_complex(&alpha, lo.max(0.05 * d.mass), hi, im).0;
    let dts = match dt_star {
        PseudoStep::Fixed(v) => v,
        PseudoStep::Auto => auto(),
    };
    residuals.push(rho);
    let rule = StopRule::new(opts, rho);
    let mut it = 0u32;
    loop {
        let spectrum = || {
            let pinned = match dt_star {
                PseudoStep::Fixed(v) => Some(v),
                PseudoStep::Auto => None,
            };
            Some(RkSpectrum { lo, hi, im, c2_min: sys.eval.c2_min, auto_dt_star: auto(), pinned })
        };
        if let Some(end) = rule.end(rho, it, evals, Some(dts), sys, spectrum) {
            return end;
        }
        // One multistage cycle: W_k = W_0 - alpha_k dt* R(W_{k-1}).
        base.copy_from_slice(w);
        for (k, &a) in alpha.iter().enumerate() {
            if k > 0 {
                sys.residual(w, Want::Residual);
                evals += 1;
            }
            let c = a * dts;
            for i in d.lo..d.hi + 1 {
                w[i] = base[i] - sys.eval.res[i] * c;
            }
        }
        it += 1;
        rho = sys.residual(w, Want::Residual);
        evals += 1;
        residuals.push(rho);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_step_estimate_reproduces_the_paper_value_on_the_paper_grid() {
        let (lo, hi) = spectral_bounds(5e-4, 2e-3, 2.5e-4, 0.0, 1.0);
        let (dts, rate) = optimal_pseudo_step(&JAMESON_RK4, lo, hi);
        // The minimax optimum is 1.2625e-7; the paper rounds to 1.25e-7 (1 %).
        assert!((dts / 1.25e-7 - 1.0).abs() < 0.015, "dt* = {dts:e}");
        assert!((rate - 0.275).abs() < 0.002, "rate = {rate}");
        // The paper's value contracts at 0.28 per iteration (NOTES Sec. 4).
        let paper = rk_amplification(&JAMESON_RK4, -1.25e-7 * lo)
            .abs()
            .max(rk_amplification(&JAMESON_RK4, -1.25e-7 * hi).abs());
        assert!((paper - 0.2766).abs() < 5e-4, "{paper}");
    }

    #[test]
    fn complex_amplification_matches_the_real_polynomial_on_the_real_axis() {
        for z in [-2.7, -1.6, -0.3, 0.0, 0.4] {
            assert!(
                (rk_amplification_abs(&JAMESON_RK4, z, 0.0) - rk_amplification(&JAMESON_RK4, z).abs()).abs()
                    < 1e-14
            );
        }
        // On the imaginary axis the classical four-stage polynomial has |g(i y)| <= 1 up to
        // y = 2 sqrt(2).
        assert!(rk_amplification_abs(&JAMESON_RK4, 0.0, 2.8) <= 1.0);
        assert!(rk_amplification_abs(&JAMESON_RK4, 0.0, 2.9) > 1.0);
    }

    #[test]
    fn pseudo_step_follows_dt_squared_and_keeps_the_contraction() {
        let (lo, hi) = spectral_bounds(2.5e-4, 2e-3, 2.5e-4, 0.0, 1.0);
        let (dts, rate) = optimal_pseudo_step(&JAMESON_RK4, lo, hi);
        assert!(rate < 0.3, "{rate}");
        // The paper's fixed 1.25e-7 leaves the stability region at dt = 2.5e-4 (NOTES Sec. 4).
        let paper = rk_amplification(&JAMESON_RK4, -1.25e-7 * hi).abs();
        assert!(paper > 1.0, "{paper}");
        assert!(dts < 0.3 * 1.25e-7, "{dts:e}");
    }
}
