//! The local error estimates: the one-step schemes' from their accelerations, the paper
//! formula's from the fifth backward difference of its levels.

use super::{SchemeState, Stepper};
use crate::model::V2;

/// The stored fourth difference of the newest level: replaced by the next one, or read and
/// the next one written beside it (an attempted step, accepted by swapping the two).
pub(super) enum Fourth<'a> {
    Update(&'a mut [V2]),
    Beside(&'a [V2], &'a mut [V2]),
}

/// The largest component of `Delta^4(levels) - d`, the change of the fourth difference
/// `l0 - 4 l1 + 6 l2 - 4 l3 + l4` of the five levels (newest first) from the stored one:
/// their fifth backward difference.  Zipped slices and running maxima by comparison (a
/// `select`, where `f64::max` would order the reduction): one pass, vectorised.
pub(super) fn fifth_difference(levels: [&[V2]; 5], d: Fourth) -> f64 {
    let m = levels[0].len();
    let [a, b, c, e, w] = levels.map(|l| &l[..m]);
    let (mut mx, mut my) = (0.0f64, 0.0f64);
    let mut step = |next: V2, d: V2| {
        let jump = next - d;
        let (x, y) = (jump.x.abs(), jump.y.abs());
        mx = if x > mx { x } else { mx };
        my = if y > my { y } else { my };
    };
    let nodes = a.iter().zip(b).zip(c).zip(e).zip(w);
    match d {
        Fourth::Beside(d, out) => {
            for ((((((a, b), c), e), w), d), out) in nodes.zip(&d[..m]).zip(&mut out[..m]) {
                let next = a - b * 4.0 + c * 6.0 - e * 4.0 + w;
                step(next, *d);
                *out = next;
            }
        }
        Fourth::Update(d) => {
            for (((((a, b), c), e), w), d) in nodes.zip(&mut d[..m]) {
                let next = a - b * 4.0 + c * 6.0 - e * 4.0 + w;
                step(next, *d);
                *d = next;
            }
        }
    }
    mx.max(my)
}

impl Stepper {
    /// The estimate of [`Self::local_error_estimate`] for the step just accepted (`hist[0]`
    /// the new level; for the paper's scheme `w` still holds the level four before it).
    pub(super) fn estimate_local_error(&mut self) -> Option<f64> {
        match &self.scheme {
            SchemeState::Alpha(_) | SchemeState::Leapfrog(_) => self.one_step_estimate(),
            SchemeState::Paper => {
                let [h0, h1, h2, h3] = &self.hist;
                let known = self.fourth_diff.is_some();
                let d = self.fourth_diff.get_or_insert_with(|| vec![V2::zeros(); h0.len()]);
                let jump = fifth_difference([h0, h1, h2, h3, &self.w], Fourth::Update(d));
                known.then_some(jump * (2.0 / 7.0))
            }
        }
    }

    /// The one-step schemes' estimate from the accelerations they carry (none for the
    /// paper's scheme).
    pub(super) fn one_step_estimate(&self) -> Option<f64> {
        // Two running maxima by comparison (a `select`, where `f64::max` would order the
        // reduction): vectorised.
        let max_diff = |a: &[V2], b: &[V2]| {
            let (mut mx, mut my) = (0.0f64, 0.0f64);
            for (p, q) in a.iter().zip(b) {
                let (x, y) = ((p.x - q.x).abs(), (p.y - q.y).abs());
                mx = if x > mx { x } else { mx };
                my = if y > my { y } else { my };
            }
            mx.max(my)
        };
        let dt2 = self.dt * self.dt;
        let (a, a_prev, c) = match &self.scheme {
            SchemeState::Alpha(s) => s.error_terms(),
            SchemeState::Leapfrog(s) => s.error_terms(),
            SchemeState::Paper => return None,
        };
        Some(c * dt2 * max_diff(a, a_prev))
    }
}
