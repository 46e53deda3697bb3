//! The static elastic catenary (Hooke's law, EA = 1, weight w per unit unstretched length):
//! what a damped cable hanging between two fixed supports settles to.
//!
//! In the frame whose second axis points against gravity, with `V(s) = V0 + w s` the vertical
//! and `H` the horizontal tension, `T = sqrt(H^2 + V^2)` and the stretch `lam = 1 + T`,
//! equilibrium `d(T t)/ds = w e_y` integrates in closed form (Irvine's elastic catenary):
//!
//! ```text
//! x(s) = H s + (H/w) (asinh(V(s)/H) - asinh(V0/H))
//! y(s) = V0 s + w s^2/2 + (1/w) (sqrt(H^2 + V(s)^2) - sqrt(H^2 + V0^2))
//! ```
//!
//! `H` and `V0` follow from the second support's position (`x(1)`, `y(1)`), by Newton's method.

use crate::reference::Reference;
use cablesim_core::model::V2;

/// The catenary between two supports under a uniform body force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticCatenary {
    /// First support (S = 0).
    pub a: V2,
    /// Horizontal axis of the frame (perpendicular to gravity, towards the second support).
    pub u: V2,
    /// Vertical axis (against gravity).
    pub e: V2,
    /// Weight per unit length |g|.
    pub w: f64,
    /// Horizontal tension.
    pub h: f64,
    /// Vertical tension at S = 0.
    pub v0: f64,
}

/// Why no catenary exists.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CatenaryError {
    /// The supports are one above the other (no horizontal span).
    #[error("the supports must be apart across gravity (span {0:.3e})")]
    NoSpan(f64),
    /// Newton did not converge.
    #[error("no catenary found for the supports and gravity (Newton residual {0:.3e})")]
    NotFound(f64),
}

impl ElasticCatenary {
    /// The position in the frame (x along u, y along e) of material point `s`.
    fn local(w: f64, h: f64, v0: f64, s: f64) -> (f64, f64) {
        let v = v0 + w * s;
        let x = h * s + (h / w) * ((v / h).asinh() - (v0 / h).asinh());
        let y = v0 * s + 0.5 * w * s * s + ((h * h + v * v).sqrt() - (h * h + v0 * v0).sqrt()) / w;
        (x, y)
    }

    /// Solves for the supports `a` (S = 0) and `b` (S = 1) under the body force `g`.
    pub fn new(a: V2, b: V2, g: V2) -> Result<Self, CatenaryError> {
        let w = g.norm();
        let e = -g / w;
        let mut u = V2::new(e.y, -e.x);
        let d = b - a;
        if d.dot(&u) < 0.0 {
            u = -u;
        }
        let (span, rise) = (d.dot(&u), d.dot(&e));
        if span <= 1e-12 {
            return Err(CatenaryError::NoSpan(span));
        }
        // Newton on (ln H, V0) (H stays positive), finite-difference Jacobian.
        let f = |lh: f64, v0: f64| {
            let (x, y) = Self::local(w, lh.exp(), v0, 1.0);
            (x - span, y - rise)
        };
        let (mut lh, mut v0) = (w.ln(), rise - 0.5 * w);
        let mut r = f(lh, v0);
        for _ in 0..200 {
            let norm = r.0.hypot(r.1);
            if norm < 1e-15 {
                break;
            }
            let eps = 1e-7;
            let (a1, b1) = f(lh + eps, v0);
            let (a2, b2) = f(lh, v0 + eps);
            let j = [[(a1 - r.0) / eps, (a2 - r.0) / eps], [(b1 - r.1) / eps, (b2 - r.1) / eps]];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det == 0.0 || !det.is_finite() {
                break;
            }
            let dl = (r.0 * j[1][1] - r.1 * j[0][1]) / det;
            let dv = (j[0][0] * r.1 - j[1][0] * r.0) / det;
            // Backtracking: take the largest of 1, 1/2, ... that reduces the residual.
            let mut step = 1.0;
            loop {
                let (nl, nv) = (lh - step * dl, v0 - step * dv);
                let nr = f(nl, nv);
                if nr.0.hypot(nr.1) < norm || step < 1e-6 {
                    (lh, v0, r) = (nl, nv, nr);
                    break;
                }
                step *= 0.5;
            }
        }
        let norm = r.0.hypot(r.1);
        if norm.partial_cmp(&1e-12) != Some(std::cmp::Ordering::Less) {
            return Err(CatenaryError::NotFound(norm));
        }
        Ok(ElasticCatenary { a, u, e, w, h: lh.exp(), v0 })
    }

    /// Tension at material point `s`.
    pub fn tension(&self, s: f64) -> f64 {
        self.h.hypot(self.v0 + self.w * s)
    }
}

impl Reference for ElasticCatenary {
    fn position(&self, s: f64, _t: f64) -> V2 {
        let (x, y) = Self::local(self.w, self.h, self.v0, s);
        self.a + self.u * x + self.e * y
    }

    fn describe(&self) -> String {
        format!(
            "elastic catenary (Hooke, EA = 1): weight {} per length, horizontal tension H = {:.6}, vertical tension at S = 0 V0 = {:.6}",
            self.w, self.h, self.v0
        )
    }

    fn describe_short(&self) -> String {
        "catenary".to_string()
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form must satisfy the equilibrium it comes from: the stretch is 1 + T and
    /// the tangent r_S/lam follows the tension (H, V(s)).  Central differences with h = 1e-5
    /// have truncation ~1e-10 and round-off ~1e-11 here: 1e-8 is well above both.
    #[test]
    fn the_closed_form_satisfies_the_equilibrium_and_meets_the_supports() {
        let (a, b, g) = (V2::new(-0.4, 0.0), V2::new(0.45, 0.1), V2::new(0.0, -0.05));
        let c = ElasticCatenary::new(a, b, g).unwrap();
        assert!((c.position(0.0, 0.0) - a).norm() < 1e-14);
        assert!((c.position(1.0, 0.0) - b).norm() < 1e-12);
        let h = 1e-5;
        for s in [0.1, 0.37, 0.8] {
            let rs = (c.position(s + h, 0.0) - c.position(s - h, 0.0)) / (2.0 * h);
            let lam = rs.norm();
            assert!((lam - (1.0 + c.tension(s))).abs() < 1e-8, "stretch at {s}");
            let t = V2::new(c.h, c.v0 + c.w * s) / c.tension(s);
            let dir = rs / lam;
            assert!((dir.x - t.x).abs() < 1e-8 && (dir.y - t.y).abs() < 1e-8, "tangent at {s}");
        }
        assert!(ElasticCatenary::new(a, a + V2::new(0.0, 0.5), g).is_err());
    }
}
