//! The hard-case suite: each case has its documented outcome, stable and accurate (with the
//! measured error) or stopped with a diagnosis.  Outcomes measured with the commands in the
//! README's hard-case table.

use std::sync::atomic::AtomicBool;

use cablesim::core::inner::{InnerOptions, InnerSolver};
use cablesim::core::model::Law;
use cablesim::core::scheme::TimeScheme;
use cablesim::run::{self as runner, Finished, RunError, RunOptions, Status};
use cablesim::scenes::exact::TransverseImpact;
use cablesim::scenes::Scene;

fn run(cfg: &Scene) -> Finished {
    let sc = cablesim::scenes::build(cfg).expect("valid config");
    runner::run(cfg, "hard-case", sc, &RunOptions::default(), &mut [], &AtomicBool::new(false))
}

fn ga(rho_inf: f64) -> TimeScheme {
    TimeScheme::GeneralizedAlpha { rho_inf }
}

fn rk4(max_iter: u32) -> InnerOptions {
    InnerOptions { solver: Scene::rk4_default(), tol: 1e-12, max_iter }
}

/// The pressure impact at Courant `cn`, with Newton's method proper: the outcomes below at the
/// edge of Newton's reach (near collapse, Courant 2) depend on the iteration's path at the
/// tolerance's level, and were measured with the exact Jacobian.  The lagged matrix (the
/// default) reaches states there from which the exact iteration fails as well (measured:
/// from the lagged run's state before step 6314 of the inviscid generalized-alpha case,
/// and before step 22 at Courant 2, exact Newton stalls at 2e-7 and needs all 30 updates);
/// its own ladder is `the_lagged_newton_matrix_keeps_the_courant_ladders_up_to_their_edge`.
fn pressure(cn: f64, steps: u64) -> Scene {
    let mut c = Scene::paper("pressure-impact");
    c.numerics.dt = cn / c.cable.cells as f64;
    c.numerics.steps = steps;
    c.numerics.inner.solver = InnerSolver::EXACT_NEWTON;
    c.outputs.loops = false;
    c
}

#[test]
fn inviscid_pressure_impact_with_the_papers_scheme_stops_with_a_diagnosis() {
    let mut c = pressure(0.25, 10_000);
    c.cable.mu = 0.0;
    let f = run(&c);
    assert_eq!(f.outcome.status, Status::Diverged);
    let e = f.outcome.error.expect("an error");
    assert!(matches!(e, RunError::EnergyGrowth { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("inviscid run with the 5-level scheme") && msg.contains("--scheme generalized-alpha"),
        "{msg}"
    );
    // Measured: stops at step 75, when the unexplained energy passes half the work put in.
    assert!(f.outcome.steps < 200, "{}", f.outcome.steps);
}

/// The same inviscid run with generalized-alpha (rho_inf 0.8): bounded over 10,000 steps
/// although segments are compressed to a stretch of 0.003 (the ill-posed compression makes
/// grid-scale wrinkles that only the scheme's high-frequency dissipation removes), and the
/// energy budget error is negative: energy is lost to the stated numerical dissipation, never
/// created (measured: -3.54, 29 % of W_p over 10,000 steps).
#[test]
fn inviscid_pressure_impact_with_generalized_alpha_stays_bounded_through_near_collapse() {
    let mut c = pressure(0.25, 10_000);
    c.cable.mu = 0.0;
    c.numerics.scheme = ga(0.8);
    let sc = cablesim::scenes::build(&c).unwrap();
    let mut s = cablesim::core::stepper::Stepper::new(sc.problem, c.numerics.inner, false).unwrap();
    let (mut lmin, mut lmax, mut emax) = (f64::INFINITY, 0.0f64, 0.0f64);
    for _ in 0..c.numerics.steps {
        let st = s.step().unwrap_or_else(|e| panic!("{e}"));
        lmin = lmin.min(st.lambda_min);
        lmax = lmax.max(st.lambda_max);
        emax = emax.max(st.energy.total);
        assert!(
            st.energy.budget_error < 0.01 * st.energy.pressure_work.max(1.0),
            "energy created at step {}",
            st.step
        );
    }
    let e = s.energy();
    eprintln!(
        "stretch {lmin:.4} .. {lmax:.2}, budget error {:.3} of W_p {:.3}",
        e.budget_error, e.pressure_work
    );
    assert!(lmin > 0.0 && lmin < 0.01, "near-collapse expected, got {lmin}");
    assert!(lmax < 100.0 && emax <= e.pressure_work, "bounded: lam_max {lmax}, E_max {emax}");
    assert!(e.budget_error < 0.0 && e.budget_error > -0.35 * e.pressure_work, "{e:?}");
}

/// The same inviscid run with the leapfrog: it has no numerical dissipation, so the grid-scale
/// wrinkles of the ill-posed compression (c_T^2 < 0 grows fastest at the grid scale) are not
/// removed: the run completes 10,000 steps within the stability limit, but the budget error
/// is positive (energy created, measured +2.8 = 25 % of W_p = 11.4, E_T above W_p) and cells
/// are compressed to a stretch of 3e-4.  The leapfrog needs the physical viscosity here (with
/// the paper's mu it runs the full 100,000 steps with a budget error of -3.4 % of W_p).
#[test]
fn inviscid_pressure_impact_with_the_leapfrog_creates_energy_where_compression_is_ill_posed() {
    let mut c = pressure(0.25, 10_000);
    c.cable.mu = 0.0;
    c.numerics.scheme = TimeScheme::Leapfrog;
    let f = run(&c);
    assert_eq!(f.outcome.status, Status::Completed, "{:?}", f.outcome.error);
    let e = f.stepper.energy();
    let lmin = f.stepper.stretch().iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "budget error {:.3} of W_p {:.3}, E_T {:.3}, stretch min now {lmin:.2e}",
        e.budget_error, e.pressure_work, e.total
    );
    assert!(e.budget_error > 0.1 * e.pressure_work && e.budget_error < 0.5 * e.pressure_work, "{e:?}");
    let mut v = pressure(0.25, 10_000);
    v.numerics.scheme = TimeScheme::Leapfrog;
    let f = run(&v);
    let e = f.stepper.energy();
    assert_eq!(f.outcome.status, Status::Completed, "{:?}", f.outcome.error);
    assert!(e.budget_error.abs() < 0.05 * e.pressure_work, "with the paper's mu: {e:?}");
}

/// Inviscid transverse impact, 10,000 steps (dt 1e-4, t = 1): generalized-alpha conserves
/// the energy budget (the end's work U V^2 t goes into E_T) to 1e-4 of the work (measured
/// 2e-5 at rho_inf = 1, below 1e-5 at 0.8), and the angle is within 0.05 % of the exact
/// solution (the paper's scheme needs mu > 0 for the same run on coarser steps).
#[test]
fn inviscid_transverse_impact_with_generalized_alpha_conserves_energy_over_10000_steps() {
    for rho in [1.0, 0.8] {
        let mut c = Scene::paper("transverse-impact");
        c.cable.mu = 0.0;
        c.numerics.dt = 1e-4;
        c.numerics.steps = 10_000;
        c.numerics.scheme = ga(rho);
        c.outputs.loops = false;
        let f = run(&c);
        assert_eq!(f.outcome.status, Status::Completed, "{:?}", f.outcome.error);
        let e = f.stepper.energy();
        let exact = TransverseImpact::new(c.cable.law, c.end_speed().unwrap(), 1.0).unwrap();
        assert!((e.boundary_work / exact.energy_input(1.0) - 1.0).abs() < 1e-2, "{e:?}");
        assert!(e.budget_error.abs() < 1e-4 * e.boundary_work, "rho_inf {rho}: {e:?}");
        let err = exact.errors(f.stepper.positions(), f.stepper.stretch(), 1.0);
        assert!(err.theta_rel.abs() < 5e-4, "rho_inf {rho}: angle error {:.4} %", 100.0 * err.theta_rel);
    }
}

/// Courant numbers 0.5, 1, 2, 4 on the transverse impact: both inner solvers converge at all
/// of them.  Newton takes 1.1 to 3.1 iterations per step; the pseudo-time RK needs more as
/// the spectrum widens with the Courant number (measured 10.4, 17.6, 45.5, 174 per step, up to
/// 1771 on the worst step at Cn 4), which is why Newton is the fast path.
#[test]
fn courant_ladder_on_the_transverse_impact_for_both_inner_solvers() {
    let mut rk_iters = Vec::new();
    for cn in [0.5, 1.0, 2.0, 4.0] {
        let mut c = Scene::paper("transverse-impact");
        c.numerics.inner.solver = InnerSolver::EXACT_NEWTON;
        c.numerics.dt = cn / c.cable.cells as f64;
        c.numerics.steps = (0.8 / c.numerics.dt).round() as u64;
        c.outputs.loops = false;
        let f = run(&c);
        assert_eq!(f.outcome.status, Status::Completed, "newton at Cn {cn}: {:?}", f.outcome.error);
        let newton_iters = f.stepper.total_inner_iterations() as f64 / c.numerics.steps as f64;
        c.numerics.inner = rk4(2000);
        let f = run(&c);
        assert_eq!(f.outcome.status, Status::Completed, "rk4 at Cn {cn}: {:?}", f.outcome.error);
        let it = f.stepper.total_inner_iterations() as f64 / c.numerics.steps as f64;
        assert!(newton_iters < 4.0 && it > 2.0 * newton_iters, "Cn {cn}: newton {newton_iters}, rk4 {it}");
        rk_iters.push(it);
    }
    assert!(
        rk_iters.windows(2).all(|w| w[1] > w[0]),
        "RK iterations grow with the Courant number: {rk_iters:?}"
    );
}

/// The pressure impact with its load applied for one step at Courant 0.5, 1, 2, 4: Newton
/// (with backtracking) completes up to Cn 2 and stops at Cn 4 on the first step; the RK
/// pseudo-time iteration completes at Cn 0.5 and stops at Cn >= 1 on the first step, naming
/// the operator's spectrum (the follower pressure's antisymmetric part |p|/dS then exceeds
/// the mass term eta_1/dt^2, outside any pseudo-time stability region).
#[test]
fn courant_ladder_on_the_pressure_impact_for_both_inner_solvers() {
    for (cn, newton_ok, rk_ok) in
        [(0.5, true, true), (1.0, true, false), (2.0, true, false), (4.0, false, false)]
    {
        let mut c = pressure(cn, (1.0 / (cn / 500.0)) as u64);
        c.loads.pressure[0].last_step = Some(1);
        let f = run(&c);
        assert_eq!(
            f.outcome.status == Status::Completed,
            newton_ok,
            "newton at Cn {cn}: {:?}",
            f.outcome.error
        );
        c.numerics.inner = rk4(2000);
        let f = run(&c);
        assert_eq!(f.outcome.status == Status::Completed, rk_ok, "rk4 at Cn {cn}: {:?}", f.outcome.error);
        if !rk_ok {
            let msg = f.outcome.error.unwrap().to_string();
            assert!(msg.contains("step 1 ") && msg.contains("no pseudo-time step converges"), "{msg}");
        }
    }
}

/// Ten times the paper's pressure (30,000): the patch is torn to a stretch of 3e6 within four
/// steps and Newton stops on step 5 with the node and the stretch named.
#[test]
fn ten_times_the_papers_pressure_stops_with_a_diagnosis() {
    let mut c = pressure(0.25, 4000);
    c.loads.pressure[0].magnitude = 30_000.0;
    let f = run(&c);
    assert_eq!(f.outcome.status, Status::Diverged);
    let msg = f.outcome.error.unwrap().to_string();
    assert!(msg.contains("step 5 ") && msg.contains("node 24") && msg.contains("stretch there"), "{msg}");
}

/// A 4000-cell grid (dt 6.25e-5, Courant 0.25, the same patch and duration in physical
/// units) through the first interaction: it completes, and the finer grid sharpens the
/// compression (smallest stretch 0.17 by t = 1, against 0.43 on the paper's 500 cells).
#[test]
fn a_4000_cell_grid_runs_through_the_first_interaction() {
    let mut c = pressure(0.25, 16_000);
    c.cable.cells = 4000;
    c.numerics.dt = 6.25e-5;
    c.loads.pressure[0].half_width_cells = Some(32);
    c.loads.pressure[0].last_step = Some(80);
    let f = run(&c);
    assert_eq!(f.outcome.status, Status::Completed, "{:?}", f.outcome.error);
    let lmin = f.stepper.stretch().iter().copied().fold(f64::INFINITY, f64::min);
    assert!(lmin > 0.0 && f.stepper.energy().total.is_finite());
}

/// Mooney–Rivlin at beta 0 (V = 0.5: beta 0 admits V < 0.574 only) and 1 (V = 1), and beta
/// 0.6 at V = 1.16, just below its admissibility limit 1.1676: all complete at the paper's
/// resolution and viscosity with the angle within 0.5 % of the exact solution; V = 1 at
/// beta 0 is rejected before running, naming the limit.
#[test]
fn mooney_rivlin_extremes_and_near_limit_speed() {
    for (beta, v) in [(0.0, 0.5), (1.0, 1.0), (0.6, 1.16)] {
        let l = cablesim::studies::validate::Ladder {
            law: Law::MooneyRivlin { beta },
            speed: v,
            mu: 2.5e-4,
            scale_mu_with_grid: false,
            courant: 0.25,
            cells: vec![500],
            times: vec![0.8],
            inner: InnerOptions { solver: InnerSolver::NEWTON, tol: 1e-12, max_iter: 30 },
            scheme: TimeScheme::Paper,
        };
        let r = cablesim::studies::validate::run_rung(&l, 500);
        assert!(r.failure.is_none(), "beta {beta}: {:?}", r.failure);
        let e = r.errors[0];
        eprintln!(
            "beta {beta} V {v}: angle {:+.4} %, stretch {:+.4} %",
            100.0 * e.theta_rel,
            100.0 * e.lam1_rel
        );
        assert!(e.theta_rel.abs() < 5e-3, "beta {beta}: {e:?}");
    }
    let mut c = Scene::paper("transverse-impact");
    c.cable.law = Law::MooneyRivlin { beta: 0.0 };
    let e = c.validate().unwrap_err();
    assert_eq!(e.parameter, "ends.left.velocity");
    assert!(e.expected.contains("0.573"), "{e}");
}

/// A segment of exactly zero length: the tension direction r_S/lam is undefined (0/0).  The
/// first step stops with a diagnosis naming the node next to the collapsed cell and its
/// stretch 0, instead of producing NaNs silently.
#[test]
fn a_collapsed_segment_stops_the_first_step_with_a_diagnosis() {
    let cfg = Scene::paper("pressure-impact");
    let mut sc = cablesim::scenes::build(&cfg).unwrap();
    if let cablesim::core::stepper::InitialHistory::Rest(p) = &mut sc.problem.initial {
        p[101] = p[100]; // cell 100 has zero length
    }
    let mut s = cablesim::core::stepper::Stepper::new(sc.problem, cfg.numerics.inner, false).unwrap();
    let e = s.step().unwrap_err();
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(msg.contains("step 1 ") && (msg.contains("node 100") || msg.contains("node 101")), "{msg}");
    assert!(msg.contains("stretch there") && msg.contains(" 0.0000"), "{msg}");
    assert!(msg.contains("collapsed") && msg.contains("tension direction"), "{msg}");
}

/// The default lagged Newton matrix on both Courant ladders: every step converges to the same
/// tolerance wherever the exact iteration is robust (the transverse impact at Courant 0.5 to
/// 4, the pressure impact at 0.5 and 1), with more, cheaper updates per step than the exact
/// Jacobian (measured 2.2-4.1 per step against 1.1-3.1 on the transverse impact, 2.4 and 3.9
/// against 1.3 and 3.1 on the pressure impact; an update with a stored matrix costs
/// about half of a fresh one, `bench kernels`) but never more than twice as many, and at
/// most 5 per step on average.  At Courant 2 on the pressure impact it stops on step 22 with
/// the iteration cap, in a state from which exact Newton also needs all 30 updates (see
/// `pressure`).
#[test]
fn the_lagged_newton_matrix_keeps_the_courant_ladders_up_to_their_edge() {
    let iterations = |c: &Scene| {
        let f = run(c);
        assert_eq!(f.outcome.status, Status::Completed, "{:?}", f.outcome.error);
        f.stepper.total_inner_iterations() as f64 / c.numerics.steps as f64
    };
    for cn in [0.5, 1.0, 2.0, 4.0] {
        let mut c = Scene::paper("transverse-impact");
        c.numerics.dt = cn / c.cable.cells as f64;
        c.numerics.steps = (0.8 / c.numerics.dt).round() as u64;
        c.outputs.loops = false;
        assert_eq!(c.numerics.inner.solver, InnerSolver::NEWTON, "the default");
        let lagged = iterations(&c);
        c.numerics.inner.solver = InnerSolver::EXACT_NEWTON;
        let exact = iterations(&c);
        eprintln!("transverse impact Cn {cn}: lagged {lagged:.2}, exact {exact:.2} updates per step");
        // More updates than the exact Jacobian's: the matrix is reused (each reused update
        // contracts less); fewer than twice as many and under 5 per step.
        assert!(
            lagged > exact && lagged < 5.0 && lagged < 2.0 * exact,
            "Cn {cn}: lagged {lagged}, exact {exact}"
        );
    }
    for cn in [0.5, 1.0] {
        let mut c = pressure(cn, (1.0 / (cn / 500.0)) as u64);
        c.loads.pressure[0].last_step = Some(1);
        c.numerics.inner.solver = InnerSolver::NEWTON;
        let lagged = iterations(&c);
        c.numerics.inner.solver = InnerSolver::EXACT_NEWTON;
        let exact = iterations(&c);
        eprintln!("pressure impact Cn {cn}: lagged {lagged:.2}, exact {exact:.2} updates per step");
        assert!(lagged > exact && lagged < 2.0 * exact, "Cn {cn}: lagged {lagged}, exact {exact}");
    }
}
