//! Linear stability of the time integrators (`cablesim stability`): the spectral radius of
//! the amplification of one step for the test equation of a grid mode,
//!
//! ```text
//! W'' = -w^2 W - mu w^2 W'      (Voigt damping of a mode of wavenumber w, wave speed 1)
//! ```
//!
//! as a function of `z = w dt` and `nu = mu/dt` (the paper: 2.5e-4/5e-4 = 0.5; its finest
//! grid mode has z = 2 dt/dS = 0.5).  The paper's scheme is a 4-step recurrence
//! (eigenvalues of its companion matrix); generalized-alpha a one-step map of
//! (x, v, a).  A radius above 1 means the mode grows.

use nalgebra::{Matrix3, Matrix4};
use serde::Serialize;

use cablesim_core::scheme::{AlphaCoefficients, TimeScheme, BDF3, ETA};

/// Spectral radius of one step of `scheme` for `z = w dt`, `nu = mu/dt`.
pub fn spectral_radius(scheme: TimeScheme, z: f64, nu: f64) -> f64 {
    let k = z * z; // stiffness w^2 dt^2
    let c = nu * z * z; // damping mu w^2 dt
    match scheme {
        TimeScheme::Paper => {
            // (eta_1 + k + c b0) W^{n+1} + sum_j (eta_{j+1} + c b_j) W^{n+1-j} = 0.
            let p: [f64; 5] = std::array::from_fn(|j| {
                ETA[j] + if j == 0 { k } else { 0.0 } + if j < 4 { c * BDF3[j] } else { 0.0 }
            });
            let mut m = Matrix4::<f64>::zeros();
            for j in 0..4 {
                m[(0, j)] = -p[j + 1] / p[0];
            }
            for j in 1..4 {
                m[(j, j - 1)] = 1.0;
            }
            m.complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max)
        }
        TimeScheme::GeneralizedAlpha { rho_inf } => {
            let a = AlphaCoefficients::new(rho_inf);
            // Rows: equilibrium at the alpha levels, Newmark position, Newmark velocity;
            // unknowns (x1, v1, a1) = A1^{-1} A0 (x0, v0, a0), dt = 1.
            let a1 = Matrix3::new(
                k * (1.0 - a.alpha_f),
                c * (1.0 - a.alpha_f),
                1.0 - a.alpha_m,
                1.0,
                0.0,
                -a.beta,
                0.0,
                1.0,
                -a.gamma,
            );
            let a0 = Matrix3::new(
                -k * a.alpha_f,
                -c * a.alpha_f,
                -a.alpha_m,
                1.0,
                1.0,
                0.5 - a.beta,
                0.0,
                1.0,
                1.0 - a.gamma,
            );
            match a1.try_inverse() {
                Some(inv) => (inv * a0).complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max),
                None => f64::NAN,
            }
        }
        TimeScheme::Leapfrog => cablesim_core::scheme::leapfrog::amplification(1.0, k, c)
            .complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max),
    }
}

/// One row of the stability table.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// w dt.
    pub z: f64,
    /// Spectral radius per scheme column.
    pub radius: Vec<f64>,
}

/// The schemes and viscosities tabulated: the paper's scheme inviscid and at the paper's
/// nu = 0.5, generalized-alpha at rho_inf = 1, 0.8, 0.5, 0 (inviscid), and 0.8 with nu = 0.5,
/// the leapfrog inviscid and with nu = 0.5 (stable up to w dt = 2, and up to
/// w dt = 2 / sqrt(1 + 4 nu) with damping).
pub fn columns(nu: f64) -> Vec<(String, TimeScheme, f64)> {
    let ga = |r: f64| TimeScheme::GeneralizedAlpha { rho_inf: r };
    vec![
        ("paper, mu=0".into(), TimeScheme::Paper, 0.0),
        (format!("paper, mu/dt={nu}"), TimeScheme::Paper, nu),
        ("g-alpha 1, mu=0".into(), ga(1.0), 0.0),
        ("g-alpha 0.8, mu=0".into(), ga(0.8), 0.0),
        ("g-alpha 0.5, mu=0".into(), ga(0.5), 0.0),
        ("g-alpha 0, mu=0".into(), ga(0.0), 0.0),
        (format!("g-alpha 0.8, mu/dt={nu}"), ga(0.8), nu),
        ("leapfrog, mu=0".into(), TimeScheme::Leapfrog, 0.0),
        (format!("leapfrog, mu/dt={nu}"), TimeScheme::Leapfrog, nu),
    ]
}

/// The table over `z`.
pub fn table(zs: &[f64], cols: &[(String, TimeScheme, f64)]) -> Vec<Row> {
    zs.iter()
        .map(|&z| Row { z, radius: cols.iter().map(|(_, s, nu)| spectral_radius(*s, z, *nu)).collect() })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_scheme_amplifies_undamped_modes_as_the_notes_say() {
        // NOTES Sec. 4: about 1 + (5/12)(w dt)^4 for w dt < 1.29; 1.0134 at w dt = 0.5.
        let r = spectral_radius(TimeScheme::Paper, 0.5, 0.0);
        assert!((r - 1.0134).abs() < 2e-4, "{r}");
        let small = spectral_radius(TimeScheme::Paper, 0.1, 0.0);
        assert!(((small - 1.0) / (5.0 / 12.0 * 1e-4) - 1.0).abs() < 0.05, "{small}");
        // Damped beyond w dt = 1.29, and damped everywhere with the paper's viscosity.
        assert!(spectral_radius(TimeScheme::Paper, 1.4, 0.0) < 1.0);
        for z in [0.05, 0.1, 0.2, 0.5] {
            assert!(spectral_radius(TimeScheme::Paper, z, 0.5) <= 1.0, "z = {z}");
        }
    }

    #[test]
    fn the_leapfrog_is_stable_up_to_its_limit_and_unstable_beyond() {
        // Inviscid: |eigenvalues| = 1 for w dt < 2 (symplectic: no damping, no growth),
        // growth beyond.  With nu = mu/dt = 0.5 the limit solves z (nu z + sqrt(nu^2 z^2 + 1))
        // = 2, i.e. z = 2/sqrt(1 + 4 nu) = 1.1547 (the formula of `leapfrog::stable_dt`).
        for z in [0.1, 0.5, 1.0, 1.9] {
            let r = spectral_radius(TimeScheme::Leapfrog, z, 0.0);
            assert!((r - 1.0).abs() < 1e-9, "z {z}: {r}");
        }
        assert!(spectral_radius(TimeScheme::Leapfrog, 2.01, 0.0) > 1.05);
        let lim = 2.0 / (1.0f64 + 4.0 * 0.5).sqrt();
        assert!(spectral_radius(TimeScheme::Leapfrog, lim * 0.99, 0.5) <= 1.0 + 1e-12);
        assert!(spectral_radius(TimeScheme::Leapfrog, lim * 1.01, 0.5) > 1.0 + 1e-4);
    }

    #[test]
    fn generalized_alpha_is_stable_with_its_stated_high_frequency_radius() {
        for rho in [1.0, 0.8, 0.5, 0.0] {
            for z in [0.01, 0.1, 0.5, 1.0, 10.0] {
                let r = spectral_radius(TimeScheme::GeneralizedAlpha { rho_inf: rho }, z, 0.0);
                assert!(r <= 1.0 + 1e-12, "rho_inf {rho}, z {z}: {r}");
            }
            let inf = spectral_radius(TimeScheme::GeneralizedAlpha { rho_inf: rho }, 1e6, 0.0);
            assert!((inf - rho).abs() < 1e-3, "rho_inf {rho}: {inf}");
        }
        // rho_inf = 1 conserves the amplitude of every undamped mode (trapezoidal rule).
        assert!(
            (spectral_radius(TimeScheme::GeneralizedAlpha { rho_inf: 1.0 }, 0.7, 0.0) - 1.0).abs() < 1e-12
        );
    }
}

/// The inner pseudo-time iteration's contraction per iteration for a grid at rest (Hooke,
/// squared wave speeds in [0, 1]): the spectrum bounds, the automatic dt*, its contraction,
/// and the contraction of a pinned dt*.
#[derive(Debug, Clone, Serialize)]
pub struct InnerContraction {
    /// Time scheme.
    pub scheme: String,
    /// Spectral bounds of the implicit operator.
    pub spectrum: (f64, f64),
    /// The automatic pseudo-time step.
    pub dt_star_auto: f64,
    /// Its worst contraction per iteration.
    pub contraction_auto: f64,
    /// The pinned pseudo-time step examined.
    pub dt_star_pinned: f64,
    /// Its worst contraction (above 1: the iteration diverges).
    pub contraction_pinned: f64,
}

/// [`InnerContraction`] for a scheme on a grid.
pub fn inner_contraction(scheme: TimeScheme, dt: f64, ds: f64, mu: f64, pinned: f64) -> InnerContraction {
    use cablesim_core::inner::rk::{optimal_pseudo_step, rk_amplification, spectral_bounds_for, JAMESON_RK4};
    let (mass, kb) = scheme.residual_slopes(dt);
    let (lo, hi) = spectral_bounds_for(mass, kb, ds, mu, 0.0, 1.0);
    let (auto, rate) = optimal_pseudo_step(&JAMESON_RK4, lo, hi);
    let worst = |a: f64| {
        rk_amplification(&JAMESON_RK4, -a * lo).abs().max(rk_amplification(&JAMESON_RK4, -a * hi).abs())
    };
    InnerContraction {
        scheme: format!("{scheme:?}"),
        spectrum: (lo, hi),
        dt_star_auto: auto,
        contraction_auto: rate,
        dt_star_pinned: pinned,
        contraction_pinned: worst(pinned),
    }
}

/// What `cablesim stability` examines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StabilityConfig {
    /// Time step of the inner-iteration report.
    pub dt: f64,
    /// Cells of the inner-iteration report.
    pub cells: usize,
    /// Viscosity (the table uses mu/dt).
    pub mu: f64,
    /// Pinned pseudo-time step to examine.
    pub dt_star: f64,
}

/// The stability report: the spectral-radius table and the inner-iteration contraction of
/// both schemes.
#[derive(Debug, Clone, Serialize)]
pub struct StabilityReport {
    /// mu/dt.
    pub mu_over_dt: f64,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows over z = w dt.
    pub rows: Vec<Row>,
    /// The RK inner iteration per scheme.
    pub inner: Vec<InnerContraction>,
    /// Largest z of the grid's modes, 2 dt/dS.
    #[serde(skip)]
    pub z_max: f64,
    #[serde(skip)]
    cols: Vec<(String, TimeScheme, f64)>,
}

/// Computes the report.
pub fn report(c: &StabilityConfig) -> StabilityReport {
    let nu = c.mu / c.dt;
    let cols = columns(nu);
    let zs: Vec<f64> = (0..=60).map(|k| 10f64.powf(-2.0 + 4.0 * k as f64 / 60.0)).collect();
    let rows = table(&zs, &cols);
    let ds = 1.0 / c.cells as f64;
    let inner =
        [TimeScheme::Paper, TimeScheme::GeneralizedAlpha { rho_inf: cablesim_core::scheme::DEFAULT_RHO_INF }]
            .into_iter()
            .map(|scheme| inner_contraction(scheme, c.dt, ds, c.mu, c.dt_star))
            .collect();
    StabilityReport {
        mu_over_dt: nu,
        columns: cols.iter().map(|c| c.0.clone()).collect(),
        rows,
        inner,
        z_max: 2.0 * c.dt / ds,
        cols,
    }
}

/// Writes `stability.json` and `stability.png` into `dir`; returns their paths.
pub fn write_outputs(
    dir: &std::path::Path,
    r: &StabilityReport,
) -> Result<(std::path::PathBuf, std::path::PathBuf), cablesim_output::plot::PlotError> {
    use cablesim_output::plot;
    let io = |e: std::io::Error| plot::PlotError { path: dir.display().to_string(), message: e.to_string() };
    std::fs::create_dir_all(dir).map_err(io)?;
    let json = dir.join("stability.json");
    let text = serde_json::to_string_pretty(r).expect("serialisable");
    std::fs::write(&json, text).map_err(io)?;
    let series: Vec<plot::Series> = r
        .cols
        .iter()
        .enumerate()
        .map(|(k, (name, ..))| {
            plot::line(name.clone(), r.rows.iter().map(|row| (row.z, row.radius[k])).collect())
        })
        .collect();
    let png = dir.join("stability.png");
    plot::draw(
        &png,
        &plot::Chart {
            x_scale: plot::Scale::Log,
            y_range: Some((0.0, 1.1)),
            ..plot::Chart::new(
                format!("Spectral radius per step, test equation of a grid mode (mu/dt = {})", r.mu_over_dt),
                "w dt",
                "spectral radius",
            )
        },
        &series,
        (1000, 600),
    )?;
    Ok((json, png))
}
