//! Predictability (`cablesim lyapunov`): the largest finite-time Lyapunov exponent of a run,
//! by Benettin's method, and its predictability horizon from a free twin.
//!
//! * **Exponent.**  A twin starts from the run's initial level displaced by `tangent_eps` (a fixed
//!   pseudo-random direction on the interior nodes, max-norm `eps`, the same on the four
//!   levels the scheme starts from: a static displacement).  Both are stepped together;
//!   every `every` steps the twin's separation `d` (the largest node distance of the newest
//!   level) is read, `ln(d / tangent_eps)` is added to a sum, and the twin is pulled back
//!   towards the run to separation `tangent_eps` along its current direction: every array of its state (the four
//!   levels, the velocities and, for the one-step schemes, the accelerations) becomes
//!   `run + (eps / d) (twin - run)`, its stretches recomputed from the levels.  The twin so
//!   follows the tangent dynamics; the finite-time exponent at `t` is the sum over `t`.
//! * **Horizon.**  A second twin, displaced the same way by `eps`, is never pulled back: the horizon
//!   is the first time its separation reaches `horizon_of` (1e-2 cable lengths by default),
//!   the time over which the run predicts itself to that accuracy from a start known to
//!   `eps` (and from steps each solved to the inner tolerance: at `eps` near that tolerance,
//!   its noise is part of what the twin starts from).
//!
//! For a linear problem the exponent is the growth rate of its fastest mode: on a uniformly
//! compressed straight Hooke cable the discrete operator's shortest mode's rate
//! ([`crate::growth`]); on a taut cable at small amplitude every mode oscillates and the
//! exponent tends to 0 (the tests check both).

use serde::Serialize;

use cablesim_core::inner::InnerOptions;
use cablesim_core::model::V2;
use cablesim_core::rng::SplitMix64;
use cablesim_core::stepper::{Problem, Restart, Stepper};

/// How to measure.
#[derive(Debug, Clone, Copy)]
pub struct LyapunovOptions {
    /// The free twin's displacement, cable lengths (max-norm).
    pub eps: f64,
    /// The renormalised twin's displacement: far above the inner solver's tolerance (whose
    /// noise, entering every step, would otherwise be a perturbation of its own) and far
    /// below where the separation stops being linear.
    pub tangent_eps: f64,
    /// Steps between renormalisations.
    pub every: u64,
    /// The free twin's separation that ends the horizon, cable lengths.
    pub horizon_of: f64,
    /// Seed of the displacement's direction.
    pub seed: u64,
}

impl Default for LyapunovOptions {
    fn default() -> Self {
        LyapunovOptions { eps: 1e-12, tangent_eps: 1e-7, every: 10, horizon_of: 1e-2, seed: 1 }
    }
}

/// One renormalisation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    /// Time.
    pub t: f64,
    /// The finite-time exponent: the sum of the logarithmic growths over t.
    pub ftle: f64,
    /// The growth rate over the last interval, `ln(d / eps) / interval`.
    pub local: f64,
    /// The free twin's separation at t (absent after the horizon: the free twin stops there).
    pub free_separation: Option<f64>,
}

/// `lyapunov.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LyapunovReport {
    /// The free twin's displacement.
    pub eps: f64,
    /// The renormalised twin's.
    pub tangent_eps: f64,
    /// Steps between renormalisations.
    pub every: u64,
    /// Time step.
    pub dt: f64,
    /// Steps taken.
    pub steps: u64,
    /// The finite-time exponent at the end.
    pub ftle_end: f64,
    /// The separation that ends the horizon.
    pub horizon_of: f64,
    /// The first time the free twin's separation reached it (absent: never, within the run).
    pub horizon: Option<f64>,
    /// The horizon the exponent predicts: the first time the renormalised twin's summed
    /// growth reached `ln(horizon_of / eps)` (a free twin started near the inner tolerance
    /// grows slower than the dynamics: its per-step changes are below what the solver
    /// resolves).
    pub horizon_predicted: Option<f64>,
    /// Every renormalisation.
    pub samples: Vec<Sample>,
}

/// The largest node distance between two levels.
fn separation(a: &[V2], b: &[V2]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).norm()).fold(0.0, f64::max)
}

/// `base + s (other - base)`, node by node.
fn towards(base: &[V2], other: &[V2], s: f64) -> Vec<V2> {
    base.iter().zip(other).map(|(b, o)| b + (o - b) * s).collect()
}

/// A stepper continuing the restart state `r` with its levels, velocities and accelerations
/// replaced (stretches recomputed from the newest level), for `problem`.
fn with_state(
    problem: &Problem,
    opts: InnerOptions,
    mut r: Restart,
    levels: [Vec<V2>; 4],
    velocities: Vec<V2>,
    acceleration: Option<(Vec<V2>, Vec<V2>)>,
) -> Result<Stepper, String> {
    let inv_ds = problem.cells as f64;
    let stretch: Vec<f64> = levels[0].windows(2).map(|w| (w[1] - w[0]).norm() * inv_ds).collect();
    r.acceleration = acceleration;
    r.stretch_range = cablesim_core::stepper::stretch_range(&stretch);
    // The stored Newton matrix and the error estimate's difference are the old state's:
    // a fresh matrix and no estimate for the next step (neither changes the solution
    // beyond the inner tolerance).
    r.jacobian = None;
    r.fourth_difference = None;
    Stepper::restore(problem.clone(), opts, levels, velocities, stretch, r).map_err(|e| e.to_string())
}

/// The run's state displaced by `eps` along a pseudo-random direction on the interior nodes.
fn displaced(
    problem: &Problem,
    opts: InnerOptions,
    base: &Stepper,
    o: &LyapunovOptions,
    eps: f64,
) -> Result<Stepper, String> {
    let mut rng = SplitMix64(o.seed);
    let n = base.positions().len();
    let dir: Vec<V2> = (0..n)
        .map(|i| {
            if i == 0 || i + 1 == n {
                return V2::zeros();
            }
            let a = std::f64::consts::TAU * rng.unit();
            V2::new(a.cos(), a.sin()) * eps
        })
        .collect();
    let levels: [Vec<V2>; 4] =
        std::array::from_fn(|k| base.history()[k].iter().zip(&dir).map(|(p, d)| p + d).collect());
    let r = base.restart();
    let acc = r.acceleration.clone();
    with_state(problem, opts, r, levels, base.velocities().to_vec(), acc)
}

/// Measures the exponent and the horizon of `problem` over `steps` steps.
pub fn measure(
    problem: Problem,
    opts: InnerOptions,
    steps: u64,
    o: LyapunovOptions,
) -> Result<LyapunovReport, String> {
    let positive = |x: f64| x > 0.0 && x.is_finite();
    if !(positive(o.eps) && positive(o.tangent_eps) && o.eps < o.horizon_of && o.horizon_of.is_finite())
        || o.every == 0
    {
        return Err(format!(
            "eps {} and tangent_eps {} positive, eps below horizon_of {}, every {} >= 1 expected",
            o.eps, o.tangent_eps, o.horizon_of, o.every
        ));
    }
    let dt = problem.dt;
    let step = |s: &mut Stepper, what: &str| s.step().map(|_| ()).map_err(|e| format!("{what}: {e}"));
    let mut base = Stepper::new(problem.clone(), opts, false).map_err(|e| e.to_string())?;
    let mut twin = displaced(&problem, opts, &base, &o, o.tangent_eps)?;
    let mut free = displaced(&problem, opts, &base, &o, o.eps)?;
    let (mut sum, mut samples, mut horizon, mut predicted) = (0.0, Vec::new(), None, None);
    let needed = (o.horizon_of / o.eps).ln();
    let mut last = 0;
    for k in 1..=steps {
        step(&mut base, "the run")?;
        step(&mut twin, "the renormalised twin")?;
        if horizon.is_none() {
            step(&mut free, "the free twin")?;
            if separation(free.positions(), base.positions()) >= o.horizon_of {
                horizon = Some(base.time());
            }
        }
        if k % o.every == 0 || k == steps {
            let d = separation(twin.positions(), base.positions());
            if !(d.is_finite() && d > 0.0) {
                return Err(format!("step {k}: the twin's separation is {d}"));
            }
            let growth = (d / o.tangent_eps).ln();
            sum += growth;
            if predicted.is_none() && sum >= needed {
                predicted = Some(base.time());
            }
            let interval = (k - last) as f64 * dt;
            last = k;
            let t = base.time();
            let free_separation = (horizon.is_none() || horizon == Some(t))
                .then(|| separation(free.positions(), base.positions()));
            samples.push(Sample { t, ftle: sum / t, local: growth / interval, free_separation });
            let s = o.tangent_eps / d;
            let levels: [Vec<V2>; 4] =
                std::array::from_fn(|j| towards(&base.history()[j], &twin.history()[j], s));
            let vel = towards(base.velocities(), twin.velocities(), s);
            let r = twin.restart();
            let acc = base
                .restart()
                .acceleration
                .zip(r.acceleration.as_ref())
                .map(|((a0, a1), (b0, b1))| (towards(&a0, b0, s), towards(&a1, b1, s)));
            twin = with_state(&problem, opts, r, levels, vel, acc)?;
        }
    }
    Ok(LyapunovReport {
        eps: o.eps,
        tangent_eps: o.tangent_eps,
        every: o.every,
        dt,
        steps,
        ftle_end: samples.last().map_or(0.0, |s| s.ftle),
        horizon_of: o.horizon_of,
        horizon,
        horizon_predicted: predicted,
        samples,
    })
}

/// The series as a Rerun recording at `path`, on the `time` timeline, each entity in one
/// `send_columns` call: `lyapunov/ftle`, `lyapunov/interval_rate` and
/// `lyapunov/log10_free_separation` (the free twin's, until it reaches the horizon).
pub fn write_recording(path: &std::path::Path, name: &str, r: &LyapunovReport) -> Result<(), String> {
    let points =
        |f: &dyn Fn(&Sample) -> Option<f64>| r.samples.iter().filter_map(|s| Some((s.t, f(s)?))).collect();
    let series: [(&str, Vec<(f64, f64)>); 3] = [
        ("lyapunov/ftle", points(&|s| Some(s.ftle))),
        ("lyapunov/interval_rate", points(&|s| Some(s.local))),
        ("lyapunov/log10_free_separation", points(&|s| s.free_separation.map(f64::log10))),
    ];
    use cablesim_output::series::Panel;
    // The exponent's axis from the last 90 % of the run (the load's first intervals would
    // flatten the rest, as in the PNG), the interval rates' clipped to their 1st..99th
    // percentiles (they swing by hundreds where the cable folds).
    let late = |v: &[(f64, f64)]| {
        let t_end = v.last().map_or(0.0, |p| p.0);
        let (lo, hi) = v
            .iter()
            .filter(|p| p.0 >= 0.1 * t_end)
            .fold((0.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
        let pad = 0.1 * (hi - lo).max(1e-9);
        (lo - pad, hi + pad)
    };
    let rates: Vec<f32> = series[1].1.iter().map(|p| p.1 as f32).collect();
    let panels = [
        Panel {
            title: "Finite-time Lyapunov exponent (1/time)".into(),
            entities: vec![series[0].0.into()],
            y: Some(late(&series[0].1)),
        },
        Panel {
            title: "Growth rate over each renormalisation interval (1/time), 1st..99th percentile".into(),
            entities: vec![series[1].0.into()],
            y: cablesim_output::blueprint::robust_axis(&rates, None, true),
        },
        Panel {
            title: format!("log10 separation of the free twin (from {:e}, cable lengths)", r.eps),
            entities: vec![series[2].0.into()],
            y: None,
        },
    ];
    cablesim_output::series::write(path, "cablesim-lyapunov", name, &series, &panels)
}

/// Writes `NAME.lyapunov.json` and `NAME.lyapunov.png` (the finite-time exponent and the
/// interval rates against time) into `dir`.
pub fn write_outputs(
    dir: &std::path::Path,
    name: &str,
    r: &LyapunovReport,
) -> Result<(std::path::PathBuf, std::path::PathBuf), cablesim_output::plot::PlotError> {
    use cablesim_output::plot;
    let io = |e: std::io::Error| plot::PlotError { path: dir.display().to_string(), message: e.to_string() };
    std::fs::create_dir_all(dir).map_err(io)?;
    let json = dir.join(format!("{name}.lyapunov.json"));
    std::fs::write(&json, serde_json::to_string_pretty(r).expect("serialisable") + "\n").map_err(io)?;
    let png = dir.join(format!("{name}.lyapunov.png"));
    // The interval rates swing by hundreds where the cable folds: their running mean over
    // about a quarter of a time unit shows the trend beside the finite-time exponent.
    let window = ((0.25 / (r.every as f64 * r.dt)).round() as usize).max(1);
    let smoothed: Vec<(f64, f64)> = r
        .samples
        .windows(window.min(r.samples.len()).max(1))
        .map(|w| (w[w.len() - 1].t, w.iter().map(|s| s.local).sum::<f64>() / w.len() as f64))
        .collect();
    let series = vec![
        plot::line("finite-time exponent", r.samples.iter().map(|s| (s.t, s.ftle)).collect()),
        plot::dashed("interval rate, running mean over 0.25", smoothed),
    ];
    // The y range of the last 90 % of the run: the first intervals (a load's violent start)
    // would flatten the rest.
    let t_end = r.samples.last().map_or(0.0, |s| s.t);
    let late = series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0 >= 0.1 * t_end).map(|p| p.1);
    let (lo, hi) = late.fold((0.0f64, 0.0f64), |(lo, hi), y| (lo.min(y), hi.max(y)));
    let pad = 0.1 * (hi - lo).max(1e-9);
    let horizon = r.horizon.map_or("not reached".to_string(), |h| format!("{h:.3}"));
    let predicted = r.horizon_predicted.map_or("not reached".to_string(), |h| format!("{h:.3}"));
    plot::draw(
        &png,
        &plot::Chart {
            y_range: Some((lo - pad, hi + pad)),
            ..plot::Chart::new(
            format!(
                "{name}: largest Lyapunov exponent; horizon {:e} -> {:e}: free twin {horizon}, exponent {predicted}",
                r.eps, r.horizon_of
            ),
            "t",
            "exponent (1/time)",
        )
        },
        &series,
        (1100, 600),
    )?;
    Ok((json, png))
}
