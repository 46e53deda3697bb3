//! Adaptive steps: a step is tried, its local error estimate compared with the tolerance,
//! and the step accepted or rolled back and retried smaller; after an accepted step a PI
//! controller (Gustafsson's, in Hairer and Wanner's form) proposes the next for the one-step
//! schemes, the elementary `(tol / err)^(1/q)` for the paper's formula (whose deadband and
//! hold already smooth the sequence: with the PI's damping on top, a steady estimate two
//! decades under the tolerance proposes `0.9 * 100^(0.3/q) = 1.19` < 1.25 and the step never
//! grows).  Steps land
//! exactly on the load breakpoints and on the horizon.  The paper's 5-level formula changes
//! its step by re-spacing its history ([`paper::respace`]), at most every few steps and only
//! by a worthwhile factor (a multistep formula's usual deadband); the one-step schemes take
//! any step.

use super::estimate::{fifth_difference, Fourth};
use super::{SchemeState, Stepper};
use crate::model::{EndMotion, V2};
use crate::scheme::paper;
use crate::stepper::types::{AdaptiveOptions, ControllerState, StepError, StepStats};

/// The controller's safety factor: the proposal aims at this fraction of the tolerance.
const SAFETY: f64 = 0.9;
/// Largest growth of the step after an accepted step, smallest shrink after a rejected one.
const GROW_MAX: f64 = 2.0;
const SHRINK_MIN: f64 = 0.2;
/// The PI controller's exponents over the estimate's order `q` (Hairer, Norsett and Wanner,
/// Solving ODEs I, Sec. II.4: 0.7/q on the newest ratio, 0.4/q on the one before).
const K_I: f64 = 0.7;
const K_P: f64 = 0.4;
/// The paper's scheme: steps kept after a change before the next one (its five levels are
/// then all of the new step's), and the factors below which a change is not made.
const PAPER_HOLD: u32 = 4;
const PAPER_KEEP: std::ops::Range<f64> = 0.9..1.25;
/// The paper's scheme grows its step by at most 4/3 at a change: its re-spaced levels
/// `t_n - k r dt`, k <= 3, then stay within the five levels it interpolates (3 r <= 4), where
/// the quartic's error is of the formula's own size; beyond them it is an extrapolation whose
/// error grows as `prod (3r - j)`.
const PAPER_GROW_MAX: f64 = 4.0 / 3.0;
/// The leapfrog: the fraction of its stability limit the controller stays below.
const LEAPFROG_MARGIN: f64 = 0.95;

/// An adaptive run's options, its controller, and the copies a rejected step restores.
#[derive(Clone)]
pub(super) struct Adapt {
    pub(super) opts: AdaptiveOptions,
    pub(super) state: ControllerState,
    saved_vel: Vec<V2>,
    saved_a: Vec<V2>,
    saved_a_prev: Vec<V2>,
    saved_c2: f64,
    /// The paper's scheme: the attempted level's fourth difference (the stored one's
    /// successor once the step is accepted).
    next_fourth: Vec<V2>,
}

impl Adapt {
    /// A controller that proposes `dt` first, for `n` cells.
    pub(super) fn new(opts: AdaptiveOptions, dt: f64, n: usize) -> Self {
        Adapt {
            opts,
            state: ControllerState { dt_next: dt, ..Default::default() },
            saved_vel: vec![V2::zeros(); n + 1],
            saved_a: Vec::new(),
            saved_a_prev: Vec::new(),
            saved_c2: 0.0,
            next_fourth: vec![V2::zeros(); n + 1],
        }
    }
}

/// How an attempt ended.
enum Tried {
    Accepted(StepStats),
    /// Retry with this step, for this reason (what a collapse reports).
    Retry(f64, String),
}

impl Stepper {
    /// One accepted adaptive step.
    pub(super) fn step_adaptive(&mut self) -> Result<StepStats, StepError> {
        let level = self.step + 1;
        let mut retried = false;
        let mut rejected = 0u32;
        loop {
            let (h, t1, clipped) = self.next_step(level);
            let a = self.adapt.as_deref().expect("an adaptive stepper");
            if h < a.opts.dt_min {
                return Err(self.collapsed(level, h, "no step this small is allowed".into()));
            }
            match self.try_step(level, h, t1, clipped, retried)? {
                Tried::Accepted(mut stats) => {
                    stats.rejected = rejected;
                    self.last = Some(stats);
                    return Ok(stats);
                }
                Tried::Retry(next, reason) => {
                    let a = self.adapt.as_deref_mut().expect("an adaptive stepper");
                    a.state.rejected += 1;
                    a.state.hold = 0;
                    a.state.dt_next = next;
                    if next < a.opts.dt_min {
                        return Err(self.collapsed(level, next, reason));
                    }
                    retried = true;
                    rejected += 1;
                }
            }
        }
    }

    /// The next step's size, its time, and whether it was clipped to land on a breakpoint
    /// or the horizon.
    fn next_step(&mut self, level: u64) -> (f64, f64, bool) {
        let a = self.adapt.as_deref().expect("an adaptive stepper");
        let t0 = self.time;
        let mut h = a.state.dt_next.min(a.opts.dt_max);
        let stop = a
            .opts
            .breakpoints
            .iter()
            .copied()
            .find(|&b| b > t0)
            .map_or(a.opts.t_end, |b| b.min(a.opts.t_end));
        if let SchemeState::Leapfrog(lf) = &self.scheme {
            self.sys.set_loads(&self.model, level, t0 + h);
            h = h.min(LEAPFROG_MARGIN * lf.limit(self.model.mu, &self.sys).0);
        }
        if t0 + h >= stop {
            (stop - t0, stop, true)
        } else {
            (h, t0 + h, false)
        }
    }

    /// Tries step `level` of length `h` to `t1`: accepted, or rolled back with the step to
    /// retry with.  Errors other than a failed inner solve or the leapfrog's limit are the
    /// run's.
    fn try_step(
        &mut self,
        level: u64,
        h: f64,
        t1: f64,
        clipped: bool,
        retried: bool,
    ) -> Result<Tried, StepError> {
        self.resize(h);
        self.save_for_retry();
        let (st, sums) = match self.attempt(level, t1) {
            Ok(done) => done,
            Err(StepError::Unstable { limit, .. }) => {
                // Nothing but the loads was touched.
                let why = format!("the leapfrog's stability limit here is {limit:.3e}");
                return Ok(Tried::Retry((LEAPFROG_MARGIN * limit).min(0.5 * h), why));
            }
            Err(
                e @ (StepError::NotConverged { .. }
                | StepError::Diverged { .. }
                | StepError::SingularJacobian { .. }),
            ) => {
                self.roll_back();
                return Ok(Tried::Retry(
                    0.25 * h,
                    format!("the inner solve failed at every step tried ({e})"),
                ));
            }
            Err(e) => return Err(e),
        };
        let a = self.adapt.as_deref().expect("an adaptive stepper");
        let tol = a.opts.tol;
        let estimate = self.candidate_error();
        let ratio = estimate.map(|e| e / tol);
        // Above the tolerance, or not a number (a blown-up step).
        if let Some(r) = ratio.filter(|r| r.is_nan() || *r > 1.0) {
            self.roll_back();
            let f = if r.is_finite() {
                (SAFETY * r.powf(-1.0 / self.order())).clamp(SHRINK_MIN, SAFETY)
            } else {
                SHRINK_MIN
            };
            let why = format!(
                "the error estimate {:.3e} exceeds numerics.adaptive.tol = {tol:.3e} at dt = {h:.3e}",
                r * tol
            );
            return Ok(Tried::Retry(f * h, why));
        }
        // The paper's scheme: the attempted level's fourth difference becomes the stored one
        // (without one stored the commit's estimate starts it).
        let known = match (&self.scheme, &mut self.fourth_diff, self.adapt.as_deref_mut()) {
            (SchemeState::Paper, Some(d), Some(a)) => {
                std::mem::swap(d, &mut a.next_fourth);
                true
            }
            (SchemeState::Paper, ..) => false,
            _ => true,
        };
        let stats = self.commit(level, t1, st, sums, known.then_some(estimate));
        self.control(h, clipped, retried, ratio);
        Ok(Tried::Accepted(stats))
    }

    /// The order `q` of the local error estimate in the step (`err ~ dt^q`).
    fn order(&self) -> f64 {
        match self.scheme {
            SchemeState::Paper => 5.0,
            SchemeState::Alpha(_) | SchemeState::Leapfrog(_) => 3.0,
        }
    }

    /// The proposal after an accepted step of length `h` whose estimate was `ratio` of the
    /// tolerance.
    fn control(&mut self, h: f64, clipped: bool, retried: bool, ratio: Option<f64>) {
        let q = self.order();
        let paper = matches!(self.scheme, SchemeState::Paper);
        let a = self.adapt.as_deref_mut().expect("an adaptive stepper");
        let s = &mut a.state;
        let Some(r) = ratio else {
            // No estimate (the paper's first step from given levels): keep the step.
            if !clipped {
                s.dt_next = h;
            }
            return;
        };
        let r = r.max(1e-10);
        let f = if paper {
            SAFETY * r.powf(-1.0 / q)
        } else {
            let pi = if s.ratio_last > 0.0 { s.ratio_last.powf(K_P / q) } else { 1.0 };
            SAFETY * r.powf(-K_I / q) * pi
        };
        let mut f = f.clamp(SHRINK_MIN, GROW_MAX);
        if retried {
            f = f.min(1.0);
        }
        s.ratio_last = r;
        let proposal = if clipped { s.dt_next } else { h * f };
        let next = if paper && !clipped && (s.hold > 0 || PAPER_KEEP.contains(&f)) {
            s.hold = s.hold.saturating_sub(1);
            h
        } else {
            if paper && proposal != h {
                s.hold = PAPER_HOLD;
            }
            if paper && !clipped {
                proposal.min(PAPER_GROW_MAX * h)
            } else {
                proposal
            }
        };
        s.dt_next = next.min(a.opts.dt_max);
    }

    /// Changes the step size to `h`: the paper's history re-spaced, the residual's slopes,
    /// the lagged Newton matrix forgotten.
    pub(super) fn resize(&mut self, h: f64) {
        if h == self.dt {
            return;
        }
        match &mut self.scheme {
            SchemeState::Paper => {
                paper::respace(&mut self.hist, self.fourth_diff.as_mut(), h / self.dt);
                // A fixed end stays put to the bit (it does no work); a moving end keeps its
                // interpolated levels, consistent with the history it had (at rest before
                // t = 0, or given levels).
                let n = self.sys.disc.n;
                for (i, end) in [(0, &self.model.left), (n, &self.model.right)] {
                    if let EndMotion::Fixed(p) = end {
                        for k in 1..4 {
                            self.hist[k][i] = *p;
                        }
                        if let Some(d) = &mut self.fourth_diff {
                            d[i] = V2::zeros();
                        }
                    }
                }
            }
            SchemeState::Alpha(st) => st.unprepare(),
            SchemeState::Leapfrog(_) => {}
        }
        let (mass, kb) = self.scheme().residual_slopes(h);
        self.sys.disc.mass = mass;
        self.sys.disc.kb = kb;
        self.sys.disc.rho_scale = 1.0 / mass;
        self.work.newton.forget();
        self.dt = h;
    }

    /// Copies what an attempt overwrites before it is accepted: the velocities and the
    /// one-step schemes' accelerations.
    fn save_for_retry(&mut self) {
        let a = self.adapt.as_deref_mut().expect("an adaptive stepper");
        a.saved_vel.copy_from_slice(&self.vel);
        match &self.scheme {
            SchemeState::Paper => {}
            SchemeState::Alpha(st) => st.save(&mut a.saved_a, &mut a.saved_a_prev),
            SchemeState::Leapfrog(st) => a.saved_c2 = st.save(&mut a.saved_a, &mut a.saved_a_prev),
        }
    }

    /// Back to the state [`Self::save_for_retry`] copied.
    fn roll_back(&mut self) {
        let a = self.adapt.as_deref().expect("an adaptive stepper");
        self.vel.copy_from_slice(&a.saved_vel);
        match &mut self.scheme {
            SchemeState::Paper => {}
            SchemeState::Alpha(st) => st.restore_saved(&a.saved_a, &a.saved_a_prev),
            SchemeState::Leapfrog(st) => st.restore_saved(&a.saved_a, &a.saved_a_prev, a.saved_c2),
        }
        self.work.newton.forget();
    }

    /// The error estimate of the attempted level in `w` before it is accepted: what
    /// [`Stepper::local_error_estimate`] will say once it is (the same operations in the same
    /// order, so the same bits).
    fn candidate_error(&mut self) -> Option<f64> {
        match &self.scheme {
            SchemeState::Alpha(_) | SchemeState::Leapfrog(_) => self.one_step_estimate(),
            SchemeState::Paper => {
                let d = self.fourth_diff.as_ref()?;
                let a = self.adapt.as_deref_mut().expect("an adaptive stepper");
                let [h0, h1, h2, h3] = &self.hist;
                let levels = [&self.w[..], h0, h1, h2, h3];
                Some(fifth_difference(levels, Fourth::Beside(d, &mut a.next_fourth)) * (2.0 / 7.0))
            }
        }
    }

    /// The error of a collapsed step: where, when, the step and why.
    fn collapsed(&self, step: u64, dt: f64, reason: String) -> StepError {
        let a = self.adapt.as_deref().expect("an adaptive stepper");
        StepError::StepCollapsed { step, time: self.time, dt, dt_min: a.opts.dt_min, reason }
    }
}
