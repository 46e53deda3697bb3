//! The energy budget E_T + D - W_p - W_b - W_s = E_T(0) closes, to a tolerance that shrinks
//! with dt.

use cablesim::config::{RunConfig, SceneKind};
use cablesim::scenes::mms::Manufactured;

use crate::common::{mms_error, newton, orders, run_to_end, table};

/// On the smooth manufactured solution every budget term is active (dissipation, follower
/// pressure, moving end, body force).  The budget error must fall at least like dt^2 (the
/// scheme is third order, the quadrature of the powers is third-order Adams–Moulton).
#[test]
fn energy_budget_error_shrinks_with_dt_on_a_smooth_solution() {
    let m = Manufactured::new(cablesim::model::Law::Hooke, 1e-2, 0.5);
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
        let mut cfg = RunConfig::defaults(SceneKind::PressureImpact);
        cfg.cells = 200;
        cfg.dt = 1.25e-3 / k as f64; // Courant 0.25 on 200 cells, then 0.125
        cfg.pressure_half_width = 2;
        cfg.pressure_steps = 10 * k; // same duration 0.0125
        cfg.pressure = 1000.0;
        cfg.steps = 400 * k; // t = 0.5: first reflections included
        cfg.inner = newton(1e-12);
        cfg.detect_loops = false;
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
