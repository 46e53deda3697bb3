//! The time scheme of paper Eq. 19 and the pseudo-time iteration of Eqs. 20–23.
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

/// `eta_1 .. eta_5` of Eq. 19 (already divided by 12).
pub const ETA: [f64; 5] = [35.0 / 12.0, -104.0 / 12.0, 114.0 / 12.0, -56.0 / 12.0, 11.0 / 12.0];

/// Backward third-order first derivative on levels n+1, n, n-1, n-2 (divide by dt).
pub const BDF3: [f64; 4] = [11.0 / 6.0, -18.0 / 6.0, 9.0 / 6.0, -2.0 / 6.0];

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
        }
    }

    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            TimeScheme::Paper => "paper",
            TimeScheme::GeneralizedAlpha { .. } => "generalized-alpha",
        }
    }
}

/// Generalized-alpha parameters from `rho_inf` (Chung & Hulbert):
/// `alpha_m = (2 rho - 1)/(rho + 1)`, `alpha_f = rho/(rho + 1)`,
/// `gamma = 1/2 - alpha_m + alpha_f`, `beta = (1 - alpha_m + alpha_f)^2 / 4`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaCoefficients {
    /// alpha_m.
    pub alpha_m: f64,
    /// alpha_f.
    pub alpha_f: f64,
    /// gamma.
    pub gamma: f64,
    /// beta.
    pub beta: f64,
}

impl AlphaCoefficients {
    /// The coefficients for a spectral radius at infinity.
    pub fn new(rho_inf: f64) -> Self {
        let alpha_m = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let alpha_f = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 - alpha_m + alpha_f;
        let beta = 0.25 * (1.0 - alpha_m + alpha_f).powi(2);
        AlphaCoefficients { alpha_m, alpha_f, gamma, beta }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_is_a_third_order_second_derivative() {
        // Exact on polynomials up to degree 4 (order 3 for a second derivative): apply to
        // t^k at t = 0 with levels t = 1, 0, -1, -2, -3 (dt = 1).
        for k in 0..=5u32 {
            let levels = [1.0f64, 0.0, -1.0, -2.0, -3.0];
            let d2: f64 = ETA.iter().zip(levels).map(|(e, t)| e * t.powi(k as i32)).sum();
            let exact = if k >= 2 { (k * (k - 1)) as f64 } else { 0.0 }; // d2/dt2 t^k at t=1
            if k <= 4 {
                assert!((d2 - exact).abs() < 1e-12, "k={k}: {d2} vs {exact}");
            } else {
                // degree 5: error -(5/6) * 5! = -100 relative to the exact 20.
                assert!((d2 - exact + 100.0).abs() < 1e-9, "k=5: {d2}");
            }
        }
    }

    #[test]
    fn bdf3_is_a_third_order_first_derivative() {
        for k in 0..=3u32 {
            let levels = [1.0f64, 0.0, -1.0, -2.0];
            let d1: f64 = BDF3.iter().zip(levels).map(|(b, t)| b * t.powi(k as i32)).sum();
            let exact = k as f64; // d/dt t^k at t = 1
            assert!((d1 - exact).abs() < 1e-12, "k={k}");
        }
    }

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
