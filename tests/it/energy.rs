//! The energy budget E_T + D - W_p - W_b - W_s = E_T(0) closes, to a tolerance that shrinks
//! with dt.

use cablesim::scenes::mms::Manufactured;
use cablesim::scenes::Scene;

use crate::common::{mms_error, newton, orders, run_to_end, table};

/// On the smooth manufactured solution every budget term is active (dissipation, follower
/// pressure, moving end, body force).  The budget error must fall at least like dt^2 (the
/// scheme is third order, the quadrature of the powers is third-order Adams–Moulton).
#[test]
fn energy_budget_error_shrinks_with_dt_on_a_smooth_solution() {
    let m = Manufactured::new(cablesim::core::model::Law::Hooke, 1e-2, 0.5);
    let dts = [1.0 / 100.0, 1.0 / 200.0, 1.0 / 400.0, 1.0 / 800.0];
    let mut errs = Vec::new();
    for &dt in &dts {
        let (_, s) = mms_error(m, 200, dt, 0.5);
        let e = s.energy();
        errs.push(e.budget_error.abs() / e.total.abs());
    }
    let o = orders(&errs);
    let t = table("dt", &dts, &errs);
    assert!(o.iter().all(|&p| p >= 2.0), "budget orders {o:?}{t}");
    // And it is small at the finest rung: 1e-4 of E_T at w dt = 0.016 (measured 8e-5).
    assert!(errs[3] < 2e-4, "{t}");
}

/// The paper's pressure impact: the load pumps energy in for 10 steps, viscosity removes it
/// afterwards.  The budget closes to a small fraction of the energy put in, and halving dt
/// (with the load duration and patch kept in physical units) shrinks the error.
#[test]
fn pressure_impact_budget_closes_and_improves_with_dt() {
    let mut rel = Vec::new();
    for k in [1u64, 2] {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.cable.cells = 200;
        cfg.numerics.dt = 1.25e-3 / k as f64; // Courant 0.25 on 200 cells, then 0.125
        cfg.loads.pressure[0].half_width_cells = Some(2);
        cfg.loads.pressure[0].last_step = Some(10 * k); // same duration 0.0125
        cfg.loads.pressure[0].magnitude = 1000.0;
        cfg.numerics.steps = 400 * k; // t = 0.5: first reflections included
        cfg.numerics.inner = newton(1e-12);
        cfg.outputs.loops = false;
        let s = run_to_end(&cfg);
        let e = s.energy();
        assert!(e.pressure_work > 0.0 && e.dissipated > 0.0);
        rel.push(e.budget_error.abs() / e.pressure_work);
    }
    // Ten steps resolve the violent loaded phase coarsely (the patch reaches lam ~ 10), so
    // the error at the coarse rung is large (20 % measured); it must fall at least like
    // dt^2 when dt halves with the load kept in physical units (measured: like dt^3).
    eprintln!("pressure impact budget error / W_p: {rel:?}");
    assert!(rel[1] < rel[0] / 4.0, "{rel:?}");
    assert!(rel[1] < 0.05, "{rel:?}");
}

/// The paper's run over its full horizon (100,000 steps): once the load is off, E_T decays
/// (dE_T/dt = -P_D <= 0 in the exact problem), and the budget E_T + D - W_p holds.  The
/// budget error is set during the violent loaded phase and its aftermath (t < 1): 8.4 % of
/// W_p at dt = 5e-4, shrinking at third order with dt (see
/// `pressure_impact_budget_closes_and_improves_with_dt`); it must stay under 10 % at the end,
/// and from t = 1 to t = 50 it must drift by less than 0.2 % of W_p.  (Around the switch-off
/// the budget error passes through -15 % of W_p for two steps: the BDF3 velocity lags the
/// acceleration of ~3e4 that the load imposed.)
#[test]
fn pressure_impact_energy_decays_after_the_load_and_the_budget_holds_over_the_full_horizon() {
    let mut cfg = Scene::paper("pressure-impact");
    cfg.outputs.loops = false;
    let sc = cablesim::scenes::build(&cfg).unwrap();
    let mut s = cablesim::core::stepper::Stepper::new(sc.problem, cfg.numerics.inner, false).unwrap();
    let marks = [2_000u64, 4_000, 10_000, 20_000, 40_000, 100_000];
    let mut at_marks = Vec::new();
    let mut err_at_1 = 0.0;
    let mut drift = 0.0f64;
    let mut worst = 0.0f64;
    let mut rises = 0u64;
    let mut prev = f64::INFINITY;
    for _ in 0..cfg.numerics.steps {
        let st = s.step().unwrap_or_else(|e| panic!("{e}"));
        let e = st.energy;
        worst = worst.max(e.budget_error.abs());
        if st.step == 2_000 {
            err_at_1 = e.budget_error;
        }
        if st.step > 2_000 {
            drift = drift.max((e.budget_error - err_at_1).abs());
        }
        if st.step > cfg.loads.pressure[0].last_step.unwrap() + 1 && e.total > prev {
            rises += 1;
        }
        prev = e.total;
        if marks.contains(&st.step) {
            at_marks.push(e.total);
        }
    }
    let wp = s.energy().pressure_work;
    let worst_rel = worst / wp;
    let final_rel = s.energy().budget_error.abs() / wp;
    eprintln!(
        "E_T at t = 1, 2, 5, 10, 20, 50: {at_marks:?}; budget error final {final_rel:.4}, max {worst_rel:.4} of W_p; drift after t = 1: \
         {:.3e} of W_p; steps where E_T rose after the load: {rises}",
        drift / wp
    );
    assert!(at_marks.windows(2).all(|w| w[1] < w[0]), "{at_marks:?}");
    assert!(final_rel < 0.1, "final budget error {final_rel}");
    assert!(drift < 2e-3 * wp, "drift {drift:e} vs W_p {wp}");
}

/// The pressure impact's load given in time (`0 <= t <= 5e-3`) and in material length
/// (`half_width = 0.009`) is the paper's 10-step, 4-cell load exactly at the paper's grid
/// (the same state, bit for bit), and the same physical load on every grid: where the
/// viscosity resolves the loaded phase (mu = 1e-2, a viscous length of 50 cells at N = 500)
/// the work it does converges as the grid is refined at a fixed Courant number, the
/// differences between successive grids shrinking at least twofold per halving (first
/// order at worst: the top-hat's edges cut cells; measured 4x, 2x, 3.7x).  At the paper's
/// mu = 2.5e-4 the same load does not converge by N = 2000: the work grows by more than a
/// third per halving of the cells (measured 1.9x, 1.5x, 1.5x), the stretch at the patch's
/// edges steepening with every grid (docs/convergence.md: the loaded phase is resolved only
/// where the cells are a few times shorter than mu).
#[test]
fn the_load_in_time_and_material_length_is_the_paper_s_and_the_same_on_every_grid() {
    use cablesim::scenes::spec::ProfileKind;
    let physical = |cells: usize, mu: f64| {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.cable.cells = cells;
        cfg.cable.mu = mu;
        cfg.numerics.dt = 0.25 / cells as f64;
        let p = &mut cfg.loads.pressure[0];
        (p.half_width_cells, p.half_width) = (None, Some(0.009));
        (p.profile, p.first_step, p.last_step, p.start, p.end) =
            (ProfileKind::Times, None, None, Some(0.0), Some(5e-3));
        // t = 0.02: the load and three times its duration after.
        cfg.numerics.steps = (0.02 * cells as f64 / 0.25).round() as u64;
        cfg.outputs.loops = false;
        cfg
    };
    let paper = {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.numerics.steps = 40;
        cfg.outputs.loops = false;
        run_to_end(&cfg)
    };
    let at_500 = run_to_end(&physical(500, 2.5e-4));
    assert_eq!(paper.positions(), at_500.positions(), "the paper's load, given in time and length");
    assert_eq!(paper.velocities(), at_500.velocities());
    let work = |mu: f64| -> Vec<f64> {
        [250usize, 500, 1000, 2000]
            .iter()
            .map(|&n| run_to_end(&physical(n, mu)).energy().pressure_work)
            .collect()
    };
    let (resolved, paper_mu) = (work(1e-2), work(2.5e-4));
    let d: Vec<f64> = resolved.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    eprintln!("W_p at N = 250, 500, 1000, 2000: mu = 1e-2 {resolved:?}, mu = 2.5e-4 {paper_mu:?}");
    assert!(d.windows(2).all(|w| w[1] < 0.5 * w[0]), "W_p {resolved:?}");
    // The finest difference is a small fraction of the work: the same load.
    assert!(d[2] < 0.01 * resolved[3], "W_p {resolved:?}");
    assert!(paper_mu.windows(2).all(|w| w[1] > 1.33 * w[0]), "W_p {paper_mu:?}");
}
