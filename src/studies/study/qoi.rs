//! The quantities of interest of one run, collected from its per-step records by
//! [`QoiSink`] (no extra pass over any file) and written as `qoi.json`.
//!
//! Per window `[start, end)` of simulated time:
//! * `loops`: loops (crossings) formed in it;
//! * `formed`: 1 if any formed, else 0 (its ensemble mean is the probability);
//! * `lam_min`: the smallest cell stretch of the cable over the window's levels;
//! * `lam_pre`: the smallest stretch from the window's start up to and including the level
//!   where its first loop formed (absent without loops): what preceded the loop;
//! * `t_first`: the time its first loop formed (absent without loops);
//! * `lam_before`: the smallest stretch over the `qoi.lookback` time units (default 0.5, half
//!   a wave crossing) up to and including that level, whatever window they lie in (absent
//!   without loops): what preceded the loop, independent of where the window starts;
//! * `pre_below_half`: 1 if `lam_before < 0.5`, 0 if not, absent without loops (its mean is
//!   the fraction of looping windows that lam < 0.5 preceded);
//! * `distinct`: the loops formed in it that are distinct, their material range clear of
//!   every other crossing present when they formed (`LoopRecord::parent`): `loops` counts
//!   crossings, a tangle that crosses itself again inside a loop counts once here;
//! * `loop_length`, `loop_area`: the largest material length `s_end - s_start` and the
//!   largest enclosed area over the life of the window's first loop (absent without loops).
//!
//! Per run: status, steps, time, the smallest stretch, the loop count and the distinct loops,
//! final E_T, the largest
//! relative budget error, inner iterations (mean, max), wall time, and E_T at the levels
//! nearest to the `energy_at` times (absent past the run's end).

use serde::{Deserialize, Serialize};

use crate::study::spec::QoiSpec;
use cablesim_core::loops::LoopEventKind;
use cablesim_run::{Outcome, RunContext, Sink, SinkError, Status, StepRecord};

/// One window's quantities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowQoi {
    /// The window's name.
    pub name: String,
    /// Start.
    pub start: f64,
    /// End.
    pub end: f64,
    /// Loops formed in it.
    pub loops: u64,
    /// Smallest stretch over its levels (absent if the run did not reach it).
    pub lam_min: Option<f64>,
    /// Smallest stretch up to its first loop's level.
    pub lam_pre: Option<f64>,
    /// Time of its first loop.
    #[serde(default)]
    pub t_first: Option<f64>,
    /// Smallest stretch over the lookback before (and at) its first loop.
    #[serde(default)]
    pub lam_before: Option<f64>,
    /// Distinct loops formed in it (absent in files written before it was counted).
    #[serde(default)]
    pub distinct: Option<u64>,
    /// Largest material length over its first loop's life.
    #[serde(default)]
    pub loop_length: Option<f64>,
    /// Largest enclosed area over its first loop's life.
    #[serde(default)]
    pub loop_area: Option<f64>,
}

/// E_T at a requested time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyAt {
    /// The requested time.
    pub t: f64,
    /// E_T at the nearest level (absent past the run's end).
    pub e_t: Option<f64>,
}

/// A run's quantities of interest (`qoi.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunQoi {
    /// The run id.
    pub id: String,
    /// How the run ended.
    pub status: Status,
    /// The diagnosis of a run that did not complete.
    pub error: Option<String>,
    /// Steps accepted.
    pub steps: u64,
    /// Simulated time reached.
    pub time: f64,
    /// Smallest stretch of the run.
    pub lambda_min: f64,
    /// Loops formed in all.
    pub loops_total: u64,
    /// Distinct loops formed in all (absent in files written before it was counted).
    #[serde(default)]
    pub distinct_total: Option<u64>,
    /// E_T at the last level.
    pub final_energy: f64,
    /// Largest |budget error| relative to the energy scale (the summary's figure).
    pub budget_error_relative: f64,
    /// Mean inner iterations per step.
    pub inner_iterations_mean: f64,
    /// Largest inner iterations in a step.
    pub inner_iterations_max: u32,
    /// Wall time of the run's step loop, seconds.
    pub wall_seconds: f64,
    /// The windows.
    pub windows: Vec<WindowQoi>,
    /// E_T at the requested times.
    pub energy_at: Vec<EnergyAt>,
}

/// Collects a run's quantities of interest.
#[derive(Debug)]
pub struct QoiSink {
    windows: Vec<WindowQoi>,
    first_loop_seen: Vec<bool>,
    /// Ids of the loops formed in each window, in order (the first is its first loop).
    formed_in: Vec<Vec<u32>>,
    energy_steps: Vec<(f64, u64, Option<f64>)>,
    lambda_min: f64,
    loops: u64,
    iters: u64,
    iters_max: u32,
    budget_max: f64,
    e0: f64,
    e_max: f64,
    lookback: f64,
    /// (time, smallest stretch) of the levels within the lookback of the last one.
    recent: std::collections::VecDeque<(f64, f64)>,
}

impl QoiSink {
    /// A sink for these quantities.
    pub fn new(spec: &QoiSpec) -> Self {
        QoiSink {
            windows: spec
                .windows
                .iter()
                .map(|w| WindowQoi {
                    name: w.name.clone(),
                    start: w.start,
                    end: w.end,
                    loops: 0,
                    lam_min: None,
                    lam_pre: None,
                    t_first: None,
                    lam_before: None,
                    distinct: None,
                    loop_length: None,
                    loop_area: None,
                })
                .collect(),
            first_loop_seen: vec![false; spec.windows.len()],
            formed_in: vec![Vec::new(); spec.windows.len()],
            energy_steps: spec.energy_at.iter().map(|&t| (t, 0, None)).collect(),
            lambda_min: f64::INFINITY,
            loops: 0,
            iters: 0,
            iters_max: 0,
            budget_max: 0.0,
            e0: 0.0,
            e_max: 0.0,
            lookback: spec.lookback,
            recent: std::collections::VecDeque::new(),
        }
    }

    fn level(&mut self, r: &StepRecord) {
        let (t, lam, step) = (r.stats.time, r.stats.lambda_min, r.stats.step);
        self.lambda_min = self.lambda_min.min(lam);
        self.recent.push_back((t, lam));
        while self.recent.front().is_some_and(|&(t0, _)| t0 < t - self.lookback) {
            self.recent.pop_front();
        }
        for (w, seen) in self.windows.iter_mut().zip(&mut self.first_loop_seen) {
            if t >= w.start && t < w.end {
                w.lam_min = Some(w.lam_min.map_or(lam, |m| m.min(lam)));
                if !*seen {
                    w.lam_pre = Some(w.lam_pre.map_or(lam, |m| m.min(lam)));
                }
            }
        }
        for e in r.loop_events.iter().filter(|e| e.kind == LoopEventKind::Formed) {
            self.loops += 1;
            for ((w, seen), ids) in
                self.windows.iter_mut().zip(&mut self.first_loop_seen).zip(&mut self.formed_in)
            {
                if e.time >= w.start && e.time < w.end {
                    w.loops += 1;
                    ids.push(e.id);
                    if !*seen {
                        w.t_first = Some(e.time);
                        w.lam_before = self.recent.iter().map(|&(_, l)| l).reduce(f64::min);
                    }
                    *seen = true;
                }
            }
        }
        for (_, k, e) in &mut self.energy_steps {
            if *k == step {
                *e = Some(r.stats.energy.total);
            }
        }
        self.e_max = self.e_max.max(r.stats.energy.total);
        self.budget_max = self.budget_max.max(r.stats.energy.budget_error.abs());
    }

    /// The quantities of the finished run (`outcome`: its end).
    pub fn finish_qoi(self, id: &str, o: &Outcome) -> RunQoi {
        let e = o.energy;
        let scale = self
            .e0
            .max(self.e_max)
            .max(e.pressure_work.abs() + e.boundary_work.abs() + e.source_work.abs())
            .max(f64::MIN_POSITIVE);
        // The loops' records, by id (a run without loop tracking has none: then the window's
        // distinct count and first-loop sizes stay absent).
        let record = |id: u32| o.loops.get(id as usize).filter(|r| r.id == id);
        let tracked = o.loops.len() as u64 == self.loops;
        let windows = self
            .windows
            .into_iter()
            .zip(self.first_loop_seen)
            .zip(self.formed_in)
            .map(|((mut w, seen), ids)| {
                if !seen {
                    w.lam_pre = None;
                }
                if tracked {
                    w.distinct = Some(
                        ids.iter().filter(|&&id| record(id).is_some_and(|r| r.distinct())).count() as u64,
                    );
                    let first = ids.first().and_then(|&id| record(id));
                    (w.loop_length, w.loop_area) = (first.map(|r| r.max_s_length), first.map(|r| r.max_area));
                }
                w
            })
            .collect();
        RunQoi {
            id: id.to_string(),
            status: o.status,
            error: o.error.as_ref().map(|e| e.to_string()),
            steps: o.steps,
            time: o.time,
            lambda_min: self.lambda_min,
            loops_total: self.loops,
            distinct_total: tracked.then(|| o.loops.iter().filter(|r| r.distinct()).count() as u64),
            final_energy: e.total,
            budget_error_relative: self.budget_max / scale,
            inner_iterations_mean: self.iters as f64 / o.steps.max(1) as f64,
            inner_iterations_max: self.iters_max,
            wall_seconds: o.wall_seconds,
            windows,
            energy_at: self.energy_steps.into_iter().map(|(t, _, e)| EnergyAt { t, e_t: e }).collect(),
        }
    }
}

impl Sink for QoiSink {
    fn start(&mut self, ctx: &RunContext, initial: &StepRecord) -> Result<(), SinkError> {
        let dt = ctx.config.numerics.dt;
        for (t, k, _) in &mut self.energy_steps {
            *k = (*t / dt).round() as u64;
        }
        self.e0 = initial.stats.energy.total;
        self.e_max = self.e0;
        self.lambda_min = initial.stats.lambda_min;
        let (t, lam) = (initial.stats.time, initial.stats.lambda_min);
        self.recent.push_back((t, lam));
        for w in &mut self.windows {
            if t >= w.start && t < w.end {
                w.lam_min = Some(lam);
                w.lam_pre = Some(lam);
            }
        }
        for (_, k, e) in &mut self.energy_steps {
            if *k == 0 {
                *e = Some(initial.stats.energy.total);
            }
        }
        Ok(())
    }

    fn step(&mut self, r: &StepRecord) -> Result<(), SinkError> {
        self.iters += u64::from(r.stats.inner_iterations);
        self.iters_max = self.iters_max.max(r.stats.inner_iterations);
        self.level(r);
        Ok(())
    }
}
