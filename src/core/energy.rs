//! Energy (paper Eq. 30) and its budget.
//!
//! `E_T = sum_cells dS w(lam_j) + sum_interior dS |v_i|^2 / 2` with `w` the strain energy
//! density (`(lam-1)^2/2` for Hooke) and `v` the BDF3 velocity.  The semi-discrete system
//! satisfies exactly (summation by parts on the staggered grid)
//!
//! ```text
//! dE_T/dt = - P_D + P_p + P_b + P_s
//! P_D = sum_cells mu |v_{j+1} - v_j|^2 / dS         (Voigt dissipation, >= 0)
//! P_p = sum_interior dS p_i (-y_S, x_S)_i . v_i      (follower pressure)
//! P_b = F_{N-1} . v_N - F_0 . v_0                   (work of the prescribed ends)
//! P_s = sum_interior dS s_i . v_i                    (body forces: gravity, manufactured source)
//! ```
//!
//! so `E_T + D - W_p - W_b - W_s` stays at `E_T(0)` up to the time discretisation error.
//! The time integrals are accumulated with the third-order Adams–Moulton rule
//! `dt (5 P^{n+1} + 8 P^n - P^{n-1}) / 12` (trapezoid on the first step), consistent with
//! the third-order scheme.  Over a run the weights sum to one per sample, so for the top-hat
//! pressure patch the total is `dt * sum_m P^m` (the rectangle rule of a load acting on the
//! steps 1..n); around the switch-off the kinetic energy of the BDF3 velocity lags the
//! violent acceleration by a few steps, which shows as a transient in the budget error.

use serde::{Deserialize, Serialize};

use crate::model::{Law, V2};
use crate::system::ImplicitSystem;

/// Energies and rates of one level.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Powers {
    /// Kinetic energy of the interior nodes.
    pub kinetic: f64,
    /// Strain energy.
    pub elastic: f64,
    /// Viscous dissipation rate `P_D >= 0`.
    pub dissipation: f64,
    /// Power of the follower pressure.
    pub pressure: f64,
    /// Power of the prescribed ends.
    pub boundary: f64,
    /// Power of body forces.
    pub source: f64,
}

/// Energies of one level and the accumulated budget terms.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergySnapshot {
    /// Kinetic energy.
    pub kinetic: f64,
    /// Strain energy.
    pub elastic: f64,
    /// `E_T` = kinetic + elastic.
    pub total: f64,
    /// Viscous dissipation `D(t)` so far.
    pub dissipated: f64,
    /// Pressure work `W_p(t)` so far.
    pub pressure_work: f64,
    /// Work of the prescribed ends so far.
    pub boundary_work: f64,
    /// Work of body forces so far.
    pub source_work: f64,
    /// `E_T + D - W_p - W_b - W_s - E_T(0)`: zero for an exact integration.
    pub budget_error: f64,
}

/// Accumulates the budget step by step.  Its fields are the whole of its state (a restart
/// checkpoint archives them, so a resumed run continues the quadrature bit for bit).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EnergyBudget {
    /// `E_T(0)`.
    pub e0: f64,
    /// Powers of the newest level.
    pub prev: Powers,
    /// Powers of the level before (`None` after the first level: the quadrature starts with
    /// the trapezoidal rule).
    pub prev2: Option<Powers>,
    /// The energies and budget terms of the newest level.
    pub snap: EnergySnapshot,
}

/// The integral over a step of length `dt` of the quadratic through the powers of the new,
/// the current and the previous level (Adams–Moulton 3): `dt (5 new + 8 cur - old) / 12` for
/// equal steps; for a previous step `dt_prev` (`r = dt / dt_prev`) the weights
/// `(2r + 3) / (6 (1 + r))`, `(r + 3) / 6` and `-r^2 / (6 (1 + r))`, which are those at r = 1.
fn am3(dt: f64, dt_prev: f64, new: f64, cur: f64, old: Option<f64>) -> f64 {
    match old {
        Some(o) if dt == dt_prev => dt * (5.0 * new + 8.0 * cur - o) / 12.0,
        Some(o) => {
            let r = dt / dt_prev;
            dt * ((2.0 * r + 3.0) * new + (r + 3.0) * (1.0 + r) * cur - r * r * o) / (6.0 * (1.0 + r))
        }
        None => 0.5 * dt * (new + cur),
    }
}

impl EnergyBudget {
    /// Starts the budget at the initial level.
    pub fn start(&mut self, p: Powers) {
        self.e0 = p.kinetic + p.elastic;
        self.prev = p;
        self.prev2 = None;
        self.snap =
            EnergySnapshot { kinetic: p.kinetic, elastic: p.elastic, total: self.e0, ..Default::default() };
    }

    /// Adds one step of length `dt` ending at a level with powers `p` (the step before it of
    /// the same length).
    pub fn advance(&mut self, dt: f64, p: Powers) -> EnergySnapshot {
        self.advance_after(dt, dt, p)
    }

    /// Adds one step of length `dt` after one of length `dt_prev`, ending at a level with
    /// powers `p`.
    pub fn advance_after(&mut self, dt: f64, dt_prev: f64, p: Powers) -> EnergySnapshot {
        let o = self.prev2;
        let c = self.prev;
        let s = &mut self.snap;
        let h = (dt, dt_prev);
        s.dissipated += am3(h.0, h.1, p.dissipation, c.dissipation, o.map(|o| o.dissipation));
        s.pressure_work += am3(h.0, h.1, p.pressure, c.pressure, o.map(|o| o.pressure));
        s.boundary_work += am3(h.0, h.1, p.boundary, c.boundary, o.map(|o| o.boundary));
        s.source_work += am3(h.0, h.1, p.source, c.source, o.map(|o| o.source));
        s.kinetic = p.kinetic;
        s.elastic = p.elastic;
        s.total = p.kinetic + p.elastic;
        s.budget_error = s.total + s.dissipated - s.pressure_work - s.boundary_work - s.source_work - self.e0;
        self.prev2 = Some(c);
        self.prev = p;
        *s
    }

    /// Current snapshot.
    pub fn snapshot(&self) -> EnergySnapshot {
        self.snap
    }

    /// `E_T(0)`.
    pub fn initial_energy(&self) -> f64 {
        self.e0
    }
}

/// The sum of `f(0) .. f(len - 1)` in four partial sums (term k goes to sum k mod 4), added
/// as `(s0 + s1) + (s2 + s3)`.
#[inline(always)]
fn sum4(len: usize, f: impl Fn(usize) -> f64) -> f64 {
    let mut s = [0.0f64; 4];
    let full = len / 4 * 4;
    for k in (0..full).step_by(4) {
        s[0] += f(k);
        s[1] += f(k + 1);
        s[2] += f(k + 2);
        s[3] += f(k + 3);
    }
    for k in full..len {
        s[k - full] += f(k);
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// The sum of `energy(lam_j)` (as [`sum4`] adds it: the same partial sums, the same result)
/// and the smallest and largest stretch, in one pass over the cells.  The extremes are kept
/// in four lanes too (one compare-select chain per lane instead of one for all cells: the
/// single chain was latency-bound, a third of this function's time), each by
/// `if l < lo { l } else { lo }`, so a NaN stretch is skipped, as `f64::min` would, and the
/// extremes are exact whatever the lane order.
#[inline(always)]
fn elastic_and_range(lam: &[f64], energy: impl Fn(f64) -> f64) -> (f64, f64, f64) {
    let (mut s, mut lo, mut hi) = ([0.0f64; 4], [f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut chunks = lam.chunks_exact(4);
    for c in &mut chunks {
        for k in 0..4 {
            let l = c[k];
            s[k] += energy(l);
            lo[k] = if l < lo[k] { l } else { lo[k] };
            hi[k] = if l > hi[k] { l } else { hi[k] };
        }
    }
    for (k, &l) in chunks.remainder().iter().enumerate() {
        s[k] += energy(l);
        lo[k] = if l < lo[k] { l } else { lo[k] };
        hi[k] = if l > hi[k] { l } else { hi[k] };
    }
    let min2 = |a: f64, b: f64| if b < a { b } else { a };
    let max2 = |a: f64, b: f64| if b > a { b } else { a };
    (
        (s[0] + s[1]) + (s[2] + s[3]),
        min2(min2(lo[0], lo[1]), min2(lo[2], lo[3])),
        max2(max2(hi[0], hi[1]), max2(hi[2], hi[3])),
    )
}

/// The first index of `v` holding `x` (`iter().position(|&l| l == x)`): eight values per
/// test, a fold of independent compares that vectorises, then the one block that holds it.
/// The element by element scan was a compare and a branch per cell, a large part of
/// `level_powers` in the leapfrog's main job (`bench/results/`, "stretch range scan").
#[inline(always)]
fn first_equal(v: &[f64], x: f64) -> Option<usize> {
    let blocks = v.chunks_exact(8);
    let rest = blocks.remainder();
    let hit = |c: &[f64]| c.iter().fold(false, |b, &l| b | (l == x));
    let found = blocks.enumerate().find(|(_, c)| hit(c)).map(|(k, _)| 8 * k);
    let start = found.unwrap_or(v.len() - rest.len());
    v[start..].iter().take(8).position(|&l| l == x).map(|i| start + i)
}

/// The level's two sums over its velocities, as [`level_powers`] adds them (four partial sums,
/// term `k` to sum `k mod 4`, folded `(s0 + s1) + (s2 + s3)`): `sum_{i=1}^{N-1} |v_i|^2` and
/// `sum_{j=0}^{N-1} |v_{j+1} - v_j|^2`.  The leapfrog adds them in its last kick, where it
/// writes the velocities (one pass over them instead of three, [`VelocitySumsAcc`]), in
/// another order: the same to rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VelocitySums {
    /// `sum |v_i|^2` over the interior nodes.
    pub(crate) speed_sq: f64,
    /// `sum |v_{j+1} - v_j|^2` over the cells.
    pub(crate) strain_rate_sq: f64,
}

impl VelocitySums {
    /// The sums of the velocities `vel` (nodes 0..=N); the second only when `viscous` (it
    /// is 0 otherwise: only the dissipation needs it).
    #[inline(always)]
    pub(crate) fn of(vel: &[V2], viscous: bool) -> Self {
        let n = vel.len() - 1;
        let inner = &vel[1..n];
        let speed_sq = sum4(n - 1, |i| inner[i].norm_squared());
        let strain_rate_sq = if viscous {
            let (left, right) = (&vel[..n], &vel[1..=n]);
            sum4(n, |j| (right[j] - left[j]).norm_squared())
        } else {
            0.0
        };
        VelocitySums { speed_sq, strain_rate_sq }
    }
}

/// The sums of [`VelocitySums`], filled node by node in the leapfrog's kick: each a vector of
/// the x and y parts, added left to right, in one register each.  (A partial sum chosen per
/// node, term `k` to sum `k mod 4` as [`VelocitySums::of`] adds them, keeps the sums in
/// memory, and those loads and stores were a visible part of the leapfrog's step:
/// `bench/results/`, "fused velocity sums".)  The same terms in
/// another order than [`VelocitySums::of`]: equal to it to rounding.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VelocitySumsAcc {
    speed: V2,
    rate: V2,
}

impl Default for VelocitySumsAcc {
    fn default() -> Self {
        VelocitySumsAcc { speed: V2::zeros(), rate: V2::zeros() }
    }
}

impl VelocitySumsAcc {
    /// Adds an interior node with velocity `v` and the cell to its left, whose left node has
    /// velocity `v_left`.
    #[inline(always)]
    pub(crate) fn add_node(&mut self, v: V2, v_left: V2) {
        let d = v - v_left;
        self.speed += v.component_mul(&v);
        self.rate += d.component_mul(&d);
    }

    /// Adds the last cell (between nodes `N-1` and `N`).
    #[inline(always)]
    pub(crate) fn add_last_cell(&mut self, v_left: V2, v_right: V2) {
        let d = v_right - v_left;
        self.rate += d.component_mul(&d);
    }

    /// The two sums.
    pub(crate) fn sums(&self) -> VelocitySums {
        VelocitySums { speed_sq: self.speed.x + self.speed.y, strain_rate_sq: self.rate.x + self.rate.y }
    }
}

/// Energies and powers of the level `w` with velocities `vel`, whose evaluation has just
/// filled the stretches and the end fluxes of `sys` (loads of the level in `sys.loads`); also
/// the smallest stretch, its cell and the largest stretch.
///
/// `velocity_sums`, when the step that made the level has them, are the two sums over the
/// velocities ([`VelocitySums`]): they are then not computed again here.
pub(crate) fn level_powers(
    sys: &ImplicitSystem,
    w: &[V2],
    vel: &[V2],
    velocity_sums: Option<VelocitySums>,
) -> (Powers, (f64, usize, f64)) {
    let d = sys.disc;
    let n = d.n;
    let lam = &sys.eval.lam[..n];
    let vel = &vel[..=n];
    // Sums over the cells and nodes in four interleaved partial sums (a strict left-to-right
    // sum is one dependency chain, latency-bound: four chains let the additions overlap and
    // vectorise), each folded in a fixed order, so the result is the same on every run.
    let (elastic, lmin, lmax) = match d.law {
        Law::Hooke => elastic_and_range(lam, |l| Law::Hooke.strain_energy(l)),
        law @ Law::MooneyRivlin { .. } => elastic_and_range(lam, |l| law.strain_energy(l)),
    };
    let elastic = elastic * d.ds;
    // The first cell at the minimum (a NaN stretch compares false everywhere: cell 0).
    let at = first_equal(lam, lmin).unwrap_or(0);
    // The kinetic energy of the interior nodes.
    let sums = velocity_sums.unwrap_or_else(|| VelocitySums::of(vel, d.mu != 0.0));
    let mut kinetic = sums.speed_sq * (0.5 * d.ds);
    if d.lo == 0 || d.hi == n {
        // A free end node carries half a cell's mass: (dS/2) |v|^2 / 2.
        for (i, free) in [(0, d.lo == 0), (n, d.hi == n)] {
            if free {
                kinetic += 0.25 * d.ds * vel[i].norm_squared();
            }
        }
    }
    let dissipation = if d.mu != 0.0 { sums.strain_rate_sq * (d.mu * d.inv_ds) } else { 0.0 };
    let loads = &sys.loads;
    let mut pressure = 0.0;
    if let Some((p0, p1)) = loads.pressure {
        // (w_{i+1} - w_{i-1})/2 = dS r_S carries the node weight dS already.
        for i in p0..=p1 {
            let rs = (w[i + 1] - w[i - 1]) * 0.5;
            pressure += loads.p[i] * V2::new(-rs.y, rs.x).dot(&vel[i]);
        }
    }
    let mut source = 0.0;
    if let Some(body) = &loads.body {
        for i in 1..n {
            source += body[i].dot(&vel[i]);
        }
        source *= d.ds;
    }
    if let Some(g) = loads.gravity {
        // The work rate of a uniform body force: g . (sum of the velocities of the unknown
        // nodes, a free end's with half weight) dS.
        let mut total: V2 = vel[1..n].iter().sum();
        for i in [0, n] {
            if (i == 0 && d.lo == 0) || (i == n && d.hi == n) {
                total += vel[i] * 0.5;
            }
        }
        source += g.dot(&total) * d.ds;
    }
    // The ends' power; a free end takes none (its flux acts on its own half cell).
    let flux = &sys.eval.flux;
    let right = if d.hi == n { 0.0 } else { flux[n - 1].dot(&vel[n]) };
    let left = if d.lo == 0 { 0.0 } else { flux[0].dot(&vel[0]) };
    let boundary = right - left;
    (Powers { kinetic, elastic, dissipation, pressure, boundary, source }, (lmin, at, lmax))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blocked_search_finds_the_first_equal_value_as_position_does() {
        // Every length up to three blocks and a remainder, the value at every index, twice
        // (the first wins), absent, and NaN (equal to nothing).
        for len in 0..=27usize {
            let v: Vec<f64> = (0..len).map(|i| 1.0 + i as f64 * 0.25).collect();
            for at in 0..len {
                let mut w = v.clone();
                w[at] = -3.0;
                if at + 5 < len {
                    w[at + 5] = -3.0;
                }
                assert_eq!(first_equal(&w, -3.0), Some(at), "len {len}, at {at}");
                assert_eq!(first_equal(&w, -3.0), w.iter().position(|&l| l == -3.0));
            }
            assert_eq!(first_equal(&v, -3.0), None, "len {len}");
            assert_eq!(first_equal(&v, f64::NAN), None, "len {len}");
        }
    }
}
