//! Helpers shared by the integration tests.

use cablesim::core::inner::{InnerOptions, InnerSolver};
use cablesim::core::model::{Law, V2};
use cablesim::core::stepper::Stepper;
use cablesim::scenes::mms::{self, Manufactured};
use cablesim::scenes::Reference;
use cablesim::scenes::Scene;

/// Newton to near machine precision: inner errors stay far below discretisation errors.
pub fn newton(tol: f64) -> InnerOptions {
    InnerOptions { solver: InnerSolver::NEWTON, tol, max_iter: 50 }
}

/// Newton's method proper (the exact Jacobian at every iterate), to near machine precision.
pub fn exact_newton(tol: f64) -> InnerOptions {
    InnerOptions { solver: InnerSolver::EXACT_NEWTON, tol, max_iter: 50 }
}

/// The scene with another number of steps.
pub fn with_steps(mut s: Scene, steps: u64) -> Scene {
    s.numerics.steps = steps;
    s
}

/// Runs a scenario to its end and returns the stepper.
pub fn run_to_end(cfg: &Scene) -> Stepper {
    let sc = cablesim::scenes::build(cfg).expect("valid config");
    let steps = sc.steps;
    let mut s = Stepper::new(sc.problem, cfg.numerics.inner, cfg.outputs.loops).unwrap();
    for _ in 0..steps {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    s
}

/// Runs the manufactured solution and returns (max-norm position error at t_end, stepper).
pub fn mms_error(m: Manufactured, cells: usize, dt: f64, t_end: f64) -> (f64, Stepper) {
    let steps = (t_end / dt).round() as u64;
    let sc = mms::scenario(m, cells, dt, steps);
    // 1e-12: above the round-off floor of the residual (~eps (N dt)^2 / eta_1, 2e-13 at
    // N = 1000, dt = 1/40) and far below every discretisation error measured here.
    let mut s = Stepper::new(sc.problem, newton(1e-12), false).unwrap();
    for _ in 0..steps {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let t = s.time();
    let err = s
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| (p - m.position(i as f64 / cells as f64, t)).amax())
        .fold(0.0, f64::max);
    (err, s)
}

/// Observed orders between successive rungs of a ladder refined by 2.
pub fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

/// A table of a convergence ladder, printed when an assertion fails.
pub fn table(head: &str, xs: &[f64], errors: &[f64]) -> String {
    let o = orders(errors);
    let mut s = format!("\n{head:>12} {:>14} {:>8}\n", "error", "order");
    for (k, (x, e)) in xs.iter().zip(errors).enumerate() {
        let ord = if k == 0 { String::new() } else { format!("{:.3}", o[k - 1]) };
        s += &format!("{x:>12.5e} {e:>14.6e} {ord:>8}\n");
    }
    s
}

/// Mirror error of a state about x = 0 (the pressure impact's frame):
/// max |r(S) - M r(1-S)|, M(x, y) = (-x, y).
pub fn mirror_error(p: &[V2]) -> f64 {
    let n = p.len() - 1;
    (0..=n).map(|i| (p[i].x + p[n - i].x).abs().max((p[i].y - p[n - i].y).abs())).fold(0.0, f64::max)
}

/// Both laws, for tests that must hold for each.
pub fn laws() -> [Law; 2] {
    [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }]
}
