//! What the commands print.

use std::path::Path;

use cablesim::core::inner::rk::JAMESON_RK4;
use cablesim::core::inner::InnerSolver;
use cablesim::output::RunSummary;
use cablesim::studies::bench::Throughput;
use cablesim::studies::stability::{StabilityConfig, StabilityReport};
use cablesim::studies::validate::Check;

use super::convert::RunRequest;

/// `cablesim scenes`: each built-in scene, its file and its main settings.
pub fn scenes() {
    for b in cablesim::scenes::CATALOGUE {
        match cablesim::scenes::Scene::builtin(b.name) {
            Ok(s) => {
                println!("{:<20} {}", s.name, s.description);
                let law = match s.cable.law {
                    cablesim::core::model::Law::Hooke => "hooke".to_string(),
                    cablesim::core::model::Law::MooneyRivlin { beta } => format!("mooney-rivlin beta {beta}"),
                };
                println!(
                    "{:<20} file {}: {} cells, {law}, mu {}, dt {}, {} steps (t = {}), {} inner, {} scheme",
                    "",
                    b.path,
                    s.cable.cells,
                    s.cable.mu,
                    s.numerics.dt,
                    s.numerics.steps,
                    s.t_end(),
                    s.numerics.inner.solver.name(),
                    s.numerics.scheme.name()
                );
            }
            Err(e) => println!("{:<20} (does not load: {e})", b.name),
        }
    }
    println!(
        "\nRun one with `cablesim run NAME` or any scene file with `cablesim run FILE.toml`; \
         `cablesim run NAME --print-scene` prints its resolved file, `cablesim scenes --schema` every key.\n\
         Rk4 coefficients default to Jameson's {JAMESON_RK4:?}."
    );
}

/// The human summary of a run.
pub fn run(req: &RunRequest, summary: &RunSummary, json: &Path) {
    figures(&req.name, summary);
    println!("  summary: {}", json.display());
    if let Some(f) = &req.rerun.file {
        println!("  rerun:   {}", f.display());
    }
    if let Some(f) = &req.mcap {
        println!("  mcap:    {}", f.display());
    }
}

/// A resumed run: the whole run's figures, and what was continued from where.
pub fn resumed(archive: &Path, recording: Option<&Path>, from: u64, summary: &RunSummary, json: &Path) {
    figures(&summary.name, summary);
    println!(
        "  resumed at step {from}: the run's files hold the whole run ({} steps); the wall time is the resumed part's",
        summary.steps
    );
    println!("  summary: {}", json.display());
    if let Some(f) = recording {
        println!("  rerun:   {}", f.display());
    }
    println!("  mcap:    {}", archive.display());
}

/// The figures of a run's summary.
fn figures(name: &str, summary: &RunSummary) {
    // A step the leapfrog's stability guard refused did not diverge: it was not taken (the
    // error below names the limit and the step that would satisfy it).
    let refused =
        summary.error.as_deref().is_some_and(|e| e.contains("exceeds the leapfrog's stability limit"));
    let what = if refused {
        format!(
            "Refused step {} (above the leapfrog's stability limit) after {} steps",
            summary.steps + 1,
            summary.steps
        )
    } else {
        format!("{:?} after {} steps", summary.status, summary.steps)
    };
    println!(
        "{}: {} (t = {:.4}) in {:.2} s ({:.0} steps/s)",
        name,
        what,
        summary.time,
        summary.wall_seconds,
        summary.steps as f64 / summary.wall_seconds.max(1e-9)
    );
    println!(
        "  stretch {:.4} (step {}) .. {:.4} (step {});  loops formed: {}",
        summary.lambda_min,
        summary.lambda_min_step,
        summary.lambda_max,
        summary.lambda_max_step,
        summary.loops.len()
    );
    // Energies below the round-off of the run's largest are printed as zero (a cable at rest
    // has E_T(0) = 3e-27 from the rounding of its stretches, fixed ends do W_b = -2e-31 of
    // work): they are not data.  The summary JSON keeps the computed values.
    let scale = [
        summary.initial_energy,
        summary.max_energy,
        summary.dissipated,
        summary.pressure_work,
        summary.boundary_work,
        summary.source_work,
    ]
    .iter()
    .fold(ENERGY_FLOOR, |m, x| m.max(x.abs()));
    let shown = |x: f64| if x.abs() < ROUND_OFF * scale { 0.0 } else { x };
    println!(
        "  E_T {:.6e} -> {:.6e};  D {:.4e}  W_p {:.4e}  W_b {:.4e};  budget error {:.2e} (max {:.2e}, {:.2e} relative)",
        shown(summary.initial_energy),
        shown(summary.final_energy),
        shown(summary.dissipated),
        shown(summary.pressure_work),
        shown(summary.boundary_work),
        summary.energy_budget_error,
        summary.energy_budget_error_max,
        summary.energy_budget_error_relative
    );
    if summary.config.numerics.scheme.is_explicit() {
        println!(
            "  explicit ({}): one force evaluation per step, dt = {:.4e}",
            summary.config.numerics.scheme.name(),
            summary.config.numerics.dt
        );
    } else {
        println!(
            "  inner ({}): {:.2} iterations/step (max {}), final residual max {:.2e}",
            match summary.config.numerics.inner.solver {
                InnerSolver::Newton { jacobian_age: 0 } => "newton, exact Jacobian".to_string(),
                InnerSolver::Newton { jacobian_age } =>
                    format!("newton, matrix kept up to {jacobian_age} steps"),
                InnerSolver::Rk4 { .. } => "rk4".to_string(),
            },
            summary.inner_iterations_mean,
            summary.inner_iterations_max,
            summary.final_residual_max
        );
    }
    if let Some(e) = &summary.error_estimate {
        println!(
            "  local error estimate: max {:.2e} (step {}), sum {:.2e} over {} steps",
            e.max, e.max_step, e.sum, e.steps
        );
    }
    if let Some(z) = &summary.step_sizes {
        println!(
            "  adaptive steps: dt {:.3e} (step {}) .. {:.3e} (step {}), mean {:.3e}; {} attempts rejected",
            z.min, z.min_step, z.max, z.max_step, z.mean, z.rejected
        );
    }
}

/// Relative to the run's largest energy, what the terminal report prints as zero: about 45
/// ulps, the rounding of sums over the nodes of terms of that size.
const ROUND_OFF: f64 = 1e-14;
/// The energy scale below which a run's energies are all round-off (a cable at rest, a run
/// refused at its first step): the watchdog's floor.
const ENERGY_FLOOR: f64 = cablesim::run::watchdog::ENERGY_SCALE_FLOOR;

/// The validation checks; returns how many failed.
pub fn checks(checks: &[Check]) -> usize {
    let mut failed = 0;
    for c in checks {
        println!("{} {}: {}", if c.passed { "pass" } else { "FAIL" }, c.name, c.detail);
        failed += usize::from(!c.passed);
    }
    failed
}

/// The stability table and the inner contraction.
pub fn stability(c: &StabilityConfig, r: &StabilityReport) {
    println!("spectral radius per step of W'' = -w^2 W - mu w^2 W' (z = w dt, mu/dt = {})", r.mu_over_dt);
    print!("{:>8}", "z");
    for name in &r.columns {
        print!(" {name:>22}");
    }
    println!();
    for row in r.rows.iter().step_by(5) {
        print!("{:>8.3}", row.z);
        for v in &row.radius {
            print!(" {v:>22.8}");
        }
        println!();
    }
    println!("\ngrid modes: z up to 2 dt/dS = {:.3} (dt = {}, {} cells)", r.z_max, c.dt, c.cells);
    for i in &r.inner {
        println!(
            "inner RK4 ({}): spectrum [{:.4e}, {:.4e}], automatic dt* {:.4e} contracts by {:.4} per iteration; \
             pinned dt* {:.4e}: {:.4}{}",
            i.scheme,
            i.spectrum.0,
            i.spectrum.1,
            i.dt_star_auto,
            i.contraction_auto,
            i.dt_star_pinned,
            i.contraction_pinned,
            if i.contraction_pinned >= 1.0 { " (diverges)" } else { "" }
        );
    }
}

/// The throughput table.
pub fn throughput(rows: &[Throughput]) {
    println!(
        "{:<8} {:<8} {:>10} {:>12} {:>13} {:>10}",
        "inner", "logging", "wall s", "steps/s", "ns/node-step", "it/step"
    );
    for r in rows {
        println!(
            "{:<8} {:<8} {:>10.3} {:>12.0} {:>13.1} {:>10.3}",
            r.inner,
            r.logging,
            r.wall_seconds,
            r.steps_per_second,
            r.ns_per_node_step,
            r.inner_iterations_per_step
        );
    }
}
