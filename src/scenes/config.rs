//! The run configuration: one typed struct, every field with its valid range, validated in
//! one place ([`RunConfig::validate`], in the catalogue) before anything runs; and the type
//! of a catalogue entry, [`SceneDef`].

use serde::{Deserialize, Serialize};

use crate::core::inner::rk::JAMESON_RK4;
use crate::core::inner::{InnerOptions, InnerSolver, PseudoStep, NEWTON_DEFAULT_MAX_ITER};
use crate::core::model::Law;
use crate::core::scheme::TimeScheme;

/// The serde default of `scheme` (archives written before generalized-alpha existed).
fn paper_scheme() -> TimeScheme {
    TimeScheme::Paper
}

/// The scenes of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SceneKind {
    /// Paper Sec. V: follower pressure impact on a Hooke cable with fixed ends.
    PressureImpact,
    /// Paper Sec. IV: one end pulled transversely at constant speed.
    TransverseImpact,
    /// Manufactured smooth solution for order verification.
    Mms,
}

impl SceneKind {
    /// All scenes, in catalogue order.
    pub const ALL: [SceneKind; 3] = [SceneKind::PressureImpact, SceneKind::TransverseImpact, SceneKind::Mms];
}

/// Everything a run needs.  Build one with [`RunConfig::defaults`] and override fields.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Scene.
    pub scene: SceneKind,
    /// Number of cells N: 4 ..= 1,000,000.
    pub cells: usize,
    /// Time step: finite, 0 < dt <= 1.
    pub dt: f64,
    /// Number of steps: 1 ..= 1e9.
    pub steps: u64,
    /// Constitutive law (Mooney–Rivlin beta in [0, 1]).
    pub law: Law,
    /// Voigt loss coefficient: 0 ..= 10.
    pub mu: f64,
    /// End speed of the transverse impact: 0 < speed < the admissibility limit (1.1676 for
    /// Mooney–Rivlin beta = 0.6; 5 for Hooke).
    pub speed: f64,
    /// Pressure magnitude |p|: pressure impact -1e6 ..= 1e6; MMS amplitude -100 ..= 100.
    pub pressure: f64,
    /// Pressure patch half-width k in cells: the 2k+1 loaded nodes must be interior.
    pub pressure_half_width: usize,
    /// Pressure duration n in steps: 0 ..= steps.
    pub pressure_steps: u64,
    /// Inner solver and stopping rule.
    pub inner: InnerOptions,
    /// Time integrator (generalized-alpha rho_inf in [0, 1]).
    #[serde(default = "paper_scheme")]
    pub scheme: TimeScheme,
    /// Detect and track loops (self-intersections) every step.
    pub detect_loops: bool,
}

/// A configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {parameter} = {value}: {expected}")]
pub struct ConfigError {
    /// Parameter name as on the command line (without dashes).
    pub parameter: &'static str,
    /// The offending value, printed.
    pub value: String,
    /// The valid range or rule.
    pub expected: String,
}

pub fn bad(parameter: &'static str, value: impl ToString, expected: impl ToString) -> ConfigError {
    ConfigError { parameter, value: value.to_string(), expected: expected.to_string() }
}

pub fn check_range(name: &'static str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), ConfigError> {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(())
    } else {
        let l = if lo_open { "(" } else { "[" };
        Err(bad(name, v, format!("expected a finite value in {l}{lo}, {hi}]")))
    }
}

/// One catalogue entry: everything the code knows of a scene, in one place (the catalogue
/// in [`crate::scenes`] lists them).
pub struct SceneDef {
    /// The scene.
    pub kind: SceneKind,
    /// Its command-line name.
    pub name: &'static str,
    /// One-line summary.
    pub summary: &'static str,
    /// The scene's own parameters (flag names without dashes) besides the common ones.
    pub params: &'static [&'static str],
    /// Defaults (the paper's values where the paper gives them).
    pub defaults: fn() -> RunConfig,
    /// Checks of the scene's own parameters (the common ones are checked by
    /// [`RunConfig::validate`]).
    pub check: fn(&RunConfig) -> Result<(), ConfigError>,
    /// Help lines of the scene's own parameters, with the defaults.
    pub help: fn(&RunConfig) -> Vec<ParamInfo>,
    /// Builds the scenario of a validated configuration.
    pub build: fn(&RunConfig) -> crate::scenes::reference::Scenario,
}

/// One documented parameter of a scene.
#[derive(Debug, Clone)]
pub struct ParamInfo {
    /// CLI flag.
    pub flag: &'static str,
    /// Default value, printed.
    pub default: String,
    /// Meaning and valid range.
    pub help: &'static str,
}

/// A help line.
pub fn param(flag: &'static str, default: impl ToString, help: &'static str) -> ParamInfo {
    ParamInfo { flag, default: default.to_string(), help }
}

/// The Newton inner solver at the scenes' default tolerance.
pub fn newton_default() -> InnerOptions {
    InnerOptions { solver: InnerSolver::Newton, tol: 1e-12, max_iter: NEWTON_DEFAULT_MAX_ITER }
}

impl RunConfig {
    /// Default Runge–Kutta inner solver (Jameson's coefficients, automatic dt*).
    pub fn rk4_default() -> InnerSolver {
        InnerSolver::Rk4 { alpha: JAMESON_RK4, dt_star: PseudoStep::Auto }
    }

    /// Simulated duration.
    pub fn t_end(&self) -> f64 {
        self.steps as f64 * self.dt
    }

    /// Checks the fields every scene has (the catalogue adds the scene's own checks).
    pub fn check_common(&self) -> Result<(), ConfigError> {
        if !(4..=1_000_000).contains(&self.cells) {
            return Err(bad("cells", self.cells, "expected an integer in [4, 1000000]"));
        }
        check_range("dt", self.dt, 0.0, 1.0, true)?;
        if !(1..=1_000_000_000).contains(&self.steps) {
            return Err(bad("steps", self.steps, "expected an integer in [1, 1000000000] (t-end / dt)"));
        }
        if let Law::MooneyRivlin { beta } = self.law {
            check_range("beta", beta, 0.0, 1.0, false)?;
        }
        check_range("mu", self.mu, 0.0, 10.0, false)?;
        Ok(())
    }

    /// Checks the numerics: scheme and inner solver.
    pub fn check_numerics(&self) -> Result<(), ConfigError> {
        if let TimeScheme::GeneralizedAlpha { rho_inf } = self.scheme {
            check_range("rho-inf", rho_inf, 0.0, 1.0, false)?;
        }
        check_range("tol", self.inner.tol, 1e-15, 1e-3, false)?;
        if !(1..=100_000).contains(&self.inner.max_iter) {
            return Err(bad("max-inner", self.inner.max_iter, "expected an integer in [1, 100000]"));
        }
        if let InnerSolver::Rk4 { alpha, dt_star } = self.inner.solver {
            for a in alpha {
                check_range("rk-alpha", a, 0.0, 1.0, true)?;
            }
            if let PseudoStep::Fixed(v) = dt_star {
                check_range("dt-star", v, 0.0, 1.0, true)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_scene_default_is_valid() {
        for k in SceneKind::ALL {
            RunConfig::defaults(k).validate().unwrap();
            assert_eq!(SceneKind::from_name(k.name()), Some(k));
        }
    }

    #[test]
    fn bad_values_name_the_parameter_and_the_range() {
        let base = RunConfig::defaults(SceneKind::PressureImpact);
        let cases: Vec<(RunConfig, &str)> = vec![
            (RunConfig { cells: 1, ..base.clone() }, "cells"),
            (RunConfig { dt: 0.0, ..base.clone() }, "dt"),
            (RunConfig { dt: f64::NAN, ..base.clone() }, "dt"),
            (RunConfig { dt: -1e-3, ..base.clone() }, "dt"),
            (RunConfig { steps: 0, ..base.clone() }, "steps"),
            (RunConfig { mu: -1.0, ..base.clone() }, "mu"),
            (RunConfig { law: Law::MooneyRivlin { beta: 1.5 }, ..base.clone() }, "beta"),
            (RunConfig { pressure: f64::INFINITY, ..base.clone() }, "pressure"),
            (RunConfig { pressure_half_width: 300, ..base.clone() }, "pressure-half-width"),
            (RunConfig { pressure_steps: 200_000, ..base.clone() }, "pressure-steps"),
            (RunConfig { inner: InnerOptions { tol: 0.0, ..base.inner }, ..base.clone() }, "tol"),
            (RunConfig { inner: InnerOptions { max_iter: 0, ..base.inner }, ..base.clone() }, "max-inner"),
            (
                RunConfig {
                    inner: InnerOptions {
                        solver: InnerSolver::Rk4 { alpha: JAMESON_RK4, dt_star: PseudoStep::Fixed(-1.0) },
                        ..base.inner
                    },
                    ..base.clone()
                },
                "dt-star",
            ),
        ];
        for (cfg, name) in cases {
            let e = cfg.validate().unwrap_err();
            assert_eq!(e.parameter, name, "{e}");
            assert!(e.to_string().contains("expected"), "{e}");
        }
        let t = RunConfig { speed: 0.0, ..RunConfig::defaults(SceneKind::TransverseImpact) };
        assert_eq!(t.validate().unwrap_err().parameter, "speed");
    }
}
