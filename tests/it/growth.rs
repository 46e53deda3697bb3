//! The compressed cable's transverse instability against linear theory (issue 30).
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

use cablesim::core::stepper::Stepper;
use cablesim::scenes::load;

/// The scene: `cells` cells held at the chord `lambda0`, fixed ends, no load, viscosity
/// `mu`, the transverse velocity `v0 sin(n pi S)` at t = 0, the paper's scheme.
fn compressed(cells: usize, lambda0: f64, mu: f64, n: usize, v0: f64, dt: f64, steps: u64) -> String {
    let rows: Vec<String> = (0..=cells)
        .map(|i| {
            format!("[0.0, {:e}]", v0 * (n as f64 * std::f64::consts::PI * i as f64 / cells as f64).sin())
        })
        .collect();
    format!(
        "name = \"compressed\"\n[cable]\ncells = {cells}\nlaw = \"hooke\"\nmu = {mu:e}\n\
         [initial]\nshape = \"straight\"\nfrom = [{:e}, 0.0]\nto = [{:e}, 0.0]\nvelocities = [{}]\n\
         [ends.left]\nkind = \"fixed\"\n[ends.right]\nkind = \"fixed\"\n\
         [numerics]\ndt = {dt:e}\nsteps = {steps}\nscheme = \"paper\"\ninner = \"newton\"\ntol = 1e-14\nmax_iter = 50\n\
         [outputs]\nrrd = false\nmcap = false\nloops = false\n",
        -lambda0 / 2.0,
        lambda0 / 2.0,
        rows.join(", ")
    )
}

/// The amplitude of mode `n` in the transverse displacement: 2/N sum y_i sin(n pi i / N).
fn amplitude(s: &Stepper, n: usize) -> f64 {
    let p = s.positions();
    let cells = p.len() - 1;
    let sum: f64 = p
        .iter()
        .enumerate()
        .map(|(i, q)| q.y * (n as f64 * std::f64::consts::PI * i as f64 / cells as f64).sin())
        .sum();
    2.0 * sum / cells as f64
}

/// The measured growth rate of mode `n`, and the discrete linear theory's.
fn growth(cells: usize, lambda0: f64, mu: f64, n: usize) -> (f64, f64) {
    let h = 1.0 / cells as f64;
    let c2 = (1.0 - lambda0) / lambda0;
    let k2 = ((2.0 / h) * (n as f64 * std::f64::consts::PI * h / 2.0).sin()).powi(2);
    // The positive root of sigma^2 + mu k^2 sigma - c^2 k^2 = 0.
    let theory = 0.5 * (-mu * k2 + ((mu * k2).powi(2) + 4.0 * c2 * k2).sqrt());
    // The grid's shortest mode grows fastest, from round-off (~1e-16): the amplitudes are
    // read before it has grown e^10 (t1 = 5 / sigma_max), 400 steps to t1.
    let fastest = (2.0 / h) * c2.sqrt();
    let t1 = 5.0 / fastest;
    let dt = t1 / 400.0;
    let text = compressed(cells, lambda0, mu, n, 1e-6, dt, 800);
    let scene = load::parse(&text, "compressed", None, &[]).unwrap_or_else(|e| panic!("{e}"));
    let scenario = cablesim::scenes::build(&scene).unwrap();
    let mut s = Stepper::new(scenario.problem, scene.numerics.inner, false).unwrap();
    let mut a = [0.0; 2];
    for k in 1..=800 {
        s.step().unwrap_or_else(|e| panic!("mode {n}, mu {mu}: step {k}: {e}"));
        if k == 400 {
            a[0] = amplitude(&s, n);
        }
    }
    a[1] = amplitude(&s, n);
    // From rest, a = A (e^{sigma t} - e^{sigma' t}), the two roots summing to -mu k^2:
    // a(2 t1) / a(t1) = e^{sigma t1} + e^{sigma' t1}, solved for sigma by bisection.
    let (t1, ratio) = (400.0 * dt, a[1] / a[0]);
    let f = |sg: f64| (sg * t1).exp() + ((-sg - mu * k2) * t1).exp() - ratio;
    let (mut lo, mut hi) = (-0.5 * mu * k2, 10.0 * fastest);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (0.5 * (lo + hi), theory)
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
