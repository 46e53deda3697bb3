//! The [`Stepper`]: advances a [`Problem`] one step at a time with the chosen time scheme
//! and inner solver, keeping the levels, the energy budget and the loop tracker.  It only
//! composes: the residual and Jacobian are in [`crate::system`], the schemes in
//! [`crate::scheme`], the inner solvers in [`crate::inner`].  No I/O here.

// Node loops over parallel arrays.
#![allow(clippy::needless_range_loop)]

use crate::energy::{level_powers, EnergyBudget, EnergySnapshot, VelocitySums};
use crate::inner::{self, InnerFailure, InnerOptions, InnerSolver, RkSpectrum, Workspace};
use crate::loops::{LoopEvent, LoopTracker};
use crate::model::{CableModel, V2};
use crate::scheme::leapfrog::{self, LeapfrogState};
use crate::scheme::{alpha::AlphaState, paper, TimeScheme};
use crate::system::{Disc, ImplicitSystem, Want};

mod adaptive;
mod estimate;
mod types;
use adaptive::Adapt;
pub use types::{
    stretch_range, AdaptiveOptions, ControllerState, InitialHistory, Problem, ProblemError, Restart,
    RestartMismatch, StepError, StepStats,
};

/// The state a time scheme carries besides the levels: nothing for the paper's scheme, the
/// acceleration for generalized-alpha and the leapfrog.
#[derive(Debug, Clone)]
enum SchemeState {
    Paper,
    Alpha(AlphaState),
    Leapfrog(LeapfrogState),
}

/// Advances the scheme one step at a time; owns the state, its history and every workspace
/// (nothing is allocated per step).
#[derive(Clone)]
pub struct Stepper {
    model: CableModel,
    sys: ImplicitSystem,
    /// The step size: the spacing of the levels in `hist`.
    dt: f64,
    opts: InnerOptions,
    step: u64,
    /// Time of the newest accepted level.
    time: f64,
    /// Length of the last step (the energy quadrature's ratio); `dt` before the first.
    dt_prev: f64,
    /// The step size was changed by hand ([`Stepper::set_dt`]): times are sums of steps.
    varied: bool,
    /// An adaptive run's controller and the copies a rejected step restores.
    adapt: Option<Box<Adapt>>,
    /// `hist[k]` = W^{n-k}.
    hist: [Vec<V2>; 4],
    /// Current iterate / accepted new level.
    w: Vec<V2>,
    /// Velocity of the newest accepted level.
    vel: Vec<V2>,
    work: Workspace,
    residuals: Vec<f64>,
    budget: EnergyBudget,
    scheme: SchemeState,
    loops: Option<LoopTracker>,
    last: Option<StepStats>,
    /// The paper's scheme: `W^n - 4 W^{n-1} + 6 W^{n-2} - 4 W^{n-3} + W^{n-4}` of the newest
    /// level `n`, when known (from rest it is zero; from given levels, known after the first
    /// step); its change over a step is the fifth difference the error estimate needs.
    fourth_diff: Option<Vec<V2>>,
    /// Stretch of each cell of the newest accepted level.
    stretch: Vec<f64>,
    /// Smallest stretch, its cell, and the largest stretch of the newest level.
    stretch_range: (f64, usize, f64),
    total_residual_evals: u64,
    total_inner_iterations: u64,
    /// The energies of the initial level.
    initial_energy: EnergySnapshot,
}

impl std::fmt::Debug for Stepper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stepper")
            .field("model", &self.model)
            .field("cells", &self.sys.disc.n)
            .field("dt", &self.dt)
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

/// The grid and residual constants of `problem`.
pub(crate) fn disc(problem: &Problem) -> Disc {
    let n = problem.cells;
    // Residual `mass w + cin - L(w, kb w + vh)`: the paper's scheme solves for W^{n+1};
    // generalized-alpha for the intermediate configuration y = x_{n+1-alpha_f}, whose
    // acceleration and velocity are linear in y with these slopes.
    let (mass, kb) = problem.scheme.residual_slopes(problem.dt);
    Disc {
        n,
        ds: 1.0 / n as f64,
        inv_ds: n as f64,
        mass,
        kb,
        rho_scale: 1.0 / mass,
        mu: problem.model.mu,
        law: problem.model.law,
        lo: if problem.model.left.is_free() { 0 } else { 1 },
        hi: if problem.model.right.is_free() { n } else { n - 1 },
    }
}

/// The leapfrog's stability limit for the first step of `problem` (from its initial
/// positions' stretches and the loads of step 1 at its `dt`), what a stepper's
/// [`Stepper::stable_dt`] gives before its first step, without building one (`--courant`
/// asks for it before the run's stepper exists).
pub fn first_step_limit(problem: &Problem) -> f64 {
    let d = disc(problem);
    let x0 = match &problem.initial {
        InitialHistory::Rest(p) => p,
        InitialHistory::Levels(l) => &l[0],
    };
    let mut lam = vec![1.0; d.n];
    crate::system::stretches(&d, x0, &mut lam);
    let c2_max = leapfrog::level_wave_speed_sq(d.law, &lam);
    let mut sys = ImplicitSystem::new(d, problem.model.forcing.is_some());
    sys.set_loads(&problem.model, 1, problem.dt);
    leapfrog::limit(c2_max, problem.model.mu, &sys).0
}

impl Stepper {
    /// Builds the stepper of `problem`.  The physics is assumed validated (a scene file's
    /// check in `cablesim-scenes` validates a scene before it builds one); this refuses what
    /// no stepper can be built for: fewer than two cells, a step that is not finite and
    /// positive, initial levels of the wrong size or with a position that is not finite.
    pub fn new(problem: Problem, opts: InnerOptions, detect_loops: bool) -> Result<Self, ProblemError> {
        let n = problem.cells;
        let dt = problem.dt;
        if n < 2 {
            return Err(ProblemError::Cells(n));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ProblemError::Step(dt));
        }
        let levels: &[Vec<V2>] = match &problem.initial {
            InitialHistory::Rest(p) => std::slice::from_ref(p),
            InitialHistory::Levels(l) => l,
        };
        for (level, h) in levels.iter().enumerate() {
            if h.len() != n + 1 {
                return Err(ProblemError::Nodes { level, nodes: h.len(), expected: n + 1 });
            }
            if let Some((node, p)) = h.iter().enumerate().find(|(_, p)| !(p.x.is_finite() && p.y.is_finite()))
            {
                return Err(ProblemError::NotFinite { level, node, x: p.x, y: p.y });
            }
        }
        let ds = 1.0 / n as f64;
        let disc = disc(&problem);
        let adapt = problem.adaptive.clone().map(|o| Box::new(Adapt::new(o, dt, n)));
        let at_rest = matches!(problem.initial, InitialHistory::Rest(_));
        let hist = match problem.initial {
            InitialHistory::Rest(p) => [p.clone(), p.clone(), p.clone(), p],
            InitialHistory::Levels(l) => l,
        };
        let sys = ImplicitSystem::new(disc, problem.model.forcing.is_some());
        let mut s = Stepper {
            model: problem.model,
            sys,
            dt,
            opts,
            step: 0,
            time: 0.0,
            dt_prev: dt,
            varied: false,
            adapt,
            w: hist[0].clone(),
            hist,
            vel: vec![V2::zeros(); n + 1],
            // Sized by the first inner solve: the explicit leapfrog has none.
            work: Workspace::empty(),
            residuals: Vec::with_capacity(64),
            budget: EnergyBudget::default(),
            scheme: SchemeState::Paper,
            loops: detect_loops.then(LoopTracker::default),
            last: None,
            fourth_diff: None,
            stretch: vec![1.0; n],
            stretch_range: (1.0, 0, 1.0),
            total_residual_evals: 0,
            total_inner_iterations: 0,
            initial_energy: EnergySnapshot::default(),
        };
        // At rest the history is constant for all t <= 0: its fourth difference is zero.
        if at_rest && matches!(problem.scheme, TimeScheme::Paper) {
            s.fourth_diff = Some(vec![V2::zeros(); n + 1]);
        }
        // Level-0 diagnostics: velocity of W^0 from W^{-1..-3} (exact from rest), flux at
        // W^0, loads at t = 0; the history term of the inertia is zero here.
        paper::level_velocity(&s.hist, dt, &mut s.vel);
        s.sys.set_loads(&s.model, 0, 0.0);
        let w0 = s.hist[0].clone();
        s.sys.forces(&w0, &s.vel, Want::Residual);
        match problem.scheme {
            TimeScheme::Paper => {}
            TimeScheme::GeneralizedAlpha { rho_inf } => {
                s.scheme = SchemeState::Alpha(AlphaState::start(rho_inf, &s.sys.eval.res, &s.model))
            }
            TimeScheme::Leapfrog => {
                s.scheme =
                    SchemeState::Leapfrog(LeapfrogState::start(&s.sys.eval.res, &s.model, &s.sys.eval.lam))
            }
        }
        s.w = w0;
        let (powers, range) = level_powers(&s.sys, &s.w, &s.vel, None);
        s.stretch_range = range;
        s.budget.start(powers);
        s.initial_energy = s.budget.snapshot();
        if let Some(t) = &mut s.loops {
            t.update(0, 0.0, &s.w, ds, &s.sys.eval.lam);
        }
        s.stretch.clone_from(&s.sys.eval.lam);
        Ok(s)
    }

    /// The state to restart from at the current level (with [`Stepper::history`],
    /// [`Stepper::velocities`] and [`Stepper::stretch`]).
    pub fn restart(&self) -> Restart {
        Restart {
            step: self.step,
            acceleration: match &self.scheme {
                SchemeState::Paper => None,
                SchemeState::Alpha(a) => Some(a.accelerations()),
                SchemeState::Leapfrog(l) => Some(l.accelerations()),
            },
            budget: self.budget.clone(),
            initial_energy: self.initial_energy,
            loops: self.loops.as_ref().map(LoopTracker::state),
            last: self.last,
            stretch_range: self.stretch_range,
            total_residual_evals: self.total_residual_evals,
            total_inner_iterations: self.total_inner_iterations,
            jacobian: self.work.newton.base().cloned(),
            fourth_difference: self.fourth_diff.clone(),
            controller: self.controller(),
        }
    }

    /// The stepper of `problem` continued from a restart point: its four levels (newest
    /// first), the newest level's velocities and stretches, and the rest of its state.  The
    /// steps that follow are bit for bit those the stepper that wrote the restart would have
    /// taken.  Refused if the arrays or the scheme's state do not fit the problem (the
    /// restart itself is assumed checked against its own figures by the reader).
    pub fn restore(
        problem: Problem,
        opts: InnerOptions,
        levels: [Vec<V2>; 4],
        velocities: Vec<V2>,
        stretch: Vec<f64>,
        r: Restart,
    ) -> Result<Self, RestartMismatch> {
        let n = problem.cells;
        let bad = |what: String| Err(RestartMismatch(what));
        if levels.iter().any(|l| l.len() != n + 1) || velocities.len() != n + 1 || stretch.len() != n {
            return bad(format!(
                "levels of {:?} nodes, {} velocities, {} stretches for {n} cells",
                levels.iter().map(Vec::len).collect::<Vec<_>>(),
                velocities.len(),
                stretch.len()
            ));
        }
        let carries = !matches!(problem.scheme, TimeScheme::Paper);
        match &r.acceleration {
            Some((a, b)) if carries && (a.len() != n + 1 || b.len() != n + 1) => {
                return bad(format!("accelerations of {} and {} nodes for {n} cells", a.len(), b.len()))
            }
            Some(_) if !carries => return bad("accelerations for the paper's scheme".into()),
            None if carries => return bad(format!("no accelerations for {}", problem.scheme.name())),
            _ => {}
        }
        if let Some(l) = &r.loops {
            l.check(n).map_err(RestartMismatch)?;
        }
        match &r.fourth_difference {
            Some(d) if carries || d.len() != n + 1 => {
                return bad(format!(
                    "a fourth difference of {} nodes for {} and {n} cells",
                    d.len(),
                    problem.scheme.name()
                ))
            }
            _ => {}
        }
        if r.last.is_some_and(|st| st.step != r.step) || (r.step > 0) != r.last.is_some() {
            return bad(format!("step {} with the last step's figures {:?}", r.step, r.last.map(|s| s.step)));
        }
        if r.controller.is_none() && problem.adaptive.is_some() {
            return bad("no step controller for a run with adaptive steps".into());
        }
        // The levels' spacing: an adaptive run's last step (its first step's before any).
        let spacing = match r.controller {
            Some(c) if c.dt_last > 0.0 => c.dt_last,
            _ => problem.dt,
        };
        let detect_loops = r.loops.is_some();
        let restored = Problem { initial: InitialHistory::Levels(levels), dt: spacing, ..problem };
        let mut s = Stepper::new(restored, opts, detect_loops).map_err(|e| RestartMismatch(e.to_string()))?;
        match (&mut s.scheme, r.acceleration) {
            (SchemeState::Alpha(st), Some((a, a_prev))) => st.restore(a, a_prev),
            (SchemeState::Leapfrog(st), Some((a, a_prev))) => st.restore(a, a_prev, s.model.law, &stretch),
            _ => {}
        }
        s.step = r.step;
        match (&mut s.adapt, r.controller) {
            (Some(a), Some(c)) => {
                a.state = c;
                s.time = c.time;
            }
            (None, Some(c)) => {
                s.varied = true;
                s.time = c.time;
            }
            _ => s.time = r.step as f64 * s.dt,
        }
        s.dt_prev = s.dt;
        s.w.clone_from(&s.hist[0]);
        s.vel = velocities;
        s.stretch = stretch;
        s.stretch_range = r.stretch_range;
        s.budget = r.budget;
        s.initial_energy = r.initial_energy;
        s.loops = r.loops.map(LoopTracker::from_state);
        s.last = r.last;
        s.fourth_diff = r.fourth_difference;
        s.total_residual_evals = r.total_residual_evals;
        s.total_inner_iterations = r.total_inner_iterations;
        if let Some(base) = r.jacobian {
            let lagged = matches!(s.opts.solver, InnerSolver::Newton { jacobian_age } if jacobian_age > 0);
            if !lagged || base.level > r.step {
                return bad(format!(
                    "a Newton matrix of level {} at step {} for the {} inner solver",
                    base.level,
                    r.step,
                    s.opts.solver.label()
                ));
            }
            s.work.fit(&s.sys);
            // The loads of that level, at the time its system took them (prepare_step; an
            // archive from before adaptive steps does not say: the level's at the fixed step).
            let level_time = base.level as f64 * s.dt;
            let t = match &s.scheme {
                _ if !base.time.is_nan() => base.time,
                SchemeState::Alpha(st) => st.load_time(level_time, s.dt),
                SchemeState::Paper | SchemeState::Leapfrog(_) => level_time,
            };
            s.work.newton.rebuild(&mut s.sys, &s.model, t, base).map_err(RestartMismatch)?;
        }
        Ok(s)
    }

    /// The energies of the initial level.
    pub fn initial_energy(&self) -> EnergySnapshot {
        self.initial_energy
    }

    /// Advances one step (an adaptive run: one accepted step, after the rejected attempts
    /// it took).  On error the state is left at the last accepted level.
    pub fn step(&mut self) -> Result<StepStats, StepError> {
        if self.adapt.is_some() {
            return self.step_adaptive();
        }
        let level = self.step + 1;
        let t1 = self.next_time();
        let (st, sums) = self.attempt(level, t1)?;
        Ok(self.commit(level, t1, st, sums, None))
    }

    /// Changes the step size for the steps that follow (a driver's own step control; an
    /// adaptive run's controller does this itself).  The paper's scheme re-spaces its history
    /// to the new step (the quartic through its five newest levels: an error of the order of
    /// its own local error), generalized-alpha and the leapfrog simply take it.  Times are
    /// then the sums of the steps.  Refused: a step that is not finite and positive.
    pub fn set_dt(&mut self, dt: f64) -> Result<(), ProblemError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ProblemError::Step(dt));
        }
        if dt != self.dt {
            self.varied = true;
            self.resize(dt);
        }
        Ok(())
    }

    /// Computes the new level of step `level` (to time `t1`, of length `self.dt`) into `w`
    /// and `vel` without accepting it: the levels, the budget, the loops and the stretches of
    /// the newest level are untouched.
    fn attempt(
        &mut self,
        level: u64,
        t1: f64,
    ) -> Result<(inner::InnerStats, Option<VelocitySums>), StepError> {
        self.residuals.clear();
        // The leapfrog's step and the paper's scheme's finish also return the new level's
        // velocity sums (`level_powers`).
        if let SchemeState::Leapfrog(lf) = &mut self.scheme {
            // One force evaluation, no inner solve: no iterations, no residual history.
            let x = &self.hist[0];
            let stepped =
                lf.step(level, t1, self.dt, &self.model, x, &mut self.vel, &mut self.sys, &mut self.w);
            let sums = stepped.map_err(|e| self.unstable(e, level, t1))?;
            Ok((
                inner::InnerStats { iterations: 0, residual_evals: 1, residual: 0.0, dt_star: None },
                Some(sums),
            ))
        } else {
            self.prepare_step(level, t1);
            let solved = inner::solve(
                &self.opts,
                &mut self.sys,
                level,
                &mut self.w,
                &mut self.work,
                &mut self.residuals,
            );
            let st = solved.map_err(|f| self.step_error(f, level, t1))?;
            let sums = self.finish_level(level, t1);
            Ok((st, sums))
        }
    }

    /// Accepts the level [`Self::attempt`] computed: the budget, the levels, the loops, the
    /// stretches and the error estimate (`estimated`: already made, by an adaptive step's
    /// acceptance test).
    fn commit(
        &mut self,
        level: u64,
        t1: f64,
        st: inner::InnerStats,
        sums: Option<VelocitySums>,
        estimated: Option<Option<f64>>,
    ) -> StepStats {
        self.total_residual_evals += st.residual_evals as u64;
        self.total_inner_iterations += st.iterations as u64;

        let (powers, (lmin, at, lmax)) = level_powers(&self.sys, &self.w, &self.vel, sums);
        self.stretch_range = (lmin, at, lmax);
        let energy = self.budget.advance_after(self.dt, self.dt_prev, powers);
        self.dt_prev = self.dt;
        // Accept: rotate the history so hist[0] = W^{n+1}; `w` takes the oldest buffer.
        self.hist.rotate_right(1);
        std::mem::swap(&mut self.hist[0], &mut self.w);
        self.step = level;
        self.time = t1;
        let loops = match &mut self.loops {
            Some(tr) => {
                tr.update(level, t1, &self.hist[0], self.sys.disc.ds, &self.sys.eval.lam);
                tr.count()
            }
            None => 0,
        };
        // The accepted level keeps its stretches: the next evaluation (of a step that may
        // fail, or of a probe) overwrites the scratch ones.  A swap, not a copy: every
        // evaluation rewrites all of `eval.lam`.
        std::mem::swap(&mut self.stretch, &mut self.sys.eval.lam);
        let error_estimate = estimated.unwrap_or_else(|| self.estimate_local_error());
        let stats = StepStats {
            step: level,
            time: t1,
            dt: self.dt,
            rejected: 0,
            inner_iterations: st.iterations,
            residual_evals: st.residual_evals,
            final_residual: st.residual,
            dt_star: st.dt_star,
            lambda_min: lmin,
            lambda_min_cell: at,
            lambda_max: lmax,
            energy,
            loops,
            error_estimate,
        };
        self.last = Some(stats);
        stats
    }

    /// The time of the next level at the current step size.
    fn next_time(&self) -> f64 {
        if self.adapt.is_some() || self.varied {
            self.time + self.dt
        } else {
            (self.step + 1) as f64 * self.dt
        }
    }

    /// Sets up the residual of the next level: history terms, predictor, prescribed ends,
    /// loads.
    fn prepare_step(&mut self, level: u64, t1: f64) {
        let n = self.sys.disc.n;
        let dt = self.dt;
        match &mut self.scheme {
            SchemeState::Paper => {
                paper::prepare(&mut self.sys, &self.hist, &mut self.w, dt);
                // Prescribed ends; a free end keeps its predictor.
                if !self.model.left.is_free() {
                    self.w[0] = self.model.left.position(t1);
                }
                if !self.model.right.is_free() {
                    self.w[n] = self.model.right.position(t1);
                }
                self.sys.set_loads(&self.model, level, t1);
            }
            SchemeState::Leapfrog(_) => {
                // No implicit system: its "predictor" is the newest level (only the probes and
                // the micro-benchmarks set a leapfrog step up this way).
                self.w.clone_from(&self.hist[0]);
                self.sys.set_loads(&self.model, level, t1);
            }
            SchemeState::Alpha(st) => {
                let t_af = st.prepare(
                    level,
                    t1,
                    dt,
                    &self.model,
                    &self.hist[0],
                    &self.vel,
                    &mut self.sys,
                    &mut self.w,
                );
                self.sys.set_loads(&self.model, level, t_af);
            }
        }
    }

    /// Turns the converged unknown into the new level in `w`, with its velocities in `vel`
    /// and (for generalized-alpha) the flux and stretch of the new level re-evaluated; the
    /// velocity sums of the level when the scheme added them on the way.
    fn finish_level(&mut self, level: u64, t1: f64) -> Option<VelocitySums> {
        match &mut self.scheme {
            SchemeState::Paper => Some(paper::finish(&self.sys, &self.w, &mut self.vel)),
            // The leapfrog's step finishes its level itself.
            SchemeState::Leapfrog(_) => None,
            SchemeState::Alpha(st) => {
                let (x, next) = {
                    let [h0, _, _, h3] = &mut self.hist;
                    (&*h0, h3)
                };
                st.finish(
                    level,
                    t1,
                    self.dt,
                    &self.model,
                    x,
                    next,
                    &mut self.sys,
                    &mut self.w,
                    &mut self.vel,
                );
                // Stretch of the new level and flux of its end cells (elastic + viscous with
                // v_{n+1}), loads at t_{n+1}, for the diagnostics and the energy budget.
                self.sys.set_loads(&self.model, level, t1);
                self.sys.forces(&self.w, &self.vel, Want::Stretch);
                None
            }
        }
    }

    /// The step error of a step above the leapfrog's limit: the limit and where the fastest
    /// wave is.
    fn unstable(&self, e: leapfrog::Exceeded, step: u64, time: f64) -> StepError {
        let (cell, _) = leapfrog::fastest_cell(self.model.law, &self.stretch);
        StepError::Unstable {
            step,
            time,
            dt: self.dt,
            limit: e.limit,
            c_max: e.c2_max.max(0.0).sqrt(),
            cell,
            stretch: self.stretch[cell],
            elastic_limit: e.elastic_limit,
            viscous_limit: e.viscous_limit,
            p_max: e.p_max,
        }
    }

    /// Turns the leapfrog's stability guard off or on (off only to measure the limit: a
    /// step above it then goes ahead).  No effect for the implicit schemes.
    pub fn set_stability_guard(&mut self, on: bool) {
        if let SchemeState::Leapfrog(l) = &mut self.scheme {
            l.set_guard(on);
        }
    }

    /// The leapfrog's stability limit for the next step from the newest level (`None` for
    /// the implicit schemes).
    pub fn stable_dt(&mut self) -> Option<f64> {
        let level = self.step + 1;
        let t1 = self.next_time();
        match &self.scheme {
            SchemeState::Leapfrog(l) => {
                self.sys.set_loads(&self.model, level, t1);
                Some(l.limit(self.model.mu, &self.sys).0)
            }
            _ => None,
        }
    }

    /// The step error of an inner failure: where, when, and the stretch there.
    fn step_error(&self, f: InnerFailure, step: u64, time: f64) -> StepError {
        let solver = self.opts.solver.name();
        match f {
            InnerFailure::NotConverged { iterations, residual, node } => StepError::NotConverged {
                step,
                time,
                solver,
                iterations,
                residual,
                tol: self.opts.tol,
                node,
                stretch: self.worst_stretch_near(node),
            },
            InnerFailure::Diverged { iteration, residual, node, rk } => {
                let stretch = self.worst_stretch_near(node);
                StepError::Diverged {
                    step,
                    time,
                    solver,
                    iteration,
                    residual,
                    node,
                    stretch,
                    hint: match rk {
                        Some(sp) => rk_hint(&sp),
                        None if stretch < 1e-3 => "a cell has collapsed to (nearly) zero length: the \
                            tension direction r_S/lam is undefined there"
                            .to_string(),
                        None => "Newton left its convergence basin; try a smaller --dt".to_string(),
                    },
                }
            }
            InnerFailure::Singular { node } => {
                StepError::SingularJacobian { step, time, node, stretch: self.worst_stretch_near(node) }
            }
        }
    }

    /// Smallest stretch of the two cells around `node` in the last accepted level (the
    /// state the failing step started from: the iterate itself may have blown up).
    fn worst_stretch_near(&self, node: usize) -> f64 {
        let n = self.sys.disc.n;
        let h = &self.hist[0];
        let cell = |j: usize| (h[j + 1] - h[j]).norm() * self.sys.disc.inv_ds;
        let a = node.saturating_sub(1).min(n - 1);
        let b = node.min(n - 1);
        cell(a).min(cell(b))
    }
    /// Replaces the inner solver options (the next steps use them).
    pub fn set_inner(&mut self, opts: InnerOptions) {
        self.opts = opts;
        self.work.newton.forget();
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.sys.disc.n
    }
    /// Cell length dS.
    pub fn ds(&self) -> f64 {
        self.sys.disc.ds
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
        self.time
    }
    /// The step controller's state: an adaptive run's, or the time and last step of a run
    /// whose step was changed by hand ([`Self::set_dt`]); `None` for fixed steps.
    pub fn controller(&self) -> Option<ControllerState> {
        let (time, dt_last) = (self.time, if self.step > 0 { self.dt_prev } else { 0.0 });
        match &self.adapt {
            Some(a) => Some(ControllerState { time, dt_last, ..a.state }),
            None if self.varied => {
                Some(ControllerState { time, dt_next: self.dt, dt_last, ..Default::default() })
            }
            None => None,
        }
    }
    /// An adaptive run's options.
    pub fn adaptive(&self) -> Option<&AdaptiveOptions> {
        self.adapt.as_ref().map(|a| &a.opts)
    }
    /// Whether the run has reached its horizon (an adaptive run's `t_end`; a fixed-step run
    /// ends by its step count, which its driver keeps).
    pub fn at_horizon(&self) -> bool {
        self.adapt.as_ref().is_some_and(|a| self.time >= a.opts.t_end)
    }
    /// An estimate of the last step's local error in the positions, the largest over the
    /// nodes (cable lengths); `None` before the first step.  The one-step schemes take it from
    /// the accelerations they carry: generalized-alpha `|beta - 1/6| dt^2 |a_{n+1} - a_n|`,
    /// the leapfrog `dt^2 |a_{n+1} - a_n| / 6` (the Taylor series' `dt^3 x'''` term each
    /// drops).  The paper's formula, `sum eta_j W^{n+1-j} = dt^2 x''(t_{n+1})
    /// - (5/6) dt^5 x^(5) + ...`, errs by `(2/7) dt^5 x^(5)` per step (the `5/6` over
    /// `eta_1 = 35/12`), estimated by `2/7` of the fifth backward difference of the levels
    /// (`None` on its first step from given levels, which lack the level before them).
    pub fn local_error_estimate(&self) -> Option<f64> {
        self.last.and_then(|s| s.error_estimate)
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
        self.loops.as_ref().map(|t| t.events()).unwrap_or(&[])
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

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: sets up the next step's system (history terms, predictor,
    /// loads) without solving it.
    pub fn bench_prepare(&mut self) {
        self.prepare_step(self.step + 1, self.next_time());
    }

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: one residual evaluation at the prepared predictor.
    pub fn bench_residual(&mut self) -> f64 {
        self.sys.residual(&self.w, Want::Residual)
    }

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: the forces of the newest level with its velocities (the
    /// leapfrog's one evaluation per step; the residual rows hold minus the accelerations).
    pub fn bench_forces(&mut self) -> f64 {
        let want = if leapfrog::law_wave_speed_bound(self.model.law).is_some() {
            Want::Forces
        } else {
            Want::WaveSpeeds
        };
        self.sys.forces(&self.hist[0], &self.vel, want);
        self.sys.eval.res[1].x
    }

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: the Newton matrix at the last evaluated iterate.
    pub fn bench_assemble(&mut self) {
        self.work.newton.forget();
        self.sys.assemble(&self.w);
    }

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: the twisted block factorisation of the assembled matrix.
    pub fn bench_factor(&mut self) -> bool {
        self.work.newton.forget();
        self.work.newton.bt.factor(&self.sys.jac.diag, &self.sys.jac.lower, &self.sys.jac.upper).is_ok()
    }

    #[cfg(feature = "bench")]
    /// Micro-benchmark hook: the forward and back substitutions with the last factorisation,
    /// on the last residual.
    pub fn bench_substitute(&mut self) -> f64 {
        self.work.fit(&self.sys);
        let (lo, hi) = (self.sys.disc.lo, self.sys.disc.hi);
        for i in lo..hi + 1 {
            self.work.newton.delta[i - lo] = self.sys.eval.res[i];
        }
        self.work.newton.bt.solve(&self.sys.jac.lower, &self.sys.jac.upper, &mut self.work.newton.delta);
        self.work.newton.delta[0].x
    }

    /// The time integrator.
    pub fn scheme(&self) -> TimeScheme {
        match &self.scheme {
            SchemeState::Paper => TimeScheme::Paper,
            SchemeState::Alpha(st) => TimeScheme::GeneralizedAlpha { rho_inf: st.rho_inf() },
            SchemeState::Leapfrog(_) => TimeScheme::Leapfrog,
        }
    }

    #[cfg(feature = "bench")]
    /// Residual of the next step's implicit system at an arbitrary iterate `w` (N+1 nodes; the
    /// rows of the unknown nodes: interior, and free ends), with
    /// the exact block-tridiagonal Jacobian as dense rows: for tests (Jacobian against
    /// finite differences) and tools.  Does not advance the state.
    pub fn probe_next_residual(&mut self, w: &[V2]) -> (Vec<V2>, nalgebra::DMatrix<f64>) {
        let (lo, hi) = (self.sys.disc.lo, self.sys.disc.hi);
        let level = self.step + 1;
        self.prepare_step(level, self.next_time());
        self.sys.residual(w, Want::Residual);
        // The probe's matrix replaces the one a lagged Newton iteration keeps.
        self.work.newton.forget();
        self.sys.assemble(w);
        let m = self.sys.disc.unknowns();
        let mut jac = nalgebra::DMatrix::<f64>::zeros(2 * m, 2 * m);
        for u in 0..m {
            jac.view_mut((2 * u, 2 * u), (2, 2)).copy_from(&self.sys.jac.diag[u]);
            if u > 0 {
                jac.view_mut((2 * u, 2 * u - 2), (2, 2)).copy_from(&self.sys.jac.lower[u]);
            }
            if u + 1 < m {
                jac.view_mut((2 * u, 2 * u + 2), (2, 2)).copy_from(&self.sys.jac.upper[u]);
            }
        }
        (self.sys.eval.res[lo..=hi].to_vec(), jac)
    }
}

/// The hint of an RK divergence: the pinned pseudo-step outside the stability region, or no
/// pseudo-step converging for the operator.
fn rk_hint(sp: &RkSpectrum) -> String {
    let RkSpectrum { lo, hi, im, c2_min, auto_dt_star, pinned } = *sp;
    match pinned {
        Some(v) => format!(
            "the pinned --dt-star {v:.3e} leaves the pseudo-time stability region of this step's operator \
             (spectrum [{lo:.3e}, {hi:.3e}], optimal dt* {auto_dt_star:.3e}); omit --dt-star for the \
             automatic choice"
        ),
        None => format!(
            "no pseudo-time step converges for this operator (spectrum [{lo:.3e}, {hi:.3e}], smallest \
             squared wave speed {c2_min:.3}, pressure part {im:.3e}: compression or a large Courant \
             number); use --inner newton"
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::VelocitySums;
    use crate::inner::InnerSolver;
    use crate::model::Law;
    use crate::model::{EndMotion, Forcing};
    use std::sync::Arc;

    /// A smooth follower pressure and body force (the core's own stand-in for a manufactured
    /// source term: every term of the model active).
    struct Waves;
    impl Forcing for Waves {
        fn pressure(&self, s: f64, t: f64) -> f64 {
            0.3 * (2.0 * std::f64::consts::PI * s).sin() * (1.0 + t).cos()
        }
        fn body_force(&self, s: f64, t: f64) -> V2 {
            V2::new(0.1 * (3.0 * s + t).sin(), -0.2 * (s - 0.5 * t).cos())
        }
    }

    /// 40 steps with `scheme` of a stretched, viscous, forced cable whose left end moves,
    /// started from a travelling wave's four levels: 101 cells.
    fn forced_stepper(scheme: TimeScheme) -> Stepper {
        let (cells, dt) = (101, 1.0 / 800.0);
        let shape =
            |s: f64, t: f64| V2::new(1.05 * s, 0.05 * (std::f64::consts::PI * s).sin() * (s - t).cos());
        let nodes = |t: f64| -> Vec<V2> { (0..=cells).map(|i| shape(i as f64 / cells as f64, t)).collect() };
        let model = CableModel {
            law: Law::Hooke,
            mu: 1e-3,
            pressure: Vec::new(),
            gravity: None,
            forcing: Some(Arc::new(Waves)),
            left: EndMotion::Path(Arc::new(|t| V2::new(0.0, 0.02 * t.sin()))),
            right: EndMotion::Fixed(V2::new(1.05, 0.0)),
        };
        let levels = [nodes(0.0), nodes(-dt), nodes(-2.0 * dt), nodes(-3.0 * dt)];
        let problem =
            Problem { model, cells, dt, initial: InitialHistory::Levels(levels), scheme, adaptive: None };
        let opts = InnerOptions { solver: InnerSolver::NEWTON, tol: 1e-12, max_iter: 30 };
        Stepper::new(problem, opts, false).expect("a valid problem")
    }

    #[test]
    fn a_problem_no_stepper_can_be_built_for_is_refused_by_name() {
        let opts = InnerOptions { solver: InnerSolver::NEWTON, tol: 1e-12, max_iter: 30 };
        let base = forced_stepper(TimeScheme::Paper);
        let problem = |cells: usize, dt: f64, initial: InitialHistory| Problem {
            model: base.model.clone(),
            cells,
            dt,
            initial,
            scheme: TimeScheme::Paper,
            adaptive: None,
        };
        let line = |n: usize| (0..=n).map(|i| V2::new(i as f64 / n as f64, 0.0)).collect::<Vec<_>>();
        let err = |p: Problem| Stepper::new(p, opts, false).err();
        assert_eq!(err(problem(1, 1e-3, InitialHistory::Rest(line(1)))), Some(ProblemError::Cells(1)));
        assert_eq!(err(problem(8, 0.0, InitialHistory::Rest(line(8)))), Some(ProblemError::Step(0.0)));
        assert!(matches!(
            err(problem(8, f64::NAN, InitialHistory::Rest(line(8)))),
            Some(ProblemError::Step(_))
        ));
        let short = [line(8), line(8), line(7), line(8)];
        assert_eq!(
            err(problem(8, 1e-3, InitialHistory::Levels(short))),
            Some(ProblemError::Nodes { level: 2, nodes: 8, expected: 9 })
        );
        let mut bad = line(8);
        bad[3].y = f64::INFINITY;
        assert!(matches!(
            err(problem(8, 1e-3, InitialHistory::Rest(bad))),
            Some(ProblemError::NotFinite { level: 0, node: 3, .. })
        ));
        assert!(err(problem(8, 1e-3, InitialHistory::Rest(line(8)))).is_none());
    }

    /// Fused velocity sums against [`VelocitySums::of`] of the same velocities: the same terms
    /// in another order (x and y parts left to right, against four interleaved partial
    /// sums): either sum of n positive terms is within (n - 1) eps of the exact one
    /// (relative), so the two within 2 (n - 1) eps; n is at most 2 x 101 parts here.
    fn assert_sums_close(fused: VelocitySums, vel: &[V2]) {
        let separate = VelocitySums::of(vel, true);
        let close = |a: f64, b: f64| (a - b).abs() <= 2.0 * 201.0 * f64::EPSILON * b.abs();
        assert!(close(fused.speed_sq, separate.speed_sq), "{fused:?} vs {separate:?}");
        assert!(close(fused.strain_rate_sq, separate.strain_rate_sq), "{fused:?} vs {separate:?}");
        assert!(separate.speed_sq > 0.0 && separate.strain_rate_sq > 0.0);
    }

    /// The leapfrog's last kick adds up the level's velocity sums (x and y parts left to
    /// right) that `level_powers` would add from the stored velocities in four partial sums:
    /// equal to rounding, so its energies are those of the other path to rounding.
    #[test]
    fn the_leapfrogs_fused_velocity_sums_equal_the_separate_ones() {
        let mut s = forced_stepper(TimeScheme::Leapfrog);
        for level in 1..=40 {
            // The scheme's step on a copy (the stepper's own keeps the sums to itself).
            let mut c = s.clone();
            let SchemeState::Leapfrog(lf) = &mut c.scheme else { panic!("not the leapfrog") };
            let t1 = level as f64 * c.dt;
            let fused =
                lf.step(level, t1, c.dt, &c.model, &c.hist[0], &mut c.vel, &mut c.sys, &mut c.w).unwrap();
            assert_sums_close(fused, &c.vel);
            s.step().unwrap();
            assert_eq!(s.velocities(), &c.vel[..], "the copy's step is the stepper's");
        }
    }

    /// The paper's scheme adds the velocity sums while it writes the BDF3 velocities of the
    /// converged level (x and y parts left to right): equal to the separate four-partial-sum
    /// form to rounding, on the same forced run.
    #[test]
    fn the_paper_schemes_fused_velocity_sums_equal_the_separate_ones() {
        let mut s = forced_stepper(TimeScheme::Paper);
        for _ in 1..=40 {
            s.step().unwrap();
            let mut vel = vec![V2::zeros(); s.vel.len()];
            let fused = paper::finish(&s.sys, &s.hist[0], &mut vel);
            assert_eq!(vel, s.vel, "the step's own finish wrote these velocities");
            assert_sums_close(fused, &s.vel);
        }
    }
}
