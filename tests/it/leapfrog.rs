//! The explicit leapfrog: its order, its agreement with the implicit schemes, its energy
//! budget, its stability limit (sharp, and enforced with a diagnosis), and the Courant
//! choice of dt.

use cablesim::core::model::{Law, V2};
use cablesim::core::scheme::leapfrog;
use cablesim::core::scheme::TimeScheme;
use cablesim::core::stepper::{StepError, Stepper};
use cablesim::scenes::mms::{self, Manufactured};
use cablesim::scenes::Scene;

use crate::common::{laws, mirror_error, newton, orders, table};

/// Runs the manufactured solution with `scheme` to `t_end` and returns the positions.
fn mms_positions(m: Manufactured, cells: usize, dt: f64, t_end: f64, scheme: TimeScheme) -> Vec<V2> {
    let steps = (t_end / dt).round() as u64;
    let sc = mms::scenario_with(m, cells, dt, steps, scheme);
    let mut s = Stepper::new(sc.problem, newton(1e-13), false).unwrap();
    for _ in 0..steps {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    s.positions().to_vec()
}

fn max_diff(a: &[V2], b: &[V2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

/// Second order in time on the manufactured solution (every term active: both laws,
/// viscosity, follower pressure, body force, a moving end).  The error is measured against
/// the same grid's semi-discrete solution (the leapfrog at dt/16 of the finest rung, whose own
/// time error is 256x smaller), so the spatial error does not mask the time error.
#[test]
fn leapfrog_time_order_is_two_on_the_manufactured_solution() {
    for law in laws() {
        // mu = 1e-3 on 100 cells: the viscous limit dS^2/(4 mu) = 0.025 is far from the
        // steps used; the elastic limit is dS = 0.01.
        let m = Manufactured::new(law, 1e-3, 0.5);
        let dts = [1.0 / 400.0, 1.0 / 800.0, 1.0 / 1600.0, 1.0 / 3200.0];
        let reference = mms_positions(m, 100, 1.0 / 51200.0, 0.5, TimeScheme::Leapfrog);
        let errs: Vec<f64> = dts
            .iter()
            .map(|&dt| max_diff(&mms_positions(m, 100, dt, 0.5, TimeScheme::Leapfrog), &reference))
            .collect();
        let o = orders(&errs);
        let t = table("dt", &dts, &errs);
        // Second order: every observed order within [1.85, 2.1], the finest pair within
        // [1.95, 2.05].  The coarse rungs are pre-asymptotic for the grid's highest modes
        // (w dt = 2 dt/dS = 0.5 at dt = 1/400), which the initial data excite: measured
        // orders 1.80, 1.90, 1.96 from dt = 1/200 on, approaching 2.
        assert!(
            o.iter().all(|&p| (1.85..=2.1).contains(&p)) && (1.95..=2.05).contains(o.last().unwrap()),
            "{law:?} leapfrog time orders {o:?}{t}"
        );
    }
}

/// The leapfrog and generalized-alpha converge to the same semi-discrete solution: at a small
/// step they agree far below either's distance from the exact solution (the spatial error).
/// (Not the paper's scheme: its 1/dt^2 history terms put a rounding floor of ~3e-7 on it at
/// these steps, measured with the same probe: its distance to both others grows from
/// dt = 1/6400 to 1/25600.)
#[test]
fn leapfrog_and_generalized_alpha_agree_at_small_steps() {
    for law in laws() {
        let m = Manufactured::new(law, 1e-2, 0.5);
        // 50 cells, dt = 1/12800.  Measured (Hooke): leapfrog vs generalized-alpha 4.7e-7,
        // 1.2e-7, 2.9e-8 at dt = 1/3200, 1/6400, 1/12800 (second order: the leapfrog's time
        // error), spatial error 3.2e-6.  Bound: twice the measured 2.9e-8, and 3 % of the
        // spatial error.
        let dt = 1.0 / 12800.0;
        let lf = mms_positions(m, 50, dt, 0.5, TimeScheme::Leapfrog);
        let ga = mms_positions(m, 50, dt, 0.5, TimeScheme::GeneralizedAlpha { rho_inf: 0.8 });
        let exact: Vec<V2> =
            (0..=50).map(|i| cablesim::scenes::Reference::position(&m, i as f64 / 50.0, 0.5)).collect();
        let between = max_diff(&lf, &ga);
        let spatial = max_diff(&ga, &exact);
        assert!(between < 6e-8, "{law:?}: leapfrog vs generalized-alpha {between:e}");
        assert!(between < 3e-2 * spatial, "{law:?}: {between:e} vs spatial {spatial:e}");
    }
}

fn transverse(cells: usize, dt: f64, steps: u64) -> Scene {
    let mut c = Scene::paper("transverse-impact");
    c.cable.law = Law::Hooke;
    c.cable.mu = 0.0;
    c.set_end_speed(0.5);
    c.cable.cells = cells;
    c.numerics.dt = dt;
    c.numerics.steps = steps;
    c.numerics.scheme = TimeScheme::Leapfrog;
    c.outputs.loops = false;
    c
}

/// The limit is sharp: on the inviscid transverse impact (200 cells, limit dS) the leapfrog
/// with its guard off stays bounded at 0.98 of the limit and blows up at 1.02 (the impulsive
/// start excites the grid's highest mode, which lies (pi/2N)^2 = 6e-5 relatively below
/// 4/dS^2); with the guard on, the step at 1.02 is refused with a diagnosis naming the limit.
#[test]
fn the_stability_limit_is_sharp_and_the_guard_stops_a_step_above_it() {
    let n = 200;
    let limit = transverse(n, 1e-3, 1).explicit_step_limit().unwrap();
    assert!((limit - 1.0 / n as f64).abs() < 1e-15, "inviscid, unloaded Hooke: dS, got {limit}");
    let energy_after = |frac: f64, steps: u64| {
        let c = transverse(n, frac * limit, steps);
        let sc = cablesim::scenes::build(&c).unwrap();
        let mut s = Stepper::new(sc.problem, c.numerics.inner, false).unwrap();
        s.set_stability_guard(false);
        for _ in 0..steps {
            if s.step().is_err() {
                return f64::INFINITY;
            }
        }
        let e = s.energy();
        if e.total.is_finite() {
            e.total / e.boundary_work
        } else {
            f64::INFINITY
        }
    };
    // Stable: the energy stays the end's work (ratio ~1); unstable: it grows by orders.
    let below = energy_after(0.98, 1500);
    let above = energy_after(1.02, 1500);
    assert!((below - 1.0).abs() < 0.05, "0.98 x limit: E_T / W_b = {below}");
    assert!(above > 1e3, "1.02 x limit: E_T / W_b = {above}");

    let c = transverse(n, 1.02 * limit, 10);
    let sc = cablesim::scenes::build(&c).unwrap();
    let mut s = Stepper::new(sc.problem, c.numerics.inner, false).unwrap();
    match s.step() {
        Err(e @ StepError::Unstable { step: 1, .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("stability limit 5.0000e-3") && msg.contains("elastic limit"), "{msg}");
        }
        other => panic!("expected the guard to stop step 1, got {other:?}"),
    }
    assert_eq!(s.step_count(), 0, "a refused step leaves the state alone");
}

/// Viscosity and pressure lower the limit as the formula says, and Mooney–Rivlin in
/// compression (c_L^2 = T' grows as 1/lam^4) stops the run with the cell and its stretch
/// named.  Measured on the paper's pressure impact with beta = 0.6: the compressed patch
/// reaches stretch 0.44 (c_L = 4.0) at step ~4100, where dS/c_L < dt = 5e-4.
#[test]
fn the_guard_follows_viscosity_pressure_and_mooney_rivlin_compression() {
    let mut c = Scene::paper("pressure-impact");
    c.numerics.scheme = TimeScheme::Leapfrog;
    c.outputs.loops = false;
    let ds: f64 = 1.0 / 500.0;
    let expect = leapfrog::stable_dt(1.0, 2.5e-4, 500.0, 3000.0);
    let g = 4.0 * 2.5e-4 / (ds * ds);
    let w2 = 4.0 / (ds * ds) + 3000.0 / ds;
    assert!((expect - 2.0 / (g + (g * g + w2).sqrt())).abs() < 1e-18);
    assert!((c.explicit_step_limit().unwrap() - expect).abs() < 1e-18, "step 1 carries the pressure");
    // The paper's dt is within the limit during the load (0.46 of it) and after.
    assert!(c.numerics.dt < 0.5 * expect);

    c.cable.law = Law::MooneyRivlin { beta: 0.6 };
    c.numerics.steps = 6000;
    let sc = cablesim::scenes::build(&c).unwrap();
    let mut s = Stepper::new(sc.problem, c.numerics.inner, false).unwrap();
    let e = loop {
        match s.step() {
            Ok(st) => assert!(st.step < 6000, "Mooney–Rivlin compression must hit the limit"),
            Err(e) => break e,
        }
    };
    let StepError::Unstable { c_max, stretch, cell, limit, dt, .. } = e else { panic!("{e}") };
    assert!(c_max > 3.0 && stretch < 0.6 && dt > limit, "{e}");
    assert!((s.stretch()[cell] - stretch).abs() < 1e-15, "the named cell is the compressed one: {e}");
}

/// Inviscid transverse impact (Hooke, V = 0.5) at Courant 1 (the limit), 800 cells, to
/// t = 0.4: the energy budget closes without drift (symplectic) and the profile is closer to
/// the exact solution than the time-exact semi-discretisation (L1 5.5e-5 against 6.2e-5:
/// the leapfrog's dispersion error partly cancels the spatial one near Courant 1).
#[test]
fn inviscid_transverse_impact_at_courant_one_is_accurate_and_conserves_energy() {
    let mut c = transverse(800, 1.0 / 800.0, 320);
    c.set_courant(1.0).unwrap();
    assert_eq!(c.numerics.dt, 1.0 / 800.0);
    assert_eq!(c.numerics.steps, 320);
    let sc = cablesim::scenes::build(&c).unwrap();
    let reference = sc.reference.clone().unwrap();
    let mut s = Stepper::new(sc.problem, c.numerics.inner, false).unwrap();
    let mut at40 = 0.0;
    for _ in 0..320 {
        let st = s.step().unwrap_or_else(|e| panic!("{e}"));
        if st.step == 40 {
            at40 = st.energy.budget_error;
        }
    }
    let l1 = cablesim::scenes::reference::l1_error(&*reference, s.positions(), s.time());
    let e = s.energy();
    let rel = e.budget_error / e.boundary_work;
    eprintln!(
        "L1 {l1:.3e}, budget error {:.3e} ({rel:.2e} of the work), {at40:.3e} at step 40",
        e.budget_error
    );
    // Measured L1 5.51e-5 (the time-exact semi-discretisation: 6.2e-5).
    assert!(l1 < 6.2e-5, "L1 {l1:e}");
    // The budget error is the impulsive start's (the first steps' quadrature of a power that
    // jumps): measured -1.1e-4 of the work at t = 0.4, and it does not grow after step 40
    // (a drift would): -1.15e-3 of the work there, 0.8x the final in absolute terms.
    assert!(rel.abs() < 2e-4, "budget {rel:e}");
    assert!(e.budget_error.abs() <= at40.abs(), "the budget error drifts: {at40:e} -> {:e}", e.budget_error);
}

/// The pressure impact with the leapfrog keeps the mirror symmetry S <-> 1-S to rounding
/// through the violent load and the first interactions (2000 steps, stretch up to 30).
#[test]
fn leapfrog_keeps_the_pressure_impacts_mirror_symmetry() {
    let mut c = Scene::paper("pressure-impact");
    c.numerics.scheme = TimeScheme::Leapfrog;
    c.numerics.steps = 2000;
    c.outputs.loops = false;
    let s = crate::common::run_to_end(&c);
    let e = mirror_error(s.positions());
    // Rounding of 2000 steps of sums in opposite orders on the two halves: ~1e-13 measured.
    assert!(e < 1e-10, "mirror error {e:e}");
}

/// The energy budget of the leapfrog on the manufactured solution (dissipation, follower
/// pressure, moving end, body force all active) falls like dt^2, the scheme's order.
#[test]
fn leapfrog_energy_budget_error_falls_at_second_order_on_the_manufactured_solution() {
    let m = Manufactured::new(Law::Hooke, 1e-3, 0.5);
    let dts: [f64; 4] = [1.0 / 400.0, 1.0 / 800.0, 1.0 / 1600.0, 1.0 / 3200.0];
    let errs: Vec<f64> = dts
        .iter()
        .map(|&dt| {
            let steps = (0.5 / dt).round() as u64;
            let sc = mms::scenario_with(m, 100, dt, steps, TimeScheme::Leapfrog);
            let mut s = Stepper::new(sc.problem, newton(1e-13), false).unwrap();
            for _ in 0..steps {
                s.step().unwrap_or_else(|e| panic!("{e}"));
            }
            let e = s.energy();
            e.budget_error.abs() / e.total.abs()
        })
        .collect();
    let o = orders(&errs);
    let t = table("dt", &dts, &errs);
    // At least second order on every rung (a first-order leak anywhere, e.g. a power
    // evaluated with the wrong velocity, would show as 1).
    assert!(o.iter().all(|&p| p >= 1.9), "leapfrog budget orders {o:?}{t}");
}

/// A free end under gravity (the hanging-cable family: the free end's half mass and natural
/// boundary condition): the leapfrog and generalized-alpha agree to the leapfrog's time error,
/// and the leapfrog's budget closes.
#[test]
fn leapfrog_with_a_free_end_agrees_with_generalized_alpha() {
    let run = |scheme: TimeScheme, dt: f64| {
        let mut c = Scene::paper("free-end");
        c.numerics.scheme = scheme;
        let t_end = c.t_end();
        c.numerics.dt = dt;
        c.numerics.steps = (t_end / dt).round() as u64;
        c.numerics.inner = newton(1e-13);
        c.outputs.loops = false;
        crate::common::run_to_end(&c)
    };
    let base = Scene::paper("free-end");
    let dt = 0.25 * base.explicit_step_limit().unwrap();
    let lf = run(TimeScheme::Leapfrog, dt);
    let lf2 = run(TimeScheme::Leapfrog, dt / 2.0);
    let ga = run(TimeScheme::GeneralizedAlpha { rho_inf: 1.0 }, dt / 2.0);
    let own = max_diff(lf.positions(), lf2.positions());
    let between = max_diff(lf2.positions(), ga.positions());
    let e = lf2.energy();
    let scale = e.total.abs() + e.source_work.abs() + e.dissipated;
    eprintln!("free end: leapfrog dt vs dt/2 {own:.3e}, leapfrog vs g-alpha {between:.3e}, budget {:.3e} of {scale:.3e}", e.budget_error);
    // Both second order to the same solution: their difference at dt/2 is of the size of the
    // leapfrog's own change from dt to dt/2 (3/4 of its error at dt), within a factor 2.
    assert!(between < 2.0 * own, "leapfrog vs generalized-alpha {between:e}, leapfrog's own change {own:e}");
    assert!(e.budget_error.abs() < 1e-3 * scale, "{e:?}");
}

/// Halving dt with the load kept in physical units shrinks the leapfrog's budget error on the
/// pressure impact (the violent loaded phase is where it is made).
#[test]
fn leapfrog_pressure_impact_budget_improves_with_dt() {
    let mut rel = Vec::new();
    for k in [1u64, 2, 4] {
        let mut cfg = Scene::paper("pressure-impact");
        cfg.numerics.scheme = TimeScheme::Leapfrog;
        cfg.cable.cells = 200;
        cfg.numerics.dt = 1.25e-3 / k as f64;
        cfg.loads.pressure[0].half_width_cells = Some(2);
        cfg.loads.pressure[0].last_step = Some(10 * k);
        cfg.loads.pressure[0].magnitude = 1000.0;
        cfg.numerics.steps = 400 * k;
        cfg.outputs.loops = false;
        let s = crate::common::run_to_end(&cfg);
        let e = s.energy();
        rel.push(e.budget_error.abs() / e.pressure_work);
    }
    eprintln!("leapfrog pressure impact budget error / W_p: {rel:?}");
    // Second order: each halving cuts it by at least 3 (4 asymptotically).
    assert!(rel[1] < rel[0] / 3.0 && rel[2] < rel[1] / 3.0, "{rel:?}");
}
