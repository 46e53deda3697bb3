//! The two inner solvers agree, and Newton's Jacobian is the derivative of the residual.

use cablesim::core::inner::rk::JAMESON_RK4;
use cablesim::core::inner::{InnerOptions, PseudoStep};
use cablesim::core::model::{Law, V2};
use cablesim::core::stepper::Stepper;
use cablesim::scenes::Scene;

use crate::common::{exact_newton, newton};

fn rk4(tol: f64) -> InnerOptions {
    InnerOptions {
        solver: cablesim::core::inner::InnerSolver::Rk4 { alpha: JAMESON_RK4, dt_star: PseudoStep::Auto },
        tol,
        max_iter: 300,
    }
}

fn max_diff(a: &[V2], b: &[V2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

/// From the same state, one step with each solver: the two new levels agree to the solve
/// tolerance.  Each solve leaves a position error |J^{-1} R| <= |(J/m)^{-1}| rho with
/// m = eta_1/dt^2; at Courant 0.25 the mass term dominates J (|(J/m)^{-1}| ~ 1, compression
/// on this run lowers its smallest eigenvalue by under 1 %), so the difference is at most
/// ~2 tol.  Checked at every step of the loaded phase, the first propagation and the first
/// reflections (1000 steps, paper grid and load).
#[test]
fn rk_and_newton_agree_to_the_solve_tolerance_step_by_step() {
    let tol = 1e-12;
    let cfg = Scene::paper("pressure-impact");
    let sc = cablesim::scenes::build(&cfg).unwrap();
    let mut s = Stepper::new(sc.problem, newton(tol), false).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let mut other = s.clone();
        other.set_inner(rk4(tol));
        s.step().unwrap_or_else(|e| panic!("{e}"));
        other.step().unwrap_or_else(|e| panic!("{e}"));
        worst = worst.max(max_diff(s.positions(), other.positions()));
    }
    eprintln!("one-step |newton - rk4| over 1000 states: {worst:.3e} (tol {tol:e})");
    assert!(worst <= 2.0 * tol, "{worst:e}");
}

/// The lagged Newton matrix (the default) against Newton's method proper, from the same state
/// at every step: both stop at the same tolerance, so their new levels agree to ~2 tol (the
/// argument above).  The loaded phase (stretch to 32 in 13 steps, where the rule makes the
/// matrix afresh), the first propagation and reflections: 1000 steps of the paper's run;
/// with the age limit at its largest the contraction rule alone keeps every step within the
/// default iteration cap.
#[test]
fn the_lagged_newton_matrix_converges_each_step_to_the_exact_newton_level() {
    use cablesim::core::inner::{InnerSolver, MAX_JACOBIAN_AGE, NEWTON_DEFAULT_MAX_ITER};
    let tol = 1e-12;
    for age in [cablesim::core::inner::DEFAULT_JACOBIAN_AGE, MAX_JACOBIAN_AGE] {
        let cfg = Scene::paper("pressure-impact");
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let opts = InnerOptions {
            solver: InnerSolver::Newton { jacobian_age: age },
            tol,
            max_iter: NEWTON_DEFAULT_MAX_ITER,
        };
        let mut s = Stepper::new(sc.problem, opts, false).unwrap();
        let (mut worst, mut updates) = (0.0f64, 0u64);
        for _ in 0..1000 {
            let mut exact = s.clone();
            exact.set_inner(exact_newton(tol));
            let st = s.step().unwrap_or_else(|e| panic!("age {age}: {e}"));
            exact.step().unwrap_or_else(|e| panic!("{e}"));
            worst = worst.max(max_diff(s.positions(), exact.positions()));
            updates += st.inner_iterations as u64;
        }
        eprintln!("age {age}: one-step |lagged - exact| over 1000 states {worst:.3e}, {updates} updates");
        assert!(worst <= 2.0 * tol, "age {age}: {worst:e}");
        // The matrix is reused: lagged updates contract less than fresh ones, so the run
        // takes more of them than exact Newton's 1.02 per step (measured 2740 and 3249 at
        // the two ages; a run that made the matrix afresh every update would take ~1020).
        assert!(updates > 1500, "age {age}: {updates} updates in 1000 steps");
    }
}

/// Over a whole run the per-step differences propagate like perturbed initial data (a
/// position error of one level acts as a velocity kick), so the two runs drift apart by
/// more than tol, but the drift is proportional to tol: refining tol by 100 must cut it
/// by at least 20.
#[test]
fn rk_and_newton_runs_converge_to_each_other_as_the_tolerance_shrinks() {
    let cfg = crate::common::with_steps(Scene::paper("pressure-impact"), 400);
    let run = |inner: InnerOptions| {
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let mut s = Stepper::new(sc.problem, inner, false).unwrap();
        for _ in 0..cfg.numerics.steps {
            s.step().unwrap_or_else(|e| panic!("{e}"));
        }
        s.positions().to_vec()
    };
    let d: Vec<f64> = [1e-10, 1e-12].iter().map(|&t| max_diff(&run(newton(t)), &run(rk4(t)))).collect();
    eprintln!("400-step |newton - rk4|: {:.3e} (tol 1e-10), {:.3e} (tol 1e-12)", d[0], d[1]);
    assert!(d[1] < d[0] / 20.0, "{d:?}");
}

/// The exact Jacobian against central finite differences of the residual, at a perturbed
/// (stretched, compressed, loaded, moving) state, for both laws, with viscosity and the
/// follower pressure active.  h = 1e-7 on positions O(1): truncation ~h^2 |R'''| and
/// round-off ~eps |R| / h with |R| ~ eta_1/dt^2 ~ 1e7, both ~1e-2 against entries ~1e7,
/// i.e. 1e-9 relative; the tolerance 1e-6 relative leaves margin and catches any wrong
/// term (a missing pressure block alone is ~1e-3 of the largest entry).
#[test]
fn newton_jacobian_matches_finite_differences() {
    for law in [Law::Hooke, Law::MooneyRivlin { beta: 0.6 }] {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.cable.cells = 12;
        cfg.loads.pressure[0].half_width_cells = Some(2);
        cfg.cable.law = law;
        cfg.cable.mu = 1e-2;
        cfg.numerics.dt = 1e-2;
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let mut s = Stepper::new(sc.problem, newton(1e-12), false).unwrap();
        // Take two steps so the history is not constant, then probe at a perturbed state.
        s.step().unwrap();
        s.step().unwrap();
        let n = cfg.cable.cells;
        let mut w: Vec<V2> = s.positions().to_vec();
        for (i, p) in w.iter_mut().enumerate().take(n).skip(1) {
            let f = i as f64;
            *p += V2::new(0.03 * (1.7 * f).sin(), 0.05 * (0.9 * f).cos());
        }
        w[4] = w[3] + (w[4] - w[3]) * 0.3; // a compressed cell
        let (_, jac) = s.probe_next_residual(&w);
        let h = 1e-7;
        let m = n - 1;
        let mut worst = 0.0f64;
        let scale = jac.amax();
        for col in 0..2 * m {
            let node = col / 2 + 1;
            let comp = col % 2;
            let mut wp = w.clone();
            let mut wm = w.clone();
            wp[node][comp] += h;
            wm[node][comp] -= h;
            let (rp, _) = s.probe_next_residual(&wp);
            let (rm, _) = s.probe_next_residual(&wm);
            for row in 0..2 * m {
                let fd = (rp[row / 2][row % 2] - rm[row / 2][row % 2]) / (2.0 * h);
                worst = worst.max((fd - jac[(row, col)]).abs());
            }
        }
        assert!(worst <= 1e-6 * scale, "{law:?}: worst |J - FD| = {worst:e} vs scale {scale:e}");
    }
}

/// Generalized-alpha sets up each step's history terms and predictor in the previous
/// step's finishing pass; a step that has to set them up itself (here: after probing the
/// next residual, which consumes the prepared set-up) must take exactly the same step.
/// Compared bit for bit over 300 steps of the loaded, viscous pressure impact, probing at
/// every third step.
#[test]
fn generalized_alpha_fused_and_standalone_step_set_up_agree_bit_for_bit() {
    let mut cfg = Scene::paper("pressure-impact");
    cfg.numerics.scheme = cablesim::core::scheme::TimeScheme::GeneralizedAlpha { rho_inf: 0.8 };
    let sc = cablesim::scenes::build(&cfg).unwrap();
    // Newton's method proper: a probe replaces a lagged Newton matrix, which would change
    // the probed run's path (to the tolerance) for a reason other than the set-up.
    let mut fused = Stepper::new(sc.problem, exact_newton(1e-12), false).unwrap();
    let mut probed = fused.clone();
    for k in 0..300 {
        if k % 3 == 0 {
            let w = probed.positions().to_vec();
            probed.probe_next_residual(&w);
        }
        fused.step().unwrap_or_else(|e| panic!("{e}"));
        probed.step().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(fused.positions(), probed.positions(), "step {}", k + 1);
        assert_eq!(fused.velocities(), probed.velocities(), "step {}", k + 1);
    }
}

/// `stretch()` is the stretch of `positions()` after every accepted step, and stays so when
/// a step fails (the failed iterate's stretches must not leak into the final state a
/// diverging run archives) or the next residual is probed.  Both schemes, bit for bit (the
/// same formula, |r_{j+1} - r_j| N).
#[test]
fn the_stretch_reported_is_that_of_the_accepted_level_even_after_a_failed_step() {
    for scheme in [
        cablesim::core::scheme::TimeScheme::Paper,
        cablesim::core::scheme::TimeScheme::GeneralizedAlpha { rho_inf: 0.8 },
    ] {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.numerics.scheme = scheme;
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let n = cfg.cable.cells;
        let mut s = Stepper::new(sc.problem, newton(1e-12), false).unwrap();
        let of_positions = |s: &Stepper| -> Vec<f64> {
            let p = s.positions();
            (0..n).map(|j| ((p[j + 1] - p[j]) * n as f64).norm()).collect()
        };
        for k in 0..60 {
            if k % 5 == 4 {
                // One Newton update at tolerance 1e-15 cannot converge: the step fails.
                s.set_inner(InnerOptions { tol: 1e-15, max_iter: 1, ..newton(1e-12) });
                assert!(s.step().is_err(), "{scheme:?}: step {} should fail", k + 1);
                assert_eq!(s.stretch(), &of_positions(&s)[..], "{scheme:?}: after a failed step");
                s.set_inner(newton(1e-12));
                let w = s.positions().to_vec();
                s.probe_next_residual(&w);
            }
            s.step().unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.stretch(), &of_positions(&s)[..], "{scheme:?}: step {}", k + 1);
        }
    }
}

/// The same with a free end (its row: half a cell's mass, the end cell's flux doubled) and
/// gravity, for both schemes: the Jacobian of the unknown nodes, free end included, against
/// central differences (h = 1e-7; the same 1e-6 relative bound as above).
#[test]
fn newton_jacobian_with_a_free_end_matches_finite_differences() {
    for scheme in ["paper", "generalized-alpha"] {
        let mut cfg = Scene::paper("free-end");
        cfg.cable.cells = 10;
        cfg.numerics.dt = 1e-2;
        cfg.cable.mu = 1e-2;
        if scheme != "paper" {
            cfg.numerics.scheme = cablesim::core::scheme::TimeScheme::GeneralizedAlpha { rho_inf: 0.8 };
        }
        let sc = cablesim::scenes::build(&cfg).unwrap();
        let mut s = Stepper::new(sc.problem, newton(1e-12), false).unwrap();
        s.step().unwrap();
        s.step().unwrap();
        let n = cfg.cable.cells;
        let mut w: Vec<V2> = s.positions().to_vec();
        for (i, p) in w.iter_mut().enumerate().skip(1) {
            let f = i as f64;
            *p += V2::new(0.03 * (1.3 * f).sin(), 0.04 * (0.7 * f).cos());
        }
        let (res, jac) = s.probe_next_residual(&w);
        // Unknown nodes 1..=N: the free end at S = 1 is one of them.
        assert_eq!(res.len(), n);
        let h = 1e-7;
        let scale = jac.amax();
        let mut worst = 0.0f64;
        for col in 0..2 * n {
            let node = col / 2 + 1;
            let mut wp = w.clone();
            let mut wm = w.clone();
            wp[node][col % 2] += h;
            wm[node][col % 2] -= h;
            let (rp, _) = s.probe_next_residual(&wp);
            let (rm, _) = s.probe_next_residual(&wm);
            for row in 0..2 * n {
                let fd = (rp[row / 2][row % 2] - rm[row / 2][row % 2]) / (2.0 * h);
                worst = worst.max((fd - jac[(row, col)]).abs());
            }
        }
        assert!(worst <= 1e-6 * scale, "{scheme}: worst |J - FD| = {worst:e} vs scale {scale:e}");
    }
}

/// Newton converges quadratically: at every update of the paper's run (load, release,
/// first loops; 2000 steps at tol 1e-14) from a residual above 1e-10,
/// `rho_{k+1} <= C rho_k^2 + floor`.  Measured: rho_{k+1}/rho_k^2 <= 97 wherever rho_{k+1}
/// lies above 1e-13 (below it the residual is round-off: eps times the mass term's
/// ~1e7 entries, scaled by dt^2/eta_1); C = 1e3 leaves a factor 10.  A wrong block of the
/// matrix or of its factorisation, or a stale factorisation (a chord step), converges only
/// linearly, `rho_{k+1} ~ q rho_k`: from rho_k = 1e-7 a contraction q = 1e-3 already
/// exceeds the bound.
#[test]
fn newton_converges_quadratically_on_the_paper_run() {
    let cfg = Scene::paper("pressure-impact");
    let sc = cablesim::scenes::build(&cfg).unwrap();
    let mut s = Stepper::new(sc.problem, exact_newton(1e-14), false).unwrap();
    let (c, floor) = (1e3, 1e-13);
    let (mut checked, mut small) = (0, 0);
    for step in 1..=2000 {
        s.step().unwrap_or_else(|e| panic!("{e}"));
        for p in s.residual_history().windows(2) {
            if p[0] > 1e-10 {
                assert!(p[1] <= c * p[0] * p[0] + floor, "step {step}: {:e} -> {:e}", p[0], p[1]);
                checked += 1;
                small += usize::from(p[0] < 1e-7);
            }
        }
    }
    // Enough updates, and enough of them from small residuals, where the bound is tight.
    assert!(checked > 1000 && small > 100, "{checked} updates, {small} from below 1e-7");
}
