//! Generalized-alpha (Chung & Hulbert 1993) written as the same implicit system as the
//! paper's scheme, for the intermediate configuration `y = (1-af) x_{n+1} + af x_n`:
//! its coefficients, its state (the acceleration), the set-up of a step and its finish.

// Node loops over parallel arrays.
#![allow(clippy::needless_range_loop)]

use crate::model::{CableModel, EndMotion, V2};
use crate::system::ImplicitSystem;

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

/// State carried by the generalized-alpha integrator: the acceleration of the newest level
/// (its velocity is the stepper's `vel`; the paper's scheme carries positions only).
#[derive(Debug, Clone)]
pub(crate) struct AlphaState {
    c: AlphaCoefficients,
    /// The spectral radius at infinity the coefficients come from.
    rho_inf: f64,
    a: Vec<V2>,
    /// Acceleration of the level before, for the predictor's jerk estimate.
    a_prev: Vec<V2>,
    /// Level whose per-node set-up (history terms, predictor) is already in place (the
    /// previous step's finish prepares the next step while each node is at hand).
    prepared: Option<u64>,
}

/// Per-step constants of the generalized-alpha update, and the per-node set-up of a step.
#[derive(Debug, Clone, Copy)]
struct AlphaStep {
    c: AlphaCoefficients,
    dt: f64,
    af1: f64,
    inv_af1: f64,
    inv_bdt2: f64,
    /// `dt^2 (1/2 - beta)`.
    dt2_half_minus_beta: f64,
}

impl AlphaStep {
    fn new(c: AlphaCoefficients, dt: f64) -> Self {
        let af1 = 1.0 - c.alpha_f;
        AlphaStep {
            c,
            dt,
            af1,
            inv_af1: 1.0 / af1,
            inv_bdt2: 1.0 / (c.beta * dt * dt),
            dt2_half_minus_beta: dt * dt * (0.5 - c.beta),
        }
    }

    /// History terms `(cin, vh)` of the residual and the predicted unknown `y` of a node
    /// from its newest level `(x, v, a)` and the acceleration before `a_prev`.
    ///
    /// With y = (1-af) x_{n+1} + af x_n:
    ///   a_{n+1} = y / ((1-af) beta dt^2) + A0,
    ///   A0 = -(x_n/(1-af) + dt v_n + dt^2 (1/2 - beta) a_n) / (beta dt^2),
    ///   residual (1-am) a_{n+1} + am a_n - L(y, v_af, t_af),
    ///   v_af = (1-af) v_{n+1} + af v_n = (gamma/(beta dt)) y + vh.
    #[inline(always)]
    fn prepare(&self, x: V2, v: V2, a: V2, a_prev: V2) -> (V2, V2, V2) {
        let (c, dt) = (self.c, self.dt);
        let a0 = -(x * self.inv_af1 + v * dt + a * self.dt2_half_minus_beta) * self.inv_bdt2;
        let cin = a0 * (1.0 - c.alpha_m) + a * c.alpha_m;
        let vh = (v + a * (dt * (1.0 - c.gamma)) + a0 * (dt * c.gamma)) * self.af1 + v * c.alpha_f;
        // Predictor: the Taylor step x_n + dt v_n + dt^2/2 a_n + dt^3/6 j_n with the jerk
        // j_n ~ (a_n - a_{n-1})/dt, mapped to y (one Newton update then usually suffices).
        let xp = x + v * dt + (a * 0.5 + (a - a_prev) * (1.0 / 6.0)) * (dt * dt);
        (cin, vh, xp * self.af1 + x * c.alpha_f)
    }
}

impl AlphaState {
    /// The state at the initial level: the acceleration from the equation of motion
    /// (`forces_res` is the residual of the operator alone at the level, `-a` in the interior),
    /// the ends' accelerations from their paths.
    pub(crate) fn start(rho_inf: f64, forces_res: &[V2], model: &CableModel) -> Self {
        let n = forces_res.len() - 1;
        let mut a = vec![V2::zeros(); n + 1];
        let lo = usize::from(!model.left.is_free());
        let hi = if model.right.is_free() { n } else { n - 1 };
        for i in lo..=hi {
            a[i] = -forces_res[i];
        }
        for (i, end) in [(0, &model.left), (n, &model.right)] {
            if let EndMotion::Path(_) = end {
                let h = 1e-4;
                a[i] = (end.position(h) - end.position(0.0) * 2.0 + end.position(-h)) / (h * h);
            }
        }
        AlphaState { c: AlphaCoefficients::new(rho_inf), rho_inf, a_prev: a.clone(), a, prepared: None }
    }

    /// The accelerations of the newest level and of the level before (a restart point).
    pub(crate) fn accelerations(&self) -> (Vec<V2>, Vec<V2>) {
        (self.a.clone(), self.a_prev.clone())
    }

    /// The newest level's acceleration, the one before it, and the constant of the local
    /// position error `|beta - 1/6| dt^2 |a_{n+1} - a_n|` (the Newmark family's third-order
    /// term: `x(t+dt) - x_{n+1} = (1/6 - beta) dt^3 x'''`).
    pub(crate) fn error_terms(&self) -> (&[V2], &[V2], f64) {
        (&self.a, &self.a_prev, (self.c.beta - 1.0 / 6.0).abs())
    }

    /// Continues from archived accelerations: the next step sets its nodes up afresh (the
    /// same arithmetic as the finish that would have prepared them, so the same bits).
    pub(crate) fn restore(&mut self, a: Vec<V2>, a_prev: Vec<V2>) {
        self.a = a;
        self.a_prev = a_prev;
        self.prepared = None;
    }

    /// The spectral radius at infinity.
    pub(crate) fn rho_inf(&self) -> f64 {
        self.rho_inf
    }

    /// Sets up step `level` (to time `t1`, of length `dt`) from the newest level `x`
    /// (velocities `vel`): history terms in `sys`, the predicted unknown in `w` (ends
    /// included).  Returns the time of the intermediate configuration, where the forces are
    /// evaluated.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn prepare(
        &mut self,
        level: u64,
        t1: f64,
        dt: f64,
        model: &CableModel,
        x: &[V2],
        vel: &[V2],
        sys: &mut ImplicitSystem,
        w: &mut [V2],
    ) -> f64 {
        let n = sys.disc.n;
        let c = self.c;
        let af1 = 1.0 - c.alpha_f;
        // The finish of the previous step has usually prepared the nodes already (consumed
        // here: a retried step sets them up afresh).
        if self.prepared.take() != Some(level) {
            let k = AlphaStep::new(c, dt);
            for i in 0..=n {
                (sys.cin[i], sys.vh[i], w[i]) = k.prepare(x[i], vel[i], self.a[i], self.a_prev[i]);
            }
        }
        let t0 = t1 - dt;
        if !model.left.is_free() {
            w[0] = model.left.position(t1) * af1 + model.left.position(t0) * c.alpha_f;
        }
        if !model.right.is_free() {
            w[n] = model.right.position(t1) * af1 + model.right.position(t0) * c.alpha_f;
        }
        self.load_time(t1, dt)
    }

    /// The time the loads of the system of a step to `t1` of length `dt` act at,
    /// `t_{n+1-alpha_f}`.
    pub(crate) fn load_time(&self, t1: f64, dt: f64) -> f64 {
        let t0 = t1 - dt;
        t0 + (1.0 - self.c.alpha_f) * dt
    }

    /// Copies the accelerations into `a` and `a_prev` (what a rejected step restores).
    pub(crate) fn save(&self, a: &mut Vec<V2>, a_prev: &mut Vec<V2>) {
        a.clone_from(&self.a);
        a_prev.clone_from(&self.a_prev);
    }

    /// Back to the accelerations [`Self::save`] copied; the next step prepares afresh.
    pub(crate) fn restore_saved(&mut self, a: &[V2], a_prev: &[V2]) {
        self.a.copy_from_slice(a);
        self.a_prev.copy_from_slice(a_prev);
        self.prepared = None;
    }

    /// Forgets the nodes the last finish prepared for the next step (the step size changed,
    /// or the step was rejected).
    pub(crate) fn unprepare(&mut self) {
        self.prepared = None;
    }

    /// Turns the converged intermediate configuration in `w` into the new level x_{n+1}
    /// (in `w`), with its velocity (in `vel`) and acceleration, and prepares the next step's
    /// history terms and predictor in the same pass (the predictor goes to `next`, the
    /// buffer that becomes the iterate once the levels rotate).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn finish(
        &mut self,
        level: u64,
        t1: f64,
        dt: f64,
        model: &CableModel,
        x: &[V2],
        next: &mut [V2],
        sys: &mut ImplicitSystem,
        w: &mut [V2],
        vel: &mut [V2],
    ) {
        let n = sys.disc.n;
        let k = AlphaStep::new(self.c, dt);
        let (left, right) = (model.left.position(t1), model.right.position(t1));
        let (free_left, free_right) = (model.left.is_free(), model.right.is_free());
        // a_n becomes the level before: swap the buffers rather than copy.
        std::mem::swap(&mut self.a, &mut self.a_prev);
        for i in 0..=n {
            let xn1 = if i == 0 && !free_left {
                left
            } else if i == n && !free_right {
                right
            } else {
                (w[i] - x[i] * k.c.alpha_f) * k.inv_af1
            };
            let (v, a) = (vel[i], self.a_prev[i]);
            let a_new = (xn1 - x[i] - v * dt - a * k.dt2_half_minus_beta) * k.inv_bdt2;
            let v_new = v + (a * (1.0 - k.c.gamma) + a_new * k.c.gamma) * dt;
            self.a[i] = a_new;
            vel[i] = v_new;
            w[i] = xn1;
            (sys.cin[i], sys.vh[i], next[i]) = k.prepare(xn1, v_new, a_new, a);
        }
        self.prepared = Some(level + 1);
    }
}
