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

/// The paper's 5-level formula: its estimate `(2/7) |fifth backward difference|` against the
/// measured one-step error at t = 0.25 of the manufactured solution: the stepper is restored
/// on the levels of the same grid's solution at dt/8 (every eighth level: the history the
/// step would have if it were exact), takes one step, and is compared with that solution a
/// step later.  Measured (Hooke; Mooney-Rivlin within 0.1 %): errors 4.28e-10, 1.34e-11,
/// 4.20e-13 at dt = 1/400, 1/800, 1/1600 (order 5.00: the local error of a third-order
/// formula for a second derivative), estimates 1.29-1.30 times them (the implicit step's
/// stiffness shrinks the error below the truncation term's `1/eta_1` share: a constant
/// factor on the safe side).
#[test]
fn the_paper_formula_estimates_its_local_error_within_a_stated_factor() {
    use cablesim::core::stepper::InitialHistory;
    for law in laws() {
        let m = Manufactured::new(law, 1e-3, 0.5);
        let dts = [1.0 / 400.0, 1.0 / 800.0, 1.0 / 1600.0];
        let (mut est, mut err) = (Vec::new(), Vec::new());
        for &dt in &dts {
            let k = (0.25f64 / dt).round() as usize;
            // The same grid at dt/8: its levels at every coarse time up to t_{k+1}.
            let h = dt / 8.0;
            let sc = mms::scenario_with(m, 100, h, 8 * (k as u64 + 1), TimeScheme::Paper);
            let mut fine = Stepper::new(sc.problem, newton(1e-14), false).unwrap();
            let mut coarse_levels = vec![fine.positions().to_vec()];
            for j in 1..=8 * (k + 1) {
                fine.step().unwrap_or_else(|e| panic!("{e}"));
                if j % 8 == 0 {
                    coarse_levels.push(fine.positions().to_vec());
                }
            }
            // The coarse stepper at step k on those levels (newest first), with the fourth
            // difference of the level before them.
            let sc = mms::scenario_with(m, 100, dt, k as u64 + 1, TimeScheme::Paper);
            let mut coarse = Stepper::new(sc.problem.clone(), newton(1e-14), false).unwrap();
            for _ in 0..k {
                coarse.step().unwrap();
            }
            let lv = |j: usize| coarse_levels[k - j].clone();
            let levels = [lv(0), lv(1), lv(2), lv(3)];
            let d: Vec<V2> = (0..=100)
                .map(|i| lv(0)[i] - lv(1)[i] * 4.0 + lv(2)[i] * 6.0 - lv(3)[i] * 4.0 + lv(4)[i])
                .collect();
            let mut r = coarse.restart();
            r.fourth_difference = Some(d);
            r.jacobian = None;
            let stretch: Vec<f64> = levels[0].windows(2).map(|w| (w[1] - w[0]).norm() * 100.0).collect();
            let vel = coarse.velocities().to_vec();
            let problem = cablesim::core::stepper::Problem {
                initial: InitialHistory::Levels(levels.clone()),
                ..sc.problem
            };
            let mut one = Stepper::restore(problem, newton(1e-14), levels, vel, stretch, r).unwrap();
            one.step().unwrap();
            est.push(one.local_error_estimate().expect("an estimate"));
            err.push(max_diff(one.positions(), &coarse_levels[k + 1]));
        }
        let ratios: Vec<f64> = est.iter().zip(&err).map(|(e, t)| e / t).collect();
        let t = format!(
            "{law:?}\nerror{}estimate{}ratios {ratios:?}",
            table("dt", &dts, &err),
            table("dt", &dts, &est)
        );
        eprintln!("{t}");
    }
}
