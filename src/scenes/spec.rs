//! The scene: everything one run needs, as a TOML file describes it (`docs/scenes.md`).
//! The types here are the file's tables; [`Scene`] is also the validated run configuration
//! (checked by [`Scene::validate`], every error naming the key path, the value and the
//! valid range).  Units: the nondimensional ones of [`cablesim_core::model`] (length: the
//! cable's unstretched length; force: EA; time: L sqrt(rho/E); the small-strain wave speed 1).

use serde::{Deserialize, Serialize};

use cablesim_core::inner::{
    rk::JAMESON_RK4, InnerOptions, InnerSolver, PseudoStep, DEFAULT_JACOBIAN_AGE, NEWTON_DEFAULT_MAX_ITER,
    RK4_DEFAULT_MAX_ITER,
};
use cablesim_core::model::Law;
use cablesim_core::scheme::{TimeScheme, DEFAULT_RHO_INF};

/// A scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Name: the default file stem of the outputs.
    pub name: String,
    /// One line saying what the scene shows.
    #[serde(default)]
    pub description: String,
    /// The cable.
    pub cable: Cable,
    /// The initial state.
    pub initial: Initial,
    /// Both ends.
    pub ends: Ends,
    /// Loads (none by default).
    #[serde(default, skip_serializing_if = "Loads::is_empty")]
    pub loads: Loads,
    /// Time stepping and the inner solver.
    pub numerics: Numerics,
    /// What the run writes.
    #[serde(default)]
    pub outputs: Outputs,
    /// A reference solution for the error series.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<ReferenceKind>,
    /// A manufactured solution: it then sets the initial levels, the left end's path and a
    /// source term (the `initial` and `ends` tables are ignored, `loads` must be empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manufactured: Option<ManufacturedSpec>,
}

/// The constitutive law's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LawName {
    /// `T = lam - 1`, compression allowed.
    Hooke,
    /// Mooney–Rivlin with `beta`.
    MooneyRivlin,
}

/// `[cable]` as written in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CableFile {
    cells: usize,
    law: LawName,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    beta: Option<f64>,
    #[serde(default)]
    mu: f64,
}

/// The cable: grid, law, viscosity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CableFile", into = "CableFile")]
pub struct Cable {
    /// Number of cells N: 4 ..= 1,000,000.
    pub cells: usize,
    /// Constitutive law (Mooney–Rivlin beta in [0, 1]).
    pub law: Law,
    /// Voigt loss coefficient: 0 ..= 10.
    pub mu: f64,
}

impl TryFrom<CableFile> for Cable {
    type Error = String;
    fn try_from(f: CableFile) -> Result<Self, String> {
        let law = match (f.law, f.beta) {
            (LawName::Hooke, None) => Law::Hooke,
            (LawName::Hooke, Some(b)) => {
                return Err(format!("beta = {b} applies only to law = \"mooney-rivlin\""))
            }
            (LawName::MooneyRivlin, Some(beta)) => Law::MooneyRivlin { beta },
            (LawName::MooneyRivlin, None) => return Err("law = \"mooney-rivlin\" needs beta (0..=1)".into()),
        };
        Ok(Cable { cells: f.cells, law, mu: f.mu })
    }
}

impl From<Cable> for CableFile {
    fn from(c: Cable) -> Self {
        let (law, beta) = match c.law {
            Law::Hooke => (LawName::Hooke, None),
            Law::MooneyRivlin { beta } => (LawName::MooneyRivlin, Some(beta)),
        };
        CableFile { cells: c.cells, law, beta, mu: c.mu }
    }
}

/// The initial shape's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeKind {
    /// Straight from `from` to `to` (stretch |to - from|).
    Straight,
    /// A circular arc from `from` to `to` whose middle lies `bulge` left of the chord.
    Arc,
    /// Through `points` (or the points of `csv`), resampled by arc length onto the nodes.
    Polyline,
}

/// `[initial]`: the shape at t = 0 and the velocity (at rest by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// straight | arc | polyline.
    pub shape: ShapeKind,
    /// First end (straight, arc).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<[f64; 2]>,
    /// Second end (straight, arc).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<[f64; 2]>,
    /// Arc: signed height of the arc's middle over the chord (left of from -> to positive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bulge: Option<f64>,
    /// Polyline: the points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
    /// Polyline: a CSV file of x,y rows next to the scene file (read into `points` when the
    /// scene is resolved).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<String>,
    /// Uniform initial velocity (the history is that uniform motion).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// Per-node initial velocity: `N+1` rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocities: Option<Vec<[f64; 2]>>,
    /// A CSV file of vx,vy rows (`N+1`), read into `velocities` when resolved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_csv: Option<String>,
    /// Start at rest in the static equilibrium reached from the shape above under the loads
    /// of the first step (`[initial.equilibrium]`; see `cablesim_core::equilibrium`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equilibrium: Option<EquilibriumSpec>,
}

/// `[initial.equilibrium]`: how the static equilibrium a run starts from is solved for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EquilibriumSpec {
    /// Converged when a full Newton update moves no node by more than this (cable lengths).
    #[serde(default = "default_equilibrium_tol")]
    pub tol: f64,
    /// Newton updates per load fraction.
    #[serde(default = "default_equilibrium_max_iter")]
    pub max_iter: u32,
}

fn default_equilibrium_tol() -> f64 {
    1e-12
}

fn default_equilibrium_max_iter() -> u32 {
    50
}

/// What an end does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndKind {
    /// Fixed at its initial position.
    Fixed,
    /// Moving at constant `velocity` from t = 0.
    Velocity,
    /// Along a piecewise-linear `table` of [t, x, y] rows.
    Path,
    /// Shaken: `r0 + amplitude (sin(2 pi frequency t + phase) - sin(phase)) direction`.
    Sinusoid,
    /// Free: no tension at the end (the natural boundary condition); the end node moves
    /// with half a cell's mass.
    Free,
}

/// `[ends.left]` / `[ends.right]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct End {
    /// fixed | velocity | path | sinusoid.
    pub kind: EndKind,
    /// velocity: the end's velocity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// path: rows [t, x, y], times increasing; held at the first row before it and at the
    /// last after it; the first row must be the end's initial position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<Vec<[f64; 3]>>,
    /// sinusoid: amplitude (length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// sinusoid: frequency (cycles per time unit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
    /// sinusoid: phase (radians).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phase: Option<f64>,
    /// sinusoid: direction of the motion (normalised).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f64; 2]>,
}

impl End {
    /// A fixed end.
    pub fn fixed() -> Self {
        End {
            kind: EndKind::Fixed,
            velocity: None,
            table: None,
            amplitude: None,
            frequency: None,
            phase: None,
            direction: None,
        }
    }
}

/// `[ends]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ends {
    /// The end at S = 0.
    pub left: End,
    /// The end at S = 1.
    pub right: End,
}

/// When a pressure patch acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProfileKind {
    /// From step `first_step` to `last_step` (levels t_first .. t_last carry the load).
    Steps,
    /// While `start <= t <= end`.
    Times,
    /// Rising linearly from 0 at `start` to full at `end`, then held.
    Ramp,
    /// The factor of a piecewise-linear `table` of [t, factor] rows (0 outside).
    Table,
    /// At every level from t = 0.
    Always,
}

/// `[[loads.pressure]]`: a follower-pressure patch (positive pushes along `(-y_S, x_S)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressureSpec {
    /// |p| at full load (force per unit length).
    pub magnitude: f64,
    /// Centre of the patch in S (0..1).
    pub center: f64,
    /// Half-width k in cells: the nodes within k cells of the centre are loaded (what the
    /// patch covers depends on the grid).  Exactly one of this and `half_width`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width_cells: Option<usize>,
    /// Half-width in material length (S): the same load on every grid, each node carrying
    /// the fraction of its dual cell inside the patch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// When it acts.
    pub profile: ProfileKind,
    /// steps: first loaded step (>= 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_step: Option<u64>,
    /// steps: last loaded step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_step: Option<u64>,
    /// times / ramp: start time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// times / ramp: end time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<f64>,
    /// table: rows [t, factor].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub table: Option<Vec<[f64; 2]>>,
}

impl PressureSpec {
    /// The patch's width for the model: `half_width` (material length) where given, else
    /// `half_width_cells` (a checked scene has exactly one).
    pub fn width(&self) -> cablesim_core::model::PatchWidth {
        use cablesim_core::model::PatchWidth;
        match self.half_width {
            Some(w) => PatchWidth::Length(w),
            None => PatchWidth::Cells(self.half_width_cells.unwrap_or(0)),
        }
    }
}

/// `[loads]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loads {
    /// Pressure patches, any number.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pressure: Vec<PressureSpec>,
    /// A uniform body force per unit unstretched length (gravity: `[0, -g]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f64; 2]>,
}

impl Loads {
    /// No load at all.
    pub fn is_empty(&self) -> bool {
        self.pressure.is_empty() && self.gravity.is_none()
    }
}

/// The scheme's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SchemeName {
    /// The paper's 5-level formula.
    Paper,
    /// Generalized-alpha.
    GeneralizedAlpha,
    /// The explicit leapfrog.
    Leapfrog,
}

/// The inner solver's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InnerName {
    /// Newton on the exact Jacobian.
    Newton,
    /// The paper's pseudo-time Runge–Kutta.
    Rk4,
}

/// `[numerics]` as written in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsFile {
    dt: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    steps: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    t_end: Option<f64>,
    #[serde(default = "paper")]
    scheme: SchemeName,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rho_inf: Option<f64>,
    #[serde(default = "newton")]
    inner: InnerName,
    #[serde(default = "default_tol")]
    tol: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max_iter: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    jacobian_age: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dt_star: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rk_alpha: Option<[f64; 4]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    adaptive: Option<AdaptiveSpec>,
}

/// `[numerics.adaptive]`: steps chosen by a controller from a tolerance on the local error
/// estimate; `numerics.dt` is then the first step and `numerics.t_end` the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveSpec {
    /// The largest local position error per step, cable lengths: in (0, 1e-2].
    pub tol: f64,
    /// The smallest step before the run stops as collapsed (default `dt * 1e-6`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_min: Option<f64>,
    /// The largest step (default: none but the horizon and, for the leapfrog, its stability
    /// limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
}

impl AdaptiveSpec {
    /// The smallest step of a run whose first step is `dt`.
    pub fn dt_min(&self, dt: f64) -> f64 {
        self.dt_min.unwrap_or(dt * 1e-6)
    }
    /// The largest step of a run to `t_end`.
    pub fn dt_max(&self, t_end: f64) -> f64 {
        self.dt_max.unwrap_or(t_end)
    }
}

fn paper() -> SchemeName {
    SchemeName::Paper
}
fn newton() -> InnerName {
    InnerName::Newton
}
fn default_tol() -> f64 {
    1e-12
}

/// Time stepping: step, horizon, scheme and inner solver.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(try_from = "NumericsFile", into = "NumericsFile")]
pub struct Numerics {
    /// Time step: finite, 0 < dt <= 1.
    pub dt: f64,
    /// Number of steps: 1 ..= 1e9 (a file may give `t_end` instead).
    pub steps: u64,
    /// The horizon the file gave as `t_end`, if it did (a later change of `dt` keeps the
    /// horizon, not the step count); the resolved scene gives `steps`.
    pub t_end: Option<f64>,
    /// Time integrator (generalized-alpha rho_inf in [0, 1]).
    pub scheme: TimeScheme,
    /// Inner solver and stopping rule.
    pub inner: InnerOptions,
    /// Steps from a tolerance (`None`: every step is `dt`).
    pub adaptive: Option<AdaptiveSpec>,
}

impl Numerics {
    /// The horizon: `t_end` where the file gave it (an adaptive run always has one), else
    /// the steps at `dt`.
    pub fn horizon(&self) -> f64 {
        self.t_end.unwrap_or(self.steps as f64 * self.dt)
    }
}

impl TryFrom<NumericsFile> for Numerics {
    type Error = String;
    fn try_from(f: NumericsFile) -> Result<Self, String> {
        if f.adaptive.is_some() && f.t_end.is_none() {
            return Err("numerics.adaptive needs numerics.t_end: the horizon in time (the controller \
                        chooses the steps)"
                .into());
        }
        let steps = match (f.steps, f.t_end) {
            (Some(_), Some(_)) => return Err("give steps or t_end, not both".into()),
            (None, None) => return Err("missing steps (or t_end)".into()),
            (Some(k), None) => k,
            (None, Some(t)) => {
                let k = (t / f.dt).round();
                if !(t.is_finite() && t > 0.0 && f.dt.is_finite() && f.dt > 0.0 && (1.0..=1e9).contains(&k)) {
                    return Err(format!("t_end = {t}: expected t_end / dt in [1, 1e9] steps with dt > 0"));
                }
                k as u64
            }
        };
        let scheme = match (f.scheme, f.rho_inf) {
            (SchemeName::Paper, None) => TimeScheme::Paper,
            (SchemeName::Paper, Some(r)) => {
                return Err(format!("rho_inf = {r} applies only to scheme = \"generalized-alpha\""))
            }
            (SchemeName::GeneralizedAlpha, r) => {
                TimeScheme::GeneralizedAlpha { rho_inf: r.unwrap_or(DEFAULT_RHO_INF) }
            }
            (SchemeName::Leapfrog, None) => TimeScheme::Leapfrog,
            (SchemeName::Leapfrog, Some(r)) => {
                return Err(format!("rho_inf = {r} applies only to scheme = \"generalized-alpha\""))
            }
        };
        let solver = match (f.inner, f.dt_star, f.rk_alpha) {
            (InnerName::Newton, None, None) => {
                InnerSolver::Newton { jacobian_age: f.jacobian_age.unwrap_or(DEFAULT_JACOBIAN_AGE) }
            }
            (InnerName::Newton, _, _) => {
                return Err("dt_star and rk_alpha apply only to inner = \"rk4\"".into())
            }
            (InnerName::Rk4, ..) if f.jacobian_age.is_some() => {
                return Err("jacobian_age applies only to inner = \"newton\"".into())
            }
            (InnerName::Rk4, d, a) => InnerSolver::Rk4 {
                alpha: a.unwrap_or(JAMESON_RK4),
                dt_star: d.map_or(PseudoStep::Auto, PseudoStep::Fixed),
            },
        };
        let max_iter = f.max_iter.unwrap_or(match solver {
            InnerSolver::Newton { .. } => NEWTON_DEFAULT_MAX_ITER,
            InnerSolver::Rk4 { .. } => RK4_DEFAULT_MAX_ITER,
        });
        Ok(Numerics {
            dt: f.dt,
            steps,
            t_end: f.t_end,
            scheme,
            inner: InnerOptions { solver, tol: f.tol, max_iter },
            adaptive: f.adaptive,
        })
    }
}

impl PartialEq for Numerics {
    /// The run's numerics: the horizon's origin (`t_end` or `steps` in the file) is not part
    /// of them.
    fn eq(&self, o: &Self) -> bool {
        // An adaptive run's horizon is its t_end (its steps are an estimate).
        let horizon = match (self.adaptive, o.adaptive) {
            (None, None) => self.steps == o.steps,
            _ => self.t_end == o.t_end,
        };
        self.dt == o.dt
            && horizon
            && self.scheme == o.scheme
            && self.inner == o.inner
            && self.adaptive == o.adaptive
    }
}

impl From<Numerics> for NumericsFile {
    fn from(n: Numerics) -> Self {
        let (scheme, rho_inf) = match n.scheme {
            TimeScheme::Paper => (SchemeName::Paper, None),
            TimeScheme::GeneralizedAlpha { rho_inf } => (SchemeName::GeneralizedAlpha, Some(rho_inf)),
            TimeScheme::Leapfrog => (SchemeName::Leapfrog, None),
        };
        // Written only when it is not the default: a scene's canonical form (and so a study
        // run's id) is that of the files written before the key existed, and a study that
        // switches a default scene to rk4 does not trip over it.
        let (inner, jacobian_age, dt_star, rk_alpha) = match n.inner.solver {
            InnerSolver::Newton { jacobian_age } => (
                InnerName::Newton,
                (jacobian_age != DEFAULT_JACOBIAN_AGE).then_some(jacobian_age),
                None,
                None,
            ),
            InnerSolver::Rk4 { alpha, dt_star } => (
                InnerName::Rk4,
                None,
                match dt_star {
                    PseudoStep::Fixed(v) => Some(v),
                    PseudoStep::Auto => None,
                },
                Some(alpha),
            ),
        };
        // An adaptive run is written with its horizon in time.
        let (steps, t_end) = match n.adaptive {
            Some(_) => (None, n.t_end),
            None => (Some(n.steps), None),
        };
        NumericsFile {
            dt: n.dt,
            steps,
            t_end,
            scheme,
            rho_inf,
            inner,
            tol: n.inner.tol,
            max_iter: Some(n.inner.max_iter),
            jacobian_age,
            dt_star,
            rk_alpha,
            adaptive: n.adaptive,
        }
    }
}

/// `[outputs]`: what the run writes and computes for its outputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Outputs {
    /// Write the Rerun recording.
    #[serde(default = "yes")]
    pub rrd: bool,
    /// Write the MCAP archive.
    #[serde(default = "yes")]
    pub mcap: bool,
    /// The cable shape every this many steps (scalar series are never decimated).
    #[serde(default = "default_log_every")]
    pub log_every: u64,
    /// Log the residual of every inner iteration (per step figures are always logged).
    #[serde(default = "yes")]
    pub residuals: bool,
    /// Detect and track loops (self-intersections) every step.
    #[serde(default = "yes")]
    pub loops: bool,
    /// How the archive's chunks are compressed (written only when not the default, so the
    /// configs and study ids of scenes that do not set it are those of before the key).
    #[serde(default, skip_serializing_if = "ArchiveCompression::is_default")]
    pub mcap_compression: ArchiveCompression,
}

/// The compression of the MCAP archive's chunks (`outputs.mcap_compression`,
/// `--mcap-compression`).  Both are MCAP's standard chunk compressions, read by every MCAP
/// reader (the mcap CLI, Foxglove, the PyPI and npm readers) and by `cablesim` itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArchiveCompression {
    /// LZ4 frames: the default: much less CPU than zstd for a somewhat larger file (bench/results/HISTORY.md,
    /// "What the outputs cost").
    #[default]
    Lz4,
    /// zstd at its default level: the smaller archive, for long-term storage of many runs.
    Zstd,
}

impl ArchiveCompression {
    fn is_default(&self) -> bool {
        *self == ArchiveCompression::default()
    }

    /// The name MCAP's chunk headers and the scene files use.
    pub fn name(self) -> &'static str {
        match self {
            ArchiveCompression::Lz4 => "lz4",
            ArchiveCompression::Zstd => "zstd",
        }
    }
}

fn yes() -> bool {
    true
}
/// Default shape decimation of the outputs (`outputs.log_every`, `--log-every`), chosen from
/// the logging-cost measurements in bench/results/HISTORY.md.
pub const DEFAULT_LOG_EVERY: u64 = 50;

fn default_log_every() -> u64 {
    DEFAULT_LOG_EVERY
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            rrd: true,
            mcap: true,
            log_every: default_log_every(),
            residuals: true,
            loops: true,
            mcap_compression: ArchiveCompression::default(),
        }
    }
}

/// A reference solution for the error series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceKind {
    /// The exact self-similar solution of the transverse impact (paper Sec. IV): needs a
    /// straight cable from (0, 0) to (1, 0) at rest, the left end moving at (0, -V), the
    /// right end fixed, no loads.
    TransverseImpact,
    /// The static elastic catenary (Hooke's law) between the two fixed ends under the
    /// scene's gravity: what a damped hanging cable settles to.
    Catenary,
}

/// `[manufactured]`: the manufactured smooth solution of [`crate::mms`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManufacturedSpec {
    /// Prestretch eps.
    pub eps: f64,
    /// Longitudinal amplitude A.
    pub a: f64,
    /// Transverse amplitude B.
    pub b: f64,
    /// End motion amplitude C.
    pub c: f64,
    /// Angular frequency w.
    pub omega: f64,
    /// Pressure amplitude P0.
    pub p0: f64,
}
