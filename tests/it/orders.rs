//! Observed orders of accuracy on the manufactured solution: 3 in time, 2 in space.

use cablesim::scenes::mms::Manufactured;

use crate::common::{laws, mms_error, orders, table};

/// At a fine fixed grid the error is dominated by the time discretisation (the spatial
/// error of 1000 cells is ~8e-9, three decades below the finest rung's time error of
/// ~2e-5), so halving dt must cut it by ~2^3.
#[test]
fn mms_time_order_is_three_at_fixed_fine_grid() {
    for law in laws() {
        let m = Manufactured::new(law, 1e-2, 0.5);
        let dts = [1.0 / 40.0, 1.0 / 80.0, 1.0 / 160.0, 1.0 / 320.0];
        let errs: Vec<f64> = dts.iter().map(|&dt| mms_error(m, 1000, dt, 0.5).0).collect();
        let o = orders(&errs);
        let t = table("dt", &dts, &errs);
        // Asymptotic third order: every observed order within [2.7, 3.3] (the coarsest rung
        // has w dt = 0.31, still in the asymptotic range of a third-order formula).
        assert!(o.iter().all(|&p| (2.7..=3.3).contains(&p)), "{law:?} time orders {o:?}{t}");
    }
}

/// At a small fixed dt the error is dominated by the second-order space discretisation
/// (time error at dt = 2e-4 is ~6e-9, under 2 % of the finest rung's ~5e-7).
#[test]
fn mms_space_order_is_two_at_fixed_small_dt() {
    for law in laws() {
        let m = Manufactured::new(law, 1e-2, 0.5);
        let cells = [16usize, 32, 64, 128];
        let errs: Vec<f64> = cells.iter().map(|&n| mms_error(m, n, 2e-4, 0.5).0).collect();
        let o = orders(&errs);
        let xs: Vec<f64> = cells.iter().map(|&n| 1.0 / n as f64).collect();
        let t = table("dS", &xs, &errs);
        // Second order: every observed order within [1.8, 2.2].
        assert!(o.iter().all(|&p| (1.8..=2.2).contains(&p)), "{law:?} space orders {o:?}{t}");
    }
}

/// Generalized-alpha is second order (for every rho_inf): on the same manufactured solution
/// at 1000 cells, halving dt from 1/80 to 1/640 cuts the error by ~4.  (At the coarse end
/// rho_inf near 1 shows up to 2.6, a pre-asymptotic cancellation; the finest pair must be
/// within [1.8, 2.5] and every pair at least 1.8.)
#[test]
fn generalized_alpha_time_order_is_two() {
    use cablesim::core::scheme::TimeScheme;
    use cablesim::scenes::mms;
    for rho in [0.8, 0.0] {
        let m = Manufactured::new(cablesim::core::model::Law::Hooke, 1e-2, 0.5);
        let dts = [1.0 / 80.0, 1.0 / 160.0, 1.0 / 320.0, 1.0 / 640.0];
        let errs: Vec<f64> = dts
            .iter()
            .map(|&dt| {
                let steps = (0.5 / dt) as u64;
                let sc =
                    mms::scenario_with(m, 1000, dt, steps, TimeScheme::GeneralizedAlpha { rho_inf: rho });
                let mut s =
                    cablesim::core::stepper::Stepper::new(sc.problem, crate::common::newton(1e-12), false)
                        .unwrap();
                for _ in 0..steps {
                    s.step().unwrap();
                }
                let t = s.time();
                s.positions()
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        (p - cablesim::scenes::Reference::position(&m, i as f64 / 1000.0, t)).amax()
                    })
                    .fold(0.0, f64::max)
            })
            .collect();
        let o = orders(&errs);
        let t = table("dt", &dts, &errs);
        assert!(
            o.iter().all(|&p| p >= 1.8) && (1.8..=2.5).contains(o.last().unwrap()),
            "rho_inf {rho}: {o:?}{t}"
        );
    }
}
