//! The paper's figures, reproduced as PNGs (`cablesim figures`).
//!
//! * Fig. 1: transverse impact (Mooney–Rivlin beta 0.6, V = 1, 500 cells, dt 5e-4,
//!   mu 2.5e-4): positions at t = 0.2, 0.4, 0.6, 0.8, numerical (solid) and exact (dashed).
//! * Figs. 2–6 (positions) and 7–11 (stretch): the pressure impact around the first
//!   reflection, the first interaction, the second reflection, the second interaction and
//!   the 50th interaction.  Event times from the wave speed: Hooke's longitudinal speed is
//!   exactly 1, the disturbances start at the middle, so they reach the ends (distance 1/2)
//!   at `t = k - 1/2` (k-th reflection) and meet again at the middle at `t = k` (k-th
//!   interaction); the 50th interaction is then at t = 50, the paper's 100,000 steps.  Each
//!   figure shows four instants, `t_event - 0.1, -0.05, +0.05, +0.1`.
//! * Fig. 12: E_T(t) on a log scale with the dissipated energy D and the pressure work W_p.
//!
//! Positions are drawn in the paper's frame (ends at (0,0) and (1,0)).

use std::path::{Path, PathBuf};

use crate::RunFailure;
use cablesim_output::plot::{self, Chart, Scale, Series};
use cablesim_run::{Recorder, Sink};
use cablesim_scenes::exact::TransverseImpact;
use cablesim_scenes::Scene;

/// What `figures` may fail with.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// A run failed.
    #[error("simulation for the figures failed: {0}")]
    Run(#[from] RunFailure),
    /// Drawing failed.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
}

/// The run completed, or why not.
fn finished(
    r: Result<cablesim_run::Finished, cablesim_scenes::config::ConfigError>,
) -> Result<cablesim_run::Finished, FigureError> {
    let f = r.map_err(RunFailure::from)?;
    match crate::failure(&f) {
        Some(e) => Err(e.into()),
        None => Ok(f),
    }
}

/// Positions (paper frame) and stretch profile of one instant.
type Snapshot = (Vec<(f64, f64)>, Vec<(f64, f64)>);

/// The pressure-impact events and their times.
pub fn pressure_events() -> Vec<(&'static str, &'static str, f64)> {
    vec![
        ("fig02", "first wave reflection", 0.5),
        ("fig03", "first wave interaction", 1.0),
        ("fig04", "second wave reflection", 1.5),
        ("fig05", "second wave interaction", 2.0),
        ("fig06", "50th wave interaction", 50.0),
    ]
}

/// Offsets of the four instants around an event.
pub const OFFSETS: [f64; 4] = [-0.1, -0.05, 0.05, 0.1];

fn chart(title: String, x: &str, y: &str, equal: bool) -> Chart {
    Chart { equal_aspect: equal, ..Chart::new(title, x, y) }
}

/// Writes every figure into `dir`; returns the files written.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let mut files = Vec::new();
    std::fs::create_dir_all(dir)
        .map_err(|e| plot::PlotError { path: dir.display().to_string(), message: e.to_string() })?;

    // Fig. 1: transverse impact.
    let mut cfg = Scene::paper("transverse-impact");
    cfg.outputs.loops = false;
    let times = [0.2, 0.4, 0.6, 0.8];
    let marks = times.map(|t: f64| (t / cfg.numerics.dt).round() as u64);
    cfg.numerics.steps = marks[3];
    let exact = *TransverseImpact::of(&cablesim_scenes::build(&cfg).map_err(RunFailure::from)?)
        .expect("exact reference");
    let mut rec = Recorder::new().states_at(marks);
    finished(crate::run(&cfg, &mut [&mut rec as &mut dyn Sink]))?;
    let mut series = Vec::new();
    for (&t, &k) in times.iter().zip(&marks) {
        let s = rec.state(k).expect("the run reached every mark");
        series.push(plot::line(format!("t = {t}"), s.positions.iter().map(|p| (p.x, p.y)).collect()));
        let n = cfg.cable.cells;
        series.push(plot::dashed(
            format!("exact t = {t}"),
            (0..=n)
                .map(|i| {
                    let p = exact.position_at(i as f64 / n as f64, t);
                    (p.x, p.y)
                })
                .collect(),
        ));
    }
    let f = dir.join("fig01_transverse_impact_positions.png");
    plot::draw(
        &f,
        &chart(
            "Fig. 1 String position: Mooney-Rivlin beta 0.6, V = 1 (solid) vs exact (dashed)".into(),
            "x",
            "y",
            true,
        ),
        &series,
        (1000, 800),
    )?;
    files.push(f);

    // Figs. 2-12: one pressure-impact run to just past the 50th interaction.
    let cfg = Scene::paper("pressure-impact");
    let events = pressure_events();
    let last = events.iter().map(|e| e.2).fold(0.0, f64::max) + OFFSETS[3];
    let steps = (last / cfg.numerics.dt).round() as u64;
    let mut cfg = cfg;
    cfg.numerics.steps = steps;
    cfg.outputs.loops = false;
    let mut wanted: Vec<(usize, usize, u64)> = Vec::new();
    for (e, ev) in events.iter().enumerate() {
        for (o, off) in OFFSETS.iter().enumerate() {
            wanted.push((e, o, ((ev.2 + off) / cfg.numerics.dt).round() as u64));
        }
    }
    let mut shapes: Vec<Vec<Option<Snapshot>>> = vec![vec![None; 4]; events.len()];
    let mut energy: [Vec<(f64, f64)>; 3] = Default::default();
    let n = cfg.cable.cells;
    let mut rec = Recorder::new().step_stats().states_at(wanted.iter().map(|w| w.2));
    finished(crate::run(&cfg, &mut [&mut rec as &mut dyn Sink]))?;
    for st in rec.stats.iter().filter(|st| st.step > 0 && st.step % 20 == 0) {
        energy[0].push((st.time, st.energy.total));
        energy[1].push((st.time, st.energy.dissipated));
        energy[2].push((st.time, st.energy.pressure_work));
    }
    for &(e, o, k) in &wanted {
        if let Some(s) = rec.state(k) {
            let pos = s.positions.iter().map(|p| (p.x + 0.5, p.y)).collect();
            let lam = s.stretch.iter().enumerate().map(|(j, &l)| ((j as f64 + 0.5) / n as f64, l)).collect();
            shapes[e][o] = Some((pos, lam));
        }
    }
    for (e, (tag, what, t0)) in events.iter().enumerate() {
        let label = |o: usize| format!("t = {:.2}", t0 + OFFSETS[o]);
        let pos: Vec<Series> = (0..4)
            .filter_map(|o| shapes[e][o].as_ref().map(|(p, _)| plot::line(label(o), p.clone())))
            .collect();
        let f = dir.join(format!("{tag}_positions_{}.png", what.replace(' ', "_")));
        plot::draw(
            &f,
            &chart(format!("String position: linearly elastic cable: {what}"), "x", "y", true),
            &pos,
            (1000, 700),
        )?;
        files.push(f);
        let lam: Vec<Series> = (0..4)
            .filter_map(|o| shapes[e][o].as_ref().map(|(_, l)| plot::line(label(o), l.clone())))
            .collect();
        let num: u32 = tag[3..].parse::<u32>().unwrap_or(2) + 5;
        let f = dir.join(format!("fig{num:02}_stretch_{}.png", what.replace(' ', "_")));
        plot::draw(
            &f,
            &chart(format!("Stretch: linearly elastic cable: {what}"), "S", "stretch lambda", false),
            &lam,
            (1000, 600),
        )?;
        files.push(f);
    }
    let f = dir.join("fig12_energy.png");
    let [e, d, w] = energy;
    plot::draw(
        &f,
        &Chart {
            y_scale: Scale::Log,
            ..chart("Energy: E_T (Eq. 30), dissipated D, pressure work W_p".into(), "t", "energy", false)
        },
        &[plot::line("E_T", e), plot::line("D (dissipated)", d), plot::dashed("W_p (pressure work)", w)],
        (1000, 600),
    )?;
    files.push(f);
    Ok(files)
}
