//! A manufactured smooth solution with its source term, for order verification.
//!
//! ```text
//! x(S,t) = (1+eps) S + A sin(2 pi S) sin(w t)
//! y(S,t) = B sin(pi S) cos(w t) + C (1 - S) sin(w t)
//! p(S,t) = P0 sin(pi S) cos(w t)
//! ```
//!
//! Prestretched (lam >= 1 + eps - 2 pi A > 1, so Hooke's law is well posed), the left end
//! moves (y = C sin wt: boundary work), the right end is fixed at (1+eps, 0); viscosity,
//! follower pressure and the body force `s = r_tt - dF/dS - p (-y_S, x_S)` are all active.
//! The exact past levels start the 5-level scheme, so the observed orders are those of the
//! scheme: 3 in time, 2 in space.

use std::f64::consts::PI;
use std::sync::Arc;

use crate::reference::{Reference, Scenario};
use crate::spec::ManufacturedSpec;
use cablesim_core::model::{CableModel, EndMotion, Forcing, Law, V2};
use cablesim_core::scheme::TimeScheme;
use cablesim_core::stepper::{InitialHistory, Problem};

/// The manufactured solution: its amplitudes (the scene file's `[manufactured]` table) and
/// the law and viscosity its source term is built for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Manufactured {
    /// Amplitudes, frequency and prestretch.
    pub spec: ManufacturedSpec,
    /// Law used to build the source term.
    pub law: Law,
    /// Viscosity used to build the source term.
    pub mu: f64,
}

impl Manufactured {
    /// The scene's default solution for a law, viscosity and pressure amplitude.
    pub fn new(law: Law, mu: f64, p0: f64) -> Self {
        let spec = ManufacturedSpec { eps: 0.1, a: 0.01, b: 0.1, c: 0.05, omega: 4.0 * PI, p0 };
        Manufactured { spec, law, mu }
    }

    fn trig(&self, s: f64, t: f64) -> [f64; 6] {
        let (sw, cw) = (self.spec.omega * t).sin_cos();
        let (s1, c1) = (PI * s).sin_cos();
        let (s2, c2) = (2.0 * PI * s).sin_cos();
        [sw, cw, s1, c1, s2, c2]
    }

    /// `r_S` at (s, t).
    pub fn r_s(&self, s: f64, t: f64) -> V2 {
        let [sw, cw, _s1, c1, _s2, c2] = self.trig(s, t);
        V2::new(
            1.0 + self.spec.eps + 2.0 * PI * self.spec.a * c2 * sw,
            PI * self.spec.b * c1 * cw - self.spec.c * sw,
        )
    }
}

impl Reference for Manufactured {
    fn position(&self, s: f64, t: f64) -> V2 {
        let [sw, cw, s1, _c1, s2, _c2] = self.trig(s, t);
        V2::new(
            (1.0 + self.spec.eps) * s + self.spec.a * s2 * sw,
            self.spec.b * s1 * cw + self.spec.c * (1.0 - s) * sw,
        )
    }

    fn describe(&self) -> String {
        format!("manufactured solution {self:?}")
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

impl Forcing for Manufactured {
    fn pressure(&self, s: f64, t: f64) -> f64 {
        let [_sw, cw, s1, ..] = self.trig(s, t);
        self.spec.p0 * s1 * cw
    }

    fn body_force(&self, s: f64, t: f64) -> V2 {
        let [sw, cw, s1, c1, s2, c2] = self.trig(s, t);
        let (a, b, c, w) = (self.spec.a, self.spec.b, self.spec.c, self.spec.omega);
        let pi2 = PI * PI;
        let rs = V2::new(1.0 + self.spec.eps + 2.0 * PI * a * c2 * sw, PI * b * c1 * cw - c * sw);
        let rss = V2::new(-4.0 * pi2 * a * s2 * sw, -pi2 * b * s1 * cw);
        let rsst = V2::new(-4.0 * pi2 * a * w * s2 * cw, pi2 * b * w * s1 * sw);
        let rtt = V2::new(-w * w * a * s2 * sw, -w * w * b * s1 * cw - w * w * c * (1.0 - s) * sw);
        let lam = rs.norm();
        let (to, sl) = self.law.tension_over_stretch_and_slope(lam);
        let lam_s = rs.dot(&rss) / lam;
        // d/dS [(T/lam) r_S] = (T/lam) r_SS + d(T/lam)/dlam * lam_S * r_S
        let df = rss * to + rs * ((sl - to) / lam * lam_s) + rsst * self.mu;
        let p = self.spec.p0 * s1 * cw;
        rtt - df - V2::new(-rs.y, rs.x) * p
    }
}

/// Builds a manufactured-solution scenario for explicit parameters (the paper's scheme).
pub fn scenario(m: Manufactured, cells: usize, dt: f64, steps: u64) -> Scenario {
    scenario_with(m, cells, dt, steps, TimeScheme::Paper)
}

/// The same with a chosen time integrator.
pub fn scenario_with(m: Manufactured, cells: usize, dt: f64, steps: u64, scheme: TimeScheme) -> Scenario {
    let m = Arc::new(m);
    let nodes = |t: f64| -> Vec<V2> { (0..=cells).map(|i| m.position(i as f64 / cells as f64, t)).collect() };
    let levels = [nodes(0.0), nodes(-dt), nodes(-2.0 * dt), nodes(-3.0 * dt)];
    let left = Arc::clone(&m);
    let model = CableModel {
        law: m.law,
        mu: m.mu,
        pressure: Vec::new(),
        gravity: None,
        forcing: Some(Arc::clone(&m) as Arc<dyn Forcing>),
        left: EndMotion::Path(Arc::new(move |t| left.position(0.0, t))),
        right: EndMotion::Fixed(V2::new(1.0 + m.spec.eps, 0.0)),
    };
    Scenario {
        problem: Problem {
            model,
            cells,
            dt,
            initial: InitialHistory::Levels(levels),
            scheme,
            adaptive: None,
        },
        steps,
        reference: Some(m),
        equilibrium: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The source term must make the exact solution satisfy the PDE: check it against
    /// nested central differences of the exact solution.  With h = 1e-4 the truncation
    /// error is about h^2 times fourth derivatives of size (2 pi)^4, i.e. ~2e-5, and the
    /// round-off of the nested third derivative (mu r_SSt) about mu * 1e-16 / h^3 = 1e-6:
    /// a tolerance of 1e-4 relative to |r_tt| (~16) is above both and far below any real
    /// sign or factor error (terms of size 1..100).
    #[test]
    fn source_term_balances_the_pde_for_the_exact_solution() {
        for law in [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }] {
            let m = Manufactured::new(law, 0.01, 0.5);
            let h = 1e-4;
            for &(s, t) in &[(0.2, 0.05), (0.55, 0.3), (0.9, 0.77)] {
                let r = |s: f64, t: f64| m.position(s, t);
                let rtt = (r(s, t + h) - r(s, t) * 2.0 + r(s, t - h)) / (h * h);
                let flux = |s: f64| {
                    let rs = (r(s + h, t) - r(s - h, t)) / (2.0 * h);
                    let rst = ((r(s + h, t + h) - r(s - h, t + h)) - (r(s + h, t - h) - r(s - h, t - h)))
                        / (4.0 * h * h);
                    rs * law.tension_over_stretch(rs.norm()) + rst * m.mu
                };
                let dfds = (flux(s + h) - flux(s - h)) / (2.0 * h);
                let rs = (r(s + h, t) - r(s - h, t)) / (2.0 * h);
                let b = V2::new(-rs.y, rs.x) * m.pressure(s, t);
                let resid = rtt - dfds - b - m.body_force(s, t);
                assert!(resid.norm() < 1e-4 * (1.0 + rtt.norm()), "{law:?} s={s} t={t}: {resid:?}");
            }
        }
    }
}
