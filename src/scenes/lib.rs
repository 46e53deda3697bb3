//! Scenes: a run described as a TOML file ([`spec::Scene`], `docs/scenes.md`), read with
//! overrides ([`load`]), checked in one place ([`check`]) and built into the core's problem
//! with its reference solution ([`build()`]).  The built-in scenes are the files in
//! `examples/scenes/`, embedded: [`CATALOGUE`] is the one list of them.

#![deny(missing_docs)]

pub mod build;
pub mod catenary;
pub mod check;
pub mod config;
pub mod diagnose;
pub mod exact;
pub mod load;
pub mod mms;
pub mod reference;
pub mod spec;

pub use config::ConfigError;
pub use load::SceneError;
pub use reference::{Reference, Scenario};
pub use spec::{Scene, DEFAULT_LOG_EVERY};

/// The core's prelude and what turns a scene file into its problem, in one import:
/// `use cablesim_scenes::prelude::*;` (see `examples/step_scene.rs`).
pub mod prelude {
    pub use crate::build;
    pub use crate::load;
    pub use crate::{Reference, Scenario, Scene, SceneError};
    pub use cablesim_core::prelude::*;
}

/// A built-in scene: its file, embedded.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    /// Name (`cablesim run NAME`).
    pub name: &'static str,
    /// Its file in the repository.
    pub path: &'static str,
    /// The file's text.
    pub text: &'static str,
}

macro_rules! builtin {
    ($name:literal) => {
        Builtin {
            name: $name,
            path: concat!("examples/scenes/", $name, ".toml"),
            text: include_str!(concat!("../../examples/scenes/", $name, ".toml")),
        }
    };
}

/// The built-in scenes, in the order `cablesim scenes` lists them.
pub const CATALOGUE: [Builtin; 8] = [
    builtin!("pressure-impact"),
    builtin!("pressure-impact-resolved"),
    builtin!("transverse-impact"),
    builtin!("mms"),
    builtin!("hanging-cable"),
    builtin!("off-centre-impact"),
    builtin!("whip"),
    builtin!("free-end"),
];

/// The error for a scene name that is neither a file nor a built-in scene: the catalogue,
/// and the closest name.
pub fn unknown_scene(name: &str) -> SceneError {
    let names: Vec<&str> = CATALOGUE.iter().map(|b| b.name).collect();
    let suggestion = names
        .iter()
        .map(|n| (load::distance(&name.to_lowercase().replace('_', "-"), n), *n))
        .min_by_key(|(d, _)| *d)
        .filter(|(d, n)| *d <= (n.len() / 3).max(2))
        .map(|(_, n)| n.into());
    SceneError::Key {
        origin: "cablesim".into(),
        path: name.to_string(),
        message: format!("no scene file and no built-in scene of this name (built-in: {})", names.join(", ")),
        suggestion,
        at: None,
        set: None,
    }
}

/// A built-in scene's file.
pub fn builtin(name: &str) -> Option<&'static Builtin> {
    CATALOGUE.iter().find(|b| b.name == name)
}

impl Scene {
    /// A built-in scene, resolved (`name` must be in the catalogue; the catalogue's files are
    /// checked by the tests, so this only fails on a name that is not there).
    pub fn builtin(name: &str) -> Result<Scene, SceneError> {
        let b = builtin(name).ok_or_else(|| unknown_scene(name))?;
        load::parse(b.text, b.path, None, &[])
    }

    /// The built-in scene of this name, for code that names a catalogue entry.
    ///
    /// # Panics
    /// If `name` is not in the catalogue (a programming error; the catalogue test parses
    /// every entry).
    pub fn paper(name: &str) -> Scene {
        Scene::builtin(name).unwrap_or_else(|e| panic!("built-in scene {name}: {e}"))
    }

    /// The default Runge–Kutta inner solver (Jameson's coefficients, automatic dt*).
    pub fn rk4_default() -> cablesim_core::inner::InnerSolver {
        cablesim_core::inner::InnerSolver::Rk4 {
            alpha: cablesim_core::inner::rk::JAMESON_RK4,
            dt_star: cablesim_core::inner::PseudoStep::Auto,
        }
    }

    /// Simulated duration.
    pub fn t_end(&self) -> f64 {
        self.numerics.steps as f64 * self.numerics.dt
    }

    /// The speed of the left end when it moves at `[0, -V]` (the transverse impact's V).
    pub fn end_speed(&self) -> Option<f64> {
        match (self.ends.left.kind, self.ends.left.velocity) {
            (spec::EndKind::Velocity, Some(v)) if v[0] == 0.0 => Some(-v[1]),
            _ => None,
        }
    }

    /// Sets the left end's velocity to `[0, -V]` (a scene whose left end moves).
    pub fn set_end_speed(&mut self, v: f64) -> bool {
        if self.end_speed().is_none() {
            return false;
        }
        self.ends.left.velocity = Some([0.0, -v]);
        true
    }
}

impl Scene {
    /// The leapfrog's stability limit for the scene's first step (its initial stretches and
    /// the loads of step 1; see `core::scheme::leapfrog::stable_dt`): the step that
    /// `courant = 1` means, for every scheme.
    pub fn explicit_step_limit(&self) -> Result<f64, ConfigError> {
        let mut s = self.clone();
        s.numerics.scheme = cablesim_core::scheme::TimeScheme::Leapfrog;
        Ok(cablesim_core::stepper::first_step_limit(&build(&s)?.problem))
    }

    /// Sets `dt` to `courant` times [`Scene::explicit_step_limit`], keeping the horizon (the
    /// file's `t_end`, else steps x dt); returns the new step.
    pub fn set_courant(&mut self, courant: f64) -> Result<f64, ConfigError> {
        let horizon = self.numerics.t_end.unwrap_or_else(|| self.t_end());
        let dt = courant * self.explicit_step_limit()?;
        let steps = (horizon / dt).round().max(1.0);
        if !(dt.is_finite() && dt > 0.0 && dt <= 1.0 && steps <= 1e9) {
            return Err(config::bad(
                "courant",
                courant,
                format!(
                    "gives dt = {dt:e} for a horizon of {horizon}: expected 0 < dt <= 1 and at most 1e9 steps"
                ),
            ));
        }
        self.numerics.dt = dt;
        self.numerics.steps = steps as u64;
        Ok(dt)
    }
}

/// Builds the scenario of a scene (validated here first).
pub fn build(scene: &Scene) -> Result<Scenario, ConfigError> {
    scene.validate()?;
    let mut s = scene.scenario();
    if let Some(e) = &scene.initial.equilibrium {
        use cablesim_core::equilibrium::{static_equilibrium, EquilibriumOptions};
        let opts = EquilibriumOptions { tol: e.tol, max_iter: e.max_iter, ..Default::default() };
        let eq = static_equilibrium(&s.problem, &opts).map_err(|err| {
            config::bad(
                "initial.equilibrium",
                format!("{{ tol = {:e}, max_iter = {} }}", e.tol, e.max_iter),
                err,
            )
        })?;
        s.problem.initial = cablesim_core::stepper::InitialHistory::Rest(eq.positions.clone());
        s.equilibrium = Some(eq);
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_in_scene_parses_validates_and_round_trips_through_its_printed_form() {
        for b in CATALOGUE {
            let s = Scene::builtin(b.name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.name, b.name);
            let printed = load::to_toml(&s);
            let again =
                load::parse(&printed, "printed", None, &[]).unwrap_or_else(|e| panic!("{e}\n{printed}"));
            assert_eq!(again, s, "{printed}");
            build(&s).unwrap();
        }
    }

    /// `--courant` scales the first step's limit computed without a stepper
    /// (`first_step_limit`); it must be the limit the run's own stepper checks its first step
    /// against, to the bit: every built-in scene (Hooke and Mooney–Rivlin, pressure from step
    /// 1, body forces, gravity, free and moving ends), and each with viscosity.
    #[test]
    fn the_courant_limit_is_the_first_steps_own_limit() {
        for b in CATALOGUE {
            for mu in [None, Some(1e-3)] {
                let mut s = Scene::builtin(b.name).unwrap();
                s.numerics.scheme = cablesim_core::scheme::TimeScheme::Leapfrog;
                if let Some(mu) = mu {
                    s.cable.mu = mu;
                }
                let problem = build(&s).unwrap().problem;
                let direct = cablesim_core::stepper::first_step_limit(&problem);
                let mut stepper =
                    cablesim_core::stepper::Stepper::new(problem, s.numerics.inner, false).unwrap();
                let own = stepper.stable_dt().unwrap();
                assert!(direct.is_finite() && direct > 0.0, "{}: {direct}", b.name);
                assert_eq!(direct.to_bits(), own.to_bits(), "{} mu {mu:?}: {direct} vs {own}", b.name);
            }
        }
    }
}
