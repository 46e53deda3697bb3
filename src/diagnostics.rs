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
//! P_s = sum_interior dS s_i . v_i                    (body force, manufactured solutions)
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

/// Accumulates the budget step by step.
#[derive(Debug, Clone, Default)]
pub struct EnergyBudget {
    e0: f64,
    prev: Powers,
    prev2: Option<Powers>,
    snap: EnergySnapshot,
}

fn am3(dt: f64, new: f64, cur: f64, old: Option<f64>) -> f64 {
    match old {
        Some(o) => dt * (5.0 * new + 8.0 * cur - o) / 12.0,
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

    /// Adds one step of length `dt` ending at a level with powers `p`.
    pub fn advance(&mut self, dt: f64, p: Powers) -> EnergySnapshot {
        let o = self.prev2;
        let c = self.prev;
        let s = &mut self.snap;
        s.dissipated += am3(dt, p.dissipation, c.dissipation, o.map(|o| o.dissipation));
        s.pressure_work += am3(dt, p.pressure, c.pressure, o.map(|o| o.pressure));
        s.boundary_work += am3(dt, p.boundary, c.boundary, o.map(|o| o.boundary));
        s.source_work += am3(dt, p.source, c.source, o.map(|o| o.source));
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
