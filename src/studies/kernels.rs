//! `cablesim bench kernels`: the time per node of the step's kernels (residual, forces,
//! Newton matrix, factorisation, substitution, whole steps), each the median over batches.

use std::time::Instant;

use serde::Serialize;

use crate::bench::{median, quartiles};
use crate::RunFailure;
use cablesim_core::scheme::TimeScheme;
use cablesim_scenes::Scene;

/// Median time of `f` over `batches` batches of `reps` calls, nanoseconds per call.
pub fn time_kernel(batches: usize, reps: usize, mut f: impl FnMut()) -> f64 {
    let mut v = Vec::with_capacity(batches);
    for _ in 0..batches {
        let t0 = Instant::now();
        for _ in 0..reps {
            f();
        }
        v.push(t0.elapsed().as_nanos() as f64 / reps as f64);
    }
    median(v)
}

/// The median over `batches` of the time per step of `reps` consecutive steps, each batch
/// from its own copy of `stepper` (made outside the timed region), ns.  A failed step ends
/// the timing of its batch (none fails on the states this is used on).
fn time_steps(batches: usize, reps: usize, stepper: &cablesim_core::stepper::Stepper) -> f64 {
    let mut v = Vec::with_capacity(batches);
    for _ in 0..batches {
        let mut c = stepper.clone();
        let t0 = Instant::now();
        let mut done = 0;
        for _ in 0..reps {
            if std::hint::black_box(c.step()).is_err() {
                break;
            }
            done += 1;
        }
        v.push(t0.elapsed().as_nanos() as f64 / done.max(1) as f64);
    }
    median(v)
}

/// Kernel timings on a state of the paper's run (500 cells, after `steps_before` steps).
#[derive(Debug, Clone, Serialize)]
pub struct KernelTimes {
    /// Cells.
    pub cells: usize,
    /// Residual evaluation, ns.
    pub residual_ns: f64,
    /// Assembly of the block-tridiagonal Newton matrix (cell stiffnesses included), ns.
    pub jacobian_ns: f64,
    /// Twisted block factorisation, ns.
    pub factor_ns: f64,
    /// Forward and back substitution with an existing factorisation, ns.
    pub substitute_ns: f64,
    /// Loop search (x-monotone chains), ns.
    pub loop_search_ns: f64,
    /// Loop search forced onto the uniform grid, ns.
    pub loop_search_grid_ns: f64,
    /// One whole Newton step (all of the above plus bookkeeping), ns.
    pub step_ns: f64,
    /// The compute bound of a force evaluation: its unavoidable throughput-bound operations
    /// alone, one square root and one division per cell (`1 - 1/sqrt(|a|^2)` over the
    /// cells, Hooke's `T/lam`), ns.
    pub floor_ns: f64,
    /// The leapfrog's force evaluation (forces and stretches of a level, the viscous term
    /// included), ns.
    pub forces_ns: f64,
    /// One whole leapfrog step (kicks, drift, the force evaluation, the energy budget; loop
    /// detection off), ns.
    pub leapfrog_step_ns: f64,
    /// The leapfrog step over the force evaluation, measured in adjacent batches: first
    /// quartile, median, third quartile over the rounds.
    pub leapfrog_step_over_forces: [f64; 3],
}

/// Times the kernels.
pub fn kernels(steps_before: u64) -> Result<KernelTimes, RunFailure> {
    let cfg = Scene::paper("pressure-impact");
    // At least the load's duration: the scene requires the patch to act within the run.
    let mut cfg = cfg;
    let load_steps = cfg.loads.pressure.iter().filter_map(|p| p.last_step).max().unwrap_or(1);
    cfg.numerics.steps = steps_before.max(load_steps).max(1);
    let f = crate::run(&cfg, &mut [])?;
    if let Some(e) = crate::failure(&f) {
        return Err(e);
    }
    let mut s = f.stepper;
    let (b, r) = (31, 200);
    s.bench_prepare();
    let residual_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_residual());
    });
    let jacobian_ns = time_kernel(b, r, || s.bench_assemble());
    let factor_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_factor());
    });
    let substitute_ns = time_kernel(b, r, || {
        std::hint::black_box(s.bench_substitute());
    });
    let pts = s.positions().to_vec();
    let ds = s.ds();
    let mut f = cablesim_core::loops::CrossingFinder::default();
    let loop_search_ns = time_kernel(b, r, || {
        std::hint::black_box(f.find_with(&pts, ds, cablesim_core::loops::Strategy::Auto).len());
    });
    let loop_search_grid_ns = time_kernel(b, r, || {
        std::hint::black_box(f.find_with(&pts, ds, cablesim_core::loops::Strategy::Grid).len());
    });
    // A whole step: `reps` consecutive steps from a copy of the same state per batch (the
    // copy is made outside the timed region).
    let step_ns = time_steps(b, 20, &s);
    // The leapfrog on the same scene and step.
    let mut lf_cfg = cfg.clone();
    lf_cfg.numerics.scheme = TimeScheme::Leapfrog;
    lf_cfg.outputs.loops = false;
    let f = crate::run(&lf_cfg, &mut [])?;
    if let Some(e) = crate::failure(&f) {
        return Err(e);
    }
    let mut lf = f.stepper;
    let forces_ns = time_kernel(b, r, || {
        std::hint::black_box(lf.bench_forces());
    });
    let squared: Vec<f64> = lf.stretch().iter().map(|l| l * l).collect();
    let mut out = vec![0.0; squared.len()];
    let floor_ns = time_kernel(b, r, || {
        for (o, &l2) in out.iter_mut().zip(std::hint::black_box(&squared)) {
            *o = 1.0 - 1.0 / l2.sqrt();
        }
        std::hint::black_box(&mut out);
    });
    let leapfrog_step_ns = time_steps(b, r, &lf);
    // The ratio side by side: each round one batch of force evaluations and right after it
    // one batch of steps, so that a slow phase of the machine (a shared VM's speed drifts
    // between processes) hits both alike.
    let ratios: Vec<f64> = (0..b)
        .map(|_| {
            let f = time_kernel(1, r, || {
                std::hint::black_box(lf.bench_forces());
            });
            time_steps(1, r, &lf) / f
        })
        .collect();
    Ok(KernelTimes {
        floor_ns,
        forces_ns,
        leapfrog_step_ns,
        leapfrog_step_over_forces: quartiles(ratios),
        cells: cfg.cable.cells,
        residual_ns,
        jacobian_ns,
        factor_ns,
        substitute_ns,
        loop_search_ns,
        loop_search_grid_ns,
        step_ns,
    })
}
