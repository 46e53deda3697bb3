//! The exact self-similar solution of the transverse impact (NOTES Sec. 3), for Hooke and
//! Mooney–Rivlin strings, any end speed below the admissibility limit, any beta, optional
//! prestretch.
//!
//! A semi-infinite string along +x, stretch `lam0`, at rest; for t > 0 the end S = 0 moves
//! with velocity (0, -V).  From the far side towards the end:
//!
//! 1. undisturbed, `S > c_L(lam0) t`: `r = (lam0 S, 0)`;
//! 2. longitudinal fan, `c_L(lam1) t < S < c_L(lam0) t`, `c_L(lam) = S/t`:
//!    `r = (lam S - phi(lam) t, 0)`, velocity `(-phi(lam), 0)`, `phi(lam) = int_lam0^lam c_L`
//!    (for Hooke's law `c_L = 1` and the fan is a jump at speed 1);
//! 3. constant state `lam1`, `U t < S < c_L(lam1) t`: `r = (lam1 S - phi1 t, 0)`;
//! 4. behind the kink, `S < U t`, `U = c_T(lam1)`: the straight segment
//!    `r = (0, -V t) + lam1 S (cos theta, sin theta)` translating with the end.
//!
//! Jump conditions across the kink (stretch continuous): `U = c_T(lam1)`,
//! `V = U lam1 sin theta`, `phi1 = U lam1 (1 - cos theta)`, hence
//! `V^2 = phi1 (2 lam1 U - phi1)`.  Admissible while `c_T(lam1) <= c_L(lam1)`.  Inviscid
//! energy input: `E_T(t) - E_T(0) = U V^2 t`.

use crate::reference::{l1_error, Reference};
use cablesim_core::model::{Law, V2};

/// Why no exact solution exists for the parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ExactError {
    /// The end speed exceeds the admissibility limit of the law.
    #[error("invalid speed = {speed}: expected 0 < speed < {limit:.6} (c_T(lam1) <= c_L(lam1) for {law})")]
    Inadmissible {
        /// Requested speed.
        speed: f64,
        /// The limit.
        limit: f64,
        /// The law.
        law: String,
    },
    /// The prestretch is out of range.
    #[error("invalid prestretch = {0}: expected 1 <= prestretch < the admissibility stretch")]
    Prestretch(f64),
}

/// 16-point Gauss–Legendre nodes and weights on [-1, 1].
const GL_X: [f64; 8] = [
    0.0950125098376374,
    0.2816035507792589,
    0.4580167776572274,
    0.6178762444026438,
    0.755404408355003,
    0.8656312023878318,
    0.9445750230732326,
    0.9894009349916499,
];
const GL_W: [f64; 8] = [
    0.1894506104550685,
    0.1826034150449236,
    0.1691565193950025,
    0.1495959888165767,
    0.1246289712555339,
    0.0951585116824928,
    0.0622535239386479,
    0.0271524594117541,
];

/// Composite Gauss–Legendre quadrature of a smooth function (error ~1e-15 here).
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let panels = 8;
    let h = (b - a) / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let c = a + (p as f64 + 0.5) * h;
        for k in 0..8 {
            let d = 0.5 * h * GL_X[k];
            sum += GL_W[k] * (f(c - d) + f(c + d));
        }
    }
    0.5 * h * sum
}

/// Bisection for a sign change of `f` on [a, b], to round-off.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m == a || m == b {
            break;
        }
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The exact transverse-impact solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransverseImpact {
    /// The law.
    pub law: Law,
    /// End speed V (the end moves along -y).
    pub speed: f64,
    /// Prestretch lam0 of the undisturbed string.
    pub prestretch: f64,
    /// Stretch behind the fan and the kink, lam1.
    pub lam1: f64,
    /// Kink speed U = c_T(lam1) (material coordinate per time).
    pub kink_speed: f64,
    /// Angle theta of the straight segment to the x axis, radians.
    pub theta: f64,
    /// phi(lam1): longitudinal particle speed behind the fan.
    pub phi1: f64,
}

impl TransverseImpact {
    /// `phi(lam) = int_lam0^lam c_L` for a law and prestretch.
    pub fn phi_of(law: Law, lam0: f64, lam: f64) -> f64 {
        match law {
            Law::Hooke => lam - lam0,
            Law::MooneyRivlin { .. } => integrate(|l| law.c_l2(l).sqrt(), lam0, lam),
        }
    }

    /// The stretch where `c_T = c_L` (admissibility limit; infinity for Hooke's law).
    pub fn admissible_stretch(law: Law) -> f64 {
        match law {
            Law::Hooke => f64::INFINITY,
            Law::MooneyRivlin { .. } => {
                // c_T^2 - c_L^2 is negative at lam = 1 (0 - 1) and positive for large lam.
                let g = |l: f64| law.c_t2(l) - law.c_l2(l);
                let mut hi = 2.0;
                while g(hi) < 0.0 && hi < 1e6 {
                    hi *= 2.0;
                }
                if g(hi) < 0.0 {
                    f64::INFINITY
                } else {
                    bisect(g, 1.0, hi)
                }
            }
        }
    }

    fn speed_squared(law: Law, lam0: f64, lam: f64) -> f64 {
        let u = law.c_t2(lam).max(0.0).sqrt();
        let phi = Self::phi_of(law, lam0, lam);
        phi * (2.0 * lam * u - phi)
    }

    /// The largest admissible end speed for a law and prestretch.
    pub fn speed_limit(law: Law, lam0: f64) -> f64 {
        let la = Self::admissible_stretch(law);
        if la.is_finite() {
            Self::speed_squared(law, lam0, la).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// Solves the jump conditions for `lam1` and the angle.
    pub fn new(law: Law, speed: f64, prestretch: f64) -> Result<Self, ExactError> {
        let la = Self::admissible_stretch(law);
        if !(prestretch >= 1.0 && prestretch < la && prestretch.is_finite()) {
            return Err(ExactError::Prestretch(prestretch));
        }
        let limit = Self::speed_limit(law, prestretch);
        if !(speed > 0.0 && speed < limit && speed.is_finite()) {
            return Err(ExactError::Inadmissible { speed, limit, law: format!("{law:?}") });
        }
        let f = |l: f64| Self::speed_squared(law, prestretch, l) - speed * speed;
        let mut hi = if la.is_finite() { la } else { prestretch + 1.0 };
        while f(hi) < 0.0 {
            hi = prestretch + 2.0 * (hi - prestretch);
        }
        let lam1 = bisect(f, prestretch, hi);
        let u = law.c_t2(lam1).sqrt();
        let phi1 = Self::phi_of(law, prestretch, lam1);
        let theta = (speed / (u * lam1)).atan2(1.0 - phi1 / (u * lam1));
        Ok(TransverseImpact { law, speed, prestretch, lam1, kink_speed: u, theta, phi1 })
    }

    /// Stretch in the fan at similarity coordinate `xi = S/t` (`c_L(lam) = xi`).
    fn fan_stretch(&self, xi: f64) -> f64 {
        // c_L decreases with lam for every Mooney-Rivlin beta in [0, 1].
        bisect(|l| self.law.c_l2(l).sqrt() - xi, self.prestretch, self.lam1)
    }

    /// Speed of the leading longitudinal front, `c_L(lam0)`.
    pub fn front_speed(&self) -> f64 {
        self.law.c_l2(self.prestretch).sqrt()
    }

    /// Stretch at (s, t).
    pub fn stretch(&self, s: f64, t: f64) -> f64 {
        if t <= 0.0 {
            return self.prestretch;
        }
        let xi = s / t;
        let c1 = self.law.c_l2(self.lam1).sqrt();
        if xi >= self.front_speed() {
            self.prestretch
        } else if xi > c1 {
            self.fan_stretch(xi)
        } else {
            self.lam1
        }
    }

    /// Position of material point `s` at time `t` (the end starts at the origin).
    pub fn position_at(&self, s: f64, t: f64) -> V2 {
        if t <= 0.0 {
            return V2::new(self.prestretch * s, 0.0);
        }
        let xi = s / t;
        let c1 = self.law.c_l2(self.lam1).sqrt();
        if xi >= self.front_speed() {
            V2::new(self.prestretch * s, 0.0)
        } else if xi > c1 {
            let lam = self.fan_stretch(xi);
            V2::new(lam * s - Self::phi_of(self.law, self.prestretch, lam) * t, 0.0)
        } else if xi >= self.kink_speed {
            V2::new(self.lam1 * s - self.phi1 * t, 0.0)
        } else {
            V2::new(self.lam1 * s * self.theta.cos(), -self.speed * t + self.lam1 * s * self.theta.sin())
        }
    }

    /// Velocity of material point `s` at time `t`.
    pub fn velocity_at(&self, s: f64, t: f64) -> V2 {
        if t <= 0.0 || s / t >= self.front_speed() {
            return V2::zeros();
        }
        let xi = s / t;
        let c1 = self.law.c_l2(self.lam1).sqrt();
        if xi > c1 {
            V2::new(-Self::phi_of(self.law, self.prestretch, self.fan_stretch(xi)), 0.0)
        } else if xi >= self.kink_speed {
            V2::new(-self.phi1, 0.0)
        } else {
            V2::new(0.0, -self.speed)
        }
    }

    /// Inviscid energy put in by the end up to time t: `U V^2 t`.
    pub fn energy_input(&self, t: f64) -> f64 {
        self.kink_speed * self.speed * self.speed * t
    }

    /// The time the leading front reaches S = 1 (the solution holds for a unit cable until then).
    pub fn valid_until(&self) -> f64 {
        1.0 / self.front_speed()
    }
}

impl TransverseImpact {
    /// The exact solution of a scenario whose reference it is.
    pub fn of(sc: &crate::reference::Scenario) -> Option<&TransverseImpact> {
        sc.reference.as_deref().and_then(|r| r.as_any().downcast_ref::<TransverseImpact>())
    }
}

impl Reference for TransverseImpact {
    fn position(&self, s: f64, t: f64) -> V2 {
        self.position_at(s, t)
    }

    fn describe(&self) -> String {
        format!(
            "exact transverse impact: {:?}, V = {}, lam0 = {}, lam1 = {:.6}, U = {:.6}, theta = {:.4} deg",
            self.law,
            self.speed,
            self.prestretch,
            self.lam1,
            self.kink_speed,
            self.theta.to_degrees()
        )
    }

    fn describe_short(&self) -> String {
        "exact".to_string()
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// Errors of a numerical transverse-impact state against the exact solution at time t.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ImpactErrors {
    /// Time of the comparison.
    pub time: f64,
    /// L1 profile error `int |r - r_exact| dS` (trapezoid).
    pub l1: f64,
    /// Stretch behind the kink (median of the cells in the middle half of the segment).
    pub lam1: f64,
    /// Angle of the straight segment (least-squares fit of the same nodes), degrees.
    pub theta_deg: f64,
    /// Kink position in S: where the fitted segment reaches y = 0.
    pub kink_s: f64,
    /// Relative errors of the three against the exact values.
    pub lam1_rel: f64,
    /// Relative angle error.
    pub theta_rel: f64,
    /// Relative kink-position error.
    pub kink_rel: f64,
}

impl TransverseImpact {
    /// Compares node positions `p` (N+1 nodes, node i at S = i/N) and cell stretches with
    /// the exact solution at time `t`.
    pub fn errors(&self, p: &[V2], stretch: &[f64], t: f64) -> ImpactErrors {
        let n = p.len() - 1;
        let ds = 1.0 / n as f64;
        let l1 = l1_error(self, p, t);
        // The middle half of the straight segment S in [U t/4, 3 U t/4]: away from the end
        // (impulsive start) and from the kink (smoothed by viscosity over ~sqrt(mu t)).
        let sk = self.kink_speed * t;
        let (a, b) = (((0.25 * sk) / ds).ceil() as usize, ((0.75 * sk) / ds).floor() as usize);
        let mut cells: Vec<f64> = stretch[a.min(n - 1)..b.clamp(a + 1, n)].to_vec();
        cells.sort_by(f64::total_cmp);
        let lam1 = cells[cells.len() / 2];
        // Least squares of x(S) and y(S) on the nodes a..=b: slopes give the direction.
        let (mut ss, mut sx, mut sy, mut sss, mut ssx, mut ssy, mut m) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, q) in p.iter().enumerate().take(b.max(a + 1) + 1).skip(a) {
            let s = i as f64 * ds;
            ss += s;
            sx += q.x;
            sy += q.y;
            sss += s * s;
            ssx += s * q.x;
            ssy += s * q.y;
            m += 1.0;
        }
        let den = m * sss - ss * ss;
        let bx = (m * ssx - ss * sx) / den;
        let by = (m * ssy - ss * sy) / den;
        let ay = (sy - by * ss) / m;
        let theta = by.atan2(bx);
        let kink_s = -ay / by;
        ImpactErrors {
            time: t,
            l1,
            lam1,
            theta_deg: theta.to_degrees(),
            kink_s,
            lam1_rel: (lam1 - self.lam1) / self.lam1,
            theta_rel: (theta - self.theta) / self.theta,
            kink_rel: (kink_s - sk) / sk,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_the_reference_values_of_the_notes() {
        // NOTES Sec. 3 (beta = 0.6, V = 1), quoted to 6-7 digits.
        let mr = TransverseImpact::new(Law::MooneyRivlin { beta: 0.6 }, 1.0, 1.0).unwrap();
        assert!((mr.lam1 - 2.148039).abs() < 2e-6, "{}", mr.lam1);
        assert!((mr.kink_speed - 0.485418).abs() < 2e-6, "{}", mr.kink_speed);
        assert!((mr.theta.to_degrees() - 73.547).abs() < 1e-3, "{}", mr.theta.to_degrees());
        let h = TransverseImpact::new(Law::Hooke, 1.0, 1.0).unwrap();
        assert!((h.lam1 - 1.683850).abs() < 2e-6, "{}", h.lam1);
        assert!((h.kink_speed - 0.637278).abs() < 2e-6);
        assert!((h.theta.to_degrees() - 68.733).abs() < 1e-3, "{}", h.theta.to_degrees());
        // Admissibility (NOTES: lam1 < 2.4733, V < 1.1676 for beta = 0.6).
        let law = Law::MooneyRivlin { beta: 0.6 };
        assert!((TransverseImpact::admissible_stretch(law) - 2.4733).abs() < 1e-4);
        assert!((TransverseImpact::speed_limit(law, 1.0) - 1.1676).abs() < 1e-4);
        assert!(matches!(TransverseImpact::new(law, 1.2, 1.0), Err(ExactError::Inadmissible { .. })));
    }

    /// The profile satisfies its own jump conditions: continuous positions at every front
    /// and at the kink, the end at (0, -V t), and the particle velocity equals dr/dt; the
    /// energy of the exact profile equals the work U V^2 t of the end.
    #[test]
    fn profile_is_continuous_consistent_and_conserves_energy() {
        for (law, v, lam0) in [
            (Law::Hooke, 0.5, 1.0),
            (Law::Hooke, 1.0, 1.1),
            (Law::MooneyRivlin { beta: 0.6 }, 1.0, 1.0),
            (Law::MooneyRivlin { beta: 0.0 }, 0.4, 1.0),
            (Law::MooneyRivlin { beta: 1.0 }, 0.3, 1.2),
        ] {
            let e = TransverseImpact::new(law, v, lam0).unwrap();
            let t = 0.5;
            let end = e.position_at(0.0, t);
            assert!(end.x.abs() < 1e-12 && (end.y + v * t).abs() < 1e-12, "{law:?}: end {end:?}");
            let c1 = law.c_l2(e.lam1).sqrt();
            for s in [e.kink_speed * t, c1 * t, e.front_speed() * t] {
                let gap = (e.position_at(s - 1e-9, t) - e.position_at(s + 1e-9, t)).norm();
                assert!(gap < 1e-7, "{law:?}: jump {gap:e} at S = {s}");
            }
            // dr/dt = velocity (central difference, h = 1e-6: error ~1e-10 away from fronts).
            let mut samples = vec![0.3 * e.kink_speed * t, 0.5 * (e.kink_speed + c1) * t];
            if e.front_speed() > c1 + 1e-3 {
                samples.push(0.5 * (c1 + e.front_speed()) * t); // inside the fan (no fan for Hooke)
            }
            for s in samples {
                let h = 1e-6;
                let d = (e.position_at(s, t + h) - e.position_at(s, t - h)) / (2.0 * h);
                assert!((d - e.velocity_at(s, t)).norm() < 1e-6, "{law:?} S = {s}: {d:?}");
            }
            // Energy of the profile (strain energy relative to lam0, kinetic) by quadrature
            // on 200,000 cells: first-order quadrature error at the fronts, ~1e-5 relative.
            let n = 200_000;
            let ds = 1.0 / n as f64;
            let w0 = law.strain_energy(lam0);
            let mut energy = 0.0;
            for k in 0..n {
                let s = (k as f64 + 0.5) * ds;
                let lam = (e.position_at(s + 0.5 * ds, t) - e.position_at(s - 0.5 * ds, t)).norm() / ds;
                energy += (law.strain_energy(lam) - w0 + 0.5 * e.velocity_at(s, t).norm_squared()) * ds;
            }
            // dE/dt is the end's power -F(0).v = T1 V sin(theta) = U V^2: no other boundary
            // works (the far field is at rest), and the kink conserves energy.
            let expected = e.energy_input(t);
            assert!((energy - expected).abs() < 1e-4 * expected, "{law:?}: {energy} vs {expected}");
        }
    }
}
