//! The local error estimates of the one-step schemes against their measured one-step errors.

use cablesim::core::model::V2;
use cablesim::core::scheme::TimeScheme;
use cablesim::core::stepper::Stepper;
use cablesim::scenes::mms::{self, Manufactured};

use crate::common::{laws, newton, orders, table};

/// One step of `dt` from the manufactured solution's initial level, and the same interval
/// in `refine` steps of `dt / refine`: (the coarse step's estimate, its positions, the fine
/// positions).
fn one_step(
    m: Manufactured,
    cells: usize,
    dt: f64,
    refine: u32,
    scheme: TimeScheme,
) -> (f64, Vec<V2>, Vec<V2>) {
    let coarse = {
        let sc = mms::scenario_with(m, cells, dt, 1, scheme);
        let mut s = Stepper::new(sc.problem, newton(1e-14), false).unwrap();
        s.step().unwrap_or_else(|e| panic!("{e}"));
        (s.local_error_estimate().expect("an estimate after a step"), s.positions().to_vec())
    };
    let h = dt / f64::from(refine);
    let sc = mms::scenario_with(m, cells, h, u64::from(refine), scheme);
    let mut s = Stepper::new(sc.problem, newton(1e-14), false).unwrap();
    for _ in 0..refine {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    (coarse.0, coarse.1, s.positions().to_vec())
}

fn max_diff(a: &[V2], b: &[V2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

/// The local error estimates of the leapfrog and generalized-alpha
/// ([`Stepper::local_error_estimate`]) against the measured one-step error: one step of dt
/// from the manufactured solution's initial level against eight steps of dt/8 on the same
/// grid (whose own local error is 64x smaller at third order), both laws, every term of the
/// model active, at three steps.  Measured (Hooke; Mooney-Rivlin within 0.1 %): the errors
/// fall at order 3.00 and the estimates track them, the leapfrog's at 1.03, 1.02, 1.02 times
/// the error, generalized-alpha's at 1.33 (rho_inf 0.8) and 1.29-1.30 (rho_inf 0): its
/// Newmark constant |beta - 1/6| leaves out the alpha terms' share, a constant factor on the
/// safe side.
#[test]
fn the_one_step_schemes_estimate_their_local_error_within_a_stated_factor() {
    // (scheme, the band of estimate / error: measured +- about 5 %).
    let cases = [
        (TimeScheme::Leapfrog, 0.97..=1.08),
        (TimeScheme::GeneralizedAlpha { rho_inf: 0.8 }, 1.26..=1.40),
        (TimeScheme::GeneralizedAlpha { rho_inf: 0.0 }, 1.23..=1.36),
    ];
    for (scheme, band) in cases {
        for law in laws() {
            let m = Manufactured::new(law, 1e-3, 0.5);
            let dts = [1.0 / 400.0, 1.0 / 800.0, 1.0 / 1600.0];
            let (mut est, mut err) = (Vec::new(), Vec::new());
            for &dt in &dts {
                let (e, x, r) = one_step(m, 100, dt, 8, scheme);
                est.push(e);
                err.push(max_diff(&x, &r));
            }
            let ratios: Vec<f64> = est.iter().zip(&err).map(|(e, t)| e / t).collect();
            let t = format!(
                "{scheme:?} {law:?}\nerror{}estimate{}ratios {ratios:?}",
                table("dt", &dts, &err),
                table("dt", &dts, &est)
            );
            // A local error of a second-order scheme is third order: both within 0.05 of 3
            // (measured 2.99-3.01).
            for o in orders(&err).iter().chain(&orders(&est)) {
                assert!((o - 3.0).abs() < 0.05, "{t}");
            }
            assert!(ratios.iter().all(|r| band.contains(r)), "{t}");
        }
    }
}
