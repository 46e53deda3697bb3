//! The compressed cable's transverse instability against linear theory (issue 30; the
//! measurement is `cablesim::studies::growth`, which `cablesim growth` plots).
//!
//! A straight cable held at a chord lambda0 < 1 by its fixed ends is in equilibrium under
//! the uniform compression T0 = lambda0 - 1 (Hooke's law with compression allowed, EA = 1).
//! Linearised about it, with the Voigt viscosity mu r_St on the whole velocity gradient
//! (docs/model.md), a transverse displacement v(S, t) obeys
//!
//!   v_tt = (T0 / lambda0) v_SS + mu v_SSt
//!
//! (the stretch changes only at second order in v).  The mode sin(k S) grows at the positive
//! root of sigma^2 + mu k^2 sigma - c^2 k^2 = 0, c^2 = (1 - lambda0) / lambda0: without
//! viscosity sigma = c k, without bound in k; with it the rate saturates at c^2 / mu for
//! k >> c / mu.  The viscosity selects no fastest wavelength: every mode shorter than about
//! mu / c grows at nearly c^2 / mu, and a finer grid adds such modes.  On N cells (h = 1/N)
//! k^2 becomes the second difference's (2 / h)^2 sin^2(k h / 2), the same for the elastic and
//! the viscous term.  The test starts each mode straight with a small velocity and measures
//! sigma from the amplitudes at t1 and 2 t1: from rest a = A (e^{sigma t} - e^{sigma' t}),
//! the roots summing to -mu k^2, so a(2 t1) / a(t1) = e^{sigma t1} + e^{sigma' t1}.

use cablesim::studies::growth;

fn growth(cells: usize, lambda0: f64, mu: f64, n: usize) -> (f64, f64) {
    growth::measure(cells, lambda0, mu, n).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_compressed_cable_s_transverse_modes_grow_at_the_linear_rate_the_viscosity_saturates() {
    let lambda0 = 0.9;
    let mut table = Vec::new();
    for mu in [0.0, 2.5e-4, 1e-2] {
        // Modes at a tenth to nine tenths of the grid's shortest, on 20 and 100 cells.
        for (cells, n) in [(20, 2), (20, 6), (20, 12), (20, 18), (100, 10), (100, 50), (100, 90)] {
            let (measured, theory) = growth(cells, lambda0, mu, n);
            table.push(format!("mu {mu:e} cells {cells} mode {n}: sigma {measured:.6} (theory {theory:.6})"));
            // The rate from two amplitudes of a mode that is linear (amplitude ~1e-7 against
            // h >= 0.01), resolved in time (400 steps to t1, a third-order scheme) and not
            // yet swamped by the round-off grown in the fastest mode (e^10 * 1e-16 against
            // 1e-7): within 0.3 % of the discrete linear theory (the bound is set by the
            // lowest mode, whose sinh departs least from its first term by t1: its rate is
            // the least precise).
            assert!((measured / theory - 1.0).abs() < 3e-3, "{}", table.join("\n"));
        }
    }
    eprintln!("{}", table.join("\n"));
    // The saturation: at mu = 1e-2 the grid's shortest mode on 20 cells grows at about half
    // its inviscid rate, and at most c^2 / mu.
    let (viscous, _) = growth(20, lambda0, 1e-2, 18);
    let (inviscid, _) = growth(20, lambda0, 0.0, 18);
    assert!(viscous < 0.6 * inviscid && viscous < (1.0 - lambda0) / lambda0 / 1e-2, "{viscous} {inviscid}");
}
