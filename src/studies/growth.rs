//! The compressed cable's transverse instability, measured against linear theory
//! (`cablesim growth`, docs/model.md and docs/convergence.md).
//!
//! A straight cable held at a chord `lambda0 < 1` by its fixed ends is in equilibrium under
//! the uniform compression `T0 = lambda0 - 1` (Hooke's law with compression allowed,
//! EA = 1).  Linearised about it, with the Voigt viscosity `mu r_St` on the whole velocity
//! gradient, a transverse displacement `v(S, t)` obeys
//!
//! ```text
//! v_tt = (T0 / lambda0) v_SS + mu v_SSt
//! ```
//!
//! (the stretch changes only at second order in v).  The mode `sin(k S)` grows at the
//! positive root of `sigma^2 + mu k^2 sigma - c^2 k^2 = 0`, `c^2 = (1 - lambda0) / lambda0`:
//! without viscosity `sigma = c k`, without bound in k; with it the rate saturates at
//! `c^2 / mu` for `k >> c / mu`.  The viscosity selects no fastest wavelength: every mode
//! shorter than about `mu / c` grows at nearly `c^2 / mu`, and a finer grid adds such modes.
//! On N cells (`h = 1/N`) `k^2` becomes the second difference's `(2/h)^2 sin^2(k h / 2)`, the
//! same for the elastic and the viscous term.
//!
//! Measurement: each mode starts straight with the small velocity `v0 sin(n pi S)`; the rate
//! comes from the mode's amplitudes at `t1` and `2 t1`: from rest `a = A (e^{sigma t} -
//! e^{sigma' t})`, the roots summing to `-mu k^2`, so `a(2 t1) / a(t1) = e^{sigma t1} +
//! e^{sigma' t1}`, solved for sigma by bisection.

use serde::Serialize;

use cablesim_core::stepper::Stepper;
use cablesim_scenes::load;

/// The scene: `cells` cells held at the chord `lambda0`, fixed ends, no load, viscosity
/// `mu`, the transverse velocity `v0 sin(n pi S)` at t = 0, the paper's scheme.
pub fn scene_text(cells: usize, lambda0: f64, mu: f64, n: usize, v0: f64, dt: f64, steps: u64) -> String {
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

/// The squared transverse wave speed of the compressed cable (negative `T0 / lambda0`, as a
/// positive `c^2` of the growth).
pub fn c2(lambda0: f64) -> f64 {
    (1.0 - lambda0) / lambda0
}

/// The positive root of `sigma^2 + mu k2 sigma - c^2 k2 = 0`.
pub fn rate(k2: f64, lambda0: f64, mu: f64) -> f64 {
    0.5 * (-mu * k2 + ((mu * k2).powi(2) + 4.0 * c2(lambda0) * k2).sqrt())
}

/// The squared wavenumber of mode `n` on `cells` cells: the second difference's.
pub fn discrete_k2(cells: usize, n: usize) -> f64 {
    let h = 1.0 / cells as f64;
    ((2.0 / h) * (n as f64 * std::f64::consts::PI * h / 2.0).sin()).powi(2)
}

/// The amplitude of mode `n` in the transverse displacement: 2/N sum y_i sin(n pi i / N).
pub fn amplitude(s: &Stepper, n: usize) -> f64 {
    let p = s.positions();
    let cells = p.len() - 1;
    let sum: f64 = p
        .iter()
        .enumerate()
        .map(|(i, q)| q.y * (n as f64 * std::f64::consts::PI * i as f64 / cells as f64).sin())
        .sum();
    2.0 * sum / cells as f64
}

/// The measured growth rate of mode `n` on `cells` cells, and the discrete linear theory's.
pub fn measure(cells: usize, lambda0: f64, mu: f64, n: usize) -> Result<(f64, f64), String> {
    let k2 = discrete_k2(cells, n);
    let theory = rate(k2, lambda0, mu);
    // The grid's shortest mode grows fastest, from round-off (~1e-16): the amplitudes are
    // read before it has grown e^10 (t1 = 5 / sigma_max), 400 steps to t1.
    let fastest = 2.0 * cells as f64 * c2(lambda0).sqrt();
    let t1 = 5.0 / fastest;
    let dt = t1 / 400.0;
    let text = scene_text(cells, lambda0, mu, n, 1e-6, dt, 800);
    let scene = load::parse(&text, "compressed", None, &[]).map_err(|e| e.to_string())?;
    let scenario = cablesim_scenes::build(&scene).map_err(|e| e.to_string())?;
    let mut s = Stepper::new(scenario.problem, scene.numerics.inner, false).map_err(|e| e.to_string())?;
    let mut a = [0.0; 2];
    for k in 1..=800 {
        s.step().map_err(|e| format!("mode {n}, mu {mu}: step {k}: {e}"))?;
        if k == 400 {
            a[0] = amplitude(&s, n);
        }
    }
    a[1] = amplitude(&s, n);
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
    Ok((0.5 * (lo + hi), theory))
}

/// One measured mode.
#[derive(Debug, Clone, Serialize)]
pub struct Mode {
    /// Mode number n (`sin(n pi S)`).
    pub n: usize,
    /// Its wavenumber `n pi`.
    pub k: f64,
    /// The measured rate.
    pub measured: f64,
    /// The discrete linear theory's.
    pub discrete: f64,
    /// The continuum's.
    pub continuum: f64,
}

/// The rates of one viscosity.
#[derive(Debug, Clone, Serialize)]
pub struct Curve {
    /// Viscosity.
    pub mu: f64,
    /// The saturated rate `c^2 / mu` (absent without viscosity).
    pub saturation: Option<f64>,
    /// The crossover wavenumber `c / mu`, where viscosity takes over (absent without it).
    pub crossover_k: Option<f64>,
    /// The modes.
    pub modes: Vec<Mode>,
}

/// `growth.json`.
#[derive(Debug, Clone, Serialize)]
pub struct GrowthReport {
    /// The chord stretch.
    pub lambda0: f64,
    /// Cells.
    pub cells: usize,
    /// The largest relative difference between measured and discrete-theory rates.
    pub worst_relative_error: f64,
    /// One per viscosity.
    pub curves: Vec<Curve>,
}

/// Measures the modes `modes` at each viscosity of `mus` on `cells` cells at chord `lambda0`.
pub fn report(cells: usize, lambda0: f64, mus: &[f64], modes: &[usize]) -> Result<GrowthReport, String> {
    let mut curves = Vec::new();
    let mut worst = 0.0f64;
    for &mu in mus {
        let mut out = Vec::new();
        for &n in modes {
            let (measured, discrete) = measure(cells, lambda0, mu, n)?;
            worst = worst.max((measured / discrete - 1.0).abs());
            let k = n as f64 * std::f64::consts::PI;
            out.push(Mode { n, k, measured, discrete, continuum: rate(k * k, lambda0, mu) });
        }
        let c = c2(lambda0).sqrt();
        curves.push(Curve {
            mu,
            saturation: (mu > 0.0).then(|| c * c / mu),
            crossover_k: (mu > 0.0).then(|| c / mu),
            modes: out,
        });
    }
    Ok(GrowthReport { lambda0, cells, worst_relative_error: worst, curves })
}

/// Writes `growth.json` and `growth.png` (rate against wavenumber: the continuum theory as a
/// dashed line, the measured rates as markers) into `dir`.
pub fn write_outputs(
    dir: &std::path::Path,
    r: &GrowthReport,
) -> Result<(std::path::PathBuf, std::path::PathBuf), cablesim_output::plot::PlotError> {
    use cablesim_output::plot;
    let io = |e: std::io::Error| plot::PlotError { path: dir.display().to_string(), message: e.to_string() };
    std::fs::create_dir_all(dir).map_err(io)?;
    let json = dir.join("growth.json");
    std::fs::write(&json, serde_json::to_string_pretty(r).expect("serialisable") + "\n").map_err(io)?;
    let mut series = Vec::new();
    for c in &r.curves {
        // The continuum from k = 30 to 2e4 (past every crossover but the inviscid one), the
        // grid's measured rates as markers on a line (the discrete theory's are in the JSON
        // and the chapter's table: drawn, they would hide under the measured ones).
        let ks: Vec<f64> =
            (0..=60).map(|j| 30.0 * 10f64.powf(j as f64 * (2e4f64 / 30.0).log10() / 60.0)).collect();
        let name = if c.mu == 0.0 { "mu = 0".to_string() } else { format!("mu = {:e}", c.mu) };
        series.push(plot::dashed(
            format!("{name}: continuum theory"),
            ks.iter().map(|k| (*k, rate(k * k, r.lambda0, c.mu))).collect(),
        ));
        series.push(plot::marked(
            format!("{name}: measured, {} cells", r.cells),
            c.modes.iter().map(|m| (m.k, m.measured)).collect(),
        ));
    }
    let png = dir.join("growth.png");
    plot::draw(
        &png,
        &plot::Chart::new(
            format!("Growth rate of transverse modes, cable compressed to lambda0 = {}", r.lambda0),
            "wavenumber k",
            "growth rate sigma",
        )
        .log_log(),
        &series,
        (1100, 700),
    )?;
    Ok((json, png))
}
