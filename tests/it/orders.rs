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
