//! The pressure impact is mirror-symmetric about S = 1/2; the scheme must keep it so.

use cablesim::scenes::Scene;

use crate::common::{mirror_error, newton, run_to_end};

/// Paper grid and load, 4000 steps (t = 2: the waves have crossed the cable twice and the
/// first interactions with loops have happened).  Round-off breaks the mirror symmetry at
/// the 1e-16 level per operation; the requirement is that it stays below 1e-9.
#[test]
fn pressure_impact_stays_mirror_symmetric_for_4000_steps() {
    let mut cfg = Scene::paper("pressure-impact");
    cfg.numerics.steps = 4000;
    cfg.numerics.inner = newton(1e-13);
    let s = run_to_end(&cfg);
    let e = mirror_error(s.positions());
    eprintln!("mirror error after {} steps: {e:.3e}", cfg.numerics.steps);
    assert!(e < 1e-9, "mirror error {e:e}");
}
