//! The scene catalogue: the one place that knows each scene's name, parameters, defaults,
//! checks, help text and reference solution.  Each scene is one module exporting its
//! [`SceneDef`]; [`CATALOGUE`] lists them, and everything else asks the catalogue.

pub mod config;
pub mod mms;
pub mod pressure_impact;
pub mod reference;
pub mod transverse_impact;

use crate::core::model::Law;
use crate::core::scheme::TimeScheme;
pub use config::{ConfigError, ParamInfo, RunConfig, SceneDef, SceneKind};
pub use reference::{Reference, Scenario};

use config::param;

/// Every scene, in the order `cablesim scenes` lists them.
pub const CATALOGUE: [SceneDef; 3] = [pressure_impact::SCENE, transverse_impact::SCENE, mms::SCENE];

/// The catalogue entry of a scene.
pub fn def(kind: SceneKind) -> &'static SceneDef {
    CATALOGUE.iter().find(|d| d.kind == kind).expect("every scene kind is in the catalogue")
}

impl SceneKind {
    /// CLI name.
    pub fn name(&self) -> &'static str {
        def(*self).name
    }

    /// Parses a CLI name.
    pub fn from_name(s: &str) -> Option<Self> {
        CATALOGUE.iter().find(|d| d.name == s).map(|d| d.kind)
    }

    /// Whether the scene has its own parameter `flag` (name without dashes).
    pub fn has_param(&self, flag: &str) -> bool {
        def(*self).params.contains(&flag)
    }
}

impl RunConfig {
    /// The scene's defaults (the paper's values where the paper gives them).
    pub fn defaults(scene: SceneKind) -> Self {
        (def(scene).defaults)()
    }

    /// Checks every field against its range and the fields against each other.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_common()?;
        (def(self.scene).check)(self)?;
        self.check_numerics()
    }

    /// A file-name stem that identifies the run: scene plus the overrides that differ from
    /// the scene's defaults.
    pub fn default_name(&self) -> String {
        let d = RunConfig::defaults(self.scene);
        let mut s = self.scene.name().to_string();
        if self.cells != d.cells {
            s += &format!("_n{}", self.cells);
        }
        if self.dt != d.dt {
            s += &format!("_dt{:e}", self.dt);
        }
        if self.steps != d.steps {
            s += &format!("_k{}", self.steps);
        }
        if self.law != d.law {
            match self.law {
                Law::Hooke => s += "_hooke",
                Law::MooneyRivlin { beta } => s += &format!("_mr{beta}"),
            }
        }
        if self.mu != d.mu {
            s += &format!("_mu{:e}", self.mu);
        }
        if self.speed != d.speed {
            s += &format!("_v{}", self.speed);
        }
        if self.pressure != d.pressure {
            s += &format!("_p{}", self.pressure);
        }
        if self.inner.solver.name() != d.inner.solver.name() {
            s += &format!("_{}", self.inner.solver.name());
        }
        if let TimeScheme::GeneralizedAlpha { rho_inf } = self.scheme {
            s += &format!("_ga{rho_inf}");
        }
        s
    }
}

/// A catalogue entry as `cablesim scenes` prints it.
#[derive(Debug, Clone)]
pub struct SceneInfo {
    /// The scene.
    pub kind: SceneKind,
    /// One-line summary.
    pub summary: &'static str,
    /// Parameters the scene uses, with defaults.
    pub params: Vec<ParamInfo>,
}

/// The catalogue with the parameters and defaults of each scene, for `cablesim scenes`.
pub fn catalogue() -> Vec<SceneInfo> {
    CATALOGUE
        .iter()
        .map(|s| {
            let d = (s.defaults)();
            let mut params = vec![
                param("--cells", d.cells, "cells N, 4..=1000000"),
                param("--dt", d.dt, "time step, 0 < dt <= 1"),
                param("--steps", d.steps, "steps, 1..=1e9 (or --t-end T)"),
                param("--law", d.law.name(), "hooke | mooney-rivlin"),
            ];
            if let Law::MooneyRivlin { beta } = d.law {
                params.push(param("--beta", beta, "Mooney-Rivlin beta = C1/(C1+C2), 0..=1"));
            }
            params.push(param("--mu", d.mu, "Voigt loss coefficient, 0..=10"));
            params.extend((s.help)(&d));
            params.push(param("--inner", d.inner.solver.name(), "newton | rk4"));
            params.push(param(
                "--tol",
                d.inner.tol,
                "inner tolerance on the position-equivalent residual, 1e-15..=1e-3",
            ));
            params.push(param("--max-inner", d.inner.max_iter, "inner iteration cap, 1..=100000"));
            params.push(param("--dt-star", "auto", "pin the RK pseudo-time step (paper: 1.25e-7)"));
            SceneInfo { kind: s.kind, summary: s.summary, params }
        })
        .collect()
}

/// Builds the scene of a configuration (validated here first).
pub fn build(cfg: &RunConfig) -> Result<Scenario, ConfigError> {
    cfg.validate()?;
    Ok((def(cfg.scene).build)(cfg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_catalogue_lists_every_scene_kind_once_with_valid_defaults() {
        for k in SceneKind::ALL {
            assert_eq!(CATALOGUE.iter().filter(|d| d.kind == k).count(), 1, "{k:?}");
            let d = RunConfig::defaults(k);
            assert_eq!(d.scene, k);
            d.validate().unwrap();
            assert_eq!(SceneKind::from_name(k.name()), Some(k));
        }
    }
}
