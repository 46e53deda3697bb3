//! The explicit symplectic leapfrog (Störmer–Verlet, kick-drift-kick; the central difference
//! in velocity form), with the Voigt viscosity explicit on a predicted velocity, and its
//! stability limit.
//!
//! One step from `(x_n, v_n, a_n)`:
//!
//! ```text
//! v_{n+1/2} = v_n + (dt/2) a_n              kick
//! x_{n+1}   = x_n + dt v_{n+1/2}            drift
//! v*        = v_n + dt a_n                  predicted velocity (viscous term only)
//! a_{n+1}   = a(x_{n+1}, v*, t_{n+1})       one force evaluation
//! v_{n+1}   = v_{n+1/2} + (dt/2) a_{n+1}    kick
//! ```
//!
//! Without viscosity `v*` is unused and this is Störmer–Verlet: symplectic, time-reversible,
//! second order, one force evaluation per step.  The viscous flux needs the velocity of the
//! new level; `v*` is its second-order prediction (error O(dt^2), entering the step through
//! a dt/2 kick: the local error stays O(dt^3), the global O(dt^2)).  Evaluating it with
//! `v_{n+1/2}` instead would be first order.
//!
//! **Stability.**  On the scalar test equation `x'' = -w^2 x - g x'` the step is stable (all
//! three eigenvalues of its amplification matrix on `(x, v, a)` in the unit disc) exactly for
//!
//! ```text
//! dt <= 2 / (g + sqrt(g^2 + w^2))
//! ```
//!
//! (`dt w <= 2` without damping; `dt g <= 1` for damping alone).  The unit test
//! `the_limit_is_where_the_amplification_matrix_leaves_the_unit_disc` checks the formula
//! against the matrix's eigenvalues.  For the cable, linearised about its current state,
//! Gershgorin bounds the operators node by node: the elastic stiffness of cell `j` has
//! eigenvalues `c_L^2 = T'(lam_j)` and `c_T^2 = T(lam_j)/lam_j`, so
//! `w^2 <= 4 c_max^2 / dS^2` with `c_max^2` the largest of them over the cells (a negative
//! `c_T^2`, compression, is a physical growth, not a step limit); the Voigt term is
//! `mu` times the same difference operator on the velocity, `g <= 4 mu / dS^2`; a follower
//! pressure `p` adds the symmetric operator `p [[0, -D], [D, 0]]` (`D` the central first
//! difference, eigenvalues up to `1/dS`), `w^2 += |p|_max / dS`.  A free end's half mass
//! keeps every bound (its Gershgorin row is the same).  The bound is sharp for the straight
//! uniform cable, the state every shipped scene starts from.

// Node loops over parallel arrays.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix3;

use crate::energy::{VelocitySums, VelocitySumsAcc};
use crate::model::{CableModel, Law, V2};
use crate::system::{stretches, tensions, Disc, Eval, ImplicitSystem, Want};

/// The largest stable step of the leapfrog for a largest squared wave speed `c2_max`,
/// viscosity `mu`, cell length `1/inv_ds` and largest pressure magnitude `p_max` (0 when no
/// pressure acts): `2 / (g + sqrt(g^2 + w^2))` with `w^2 = 4 c2_max / dS^2 + p_max / dS`
/// and `g = 4 mu / dS^2` (module docs).
pub fn stable_dt(c2_max: f64, mu: f64, inv_ds: f64, p_max: f64) -> f64 {
    let w2 = 4.0 * c2_max.max(0.0) * inv_ds * inv_ds + p_max.abs() * inv_ds;
    let g = 4.0 * mu * inv_ds * inv_ds;
    2.0 / (g + (g * g + w2).sqrt())
}

/// The stability limit of a step from a level whose largest squared wave speed is `c2_max`,
/// with the step's loads in `sys`, and their largest pressure.
pub(crate) fn limit(c2_max: f64, mu: f64, sys: &ImplicitSystem) -> (f64, f64) {
    let p_max = match sys.loads.pressure {
        Some((p0, p1)) => sys.loads.p[p0..=p1].iter().fold(0.0f64, |m, p| m.max(p.abs())),
        None => 0.0,
    };
    (stable_dt(c2_max, mu, sys.disc.inv_ds, p_max), p_max)
}

/// The largest squared wave speed of a level with stretches `lam`: the law's bound where it
/// has one ([`law_wave_speed_bound`]), else the largest over the stretches.
pub(crate) fn level_wave_speed_sq(law: Law, lam: &[f64]) -> f64 {
    law_wave_speed_bound(law).unwrap_or_else(|| max_wave_speed_sq(law, lam))
}

/// The largest squared wave speed of a law over every stretch, when one exists: Hooke's
/// `c_L^2 = 1` and `c_T^2 = 1 - 1/lam < 1`, so 1; Mooney–Rivlin's `c_L` grows without
/// bound in compression (`None`: the stepper takes it from the stretches each step).
pub fn law_wave_speed_bound(law: Law) -> Option<f64> {
    match law {
        Law::Hooke => Some(1.0),
        Law::MooneyRivlin { .. } => None,
    }
}

/// The step exceeds the stability limit of the leapfrog (what the stepper reports).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exceeded {
    /// The limit at the state the step starts from.
    pub limit: f64,
    /// Largest squared wave speed there.
    pub c2_max: f64,
    /// Largest pressure magnitude of the step.
    pub p_max: f64,
    /// The viscous limit alone, `dS^2 / (4 mu)` (infinite without viscosity).
    pub viscous_limit: f64,
    /// The elastic limit alone, `dS / c_max`.
    pub elastic_limit: f64,
}

/// The leapfrog's state besides positions and velocities: the acceleration of the newest
/// level and of the level before (a restart archives both; the step uses the newest), the
/// predicted velocities (scratch), and the guard's figures.
#[derive(Debug, Clone)]
pub(crate) struct LeapfrogState {
    a: Vec<V2>,
    a_prev: Vec<V2>,
    vp: Vec<V2>,
    /// The law's state-independent wave-speed bound, if it has one.
    c2_bound: Option<f64>,
    /// Largest squared wave speed of the newest level (from its force evaluation).
    pub(crate) c2_max: f64,
    /// Whether the guard stops a step above the limit (off only to measure the limit).
    pub(crate) guard: bool,
}

impl LeapfrogState {
    /// The state at the initial level: the acceleration from the equation of motion
    /// (`forces_res` is the residual of the operator alone at the level with its velocities,
    /// `-a` at the unknown nodes), and the wave speeds of its stretches `lam`.
    pub(crate) fn start(forces_res: &[V2], model: &CableModel, lam: &[f64]) -> Self {
        let n = forces_res.len() - 1;
        let mut a = vec![V2::zeros(); n + 1];
        let (lo, hi) = unknown_range(model, n);
        for i in lo..=hi {
            a[i] = -forces_res[i];
        }
        let c2_bound = law_wave_speed_bound(model.law);
        let c2_max = level_wave_speed_sq(model.law, lam);
        LeapfrogState { a_prev: a.clone(), a, vp: vec![V2::zeros(); n + 1], c2_bound, c2_max, guard: true }
    }

    /// The accelerations of the newest level and of the level before (a restart point).
    pub(crate) fn accelerations(&self) -> (Vec<V2>, Vec<V2>) {
        (self.a.clone(), self.a_prev.clone())
    }

    /// The newest level's acceleration, the one before it, and the constant of the local
    /// position error `dt^2 |a_{n+1} - a_n| / 6` (velocity Verlet drops the `dt^3 x'''/6` of
    /// the Taylor series; `a_{n+1} - a_n = dt x''' + O(dt^2)`).
    pub(crate) fn error_terms(&self) -> (&[V2], &[V2], f64) {
        (&self.a, &self.a_prev, 1.0 / 6.0)
    }

    /// Continues from archived accelerations and the newest level's stretches.
    pub(crate) fn restore(&mut self, a: Vec<V2>, a_prev: Vec<V2>, law: Law, lam: &[f64]) {
        self.a = a;
        self.a_prev = a_prev;
        self.c2_max = self.c2_bound.unwrap_or_else(|| max_wave_speed_sq(law, lam));
    }

    /// The stability limit of the step whose loads are in `sys`, and their largest pressure.
    pub(crate) fn limit(&self, mu: f64, sys: &ImplicitSystem) -> (f64, f64) {
        limit(self.c2_max, mu, sys)
    }

    /// The stability check of step `level` (loads of that level already in `sys`): `Err`
    /// with the limit when `dt` exceeds it.
    pub(crate) fn check(&self, dt: f64, mu: f64, sys: &ImplicitSystem) -> Result<(), Exceeded> {
        let d = &sys.disc;
        let (limit, p_max) = self.limit(mu, sys);
        // A relative slack of 1e-9 absorbs the rounding of the stretches (Mooney–Rivlin's
        // c_L^2 at rest evaluates to 1 + 6e-14): far below the bound's own margin, the
        // fixed-end grid's highest mode lying (pi / 2N)^2 (>= 4e-8 relatively, N <= 1e4)
        // below 4 / dS^2.
        if !self.guard || dt <= limit * (1.0 + 1e-9) {
            return Ok(());
        }
        Err(Exceeded {
            limit,
            c2_max: self.c2_max,
            p_max,
            viscous_limit: if mu > 0.0 { d.ds * d.ds / (4.0 * mu) } else { f64::INFINITY },
            elastic_limit: d.ds / self.c2_max.max(0.0).sqrt(),
        })
    }

    /// Advances `x` (the newest level, velocities `vel`) by one step into `w` and `vel`; the
    /// forces of the new level are left in `sys.eval` (stretches, fluxes: the end cells'
    /// with the new velocities, as the energy budget needs them).  Checks the stability
    /// limit first (with the loads of the new level): above it nothing but the loads is
    /// touched.  Returns the new level's velocity sums for its energies.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step(
        &mut self,
        level: u64,
        t1: f64,
        dt: f64,
        model: &CableModel,
        x: &[V2],
        vel: &mut [V2],
        sys: &mut ImplicitSystem,
        w: &mut [V2],
    ) -> Result<VelocitySums, Exceeded> {
        sys.set_loads(model, level, t1);
        self.check(dt, model.mu, sys)?;
        let n = sys.disc.n;
        let h = 0.5 * dt;
        let (lo, hi) = unknown_range(model, n);
        let viscous = sys.disc.mu != 0.0;
        // Kick and drift of the unknown nodes; the predicted velocity v_n + dt a_n =
        // v_{n+1/2} + (dt/2) a_n for the viscous term.  Zipped slices: no bounds checks, so
        // the loops vectorise.
        let (x, a) = (&x[lo..=hi], &self.a[lo..=hi]);
        let (wu, vu) = (&mut w[lo..=hi], &mut vel[lo..=hi]);
        // A level without loads forms the predicted velocities where the fused kernel needs
        // them (from `vel` and `a_prev`, the same operations): only a loaded level stores them.
        let loaded = sys.loads.any();
        if viscous && loaded {
            let vp = &mut self.vp[lo..=hi];
            for ((((w, v), p), &x), &a) in wu.iter_mut().zip(vu.iter_mut()).zip(vp.iter_mut()).zip(x).zip(a) {
                let vh = *v + a * h;
                *w = x + vh * dt;
                *v = vh;
                *p = vh + a * h;
            }
        } else {
            for (((w, v), &x), &a) in wu.iter_mut().zip(vu.iter_mut()).zip(x).zip(a) {
                let vh = *v + a * h;
                *w = x + vh * dt;
                *v = vh;
                // Kept scalar, each node's x and y in one register: vectorised two nodes per
                // iteration, LLVM transposes the three interleaved inputs and two outputs
                // (`unpcklpd`/`unpckhpd`/`movhlps`, 10 shuffles for 8 arithmetic operations).
                std::hint::black_box(());
            }
        }
        for (i, end) in [(0, &model.left), (n, &model.right)] {
            if !end.is_free() {
                w[i] = end.position(t1);
                let v = end.velocity(t1);
                vel[i] = v;
                self.vp[i] = v;
            }
        }
        let speeds = self.c2_bound.is_none();
        std::mem::swap(&mut self.a, &mut self.a_prev);
        // Without viscosity the velocities do not enter the forces (`vp` is then not read).
        let sums = if loaded {
            // A loaded level: the evaluation, then the last kick with the level's sums.
            sys.forces(w, &self.vp, if speeds { Want::WaveSpeeds } else { Want::Forces });
            last_kick(h, &sys.eval.res, &mut self.a, vel, lo, hi)
        } else {
            // Without loads, the evaluation and the kick in one pass over the nodes.
            accelerate(sys, w, &self.a_prev, h, &mut self.a, vel, speeds)
        };
        if speeds {
            self.c2_max = sys.eval.c2_max;
        }
        if viscous {
            sys.end_fluxes(w, vel);
        }
        Ok(sums)
    }

    /// Copies the accelerations into `a` and `a_prev` and returns the wave speed bound
    /// (what a rejected step restores).
    pub(crate) fn save(&self, a: &mut Vec<V2>, a_prev: &mut Vec<V2>) -> f64 {
        a.clone_from(&self.a);
        a_prev.clone_from(&self.a_prev);
        self.c2_max
    }

    /// Back to what [`Self::save`] copied.
    pub(crate) fn restore_saved(&mut self, a: &[V2], a_prev: &[V2], c2_max: f64) {
        self.a.copy_from_slice(a);
        self.a_prev.copy_from_slice(a_prev);
        self.c2_max = c2_max;
    }

    /// Turns the guard off (to measure the limit) or on.
    pub(crate) fn set_guard(&mut self, on: bool) {
        self.guard = on;
    }
}

/// The amplification matrix of one step of length `dt` on `x'' = -k x - g x'`, acting on
/// the state `(x, v, a)` (the stability analysis of the module docs and of `cablesim
/// stability`).
pub fn amplification(dt: f64, k: f64, g: f64) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for c in 0..3 {
        let mut e = [0.0; 3];
        e[c] = 1.0;
        let [x, v, a] = e;
        let vh = v + 0.5 * dt * a;
        let x1 = x + dt * vh;
        let vp = v + dt * a;
        let a1 = -k * x1 - g * vp;
        let v1 = vh + 0.5 * dt * a1;
        m.set_column(c, &nalgebra::Vector3::new(x1, v1, a1));
    }
    m
}

/// The unknown (not prescribed) nodes: the interior, and the free ends.
fn unknown_range(model: &CableModel, n: usize) -> (usize, usize) {
    (usize::from(!model.left.is_free()), if model.right.is_free() { n } else { n - 1 })
}

/// The leapfrog's fused force evaluation and last kick of a level without loads
/// ([`accelerate_law`]): accelerations into `a`, `vel += h a` at the unknown nodes, the
/// level's velocity sums returned.  `vel` holds the half-step velocities, `a_prev` the
/// accelerations of the level before (the predicted velocity of the Voigt term is
/// `vel + h a_prev` at the unknown nodes, `vel` at a prescribed end).
fn accelerate(
    sys: &mut ImplicitSystem,
    w: &[V2],
    a_prev: &[V2],
    h: f64,
    a: &mut [V2],
    vel: &mut [V2],
    speeds: bool,
) -> VelocitySums {
    debug_assert!(!sys.loads.any(), "the fused explicit kernel takes no loads");
    let d = sys.disc;
    match d.law {
        Law::Hooke => accelerate_law(&d, w, a_prev, h, a, vel, &mut sys.eval, speeds, |l| {
            Law::Hooke.tension_over_stretch_and_slope(l)
        }),
        law @ Law::MooneyRivlin { .. } => {
            accelerate_law(&d, w, a_prev, h, a, vel, &mut sys.eval, speeds, move |l| {
                law.tension_over_stretch_and_slope(l)
            })
        }
    }
}

/// The accelerations of the level `w` at the unknown nodes into `a` and, in the same pass,
/// the leapfrog's last kick `vel += h a` with the level's velocity sums
/// ([`VelocitySums`], added as [`crate::energy::VelocitySumsAcc`] adds them): the explicit
/// step's force evaluation, for a level without loads (pressure, body force, gravity).  The
/// Voigt term takes the step's predicted velocities `v* = vel + h a_prev` (`vel` the
/// half-step velocities, before their kick; at a prescribed end `vel`, its velocity), formed
/// node by node as the pass reaches them.  Leaves the stretches in
/// `e.lam`, the fluxes of the two end cells (with `v*`) in `e.flux`, and with `speeds` the
/// range of the wave speeds.  The same operations as [`evaluate`](crate::system::evaluate) with `mass = kb = 0` and
/// `cin = 0` followed by `a = -R`: bit-identical for finite positions (test
/// `the_fused_explicit_kernel_equals_the_evaluation_and_kick`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn accelerate_law(
    d: &Disc,
    w: &[V2],
    a_prev: &[V2],
    h: f64,
    a: &mut [V2],
    vel: &mut [V2],
    e: &mut Eval,
    speeds: bool,
    law: impl Fn(f64) -> (f64, f64),
) -> VelocitySums {
    let n = d.n;
    let (w, a_prev, flux, lam, tov) =
        (&w[..=n], &a_prev[..=n], &mut e.flux[..n], &mut e.lam[..n], &mut e.tov[..n]);
    let (a, vel) = (&mut a[..=n], &mut vel[..=n]);
    stretches(d, w, lam);
    // (Computing the tensions in the pass that adds up the strain energy and the stretch
    // range for `level_powers`, saving it a pass over the cells, was slower: `bench/results/`,
    // "not kept".)
    if let Some(range) = tensions(lam, tov, speeds, &law) {
        (e.c2_min, e.c2_max) = range;
    }
    let vis = d.mu * d.inv_ds;
    let viscous = d.mu != 0.0;
    let elastic = |j: usize| (w[j + 1] - w[j]) * (d.inv_ds * tov[j]);
    // The predicted velocity of node j from its half-step velocity, read before its kick
    // (the drift's `v_{n+1/2} + h a_n`); a prescribed end's is its velocity.
    let predicted = |vel: &[V2], j: usize| {
        let prescribed = (j == 0 && d.lo != 0) || (j == n && d.hi != n);
        if prescribed {
            vel[j]
        } else {
            vel[j] + a_prev[j] * h
        }
    };
    // The second node's prediction serves cell 0 and then cell 1: node 1 is interior, and
    // the loop below ends with cell n - 1 >= 1 (a scene has at least 4 cells).
    debug_assert!(n >= 2, "the fused kernel needs two cells");
    let mut vp_next = if viscous { vel[1] + a_prev[1] * h } else { V2::zeros() };
    let mut f_prev = elastic(0);
    if viscous {
        f_prev += (vp_next - predicted(vel, 0)) * vis;
    }
    flux[0] = f_prev;
    // A free end: half a cell's mass, R = -2 F / dS.
    if d.lo == 0 {
        a[0] = f_prev * (2.0 * d.inv_ds);
        vel[0] += a[0] * h;
    }
    let mut acc = VelocitySumsAcc::default();
    let mut v_left = vel[0];
    // Node j closes cell j - 1 and opens cell j; its acceleration is (F_j - F_{j-1}) / dS,
    // then the kick, then the sums over its velocity and the cell to its left.  (Unrolling
    // by four with a constant partial sum per node, to keep the sums in registers, was
    // slower: `bench/results/`, "not kept".)
    let mut node = |vel: &mut [V2], j: usize, f: V2, f_prev: V2| {
        let x = (f - f_prev) * d.inv_ds;
        a[j] = x;
        let v = vel[j] + x * h;
        vel[j] = v;
        acc.add_node(v, v_left);
        v_left = v;
    };
    if viscous {
        // Cell j needs the predictions of nodes j and j + 1, both before their kicks: node
        // j's was formed for cell j - 1, node j + 1's is formed here.
        for j in 1..n - 1 {
            let vp_j = vp_next;
            vp_next = vel[j + 1] + a_prev[j + 1] * h;
            let f = elastic(j) + (vp_next - vp_j) * vis;
            node(vel, j, f, f_prev);
            f_prev = f;
        }
        let f = elastic(n - 1) + (predicted(vel, n) - vp_next) * vis;
        node(vel, n - 1, f, f_prev);
        f_prev = f;
    } else {
        for j in 1..n {
            let f = elastic(j);
            node(vel, j, f, f_prev);
            f_prev = f;
        }
    }
    flux[n - 1] = f_prev;
    if d.hi == n {
        a[n] = -f_prev * (2.0 * d.inv_ds);
        vel[n] += a[n] * h;
    }
    acc.add_last_cell(vel[n - 1], vel[n]);
    acc.sums()
}

/// The last kick of a loaded level, `a = -R`, `v += h a` at the unknown nodes `lo..=hi` from
/// the residual rows `res` of the operator alone, adding up the level's velocity sums in the
/// same pass (one pass over the new velocities instead of three).  A free end is kicked on
/// its own: its half mass enters the kinetic energy apart.
fn last_kick(h: f64, res: &[V2], a: &mut [V2], vel: &mut [V2], lo: usize, hi: usize) -> VelocitySums {
    let n = res.len() - 1;
    let mut acc = VelocitySumsAcc::default();
    let kick = |a: &mut V2, v: &mut V2, r: V2| {
        *a = -r;
        *v += *a * h;
    };
    if lo == 0 {
        kick(&mut a[0], &mut vel[0], res[0]);
    }
    let mut v_left = vel[0];
    let (res_i, a_i, v_i) = (&res[1..n], &mut a[1..n], &mut vel[1..n]);
    for ((a, v), &r) in a_i.iter_mut().zip(v_i.iter_mut()).zip(res_i) {
        kick(a, v, r);
        acc.add_node(*v, v_left);
        v_left = *v;
    }
    if hi == n {
        kick(&mut a[n], &mut vel[n], res[n]);
    }
    acc.add_last_cell(vel[n - 1], vel[n]);
    acc.sums()
}

/// The largest of `c_L^2 = T'` and `c_T^2 = T/lam` over the stretches `lam`.
pub(crate) fn max_wave_speed_sq(law: Law, lam: &[f64]) -> f64 {
    lam.iter().fold(0.0f64, |m, &l| {
        let (to, sl) = law.tension_over_stretch_and_slope(l);
        m.max(to).max(sl)
    })
}

/// The cell with the largest squared wave speed and that speed (for a diagnosis).
pub fn fastest_cell(law: Law, lam: &[f64]) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (j, &l) in lam.iter().enumerate() {
        let (to, sl) = law.tension_over_stretch_and_slope(l);
        let c2 = to.max(sl);
        if c2 > best.1 {
            best = (j, c2);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spectral_radius(m: &Matrix3<f64>) -> f64 {
        m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
    }

    #[test]
    fn the_limit_is_where_the_amplification_matrix_leaves_the_unit_disc() {
        // For damping ratios from 0 to 5 the spectral radius is at most 1 (to rounding) 0.1 %
        // below the limit and above 1 + 1e-6 at 0.1 % above it: the formula is the boundary
        // to 0.1 %.  (At the limit itself an eigenvalue sits on -1, so the margin is set
        // by how fast it leaves; 1e-6 is well above the eigenvalue solver's ~1e-13.)
        for zeta in [0.0, 0.01, 0.1, 0.3, 0.5, 1.0, 2.0, 5.0] {
            let w: f64 = 1.0;
            let g = 2.0 * zeta * w;
            let lim = 2.0 / (g + (g * g + w * w).sqrt());
            // The cable's formula reduces to it for one cell of a uniform chain: 4 c2 / dS^2
            // = w^2 and 4 mu / dS^2 = g with dS = 1.
            assert!((stable_dt(0.25, g / 4.0, 1.0, 0.0) - lim).abs() < 1e-15);
            let below = spectral_radius(&amplification(lim * 0.999, w * w, g));
            let above = spectral_radius(&amplification(lim * 1.001, w * w, g));
            assert!(below <= 1.0 + 1e-12, "zeta {zeta}: rho {below} below the limit");
            assert!(above > 1.0 + 1e-6, "zeta {zeta}: rho {above} above the limit");
        }
    }

    #[test]
    fn the_step_is_second_order_on_the_damped_oscillator() {
        // x'' = -x - 0.2 x', x(0) = 1, v(0) = 0: errors at t = 2 for dt and dt/2 have a
        // ratio of 4 (second order) to within 2 % at these steps (the next term is O(dt^2)
        // relative).
        let (k, g) = (1.0f64, 0.2f64);
        let exact = |t: f64| {
            let wd = (k - g * g / 4.0).sqrt();
            (-g * t / 2.0).exp() * ((wd * t).cos() + g / (2.0 * wd) * (wd * t).sin())
        };
        let run = |dt: f64| {
            let steps = (2.0 / dt).round() as usize;
            let (mut x, mut v) = (1.0, 0.0);
            let mut a = -k * x - g * v;
            for _ in 0..steps {
                let vh = v + 0.5 * dt * a;
                x += dt * vh;
                let vp = v + dt * a;
                a = -k * x - g * vp;
                v = vh + 0.5 * dt * a;
            }
            (x - exact(2.0)).abs()
        };
        let ratio = run(0.01) / run(0.005);
        assert!((ratio - 4.0).abs() < 0.08, "ratio {ratio}");
    }

    #[test]
    fn the_fused_explicit_kernel_equals_the_evaluation_and_kick() {
        // The fused pass (`accelerate`) against the operator's evaluation
        // followed by the separate kick, on a wavy, stretched and compressed state with
        // random velocities: the accelerations, velocities, stretches, end fluxes, wave-speed
        // range and velocity sums agree to the bit, for both laws, with and without
        // viscosity, with fixed and free ends; on the shortest cables the viscous loop's
        // first and last cells meet (n = 2, 3, 4) and on a longer one.
        for n in [2usize, 3, 4, 37] {
            let ds = 1.0 / n as f64;
            let mut seed = 12345u64;
            let mut rnd = || {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let w: Vec<V2> = (0..=n)
                .map(|i| {
                    let s = i as f64 * ds;
                    V2::new(s * (1.0 + 0.6 * (7.0 * s).sin()), 0.2 * (5.0 * s).cos())
                        + V2::new(rnd(), rnd()) * 1e-3
                })
                .collect();
            let a_prev: Vec<V2> = (0..=n).map(|_| V2::new(rnd(), rnd())).collect();
            let v0: Vec<V2> = (0..=n).map(|_| V2::new(rnd(), rnd())).collect();
            let h = 0.37 * ds;
            for law in [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }] {
                for mu in [0.0, 2.5e-4] {
                    for (lo, hi) in [(1, n - 1), (0, n - 1), (1, n), (0, n)] {
                        let disc = Disc {
                            n,
                            ds,
                            inv_ds: 1.0 / ds,
                            mass: 0.0,
                            kb: 0.0,
                            rho_scale: 1.0,
                            mu,
                            law,
                            lo,
                            hi,
                        };
                        let speeds = matches!(law, Law::MooneyRivlin { .. });
                        let want = if speeds { Want::WaveSpeeds } else { Want::Forces };
                        // The drift's predicted velocities: `v + h a_prev` at the unknown nodes, the
                        // velocity itself at a prescribed end.
                        let vp: Vec<V2> = (0..=n)
                            .map(|i| if (lo..=hi).contains(&i) { v0[i] + a_prev[i] * h } else { v0[i] })
                            .collect();
                        let mut sys = ImplicitSystem::new(disc, false);
                        sys.forces(&w, &vp, want);
                        let (mut a1, mut v1) = (vec![V2::zeros(); n + 1], v0.clone());
                        let s1 = last_kick(h, &sys.eval.res, &mut a1, &mut v1, lo, hi);
                        let (lam1, f1, c1) =
                            (sys.eval.lam.clone(), sys.eval.flux.clone(), (sys.eval.c2_min, sys.eval.c2_max));
                        let mut sys2 = ImplicitSystem::new(disc, false);
                        let (mut a2, mut v2) = (vec![V2::zeros(); n + 1], v0.clone());
                        let s2 = accelerate(&mut sys2, &w, &a_prev, h, &mut a2, &mut v2, speeds);
                        let what = format!("n {n}, {law:?} mu {mu} unknowns {lo}..={hi}");
                        assert_eq!(a1, a2, "{what}: accelerations");
                        assert_eq!(v1, v2, "{what}: velocities");
                        assert_eq!(s1, s2, "{what}: velocity sums");
                        assert_eq!(lam1, sys2.eval.lam, "{what}: stretches");
                        assert_eq!(
                            (f1[0], f1[n - 1]),
                            (sys2.eval.flux[0], sys2.eval.flux[n - 1]),
                            "{what}: end fluxes"
                        );
                        if speeds {
                            assert_eq!(c1, (sys2.eval.c2_min, sys2.eval.c2_max), "{what}: wave speeds");
                        }
                        // The state is not trivial: every node moved and the free ends too.
                        assert!(a1[lo..=hi].iter().all(|x| x.norm() > 0.0), "{what}");
                    }
                }
            }
        }
    }

    #[test]
    fn hooke_wave_speeds_never_exceed_one_and_mooney_rivlin_grow_in_compression() {
        for lam in [0.05, 0.3, 0.9, 1.0, 1.7, 30.0] {
            assert!(max_wave_speed_sq(Law::Hooke, &[lam]) <= 1.0);
        }
        let mr = Law::MooneyRivlin { beta: 0.6 };
        assert!((max_wave_speed_sq(mr, &[1.0]) - 1.0).abs() < 1e-15);
        assert!(max_wave_speed_sq(mr, &[0.5]) > 4.0);
        assert_eq!(fastest_cell(mr, &[1.2, 0.5, 1.0]).0, 1);
    }
}
