//! The paper's 5-level third-order implicit formula (Eq. 19) with the BDF3 velocity: its
//! coefficients, the history terms of a step, its predictor and the velocity of a new level.

// Node loops over parallel arrays.
#![allow(clippy::needless_range_loop)]

use crate::energy::{VelocitySums, VelocitySumsAcc};
use crate::model::V2;
use crate::system::ImplicitSystem;

/// `eta_1 .. eta_5` of Eq. 19 (already divided by 12).
pub const ETA: [f64; 5] = [35.0 / 12.0, -104.0 / 12.0, 114.0 / 12.0, -56.0 / 12.0, 11.0 / 12.0];

/// Backward third-order first derivative on levels n+1, n, n-1, n-2 (divide by dt).
pub const BDF3: [f64; 4] = [11.0 / 6.0, -18.0 / 6.0, 9.0 / 6.0, -2.0 / 6.0];

/// History terms of the inertia (Eq. 22) and of the BDF3 velocity for the next level, and
/// the predictor (cubic extrapolation, exact for a cubic path) in `w`; the ends of `w` are
/// set by the caller.
pub(crate) fn prepare(sys: &mut ImplicitSystem, hist: &[Vec<V2>; 4], w: &mut [V2], dt: f64) {
    let inv_dt2 = 1.0 / (dt * dt);
    let inv_dt = 1.0 / dt;
    let m = sys.disc.n + 1;
    let [h0, h1, h2, h3] = hist;
    let (h0, h1, h2, h3) = (&h0[..m], &h1[..m], &h2[..m], &h3[..m]);
    // Zipped slices: no bounds checks, one pass, vectorised.
    let nodes = sys.cin[..m].iter_mut().zip(sys.vh[..m].iter_mut()).zip(w[..m].iter_mut());
    for (i, ((cin, vh), w)) in nodes.enumerate() {
        let (a, b, c, d) = (h0[i], h1[i], h2[i], h3[i]);
        *cin = (a * ETA[1] + b * ETA[2] + c * ETA[3] + d * ETA[4]) * inv_dt2;
        *vh = (a * BDF3[1] + b * BDF3[2] + c * BDF3[3]) * inv_dt;
        *w = a * 4.0 - b * 6.0 + c * 4.0 - d;
    }
}

/// The BDF3 velocity of the converged level `w`, and the level's velocity sums for its
/// energies, added as the velocities are written (as the leapfrog's last kick adds them:
/// two passes fewer over the velocities; the same sums to rounding as
/// [`VelocitySums::of`], which adds them in another order; the strain rate's sum is added
/// whether or not the cable is viscous, and read only when it is).
pub(crate) fn finish(sys: &ImplicitSystem, w: &[V2], vel: &mut [V2]) -> VelocitySums {
    let n = sys.disc.n;
    let kb = sys.disc.kb;
    let (w, vh, vel) = (&w[..=n], &sys.vh[..=n], &mut vel[..=n]);
    let mut acc = VelocitySumsAcc::default();
    let mut v_left = w[0] * kb + vh[0];
    vel[0] = v_left;
    for i in 1..n {
        let v = w[i] * kb + vh[i];
        vel[i] = v;
        acc.add_node(v, v_left);
        v_left = v;
    }
    let v_last = w[n] * kb + vh[n];
    vel[n] = v_last;
    acc.add_last_cell(v_left, v_last);
    acc.sums()
}

/// The BDF3 velocity of the newest of four levels (exact from rest).
pub(crate) fn level_velocity(hist: &[Vec<V2>; 4], dt: f64, vel: &mut [V2]) {
    let inv_dt = 1.0 / dt;
    for i in 0..vel.len() {
        vel[i] = (hist[0][i] * BDF3[0] + hist[1][i] * BDF3[1] + hist[2][i] * BDF3[2] + hist[3][i] * BDF3[3])
            * inv_dt;
    }
}

/// The Lagrange weights at `x` of the polynomial through the values at `0, 1, .., m - 1`.
fn lagrange(m: usize, x: f64) -> [f64; 5] {
    let mut w = [0.0; 5];
    for (j, wj) in w.iter_mut().enumerate().take(m) {
        let mut l = 1.0;
        for k in 0..m {
            if k != j {
                l *= (x - k as f64) / (j as f64 - k as f64);
            }
        }
        *wj = l;
    }
    w
}

/// Re-spaces the history from step `dt` to step `r dt` (a change of step size): the levels
/// `W^{n-k}`, k = 1, 2, 3, become the values at `t_n - k r dt` of the polynomial through the
/// levels at the old spacing.  With the fourth difference of the newest level known (it
/// gives `W^{n-4}`) the polynomial is the quartic through five levels, whose error
/// `O(dt^5 x^(5))` is the order of the formula's own local error, and the fourth difference
/// is re-spaced with them; without it (the first step from given levels), the cubic
/// through four.  The newest level is kept as it is.
pub(crate) fn respace(hist: &mut [Vec<V2>; 4], fourth: Option<&mut Vec<V2>>, r: f64) {
    let m = hist[0].len();
    let points = if fourth.is_some() { 5 } else { 4 };
    let weights: [[f64; 5]; 4] = std::array::from_fn(|k| lagrange(points, (k + 1) as f64 * r));
    let [h0, h1, h2, h3] = hist;
    match fourth {
        Some(d) => {
            for i in 0..m {
                let (a, b, c, e) = (h0[i], h1[i], h2[i], h3[i]);
                let old = [a, b, c, e, d[i] - (a - b * 4.0 + c * 6.0 - e * 4.0)];
                let at = |k: usize| (0..5).fold(V2::zeros(), |s, j| s + old[j] * weights[k][j]);
                let (n1, n2, n3, n4) = (at(0), at(1), at(2), at(3));
                (h1[i], h2[i], h3[i]) = (n1, n2, n3);
                d[i] = a - n1 * 4.0 + n2 * 6.0 - n3 * 4.0 + n4;
            }
        }
        None => {
            for i in 0..m {
                let old = [h0[i], h1[i], h2[i], h3[i]];
                let at = |k: usize| (0..4).fold(V2::zeros(), |s, j| s + old[j] * weights[k][j]);
                (h1[i], h2[i], h3[i]) = (at(0), at(1), at(2));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Re-spacing is exact for the polynomials it interpolates: a quartic path with the
    /// fourth difference known, a cubic without, at a halving and a doubling of the step;
    /// and the fourth difference comes out as the new spacing's.  Exact to rounding: values
    /// of order 1, weights below 2^5 in size at r = 2, so a few ulps of 16.
    #[test]
    fn respacing_reproduces_the_polynomials_it_interpolates() {
        let quartic =
            |t: f64| V2::new(1.0 + t - 2.0 * t * t + 0.5 * t.powi(3) + 0.25 * t.powi(4), 0.3 * t.powi(4));
        let cubic = |t: f64| V2::new(0.5 - t + 0.7 * t.powi(3), 2.0 * t * t);
        for r in [0.5, 2.0, 0.8125] {
            let (dt, tn) = (0.1, 0.3);
            let levels = |f: &dyn Fn(f64) -> V2, h: f64| -> [Vec<V2>; 4] {
                std::array::from_fn(|k| vec![f(tn - k as f64 * h)])
            };
            let fourth = |f: &dyn Fn(f64) -> V2, h: f64| {
                vec![
                    f(tn) - f(tn - h) * 4.0 + f(tn - 2.0 * h) * 6.0 - f(tn - 3.0 * h) * 4.0 + f(tn - 4.0 * h),
                ]
            };
            let mut h = levels(&quartic, dt);
            let mut d = fourth(&quartic, dt);
            respace(&mut h, Some(&mut d), r);
            let want = levels(&quartic, r * dt);
            for k in 0..4 {
                assert!((h[k][0] - want[k][0]).norm() < 1e-14, "quartic, r = {r}, level {k}");
            }
            // The new fourth difference takes `W^{n-4}` at 4 r old steps back: at r = 2 an
            // extrapolation to x = 8 with Lagrange weights up to 70, on values of order 1,
            // then a difference with coefficients up to 6: rounding of a few 1e-13.
            assert!((d[0] - fourth(&quartic, r * dt)[0]).norm() < 1e-12, "fourth difference, r = {r}");
            let mut h = levels(&cubic, dt);
            respace(&mut h, None, r);
            let want = levels(&cubic, r * dt);
            for k in 0..4 {
                assert!((h[k][0] - want[k][0]).norm() < 1e-14, "cubic, r = {r}, level {k}");
            }
        }
    }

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
}
