//! The one place where flags become validated, typed configurations.  Every check names the
//! parameter, the value and the valid range ([`ConfigError`]); the caller exits with 2.

use std::path::PathBuf;

use cablesim::core::inner::{InnerSolver, PseudoStep, NEWTON_DEFAULT_MAX_ITER, RK4_DEFAULT_MAX_ITER};
use cablesim::core::model::{Law, PAPER_MOONEY_RIVLIN_BETA};
use cablesim::core::scheme::{TimeScheme, DEFAULT_RHO_INF};
use cablesim::output::RerunTargets;
use cablesim::scenes::config::{bad, check_range};
use cablesim::scenes::exact::TransverseImpact;
use cablesim::scenes::load;
use cablesim::scenes::spec::{ArchiveCompression, ProfileKind};
use cablesim::scenes::{ConfigError, Scene, SceneError};
use cablesim::studies::stability::StabilityConfig;
use cablesim::studies::study::exec::Selection;
use cablesim::studies::study::plan::scene_digest;
use cablesim::studies::study::slurm::SlurmOptions;
use cablesim::studies::validate::{self, Ladder};

use super::args::{
    BenchCommand, CompressionArg, InnerArg, LawArg, RecoverArgs, ReplayArgs, ResumeArgs, RunArgs, SchemeArg,
    ValidateArgs,
};

/// A run as the command line asks for it.
pub struct RunRequest {
    /// The validated configuration.
    pub cfg: Scene,
    /// Run name (file stem).
    pub name: String,
    /// Output folder.
    pub out: PathBuf,
    /// Extra copy of the summary.
    pub summary: Option<PathBuf>,
    /// Where the recording goes.
    pub rerun: RerunTargets,
    /// The archive, unless `--no-mcap`.
    pub mcap: Option<PathBuf>,
    /// Shape decimation.
    pub log_every: u64,
    /// No human summary, no progress bar.
    pub quiet: bool,
    /// Print the resolved scene and exit.
    pub print_scene: bool,
}

fn scheme(s: SchemeArg, rho_inf: f64) -> Result<TimeScheme, ConfigError> {
    Ok(match s {
        SchemeArg::Paper => TimeScheme::Paper,
        SchemeArg::GeneralizedAlpha => {
            check_range("rho-inf", rho_inf, 0.0, 1.0, false)?;
            TimeScheme::GeneralizedAlpha { rho_inf }
        }
        SchemeArg::Leapfrog => TimeScheme::Leapfrog,
    })
}

fn finite_positive(parameter: &'static str, v: f64, expected: &str) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad(parameter, v, expected))
    }
}

fn int_in(parameter: &'static str, v: u64, lo: u64, hi: u64) -> Result<u64, ConfigError> {
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(bad(parameter, v, format!("expected an integer in [{lo}, {hi}]")))
    }
}

/// The scene a `run` names: a built-in name or a file, with the `--set` overrides (not yet
/// checked: the shorthand flags come next).
fn scene_of(a: &RunArgs) -> Result<(Scene, String, String), SceneError> {
    let path = std::path::Path::new(&a.scene);
    let (text, origin, dir) = match cablesim::scenes::builtin(&a.scene) {
        Some(b) if !path.exists() => (b.text.to_string(), b.path.to_string(), None),
        // A bare word that names no file: a mistyped scene name, not a missing file.
        None if !path.exists() && !a.scene.contains(['/', '.']) => {
            return Err(cablesim::scenes::unknown_scene(&a.scene))
        }
        _ => {
            let text = std::fs::read_to_string(path)
                .map_err(|source| SceneError::Io { path: a.scene.clone(), source })?;
            (text, a.scene.clone(), path.parent().map(|p| p.to_path_buf()))
        }
    };
    match load::parse_unchecked(&text, &origin, dir.as_deref(), &a.sets) {
        Ok(scene) => Ok((scene, text, origin)),
        // Bad keys: told with the checks of the rest of the file, all at once.
        Err(e @ (SceneError::Key { .. } | SceneError::Several { .. })) => {
            Err(load::parse(&text, &origin, dir.as_deref(), &a.sets).err().unwrap_or(e))
        }
        Err(e) => Err(e),
    }
}

/// Why a `run` was refused.
#[derive(Debug, thiserror::Error)]
pub enum RunRefused {
    /// The scene (file, override).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A flag.
    #[error(transparent)]
    Flag(#[from] ConfigError),
}

/// The file stem of a run: the scene's name alone for a built-in scene as shipped, else the
/// name and the first 8 hex digits of [`scene_digest`] of the resolved scene (every flag and
/// override applied).  Runs whose scenes differ in anything (scheme, step, tolerances, outputs)
/// never share files; running the same scene again, from the catalogue, a file or the
/// `--print-scene` output of an earlier run, gives the same name and replaces its files.
pub fn default_name(c: &Scene) -> String {
    if Scene::builtin(&c.name).is_ok_and(|shipped| shipped == *c) {
        return c.name.clone();
    }
    format!("{}-{}", c.name, &scene_digest(c)[..8])
}

/// `cablesim run`.
/// `run`'s flags for the horizon, the cable, the ends and the loads.
fn horizon_and_physics(a: &RunArgs, c: &mut Scene) -> Result<(), RunRefused> {
    if let Some(v) = a.cells {
        c.cable.cells = v;
    }
    if let Some(v) = a.dt {
        c.numerics.dt = v;
        // A horizon given as t_end stays that horizon.
        if let Some(t) = c.numerics.t_end {
            let k = (t / v).round();
            if v.is_finite() && v > 0.0 && (1.0..=1e9).contains(&k) {
                c.numerics.steps = k as u64;
            }
        }
    }
    if let Some(t) = a.t_end {
        finite_positive("t-end", t, "expected a finite duration > 0")?;
        check_range("dt", c.numerics.dt, 0.0, 1.0, true)?;
        let k = (t / c.numerics.dt).round();
        if !(1.0..=1e9).contains(&k) {
            return Err(bad("t-end", t, "expected t-end / dt in [1, 1e9] steps").into());
        }
        c.numerics.steps = k as u64;
        c.numerics.t_end = Some(t);
    }
    if let Some(v) = a.steps {
        c.numerics.steps = v;
        c.numerics.t_end = None;
    }
    if let Some(v) = a.mu {
        c.cable.mu = v;
    }
    match a.law {
        Some(LawArg::Hooke) => c.cable.law = Law::Hooke,
        Some(LawArg::MooneyRivlin) if !matches!(c.cable.law, Law::MooneyRivlin { .. }) => {
            c.cable.law = Law::MooneyRivlin { beta: PAPER_MOONEY_RIVLIN_BETA };
        }
        _ => {}
    }
    if let Some(b) = a.beta {
        match &mut c.cable.law {
            Law::MooneyRivlin { beta } => *beta = b,
            Law::Hooke => return Err(bad("beta", b, "beta applies only to --law mooney-rivlin").into()),
        }
    }
    if let Some(v) = a.speed {
        if !c.set_end_speed(v) {
            return Err(bad("speed", v, format!("the {} scene has no end moving at [0, -V]", c.name)).into());
        }
    }
    if let Some(v) = a.pressure {
        match (&mut c.manufactured, c.loads.pressure.as_mut_slice()) {
            (Some(m), _) => m.p0 = v,
            (None, [p]) => p.magnitude = v,
            _ => {
                return Err(
                    bad("pressure", v, format!("the {} scene has no single pressure patch", c.name)).into()
                )
            }
        }
    }
    let patch = |c: &mut Scene, flag: &str, v: String| -> Result<usize, ConfigError> {
        match c.loads.pressure.as_slice() {
            [_] => Ok(0),
            _ => Err(bad(
                flag,
                v,
                format!("the {} scene has no single pressure patch (use --set loads.pressure.K...)", c.name),
            )),
        }
    };
    if let Some(v) = a.pressure_half_width {
        let k = patch(c, "pressure-half-width", v.to_string())?;
        c.loads.pressure[k].half_width_cells = Some(v);
        c.loads.pressure[k].half_width = None;
    }
    if let Some(v) = a.pressure_steps {
        let k = patch(c, "pressure-steps", v.to_string())?;
        let p = &mut c.loads.pressure[k];
        if p.profile != ProfileKind::Steps {
            return Err(bad("pressure-steps", v, "the patch's profile is not \"steps\"").into());
        }
        p.last_step = Some(v);
    }
    Ok(())
}

/// `run`'s flags for the inner solver and the time scheme.
fn numerics(a: &RunArgs, c: &mut Scene) -> Result<(), RunRefused> {
    match a.inner {
        Some(InnerArg::Newton) if !matches!(c.numerics.inner.solver, InnerSolver::Newton { .. }) => {
            c.numerics.inner.solver = InnerSolver::NEWTON;
            if a.max_inner.is_none() {
                c.numerics.inner.max_iter = NEWTON_DEFAULT_MAX_ITER;
            }
        }
        Some(InnerArg::Rk4) if !matches!(c.numerics.inner.solver, InnerSolver::Rk4 { .. }) => {
            c.numerics.inner.solver = Scene::rk4_default();
            if a.max_inner.is_none() {
                c.numerics.inner.max_iter = RK4_DEFAULT_MAX_ITER;
            }
        }
        Some(InnerArg::Newton | InnerArg::Rk4) => {}
        None => {}
    }
    if let Some(v) = a.tol {
        c.numerics.inner.tol = v;
    }
    if let Some(v) = a.max_inner {
        c.numerics.inner.max_iter = v;
    }
    if let Some(v) = a.jacobian_age {
        match &mut c.numerics.inner.solver {
            InnerSolver::Newton { jacobian_age } => *jacobian_age = v,
            InnerSolver::Rk4 { .. } => {
                return Err(bad("jacobian-age", v, "applies only to --inner newton").into())
            }
        }
    }
    let rk_only = |flag: &'static str, v: String| bad(flag, v, "applies only to --inner rk4");
    if let Some(v) = a.dt_star {
        match &mut c.numerics.inner.solver {
            InnerSolver::Rk4 { dt_star, .. } => *dt_star = PseudoStep::Fixed(v),
            InnerSolver::Newton { .. } => return Err(rk_only("dt-star", v.to_string()).into()),
        }
    }
    if let Some(v) = &a.rk_alpha {
        let s = format!("{v:?}");
        match &mut c.numerics.inner.solver {
            InnerSolver::Rk4 { alpha, .. } => {
                *alpha = v
                    .as_slice()
                    .try_into()
                    .map_err(|_| bad("rk-alpha", &s, "expected four comma-separated coefficients"))?;
            }
            InnerSolver::Newton { .. } => return Err(rk_only("rk-alpha", s).into()),
        }
    }
    match (a.scheme, a.rho_inf) {
        (Some(SchemeArg::GeneralizedAlpha), r) => {
            // A scene already on generalized-alpha keeps its rho_inf unless --rho-inf says.
            let keep = match c.numerics.scheme {
                TimeScheme::GeneralizedAlpha { rho_inf } => rho_inf,
                TimeScheme::Paper | TimeScheme::Leapfrog => DEFAULT_RHO_INF,
            };
            c.numerics.scheme = TimeScheme::GeneralizedAlpha { rho_inf: r.unwrap_or(keep) }
        }
        (Some(SchemeArg::Paper), None) => c.numerics.scheme = TimeScheme::Paper,
        (Some(SchemeArg::Leapfrog), None) => c.numerics.scheme = TimeScheme::Leapfrog,
        (None, Some(r)) if matches!(c.numerics.scheme, TimeScheme::GeneralizedAlpha { .. }) => {
            c.numerics.scheme = TimeScheme::GeneralizedAlpha { rho_inf: r }
        }
        (_, Some(r)) => return Err(bad("rho-inf", r, "applies only to --scheme generalized-alpha").into()),
        _ => {}
    }
    Ok(())
}

/// `run`'s flags for what the run writes.
fn outputs(a: &RunArgs, c: &mut Scene) -> Result<(), RunRefused> {
    if a.no_loops {
        c.outputs.loops = false;
    }
    if a.no_rrd {
        c.outputs.rrd = false;
    }
    if a.no_mcap {
        c.outputs.mcap = false;
    }
    match a.mcap_compression {
        Some(CompressionArg::Lz4) => c.outputs.mcap_compression = ArchiveCompression::Lz4,
        Some(CompressionArg::Zstd) => c.outputs.mcap_compression = ArchiveCompression::Zstd,
        None => {}
    }
    if let Some(k) = a.log_every {
        c.outputs.log_every = int_in("log-every", k, 1, 1_000_000_000)?;
    }
    Ok(())
}

pub fn run(a: &RunArgs) -> Result<RunRequest, RunRefused> {
    let (mut c, text, origin) = scene_of(a)?;
    horizon_and_physics(a, &mut c)?;
    numerics(a, &mut c)?;
    outputs(a, &mut c)?;
    if let Some(n) = &a.name {
        if n.is_empty() || n.contains(['/', '\\']) {
            return Err(bad(
                "name",
                format!("{n:?}"),
                "expected a non-empty file stem without path separators",
            )
            .into());
        }
    }
    load::check(&c, &text, &origin, &a.sets)?;
    if let Some(cn) = a.courant {
        if !(cn.is_finite() && cn > 0.0 && cn <= 16.0) {
            return Err(bad("courant", cn, "expected 0 < courant <= 16").into());
        }
        c.set_courant(cn)?;
        c.validate().map_err(|source| SceneError::invalid(&a.scene, source))?;
    }
    // Named last, from the scene as it will run.
    let name = a.name.clone().unwrap_or_else(|| default_name(&c));
    let rrd = a.out.join(format!("{name}.rrd"));
    Ok(RunRequest {
        rerun: RerunTargets {
            file: c.outputs.rrd.then_some(rrd),
            spawn: a.spawn,
            bind: a.bind,
            connect: a.connect.clone(),
        },
        mcap: c.outputs.mcap.then(|| a.out.join(format!("{name}.mcap"))),
        log_every: c.outputs.log_every,
        cfg: c,
        name,
        out: a.out.clone(),
        summary: a.summary.clone(),
        quiet: a.quiet,
        print_scene: a.print_scene,
    })
}

/// `cablesim replay`: the archive and the recording's targets.
/// `cablesim replay`: the recording (written under a temporary name, beside it, until the
/// replay is whole) and where the stream goes.
pub fn replay(a: &ReplayArgs) -> (PathBuf, RerunTargets) {
    let rrd = a.rrd.clone().unwrap_or_else(|| a.file.with_extension("replay.rrd"));
    (
        rrd.clone(),
        RerunTargets {
            file: (!a.no_rrd).then(|| cablesim::output::resume::resuming_name(&rrd)),
            spawn: a.spawn,
            bind: a.bind,
            connect: a.connect.clone(),
        },
    )
}

/// `cablesim validate`: the ladders to run.
pub fn validate(a: &ValidateArgs) -> Result<Vec<Ladder>, ConfigError> {
    let newton = cablesim::core::inner::InnerOptions {
        solver: InnerSolver::NEWTON,
        tol: 1e-12,
        max_iter: NEWTON_DEFAULT_MAX_ITER,
    };
    let mut ladders = validate::default_ladders(newton);
    let mut cells = a.cells.clone();
    cells.sort_unstable();
    cells.dedup();
    if cells.is_empty() || cells[0] < 8 || cells[cells.len() - 1] > 1_000_000 {
        return Err(bad("cells", format!("{:?}", a.cells), "expected cell counts in [8, 1000000]"));
    }
    if !(a.courant.is_finite() && a.courant > 0.0 && a.courant <= 16.0) {
        return Err(bad("courant", a.courant, "expected 0 < courant <= 16"));
    }
    check_range("mu", a.mu, 0.0, 10.0, false).map_err(|_| bad("mu", a.mu, "expected 0 <= mu <= 10"))?;
    let scheme =
        scheme(a.scheme, a.rho_inf).map_err(|_| bad("rho-inf", a.rho_inf, "expected a value in [0, 1]"))?;
    ladders.retain(|l| a.speeds.contains(&l.speed));
    for &v in &a.speeds {
        for law in [Law::MooneyRivlin { beta: PAPER_MOONEY_RIVLIN_BETA }, Law::Hooke] {
            if TransverseImpact::new(law, v, 1.0).is_err() {
                let limit = TransverseImpact::speed_limit(law, 1.0);
                return Err(bad(
                    "speeds",
                    v,
                    format!("expected 0 < speed < {limit:.6} (the admissibility limit for {law:?})"),
                ));
            }
            if !ladders.iter().any(|l| l.law == law && l.speed == v) {
                ladders.push(Ladder { law, speed: v, ..validate::default_ladders(newton)[0].clone() });
            }
        }
    }
    for l in &mut ladders {
        l.scheme = scheme;
        l.cells = cells.clone();
        l.courant = a.courant;
        l.mu = a.mu;
        l.scale_mu_with_grid = !a.fixed_mu;
    }
    Ok(ladders)
}

/// `cablesim sweep`: the viscosities and the steps.
pub fn sweep(mu: &[f64], steps: u64) -> Result<(), ConfigError> {
    for &m in mu {
        if !(m.is_finite() && (0.0..=10.0).contains(&m)) {
            return Err(bad("mu", m, "expected a finite value in [0, 10]"));
        }
    }
    if let Some(m) = mu.iter().enumerate().find(|(i, m)| mu[..*i].contains(m)).map(|(_, m)| m) {
        return Err(bad("mu", m, "listed twice: expected distinct viscosities"));
    }
    int_in("steps", steps, 1, 1_000_000_000)?;
    // The pressure impact's own checks (its load must fit in the run).
    let mut c = Scene::paper("pressure-impact");
    c.numerics.steps = steps;
    c.validate()
}

/// `cablesim stability`.
pub fn stability(dt: f64, cells: usize, mu: f64, dt_star: f64) -> Result<StabilityConfig, ConfigError> {
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
        return Err(bad("dt", dt, "expected 0 < dt <= 1"));
    }
    if !(4..=1_000_000).contains(&cells) {
        return Err(bad("cells", cells, "expected 4..=1000000"));
    }
    if !(mu.is_finite() && (0.0..=10.0).contains(&mu)) {
        return Err(bad("mu", mu, "expected 0 <= mu <= 10"));
    }
    finite_positive("dt-star", dt_star, "expected dt-star > 0")?;
    Ok(StabilityConfig { dt, cells, mu, dt_star })
}

/// `cablesim bench`: checks the flags of each benchmark.
pub fn bench(what: &BenchCommand) -> Result<(), ConfigError> {
    match what {
        BenchCommand::WorkPrecision { .. } => Ok(()),
        BenchCommand::Throughput { steps, repeats, .. } => {
            int_in("steps", *steps, 10, 10_000_000)?;
            int_in("repeats", *repeats as u64, 1, 100).map(|_| ())
        }
        BenchCommand::Kernels { steps_before } => {
            int_in("steps-before", *steps_before, 0, 1_000_000).map(|_| ())
        }
        BenchCommand::Peer { cells, speed, t_end, repeats, tol, .. } => {
            if let Some(n) = cells.iter().find(|&&n| !(4..=1_000_000).contains(&n)) {
                return Err(bad("cells", n, "expected integers in [4, 1000000]"));
            }
            if !(*t_end > 0.0 && *t_end < 1.0) {
                return Err(bad("t-end", t_end, "expected 0 < t-end < 1 (the exact solution's range)"));
            }
            if !(*speed > 0.0 && *speed < 5.0) {
                return Err(bad("speed", speed, "expected 0 < speed < 5"));
            }
            int_in("repeats", *repeats as u64, 1, 100)?;
            check_range("tol", *tol, 1e-15, 1e-3, false)
        }
    }
}

/// `--flush-every` (the bound on the wall time between chunk closes, flushes and
/// checkpoints) and `--checkpoint-every` (steps between checkpoints) of `run` and `resume`.
pub fn cadence(flush_every: f64, checkpoint_every: u64) -> Result<(std::time::Duration, u64), ConfigError> {
    // Below 10 ms the chunks (and their LZ4 or zstd frames) get too small to compress; above an
    // hour the bound means nothing.
    check_range("flush-every", flush_every, 0.01, 3600.0, false)?;
    int_in("checkpoint-every", checkpoint_every, 1, 1_000_000_000_000)?;
    Ok((std::time::Duration::from_secs_f64(flush_every), checkpoint_every))
}

/// `cablesim resume`: the archive (an existing file), and the cadences.
pub fn resume(a: &ResumeArgs) -> Result<(std::time::Duration, Option<u64>), ConfigError> {
    archive_file(&a.file)?;
    if a.file.extension().is_none_or(|e| e != "mcap") {
        return Err(bad("FILE", a.file.display(), "expected a run's archive, NAME.mcap"));
    }
    let (flush, _) = cadence(a.flush_every, a.checkpoint_every.unwrap_or(1))?;
    Ok((flush, a.checkpoint_every))
}

/// An archive to read: an existing regular file (a missing file or a directory is a bad
/// argument, exit 2; what the file holds is checked by the reader, exit 1).
pub fn archive_file(path: &std::path::Path) -> Result<(), ConfigError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(_) => {
            Err(bad("FILE", path.display(), "expected an MCAP file, found a directory or other non-file"))
        }
        Err(e) => Err(bad("FILE", path.display(), format!("expected a readable MCAP file ({e})"))),
    }
}

/// `cablesim recover`: the input and the output (another path).
pub fn recover(a: &RecoverArgs) -> Result<(PathBuf, PathBuf), ConfigError> {
    archive_file(&a.file)?;
    let out = a.output.clone().unwrap_or_else(|| cablesim::output::recover::default_output(&a.file));
    let same = match (std::fs::canonicalize(&a.file), std::fs::canonicalize(&out)) {
        (Ok(x), Ok(y)) => x == y,
        _ => out == a.file,
    };
    if same || out.is_dir() {
        return Err(bad("output", out.display(), "expected a file path other than the input"));
    }
    Ok((a.file.clone(), out))
}

/// `cablesim study run`: which runs, on how many threads.
pub fn study_run(
    jobs: Option<usize>,
    index: Option<usize>,
    shard: Option<&str>,
    runs: usize,
) -> Result<(Selection, usize), ConfigError> {
    let jobs = match jobs {
        None => cablesim::studies::parallel::cores(),
        Some(j) => int_in("jobs", j as u64, 1, 4096)? as usize,
    };
    let sel = match (index, shard) {
        (Some(k), _) => {
            if k >= runs {
                return Err(bad(
                    "index",
                    k,
                    format!("expected a manifest index in [0, {}]", runs.saturating_sub(1)),
                ));
            }
            Selection::Index(k)
        }
        (None, Some(s)) => {
            let parsed = s
                .split_once('/')
                .and_then(|(i, n)| Some((i.trim().parse::<usize>().ok()?, n.trim().parse::<usize>().ok()?)));
            match parsed {
                Some((i, n)) if n >= 1 && i < n => Selection::Shard(i, n),
                _ => return Err(bad("shard", s, "expected I/N with N >= 1 and 0 <= I < N")),
            }
        }
        (None, None) => Selection::All,
    };
    Ok((sel, jobs))
}

/// A Slurm option's value: no spaces, quotes or newlines (it lands in a batch script).
fn slurm_word(flag: &'static str, v: &Option<String>) -> Result<Option<String>, ConfigError> {
    match v {
        Some(s)
            if s.is_empty() || !s.chars().all(|c| c.is_ascii_alphanumeric() || ":-_.,[]+".contains(c)) =>
        {
            Err(bad(flag, format!("{s:?}"), "expected a Slurm value of [A-Za-z0-9:-_.,[]+]"))
        }
        _ => Ok(v.clone()),
    }
}

/// `cablesim study slurm`: the scripts' options.
#[allow(clippy::too_many_arguments)]
pub fn study_slurm(
    partition: &Option<String>,
    time: &Option<String>,
    mem: &Option<String>,
    max_parallel: Option<usize>,
    tasks: Option<usize>,
    runs: usize,
    cablesim: PathBuf,
) -> Result<SlurmOptions, ConfigError> {
    if let Some(k) = max_parallel {
        int_in("max-parallel", k as u64, 1, 1_000_000)?;
    }
    let most = runs.clamp(1, 1000);
    let tasks = match tasks {
        Some(t) => int_in("tasks", t as u64, 1, most as u64)? as usize,
        None => most,
    };
    Ok(SlurmOptions {
        partition: slurm_word("partition", partition)?,
        time: slurm_word("time", time)?,
        mem: slurm_word("mem", mem)?,
        max_parallel,
        tasks,
        cablesim,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shipped_scene_keeps_its_name_and_any_change_adds_the_scenes_digest() {
        let shipped = Scene::builtin("pressure-impact").unwrap();
        assert_eq!(default_name(&shipped), "pressure-impact");
        let mut other = shipped.clone();
        other.numerics.steps = 2000;
        let name = default_name(&other);
        assert_eq!(name, format!("pressure-impact-{}", &scene_digest(&other)[..8]));
        // The digest sees every key: the scheme, a tolerance, an output switch.
        let mut names = vec![name];
        for change in [
            |s: &mut Scene| s.numerics.scheme = TimeScheme::Leapfrog,
            |s: &mut Scene| s.numerics.inner.tol *= 0.5,
            |s: &mut Scene| s.outputs.loops = false,
        ] {
            let mut s = other.clone();
            change(&mut s);
            names.push(default_name(&s));
        }
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 4, "{names:?}");
    }
}
