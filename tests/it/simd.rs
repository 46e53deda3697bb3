//! The AVX2 and the baseline (SSE2) copies of the hot loops give bit-identical steps.

use cablesim::core::model::V2;
use cablesim::core::scheme::TimeScheme;
use cablesim::core::simd;
use cablesim::core::stepper::Stepper;
use cablesim::scenes::mms::{self, Manufactured};

use crate::common::{laws, newton};

/// Positions, velocities, stretches and the energy budget's figures after `steps` steps.
fn run(m: Manufactured, scheme: TimeScheme, steps: u64) -> (Vec<V2>, Vec<V2>, Vec<f64>, [f64; 5]) {
    let sc = mms::scenario_with(m, 100, 1.0 / 800.0, steps, scheme);
    let mut s = Stepper::new(sc.problem, newton(1e-13), true);
    for _ in 0..steps {
        s.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let e = s.energy();
    let lam = s.stretch().to_vec();
    (
        s.positions().to_vec(),
        s.velocities().to_vec(),
        lam,
        [e.kinetic, e.elastic, e.dissipated, e.pressure_work, e.boundary_work],
    )
}

/// Every term of the model is active on the manufactured solution (both laws, viscosity,
/// follower pressure, body force, a moving end), so every branch of the dispatched kernels
/// runs.  Equality is exact (`==` on every number): the two copies do the same IEEE
/// operations in the same order, so any difference is a bug, not rounding.  (On a CPU
/// without AVX2 both runs take the baseline and the test checks nothing new.)
#[test]
fn both_instruction_sets_give_identical_steps() {
    for law in laws() {
        let m = Manufactured::new(law, 1e-3, 0.5);
        for scheme in [TimeScheme::Leapfrog, TimeScheme::Paper, TimeScheme::GeneralizedAlpha { rho_inf: 0.8 }]
        {
            simd::force_baseline(true);
            let base = run(m, scheme, 200);
            simd::force_baseline(false);
            let best = run(m, scheme, 200);
            assert!(base == best, "{law:?} {scheme:?}: the AVX2 step differs from the baseline step");
        }
    }
}
