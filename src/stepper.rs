//! The discretisation (residual of Eq. 20 and its exact Jacobian), the two inner solvers and
//! the [`Stepper`] that advances the 5-level scheme one step at a time.  No I/O here.
//!
//! Grid: N cells, nodes `i = 0..=N` at `S_i = i dS`.  Cell `j` (nodes j, j+1) carries the
//! stretch `lam_j = |a_j|`, `a_j = (r_{j+1} - r_j)/dS`, and the flux
//! `F_j = (T(lam_j)/lam_j) a_j + mu (v_{j+1} - v_j)/dS`.  Interior node `i` balances
//! `(F_i - F_{i-1})/dS + p_i (-y_S, x_S)_i + s_i` (central `r_S` at the node) against the
//! inertia of Eq. 19.  Both ends are prescribed (fixed or moving); the unknowns are the
//! interior nodes.

// Stencil loops index several parallel arrays (positions, fluxes, residuals) at i-1, i, i+1:
// index loops are the clearest form here.
#![allow(clippy::needless_range_loop)]

use nalgebra::Matrix2;
use std::sync::Arc;

use crate::blocktri::Factorization;
use crate::diagnostics::{EnergyBudget, EnergySnapshot, Powers};
use crate::inner::{InnerOptions, InnerSolver, PseudoStep};
use crate::loops::{LoopEvent, LoopTracker};
use crate::model::{CableModel, EndMotion, Law, V2};
use crate::scheme::{
    optimal_pseudo_step_complex, spectral_bounds_for, AlphaCoefficients, TimeScheme, BDF3, ETA,
};

/// How the levels before t = 0 are supplied (the 5-level scheme needs W^0 .. W^{-3}).
#[derive(Debug, Clone)]
pub enum InitialHistory {
    /// At rest in these positions for all t <= 0: the constant history is exact.
    Rest(Vec<V2>),
    /// The exact levels `[W^0, W^{-1}, W^{-2}, W^{-3}]` (manufactured solution).
    Levels([Vec<V2>; 4]),
}

/// Everything that defines one discrete initial-boundary-value problem.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The physics.
    pub model: CableModel,
    /// Number of cells N (nodes N+1).
    pub cells: usize,
    /// Time step.
    pub dt: f64,
    /// Start-up history.
    pub initial: InitialHistory,
    /// Time integrator.
    pub scheme: TimeScheme,
}

/// State carried by the generalized-alpha integrator: the acceleration of the newest level
/// (its velocity is the stepper's `vel`; the paper's scheme carries positions only).
#[derive(Debug, Clone)]
struct AlphaState {
    c: AlphaCoefficients,
    a: Vec<V2>,
    /// Acceleration of the level before, for the predictor's jerk estimate.
    a_prev: Vec<V2>,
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

/// Why a step failed.  Every variant carries where and when, so a run can stop with a
/// diagnosis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The inner solver hit its iteration cap above the tolerance.
    #[error(
        "step {step} (t = {time:.6}): {solver} inner solve did not converge in {iterations} \
         iterations: residual {residual:.3e} > tol {tol:.1e}, worst at node {node} \
         (stretch there {stretch:.4})"
    )]
    NotConverged {
        step: u64,
        time: f64,
        solver: &'static str,
        iterations: u32,
        residual: f64,
        tol: f64,
        node: usize,
        stretch: f64,
    },
    /// The inner iteration blew up (residual grew by orders of magnitude or became NaN).
    #[error(
        "step {step} (t = {time:.6}): {solver} inner iteration diverged at iteration \
         {iteration}: residual {residual:.3e}, worst at node {node} (stretch there at the last \
         accepted step {stretch:.4}); {hint}"
    )]
    Diverged {
        step: u64,
        time: f64,
        solver: &'static str,
        iteration: u32,
        residual: f64,
        node: usize,
        stretch: f64,
        hint: String,
    },
    /// The Newton matrix was singular.
    #[error(
        "step {step} (t = {time:.6}): singular Jacobian block at node {node} (stretch there \
         {stretch:.4}): the tension direction is undefined where a cell collapses"
    )]
    SingularJacobian { step: u64, time: f64, node: usize, stretch: f64 },
}

/// Figures of one accepted step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepStats {
    /// Step number (1 for the first step).
    pub step: u64,
    /// Simulation time of the new level.
    pub time: f64,
    /// Inner iterations (RK cycles or Newton updates) taken.
    pub inner_iterations: u32,
    /// Residual evaluations taken (RK: 4 per cycle plus the check).
    pub residual_evals: u32,
    /// Position-equivalent residual of the accepted state.
    pub final_residual: f64,
    /// Pseudo-time step used (RK only).
    pub dt_star: Option<f64>,
    /// Smallest cell stretch.
    pub lambda_min: f64,
    /// Cell where it occurs.
    pub lambda_min_cell: usize,
    /// Largest cell stretch.
    pub lambda_max: f64,
    /// Energies and budget.
    pub energy: EnergySnapshot,
    /// Loops present after the step.
    pub loops: usize,
}

/// Per-node load of the current level: pressure on an index range, and body forces.
#[derive(Debug, Clone, Default)]
struct Loads {
    /// Loaded node range (inclusive) and per-node pressure (only that range is read).
    pressure: Option<(usize, usize)>,
    p: Vec<f64>,
    /// Body force per node (manufactured solutions only).
    body: Option<Vec<V2>>,
}

/// The residual kernel's constants.
#[derive(Debug, Clone, Copy)]
struct Disc {
    n: usize,
    ds: f64,
    inv_ds: f64,
    /// `eta_1 / dt^2`.
    mass: f64,
    /// `BDF3[0] / dt`.
    kb: f64,
    /// `dt^2 / eta_1`: position-equivalent residual scale.
    rho_scale: f64,
    mu: f64,
    law: Law,
}

/// Arrays written by a residual evaluation.
#[derive(Debug, Clone, Default)]
struct Eval {
    res: Vec<V2>,
    flux: Vec<V2>,
    lam: Vec<f64>,
    /// `T/lam` per cell (scratch of the evaluation).
    tov: Vec<f64>,
    /// Range of squared wave speeds over the cells, filled on request.
    c2_min: f64,
    c2_max: f64,
}

impl Eval {
    /// Interior node with the largest residual component (the first non-finite one if any):
    /// only failure reports need it, so it is found on demand.
    fn worst_node(&self) -> usize {
        let n = self.lam.len();
        let mut worst = -1.0f64;
        let mut at = 1;
        for i in 1..n {
            let r = self.res[i];
            if !(r.x.is_finite() && r.y.is_finite()) {
                return i;
            }
            let m = r.x.abs().max(r.y.abs());
            if m > worst {
                worst = m;
                at = i;
            }
        }
        at
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Want {
    /// Flux, stretch and residual.
    Residual,
    /// Also the range of wave speeds (the RK pseudo-step needs it).
    WaveSpeeds,
    /// Stretch of every cell and the flux of the two end cells only (the diagnostics of a
    /// new level): no residual, returns 0.
    Stretch,
}

/// Residual of Eq. 20 at the iterate `w` (all N+1 nodes; ends prescribed), returning the
/// position-equivalent max norm over the interior nodes.  The Jacobian is assembled
/// separately ([`assemble_jacobian`]) from the stretches this leaves in `e.lam`, only when a
/// factorisation is due.
fn evaluate(d: &Disc, w: &[V2], cin: &[V2], vh: &[V2], loads: &Loads, e: &mut Eval, want: Want) -> f64 {
    // One copy of the kernel per law, so the constitutive law is inlined into the loop.
    match d.law {
        Law::Hooke => {
            evaluate_law(d, w, cin, vh, loads, e, want, |l| Law::Hooke.tension_over_stretch_and_slope(l))
        }
        law @ Law::MooneyRivlin { .. } => {
            evaluate_law(d, w, cin, vh, loads, e, want, move |l| law.tension_over_stretch_and_slope(l))
        }
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate_law(
    d: &Disc,
    w: &[V2],
    cin: &[V2],
    vh: &[V2],
    loads: &Loads,
    e: &mut Eval,
    want: Want,
    law: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let n = d.n;
    let speeds = want == Want::WaveSpeeds;
    let mut c2_min = f64::INFINITY;
    let mut c2_max = f64::NEG_INFINITY;
    let (w, flux, lam_out, tov) = (&w[..=n], &mut e.flux[..n], &mut e.lam[..n], &mut e.tov[..n]);
    // Separate passes over the cells (squared stretch, its root, the law, the flux) so the
    // square roots and the divisions of the law run two cells per instruction: these
    // throughput-bound operations are most of a residual's cost.
    for j in 0..n {
        let a = (w[j + 1] - w[j]) * d.inv_ds;
        lam_out[j] = a.norm_squared();
    }
    for l in lam_out.iter_mut() {
        *l = l.sqrt();
    }
    let vis = d.mu * d.inv_ds;
    let vel = |i: usize| w[i] * d.kb + vh[i];
    if want == Want::Stretch {
        // The budget's boundary power needs the flux of the two end cells only.
        for j in [0, n - 1] {
            let a = (w[j + 1] - w[j]) * d.inv_ds;
            flux[j] = a * law(lam_out[j]).0 + (vel(j + 1) - vel(j)) * vis;
        }
        return 0.0;
    }
    for (t, &l) in tov.iter_mut().zip(lam_out.iter()) {
        *t = law(l).0;
    }
    if speeds {
        for &l in lam_out.iter() {
            let (to, sl) = law(l);
            c2_min = c2_min.min(to).min(sl);
            c2_max = c2_max.max(to).max(sl);
        }
        e.c2_min = c2_min;
        e.c2_max = c2_max;
    }
    let res = &mut e.res[..=n];
    let mut worst = 0.0f64;
    let mut nan = false;
    // max |R_i|_inf, fused into the assembly when no load follows (f64::max skips NaN, so
    // NaN is tracked on the side and reported as the norm).
    let mut fold = |r: &V2| {
        nan |= r.x.is_nan() | r.y.is_nan();
        worst = worst.max(r.x.abs().max(r.y.abs()));
    };
    let loaded = loads.pressure.is_some() || loads.body.is_some();
    // Flux of each cell and, in the same pass, the residual of the node it closes.
    let node = |i: usize, f_left: V2, f_right: V2| w[i] * d.mass + cin[i] - (f_right - f_left) * d.inv_ds;
    let mut f_prev = (w[1] - w[0]) * (d.inv_ds * tov[0]);
    if d.mu != 0.0 {
        let mut v_prev = vel(1);
        f_prev += (v_prev - vel(0)) * vis;
        flux[0] = f_prev;
        for j in 1..n {
            let v_next = vel(j + 1);
            let f = (w[j + 1] - w[j]) * (d.inv_ds * tov[j]) + (v_next - v_prev) * vis;
            v_prev = v_next;
            flux[j] = f;
            res[j] = node(j, f_prev, f);
            if !loaded {
                fold(&res[j]);
            }
            f_prev = f;
        }
    } else {
        flux[0] = f_prev;
        for j in 1..n {
            let f = (w[j + 1] - w[j]) * (d.inv_ds * tov[j]);
            flux[j] = f;
            res[j] = node(j, f_prev, f);
            if !loaded {
                fold(&res[j]);
            }
            f_prev = f;
        }
    }
    if loaded {
        if let Some((p0, p1)) = loads.pressure {
            let h = 0.5 * d.inv_ds;
            for i in p0..=p1 {
                let rs = (w[i + 1] - w[i - 1]) * h;
                res[i] -= V2::new(-rs.y, rs.x) * loads.p[i];
            }
        }
        if let Some(body) = &loads.body {
            for i in 1..n {
                res[i] -= body[i];
            }
        }
        for r in &res[1..n] {
            fold(r);
        }
    }
    if nan {
        return f64::NAN;
    }
    worst * d.rho_scale
}

/// Block-tridiagonal Jacobian of the residual on the interior nodes (row u = node u+1) at
/// the iterate `w` whose stretches `lam` the last evaluation left:
/// `D = mass I + (K_{i-1} + K_i)/dS^2`, `L = -K_{i-1}/dS^2 + P_i`, `U = -K_i/dS^2 - P_i`,
/// with the cell stiffness `K_j = dF_j/da_j = (T/lam) I + (T' - T/lam) t t^T + mu kb I`
/// (`t = a_j/lam_j`) and `P_i = p_i/(2 dS) [[0,-1],[1,0]]` from the follower pressure
/// (central r_S).
fn assemble_jacobian(d: &Disc, w: &[V2], lam: &[f64], loads: &Loads, m: &mut JacobianBlocks) {
    match d.law {
        Law::Hooke => assemble_law(d, w, lam, loads, m, |l| Law::Hooke.tension_over_stretch_and_slope(l)),
        law @ Law::MooneyRivlin { .. } => {
            assemble_law(d, w, lam, loads, m, move |l| law.tension_over_stretch_and_slope(l))
        }
    }
}

#[inline(always)]
fn assemble_law(
    d: &Disc,
    w: &[V2],
    lam: &[f64],
    loads: &Loads,
    m: &mut JacobianBlocks,
    law: impl Fn(f64) -> (f64, f64),
) {
    let n = d.n;
    let inv_ds2 = d.inv_ds * d.inv_ds;
    let mu_kb = d.mu * d.kb;
    let cell = |j: usize| {
        let l = lam[j];
        let t = (w[j + 1] - w[j]) * (d.inv_ds / l);
        let (to, sl) = law(l);
        let g = (sl - to) * inv_ds2;
        let diag = (to + mu_kb) * inv_ds2;
        let gx = g * t.x;
        Matrix2::new(diag + gx * t.x, gx * t.y, gx * t.y, diag + g * t.y * t.y)
    };
    let mut kl = cell(0);
    for i in 1..n {
        let u = i - 1;
        let kr = cell(i);
        // Parenthesised so that a node and its mirror image add in the same order.
        m.diag[u] = Matrix2::identity() * d.mass + (kl + kr);
        m.lower[u] = -kl;
        m.upper[u] = -kr;
        kl = kr;
    }
    if let Some((p0, p1)) = loads.pressure {
        for i in p0..=p1 {
            let c = loads.p[i] * 0.5 * d.inv_ds;
            let rot = Matrix2::new(0.0, -c, c, 0.0);
            m.upper[i - 1] -= rot;
            m.lower[i - 1] += rot;
        }
    }
}

/// The blocks of the Newton matrix.
#[derive(Debug, Clone, Default)]
struct JacobianBlocks {
    diag: Vec<Matrix2<f64>>,
    lower: Vec<Matrix2<f64>>,
    upper: Vec<Matrix2<f64>>,
}

/// Advances the scheme of Eq. 19 one step at a time; owns the state, its history and every
/// workspace (nothing is allocated per step).
#[derive(Clone)]
pub struct Stepper {
    model: CableModel,
    disc: Disc,
    dt: f64,
    opts: InnerOptions,
    step: u64,
    /// `hist[k]` = W^{n-k}.
    hist: [Vec<V2>; 4],
    /// Current iterate / accepted new level.
    w: Vec<V2>,
    /// Velocity of the newest accepted level (BDF3).
    vel: Vec<V2>,
    cin: Vec<V2>,
    vh: Vec<V2>,
    eval: Eval,
    loads: Loads,
    rk_base: Vec<V2>,
    jac: JacobianBlocks,
    delta: Vec<V2>,
    bt: Factorization,
    residuals: Vec<f64>,
    budget: EnergyBudget,
    scheme: TimeScheme,
    alpha: Option<AlphaState>,
    loops: Option<LoopTracker>,
    last: Option<StepStats>,
    /// Stretch of each cell of the newest accepted level.
    stretch: Vec<f64>,
    /// Smallest stretch, its cell, and the largest stretch of the newest level.
    stretch_range: (f64, usize, f64),
    /// Level whose per-node set-up (history terms, predictor) is already in place.
    prepared: Option<u64>,
    total_residual_evals: u64,
    total_inner_iterations: u64,
}

impl std::fmt::Debug for Stepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stepper")
            .field("model", &self.model)
            .field("cells", &self.disc.n)
            .field("dt", &self.dt)
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

impl Stepper {
    /// Builds the stepper.  The problem is assumed validated (see [`crate::config`]); this
    /// only checks array sizes.
    pub fn new(problem: Problem, opts: InnerOptions, detect_loops: bool) -> Self {
        let n = problem.cells;
        let dt = problem.dt;
        let ds = 1.0 / n as f64;
        // Residual `mass w + cin - L(w, kb w + vh)`: the paper's scheme solves for W^{n+1};
        // generalized-alpha for the intermediate configuration y = x_{n+1-alpha_f}, whose
        // acceleration and velocity are linear in y with these slopes.
        let (mass, kb) = problem.scheme.residual_slopes(dt);
        let disc = Disc {
            n,
            ds,
            inv_ds: n as f64,
            mass,
            kb,
            rho_scale: 1.0 / mass,
            mu: problem.model.mu,
            law: problem.model.law,
        };
        let hist = match problem.initial {
            InitialHistory::Rest(p) => [p.clone(), p.clone(), p.clone(), p],
            InitialHistory::Levels(l) => l,
        };
        assert!(hist.iter().all(|h| h.len() == n + 1), "history levels must have N+1 nodes");
        let z = vec![V2::zeros(); n + 1];
        let m = n.saturating_sub(1);
        let mut s = Stepper {
            model: problem.model,
            disc,
            dt,
            opts,
            step: 0,
            w: hist[0].clone(),
            hist,
            vel: z.clone(),
            cin: z.clone(),
            vh: z.clone(),
            eval: Eval {
                res: z.clone(),
                flux: vec![V2::zeros(); n],
                lam: vec![1.0; n],
                tov: vec![0.0; n],
                ..Default::default()
            },
            loads: Loads { pressure: None, p: vec![0.0; n + 1], body: None },
            rk_base: z.clone(),
            jac: JacobianBlocks {
                diag: vec![Matrix2::zeros(); m],
                lower: vec![Matrix2::zeros(); m],
                upper: vec![Matrix2::zeros(); m],
            },
            delta: vec![V2::zeros(); m],
            bt: Factorization::default(),
            residuals: Vec::with_capacity(64),
            budget: EnergyBudget::default(),
            scheme: problem.scheme,
            alpha: None,
            loops: detect_loops.then(LoopTracker::default),
            last: None,
            stretch: vec![1.0; n],
            stretch_range: (1.0, 0, 1.0),
            prepared: None,
            total_residual_evals: 0,
            total_inner_iterations: 0,
        };
        if s.model.forcing.is_some() {
            s.loads.body = Some(vec![V2::zeros(); n + 1]);
        }
        // Level-0 diagnostics: velocity of W^0 from W^{-1..-3} (exact from rest), flux at
        // W^0, loads at t = 0.
        let inv_dt = 1.0 / dt;
        for i in 0..=n {
            s.vel[i] = (s.hist[0][i] * BDF3[0]
                + s.hist[1][i] * BDF3[1]
                + s.hist[2][i] * BDF3[2]
                + s.hist[3][i] * BDF3[3])
                * inv_dt;
            s.vh[i] = s.vel[i];
            s.cin[i] = V2::zeros();
        }
        s.set_loads(0, 0.0);
        let w0 = s.hist[0].clone();
        // mass = kb = 0: the residual is -L(W^0, v^0), the flux uses v^0.
        let d0 = Disc { mass: 0.0, kb: 0.0, ..s.disc };
        evaluate(&d0, &w0, &s.cin, &s.vh, &s.loads, &mut s.eval, Want::Residual);
        if let TimeScheme::GeneralizedAlpha { rho_inf } = s.scheme {
            // Initial acceleration from the equation of motion; the ends follow their paths.
            let mut a = vec![V2::zeros(); n + 1];
            for i in 1..n {
                a[i] = -s.eval.res[i];
            }
            for (i, end) in [(0, &s.model.left), (n, &s.model.right)] {
                if let EndMotion::Path(_) = end {
                    let h = 1e-4;
                    a[i] = (end.position(h) - end.position(0.0) * 2.0 + end.position(-h)) / (h * h);
                }
            }
            s.alpha = Some(AlphaState { c: AlphaCoefficients::new(rho_inf), a_prev: a.clone(), a });
        }
        s.w = w0;
        let powers = s.level_diagnostics();
        s.budget.start(powers);
        if let Some(t) = &mut s.loops {
            t.update(0, 0.0, &s.w, ds, &s.eval.lam);
        }
        s.stretch.clone_from(&s.eval.lam);
        s
    }

    /// Loads acting at level `level` (time `t`): the pressure patch on levels 1..=n of its
    /// duration, the smooth forcing at every level.
    fn set_loads(&mut self, level: u64, t: f64) {
        let n = self.disc.n;
        self.loads.pressure = None;
        if let Some(p) = &self.model.pressure {
            if level >= 1 && level <= p.duration_steps && p.magnitude != 0.0 {
                let (a, b) = p.node_range(n);
                for i in a..=b {
                    self.loads.p[i] = p.magnitude;
                }
                self.loads.pressure = Some((a, b));
            }
        }
        if let Some(f) = &self.model.forcing {
            let f = Arc::clone(f);
            let ds = self.disc.ds;
            for i in 1..n {
                self.loads.p[i] = f.pressure(i as f64 * ds, t);
            }
            self.loads.pressure = Some((1, n - 1));
            if let Some(body) = &mut self.loads.body {
                for (i, b) in body.iter_mut().enumerate().take(n).skip(1) {
                    *b = f.body_force(i as f64 * ds, t);
                }
            }
        }
    }

    /// Energies and powers of the level held in `w` with velocities `vel` (whose residual
    /// evaluation has just filled `eval.flux` and `eval.lam`).
    fn level_diagnostics(&mut self) -> Powers {
        let d = self.disc;
        let n = d.n;
        // One pass over the cells: strain energy, the stretch range, and the kinetic energy
        // of the interior nodes (node j+1 with cell j).
        let (mut elastic, mut kinetic) = (0.0, 0.0);
        let (mut lmin, mut lmax, mut at) = (f64::INFINITY, f64::NEG_INFINITY, 0);
        let vel = &self.vel[..=n];
        let energy = |lam: f64| d.law.strain_energy(lam);
        for (j, &lam) in self.eval.lam[..n].iter().enumerate() {
            elastic += energy(lam);
            if lam < lmin {
                lmin = lam;
                at = j;
            }
            if lam > lmax {
                lmax = lam;
            }
            if j + 1 < n {
                kinetic += vel[j + 1].norm_squared();
            }
        }
        self.stretch_range = (lmin, at, lmax);
        elastic *= d.ds;
        kinetic *= 0.5 * d.ds;
        let mut dissipation = 0.0;
        if d.mu != 0.0 {
            for j in 0..n {
                dissipation += (self.vel[j + 1] - self.vel[j]).norm_squared();
            }
            dissipation *= d.mu * d.inv_ds;
        }
        let mut pressure = 0.0;
        if let Some((p0, p1)) = self.loads.pressure {
            for i in p0..=p1 {
                let rs = (self.w[i + 1] - self.w[i - 1]) * 0.5;
                pressure += self.loads.p[i] * V2::new(-rs.y, rs.x).dot(&self.vel[i]);
            }
            // rs carries the factor dS of the node weight already: (w_{i+1}-w_{i-1})/2 = dS r_S.
        }
        let mut source = 0.0;
        if let Some(body) = &self.loads.body {
            for i in 1..n {
                source += body[i].dot(&self.vel[i]);
            }
            source *= d.ds;
        }
        let boundary = self.eval.flux[n - 1].dot(&self.vel[n]) - self.eval.flux[0].dot(&self.vel[0]);
        Powers { kinetic, elastic, dissipation, pressure, boundary, source }
    }

    /// Advances one step.  On error the state is left at the last accepted level.
    pub fn step(&mut self) -> Result<StepStats, StepError> {
        let d = self.disc;
        let level = self.step + 1;
        let t1 = level as f64 * self.dt;
        self.prepare_step(level);
        self.residuals.clear();

        let (iterations, evals, rho, dt_star) = match self.opts.solver {
            InnerSolver::Rk4 { alpha, dt_star } => self.solve_rk(level, t1, alpha, dt_star)?,
            InnerSolver::Newton => self.solve_newton(level, t1)?,
        };
        self.total_residual_evals += evals as u64;
        self.total_inner_iterations += iterations as u64;
        self.finish_level(level, t1);

        let powers = self.level_diagnostics();
        let energy = self.budget.advance(self.dt, powers);
        let (lmin, at, lmax) = self.stretch_range;
        // Accept: rotate the history so hist[0] = W^{n+1}; `w` takes the oldest buffer.
        self.hist.rotate_right(1);
        std::mem::swap(&mut self.hist[0], &mut self.w);
        self.step = level;
        let loops = match &mut self.loops {
            Some(tr) => {
                tr.update(level, t1, &self.hist[0], d.ds, &self.eval.lam);
                tr.count()
            }
            None => 0,
        };
        // The accepted level keeps its stretches: the next evaluation (of a step that may
        // fail, or of a probe) overwrites the scratch ones.  A swap, not a copy: every
        // evaluation rewrites all of `eval.lam`.
        std::mem::swap(&mut self.stretch, &mut self.eval.lam);
        let stats = StepStats {
            step: level,
            time: t1,
            inner_iterations: iterations,
            residual_evals: evals,
            final_residual: rho,
            dt_star,
            lambda_min: lmin,
            lambda_min_cell: at,
            lambda_max: lmax,
            energy,
            loops,
        };
        self.last = Some(stats);
        Ok(stats)
    }

    /// Sets up the residual of the next level: history terms, predictor, prescribed ends,
    /// loads.  Returns the time at which the forces are evaluated.
    fn prepare_step(&mut self, level: u64) -> f64 {
        let n = self.disc.n;
        let dt = self.dt;
        let t1 = level as f64 * dt;
        match &self.alpha {
            None => {
                self.prepare_history_terms();
                // Predictor: cubic extrapolation, exact for a cubic path.
                let [h0, h1, h2, h3] = &self.hist;
                for i in 0..=n {
                    self.w[i] = h0[i] * 4.0 - h1[i] * 6.0 + h2[i] * 4.0 - h3[i];
                }
                self.w[0] = self.model.left.position(t1);
                self.w[n] = self.model.right.position(t1);
                self.set_loads(level, t1);
                t1
            }
            Some(st) => {
                // With y = (1-af) x_{n+1} + af x_n:
                //   a_{n+1} = y / ((1-af) beta dt^2) + A0,
                //   A0 = -(x_n/(1-af) + dt v_n + dt^2 (1/2 - beta) a_n) / (beta dt^2),
                //   residual (1-am) a_{n+1} + am a_n - L(y, v_af, t_af),
                //   v_af = (1-af) v_{n+1} + af v_n = (gamma/(beta dt)) y + vh.
                let c = st.c;
                let af1 = 1.0 - c.alpha_f;
                // The finish of the previous step has usually prepared the nodes already
                // (consumed here: a retried step sets them up afresh).
                if self.prepared.take() != Some(level) {
                    let k = AlphaStep::new(c, dt);
                    let x = &self.hist[0];
                    for i in 0..=n {
                        (self.cin[i], self.vh[i], self.w[i]) =
                            k.prepare(x[i], self.vel[i], st.a[i], st.a_prev[i]);
                    }
                }
                let t0 = t1 - dt;
                self.w[0] = self.model.left.position(t1) * af1 + self.model.left.position(t0) * c.alpha_f;
                self.w[n] = self.model.right.position(t1) * af1 + self.model.right.position(t0) * c.alpha_f;
                let t_af = t0 + af1 * dt;
                self.set_loads(level, t_af);
                t_af
            }
        }
    }

    /// Turns the converged unknown into the new level in `w`, with its velocities in `vel`
    /// and (for generalized-alpha) the flux and stretch of the new level re-evaluated.
    fn finish_level(&mut self, level: u64, t1: f64) {
        let n = self.disc.n;
        let dt = self.dt;
        match &mut self.alpha {
            None => {
                for i in 0..=n {
                    self.vel[i] = self.w[i] * self.disc.kb + self.vh[i];
                }
            }
            Some(st) => {
                let k = AlphaStep::new(st.c, dt);
                let (x, next) = {
                    let [h0, _, _, h3] = &mut self.hist;
                    (&*h0, h3)
                };
                let (left, right) = (self.model.left.position(t1), self.model.right.position(t1));
                // a_n becomes the level before: swap the buffers rather than copy.
                std::mem::swap(&mut st.a, &mut st.a_prev);
                for i in 0..=n {
                    let xn1 = if i == 0 {
                        left
                    } else if i == n {
                        right
                    } else {
                        (self.w[i] - x[i] * k.c.alpha_f) * k.inv_af1
                    };
                    let (v, a) = (self.vel[i], st.a_prev[i]);
                    let a_new = (xn1 - x[i] - v * dt - a * k.dt2_half_minus_beta) * k.inv_bdt2;
                    let v_new = v + (a * (1.0 - k.c.gamma) + a_new * k.c.gamma) * dt;
                    st.a[i] = a_new;
                    self.vel[i] = v_new;
                    self.w[i] = xn1;
                    // The next step's history terms and predictor while the node is at hand;
                    // the predictor goes to the buffer that becomes the iterate once the
                    // levels rotate.
                    (self.cin[i], self.vh[i], next[i]) = k.prepare(xn1, v_new, a_new, a);
                }
                self.prepared = Some(level + 1);
                // Stretch of the new level and flux of its end cells (elastic + viscous with
                // v_{n+1}), loads at t_{n+1}, for the diagnostics and the energy budget.
                self.set_loads(level, t1);
                let d0 = Disc { mass: 0.0, kb: 0.0, ..self.disc };
                evaluate(&d0, &self.w, &self.cin, &self.vel, &self.loads, &mut self.eval, Want::Stretch);
            }
        }
    }

    /// History terms of the inertia (Eq. 22) and of the BDF3 velocity for the next level.
    fn prepare_history_terms(&mut self) {
        let inv_dt2 = 1.0 / (self.dt * self.dt);
        let inv_dt = 1.0 / self.dt;
        let [h0, h1, h2, h3] = &self.hist;
        for i in 0..=self.disc.n {
            self.cin[i] = (h0[i] * ETA[1] + h1[i] * ETA[2] + h2[i] * ETA[3] + h3[i] * ETA[4]) * inv_dt2;
            self.vh[i] = (h0[i] * BDF3[1] + h1[i] * BDF3[2] + h2[i] * BDF3[3]) * inv_dt;
        }
    }

    /// Smallest stretch of the two cells around `node` in the last accepted level (the
    /// state the failing step started from: the iterate itself may have blown up).
    fn worst_stretch_near(&self, node: usize) -> f64 {
        let n = self.disc.n;
        let h = &self.hist[0];
        let cell = |j: usize| (h[j + 1] - h[j]).norm() * self.disc.inv_ds;
        let a = node.saturating_sub(1).min(n - 1);
        let b = node.min(n - 1);
        cell(a).min(cell(b))
    }

    fn solve_rk(
        &mut self,
        level: u64,
        t1: f64,
        alpha: [f64; 4],
        dt_star: PseudoStep,
    ) -> Result<(u32, u32, f64, Option<f64>), StepError> {
        let d = self.disc;
        let n = d.n;
        // The wave-speed range of the predictor gives the spectral bounds: the automatic dt*
        // needs them, and a divergence message quotes them.
        let mut rho =
            evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::WaveSpeeds);
        let mut evals = 1u32;
        let (lo, hi) = spectral_bounds_for(d.mass, d.kb, d.ds, d.mu, self.eval.c2_min, self.eval.c2_max);
        // The follower pressure adds an antisymmetric part of norm <= |p|/dS.
        let im = match self.loads.pressure {
            Some((p0, p1)) => self.loads.p[p0..=p1].iter().fold(0.0f64, |m, p| m.max(p.abs())) * d.inv_ds,
            None => 0.0,
        };
        // A compressed state can push the Gershgorin lower bound below zero; the bound is
        // pessimistic, so keep a positive floor and let the iteration report divergence if
        // the operator really is indefinite.
        let auto = || optimal_pseudo_step_complex(&alpha, lo.max(0.05 * d.mass), hi, im).0;
        let dts = match dt_star {
            PseudoStep::Fixed(v) => v,
            PseudoStep::Auto => auto(),
        };
        self.residuals.push(rho);
        let rho_first = rho;
        let mut it = 0u32;
        loop {
            if rho <= self.opts.tol {
                return Ok((it, evals, rho, Some(dts)));
            }
            if !rho.is_finite() || rho > 1e6 * rho_first.max(self.opts.tol) {
                return Err(StepError::Diverged {
                    step: level,
                    time: t1,
                    solver: "rk4",
                    iteration: it,
                    residual: rho,
                    node: self.eval.worst_node(),
                    stretch: self.worst_stretch_near(self.eval.worst_node()),
                    hint: match dt_star {
                        PseudoStep::Fixed(v) => format!(
                            "the pinned --dt-star {v:.3e} leaves the pseudo-time stability region of \
                             this step's operator (spectrum [{lo:.3e}, {hi:.3e}], optimal dt* {:.3e}); \
                             omit --dt-star for the automatic choice",
                            auto()
                        ),
                        PseudoStep::Auto => format!(
                            "no pseudo-time step converges for this operator (spectrum [{lo:.3e}, {hi:.3e}], \
                             smallest squared wave speed {:.3}, pressure part {im:.3e}: compression or a \
                             large Courant number); use --inner newton",
                            self.eval.c2_min
                        ),
                    },
                });
            }
            if it >= self.opts.max_iter {
                return Err(StepError::NotConverged {
                    step: level,
                    time: t1,
                    solver: "rk4",
                    iterations: it,
                    residual: rho,
                    tol: self.opts.tol,
                    node: self.eval.worst_node(),
                    stretch: self.worst_stretch_near(self.eval.worst_node()),
                });
            }
            // One multistage cycle: W_k = W_0 - alpha_k dt* R(W_{k-1}).
            self.rk_base.copy_from_slice(&self.w);
            for (k, &a) in alpha.iter().enumerate() {
                if k > 0 {
                    evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
                    evals += 1;
                }
                let c = a * dts;
                for i in 1..n {
                    self.w[i] = self.rk_base[i] - self.eval.res[i] * c;
                }
            }
            it += 1;
            rho = evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
            evals += 1;
            self.residuals.push(rho);
        }
    }

    fn solve_newton(&mut self, level: u64, t1: f64) -> Result<(u32, u32, f64, Option<f64>), StepError> {
        let d = self.disc;
        let n = d.n;
        let mut rho = evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
        let mut evals = 1u32;
        self.residuals.push(rho);
        let rho_first = rho;
        let mut it = 0u32;
        loop {
            if rho <= self.opts.tol {
                return Ok((it, evals, rho, None));
            }
            if !rho.is_finite() || rho > 1e6 * rho_first.max(self.opts.tol) {
                return Err(StepError::Diverged {
                    step: level,
                    time: t1,
                    solver: "newton",
                    iteration: it,
                    residual: rho,
                    node: self.eval.worst_node(),
                    stretch: self.worst_stretch_near(self.eval.worst_node()),
                    hint: if self.worst_stretch_near(self.eval.worst_node()) < 1e-3 {
                        "a cell has collapsed to (nearly) zero length: the tension direction r_S/lam is \
                         undefined there"
                            .to_string()
                    } else {
                        "Newton left its convergence basin; try a smaller --dt".to_string()
                    },
                });
            }
            if it >= self.opts.max_iter {
                return Err(StepError::NotConverged {
                    step: level,
                    time: t1,
                    solver: "newton",
                    iterations: it,
                    residual: rho,
                    tol: self.opts.tol,
                    node: self.eval.worst_node(),
                    stretch: self.worst_stretch_near(self.eval.worst_node()),
                });
            }
            assemble_jacobian(&d, &self.w, &self.eval.lam, &self.loads, &mut self.jac);
            for i in 1..n {
                self.delta[i - 1] = self.eval.res[i];
            }
            if let Err(e) =
                self.bt.factor_solve(&self.jac.diag, &self.jac.lower, &self.jac.upper, &mut self.delta)
            {
                let node = e.row + 1;
                return Err(StepError::SingularJacobian {
                    step: level,
                    time: t1,
                    node,
                    stretch: self.worst_stretch_near(node),
                });
            }
            for i in 1..n {
                self.w[i] -= self.delta[i - 1];
            }
            it += 1;
            let rho_old = rho;
            rho = evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
            evals += 1;
            // Backtracking: far from the solution (large steps, strong nonlinearity) a full
            // Newton step can increase the residual; halve it (up to 6 times) until it does not.
            // (NaN counts as not smaller: a non-finite trial step is also backed off.)
            let mut frac = 1.0;
            while rho.partial_cmp(&rho_old) != Some(std::cmp::Ordering::Less) && frac > 1.0 / 64.0 {
                frac *= 0.5;
                for i in 1..n {
                    self.w[i] += self.delta[i - 1] * frac;
                }
                rho = evaluate(&d, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
                evals += 1;
            }
            self.residuals.push(rho);
        }
    }

    /// Replaces the inner solver options (the next steps use them).
    pub fn set_inner(&mut self, opts: InnerOptions) {
        self.opts = opts;
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.disc.n
    }
    /// Cell length dS.
    pub fn ds(&self) -> f64 {
        self.disc.ds
    }
    /// Time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }
    /// Time of the newest accepted level.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }
    /// Positions of the newest accepted level (N+1 nodes).
    pub fn positions(&self) -> &[V2] {
        &self.hist[0]
    }
    /// Velocities of the newest accepted level (BDF3 of the positions).
    pub fn velocities(&self) -> &[V2] {
        &self.vel
    }
    /// The four levels the next step uses, newest first (enough to restart exactly).
    pub fn history(&self) -> &[Vec<V2>; 4] {
        &self.hist
    }
    /// Cell stretches of the newest accepted level.
    pub fn stretch(&self) -> &[f64] {
        &self.stretch
    }
    /// Position-equivalent residual after each inner iteration of the last step
    /// (index 0: the predictor).
    pub fn residual_history(&self) -> &[f64] {
        &self.residuals
    }
    /// Energies and budget of the newest level.
    pub fn energy(&self) -> EnergySnapshot {
        self.budget.snapshot()
    }
    /// Loop events detected by the last step.
    pub fn loop_events(&self) -> &[LoopEvent] {
        self.loops.as_ref().map(|t| t.events.as_slice()).unwrap_or(&[])
    }
    /// The loop tracker, when loop detection is on.
    pub fn loop_tracker(&self) -> Option<&LoopTracker> {
        self.loops.as_ref()
    }
    /// Statistics of the last step.
    pub fn last_stats(&self) -> Option<&StepStats> {
        self.last.as_ref()
    }
    /// Total residual evaluations so far.
    pub fn total_residual_evals(&self) -> u64 {
        self.total_residual_evals
    }
    /// Total inner iterations so far.
    pub fn total_inner_iterations(&self) -> u64 {
        self.total_inner_iterations
    }
    /// The model.
    pub fn model(&self) -> &CableModel {
        &self.model
    }

    /// Micro-benchmark hook: sets up the next step's system (history terms, predictor,
    /// loads) without solving it.
    pub fn bench_prepare(&mut self) {
        self.prepare_step(self.step + 1);
    }

    /// Micro-benchmark hook: one residual evaluation at the prepared predictor.
    pub fn bench_residual(&mut self) -> f64 {
        evaluate(&self.disc, &self.w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual)
    }

    /// Micro-benchmark hook: the Newton matrix at the last evaluated iterate.
    pub fn bench_assemble(&mut self) {
        assemble_jacobian(&self.disc, &self.w, &self.eval.lam, &self.loads, &mut self.jac);
    }

    /// Micro-benchmark hook: the twisted block factorisation of the assembled matrix.
    pub fn bench_factor(&mut self) -> bool {
        self.bt.factor(&self.jac.diag, &self.jac.lower, &self.jac.upper).is_ok()
    }

    /// Micro-benchmark hook: the forward and back substitutions with the last factorisation,
    /// on the last residual.
    pub fn bench_substitute(&mut self) -> f64 {
        for i in 1..self.disc.n {
            self.delta[i - 1] = self.eval.res[i];
        }
        self.bt.solve(&self.jac.lower, &self.jac.upper, &mut self.delta);
        self.delta[0].x
    }

    /// The time integrator.
    pub fn scheme(&self) -> TimeScheme {
        self.scheme
    }

    /// Residual of the next step's implicit system at an arbitrary iterate `w` (N+1 nodes), with
    /// the exact block-tridiagonal Jacobian as dense rows: for tests (Jacobian against
    /// finite differences) and tools.  Does not advance the state.
    pub fn probe_next_residual(&mut self, w: &[V2]) -> (Vec<V2>, nalgebra::DMatrix<f64>) {
        let d = self.disc;
        let n = d.n;
        let level = self.step + 1;
        self.prepare_step(level);
        evaluate(&d, w, &self.cin, &self.vh, &self.loads, &mut self.eval, Want::Residual);
        assemble_jacobian(&d, w, &self.eval.lam, &self.loads, &mut self.jac);
        let m = n - 1;
        let mut jac = nalgebra::DMatrix::<f64>::zeros(2 * m, 2 * m);
        for u in 0..m {
            jac.view_mut((2 * u, 2 * u), (2, 2)).copy_from(&self.jac.diag[u]);
            if u > 0 {
                jac.view_mut((2 * u, 2 * u - 2), (2, 2)).copy_from(&self.jac.lower[u]);
            }
            if u + 1 < m {
                jac.view_mut((2 * u, 2 * u + 2), (2, 2)).copy_from(&self.jac.upper[u]);
            }
        }
        (self.eval.res[1..n].to_vec(), jac)
    }
}
