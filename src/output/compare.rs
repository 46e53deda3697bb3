//! `cablesim compare`: two or more archived runs in one Rerun recording.
//!
//! Each archive is read whole ([`read_run`], on [`cablesim_archive::runs::read_run`]: the
//! bounded, damage-tolerant reader of every archive command) into its per-step series, its logged shapes and its loop events.  The
//! first run is the reference: every other run is measured against it at their common
//! times (the logged shapes whose times agree to a millionth of the smaller step), on the
//! material coordinate S = i / N of the coarser grid, the finer one interpolated linearly
//! between its nodes (a grid that refines the other by a whole factor has nodes at the
//! coarse nodes: no interpolation error).  The distance at a common time is the largest
//! pointwise distance over the nodes and the L2 norm `sqrt(int_0^1 |x_B - x_A|^2 dS)`
//! (trapezoidal), both in cable lengths; the threshold time is the first common time at
//! which the largest distance reaches the threshold.
//!
//! Runs of different problems (another law, initial shape, load list, reference) are a
//! mismatch unless asked for ([`CompareOptions::any_scene`]); the keys in which the scenes
//! differ (numerics, grid, parameters such as a perturbed load) are listed in the report
//! and in the recording.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use cablesim_archive::archive::ArchiveError;
use cablesim_core::loops::LoopEvent;
use cablesim_scenes::Scene;

mod recording;
pub use recording::write_recording;

pub use cablesim_archive::runs::Shape;

/// One archived run, as `compare` reads it.
#[derive(Debug, Clone)]
pub struct ArchivedRun {
    /// The run's letter in the comparison: A (the reference), B, C, ...
    pub label: String,
    /// The archive.
    pub path: PathBuf,
    /// The run's name.
    pub name: String,
    /// Its scene (resolved, as archived).
    pub scene: Scene,
    /// Per step: time, lam min, lam max, E_T, loops alive.
    pub series: Vec<[f64; 5]>,
    /// The logged shapes, in time order.
    pub shapes: Vec<Shape>,
    /// The loop events.
    pub events: Vec<LoopEvent>,
    /// How the run ended (`completed`, `diverged`, ...; `interrupted` for a cut archive).
    pub status: String,
    /// For an unfinished archive: where it was cut and what was read.
    pub recovery: Option<String>,
}

impl ArchivedRun {
    /// Cells of the run's grid.
    pub fn cells(&self) -> usize {
        self.scene.cable.cells
    }

    /// One line saying what the run is.
    pub fn describe(&self) -> String {
        let n = &self.scene.numerics;
        // The scheme's name as the scene file writes it.
        let scheme = serde_json::to_value(&self.scene)
            .ok()
            .and_then(|v| v.pointer("/numerics/scheme").and_then(|s| s.as_str().map(str::to_string)));
        format!(
            "{} = {} ({}): scheme {}, N = {}, dt = {:e}, {} steps to t = {:.4}, {}",
            self.label,
            self.name,
            self.path.display(),
            scheme.unwrap_or_default(),
            self.cells(),
            n.dt,
            self.series.len(),
            self.series.last().map_or(0.0, |r| r[0]),
            self.status
        )
    }
}

/// Reads one archive for a comparison, as run `label`: the steps, shapes and events whose
/// times lie in `window` (inclusive).
pub fn read_run(path: &Path, label: &str, window: (f64, f64)) -> Result<ArchivedRun, ArchiveError> {
    let r = cablesim_archive::runs::read_run(path, window)?;
    let series = r
        .diagnostics
        .iter()
        .map(|d| [d.time, d.lambda_min, d.lambda_max, d.total_energy, f64::from(d.loops)])
        .collect();
    Ok(ArchivedRun {
        label: label.to_string(),
        path: r.path,
        name: r.name,
        scene: r.scene,
        series,
        shapes: r.shapes,
        events: r.events,
        status: r.status,
        recovery: r.recovery,
    })
}

/// A key in which the runs' scenes differ.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Difference {
    /// The key path (`cable.mu`, `loads.pressure.0.magnitude`, ...).
    pub key: String,
    /// `numerics` (steps, scheme, grid), `parameter` (a number of the problem) or `problem`
    /// (a kind, a law, a key only some scenes have: another problem).
    pub kind: &'static str,
    /// Its value in each run, in order (`absent` where a scene lacks it).
    pub values: Vec<String>,
}

/// The scene's leaves by key path.
fn leaves(v: &serde_json::Value, path: String, out: &mut BTreeMap<String, serde_json::Value>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                leaves(x, if path.is_empty() { k.clone() } else { format!("{path}.{k}") }, out);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, format!("{path}.{i}"), out);
            }
        }
        serde_json::Value::Null => {}
        x => {
            out.insert(path, x.clone());
        }
    }
}

/// The keys in which the scenes differ, classified (the run's name, description and
/// outputs are not part of the comparison).
pub fn differences(scenes: &[&Scene]) -> Vec<Difference> {
    let flat: Vec<BTreeMap<String, serde_json::Value>> = scenes
        .iter()
        .map(|s| {
            let mut m = BTreeMap::new();
            leaves(&serde_json::to_value(s).unwrap_or_default(), String::new(), &mut m);
            m
        })
        .collect();
    let mut keys: Vec<&String> = flat.iter().flat_map(|m| m.keys()).collect();
    keys.sort();
    keys.dedup();
    let mut out = Vec::new();
    for k in keys {
        if k == "name" || k == "description" || k.starts_with("outputs.") {
            continue;
        }
        let vals: Vec<Option<&serde_json::Value>> = flat.iter().map(|m| m.get(k)).collect();
        if vals.iter().all(|v| *v == vals[0]) {
            continue;
        }
        let kind = if k.starts_with("numerics.") || k == "cable.cells" {
            "numerics"
        } else if vals.iter().all(|v| v.is_some_and(|v| v.is_number())) {
            "parameter"
        } else {
            "problem"
        };
        let values = vals.iter().map(|v| v.map_or_else(|| "absent".to_string(), |v| v.to_string())).collect();
        out.push(Difference { key: k.clone(), kind, values });
    }
    out
}

/// The distance between two runs at one common time, cable lengths.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Distance {
    /// The common time.
    pub t: f64,
    /// The largest pointwise distance over the compared nodes.
    pub max: f64,
    /// `sqrt(int_0^1 |x_B - x_A|^2 dS)`, trapezoidal over the compared nodes.
    pub l2: f64,
}

/// Position `i` of `cells` equal cells on a grid of `fine` cells (`fine` >= `cells`),
/// interpolated linearly in S.  Exact at a coarse node that is a fine one.
fn at_node(v: &[f64], fine: usize, i: usize, cells: usize) -> f64 {
    let num = i * fine;
    let (j, rem) = (num / cells, num % cells);
    if rem == 0 {
        return v[j];
    }
    let f = rem as f64 / cells as f64;
    v[j] * (1.0 - f) + v[j + 1] * f
}

/// The distance between two shapes on the coarser grid's nodes.
pub fn shape_distance(a: &Shape, b: &Shape) -> (f64, f64) {
    let (na, nb) = (a.x.len() - 1, b.x.len() - 1);
    let nc = na.min(nb);
    let (mut max, mut sum) = (0.0f64, 0.0);
    for i in 0..=nc {
        let d = (at_node(&b.x, nb, i, nc) - at_node(&a.x, na, i, nc))
            .hypot(at_node(&b.y, nb, i, nc) - at_node(&a.y, na, i, nc));
        max = max.max(d);
        let w = if i == 0 || i == nc { 0.5 } else { 1.0 };
        sum += w * d * d;
    }
    (max, (sum / nc as f64).sqrt())
}

/// Two times are one common time when they agree to a millionth of the smaller step.
fn time_tolerance(a: &ArchivedRun, b: &ArchivedRun) -> f64 {
    1e-6 * a.scene.numerics.dt.min(b.scene.numerics.dt)
}

/// The distances of `b` from `a` at their common times.
pub fn distances(a: &ArchivedRun, b: &ArchivedRun) -> Vec<Distance> {
    let tol = time_tolerance(a, b);
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while i < a.shapes.len() && j < b.shapes.len() {
        let (ta, tb) = (a.shapes[i].time, b.shapes[j].time);
        if (ta - tb).abs() <= tol {
            let (max, l2) = shape_distance(&a.shapes[i], &b.shapes[j]);
            out.push(Distance { t: ta, max, l2 });
            i += 1;
            j += 1;
        } else if ta < tb {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// What the comparison may be asked.
#[derive(Debug, Clone, Copy)]
pub struct CompareOptions {
    /// The distance (cable lengths, largest over the nodes) whose first crossing is
    /// reported.
    pub threshold: f64,
    /// Compare runs of different problems too (their differences are listed).
    pub any_scene: bool,
}

/// One run against the reference.
#[derive(Debug, Clone, Serialize)]
pub struct PairReport {
    /// The run.
    pub run: String,
    /// The reference run.
    pub against: String,
    /// Common times compared.
    pub common_times: usize,
    /// The first and the last common time.
    pub span: (f64, f64),
    /// The grid the distances are measured on (cells), and whether one run was
    /// interpolated onto it.
    pub grid: usize,
    /// A run was interpolated onto `grid` (the finer grid's nodes are not all coarse nodes).
    pub interpolated: bool,
    /// The first common time at which the largest distance reaches the threshold.
    pub threshold_time: Option<f64>,
    /// The distances at the last common time.
    pub last: Distance,
    /// The largest of the largest distances.
    pub largest: f64,
}

/// What `compare` found.
#[derive(Debug, Clone, Serialize)]
pub struct CompareReport {
    /// The runs, one line each ([`ArchivedRun::describe`]).
    pub runs: Vec<String>,
    /// Where their scenes differ.
    pub differences: Vec<Difference>,
    /// The threshold, cable lengths.
    pub threshold: f64,
    /// Each run after the first against the first.
    pub pairs: Vec<PairReport>,
}

/// Why runs cannot be compared (bad input, exit 2).
#[derive(Debug, thiserror::Error)]
pub enum Mismatch {
    /// The scenes pose different problems.
    #[error(
        "{} and {} are different problems: {} (pass --any-scene to compare them anyway)",
        .a, .b, .what
    )]
    Problem {
        /// The runs.
        a: String,
        /// The other.
        b: String,
        /// The keys.
        what: String,
    },
    /// Two runs have no logged shape at a common time.
    #[error(
        "{b} and {a} have no common time among their logged shapes ({b}: {nb} shapes, t = {b0} .. {b1}; \
         {a}: {na} shapes, t = {a0} .. {a1}); log both on a common cadence (--log-every) and common steps"
    )]
    NoCommonTimes {
        /// The reference.
        a: String,
        /// The run.
        b: String,
        /// Shapes of each.
        na: usize,
        /// Shapes of the other.
        nb: usize,
        /// The reference's first shape time.
        a0: f64,
        /// Its last.
        a1: f64,
        /// The run's first.
        b0: f64,
        /// Its last.
        b1: f64,
    },
}

/// Compares `runs[1..]` against `runs[0]`: the report and each pair's distances.
pub fn compare(
    runs: &[ArchivedRun],
    o: &CompareOptions,
) -> Result<(CompareReport, Vec<Vec<Distance>>), Mismatch> {
    let scenes: Vec<&Scene> = runs.iter().map(|r| &r.scene).collect();
    let differences = differences(&scenes);
    if !o.any_scene {
        let problem: Vec<&Difference> = differences.iter().filter(|d| d.kind == "problem").collect();
        if let Some(first) = problem.first() {
            let i = (1..runs.len()).find(|&i| first.values[i] != first.values[0]).unwrap_or(1);
            let what = problem
                .iter()
                .take(4)
                .map(|d| {
                    format!(
                        "{} is {} in {}, {} in {}",
                        d.key, d.values[0], runs[0].label, d.values[i], runs[i].label
                    )
                })
                .collect::<Vec<_>>()
                .join("; ");
            return Err(Mismatch::Problem { a: runs[0].path_label(), b: runs[i].path_label(), what });
        }
    }
    let a = &runs[0];
    let mut pairs = Vec::new();
    let mut all = Vec::new();
    for b in &runs[1..] {
        let d = distances(a, b);
        let (Some(first), Some(last)) = (d.first(), d.last()) else {
            let span = |r: &ArchivedRun| (r.shapes[0].time, r.shapes[r.shapes.len() - 1].time);
            let ((a0, a1), (b0, b1)) = (span(a), span(b));
            return Err(Mismatch::NoCommonTimes {
                a: a.path_label(),
                b: b.path_label(),
                na: a.shapes.len(),
                nb: b.shapes.len(),
                a0,
                a1,
                b0,
                b1,
            });
        };
        let (na, nb) = (a.cells(), b.cells());
        pairs.push(PairReport {
            run: b.label.clone(),
            against: a.label.clone(),
            common_times: d.len(),
            span: (first.t, last.t),
            grid: na.min(nb),
            interpolated: na.max(nb) % na.min(nb) != 0,
            threshold_time: d.iter().find(|x| x.max >= o.threshold).map(|x| x.t),
            last: *last,
            largest: d.iter().map(|x| x.max).fold(0.0, f64::max),
        });
        all.push(d);
    }
    let report = CompareReport {
        runs: runs.iter().map(ArchivedRun::describe).collect(),
        differences,
        threshold: o.threshold,
        pairs,
    };
    Ok((report, all))
}

impl ArchivedRun {
    /// `A (path)`.
    fn path_label(&self) -> String {
        format!("{} ({})", self.label, self.path.display())
    }
}

/// The run letters: A, B, ..., Z, then A2, B2, ...
pub fn label(i: usize) -> String {
    let c = char::from(b'A' + (i % 26) as u8);
    if i < 26 {
        c.to_string()
    } else {
        format!("{c}{}", i / 26 + 1)
    }
}

/// The distances as CSV: one row per pair and common time (`run,against,t,max,l2`).
pub fn distances_csv(report: &CompareReport, distances: &[Vec<Distance>]) -> String {
    let mut s = String::from("run,against,t,max,l2\n");
    for (p, d) in report.pairs.iter().zip(distances) {
        for x in d {
            s += &format!("{},{},{},{:e},{:e}\n", p.run, p.against, x.t, x.max, x.l2);
        }
    }
    s
}

/// The report as text, one line per finding.
pub fn report_text(r: &CompareReport) -> String {
    let mut s = String::new();
    for run in &r.runs {
        s += &format!("{run}\n");
    }
    for d in &r.differences {
        s += &format!("  differs ({}): {} = {}\n", d.kind, d.key, d.values.join(" / "));
    }
    for p in &r.pairs {
        let grid = if p.interpolated { " (interpolated)" } else { "" };
        let crossed = match p.threshold_time {
            Some(t) => format!("reaches {:e} at t = {t:.4}", r.threshold),
            None => format!("stays below {:e}", r.threshold),
        };
        s += &format!(
            "{} vs {}: {} common times, t = {:.4} .. {:.4}, on {} cells{grid}; distance {crossed}; \
             at the end max {:.3e}, L2 {:.3e}; largest {:.3e}\n",
            p.run, p.against, p.common_times, p.span.0, p.span.1, p.grid, p.last.max, p.last.l2, p.largest
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, f: impl Fn(f64) -> (f64, f64)) -> Shape {
        let (x, y) = (0..=n).map(|i| f(i as f64 / n as f64)).unzip();
        Shape { step: 0, time: 0.0, x, y, loops: Vec::new() }
    }

    #[test]
    fn a_refined_grid_is_compared_at_the_coarse_nodes_without_interpolation_error() {
        // A parabola sampled on N and 2N: the coarse nodes are fine nodes, the distance 0 to
        // round-off (a linear interpolation would be off by h^2/8 * |y''| = 1.6e-5 here).
        let f = |s: f64| (s, 0.3 * s * (1.0 - s));
        let (max, l2) = shape_distance(&line(50, f), &line(100, f));
        assert!(max < 1e-15 && l2 < 1e-15, "{max} {l2}");
    }

    #[test]
    fn distances_are_the_pointwise_maximum_and_the_trapezoidal_l2_norm() {
        // B = A shifted by d(S) = 1e-3 * S in y: max 1e-3 at S = 1, L2 = 1e-3 / sqrt(3) up to
        // the trapezoid's error on S^2, h^2 / 6 relative at h = 1/100 (2e-5).
        let a = line(100, |s| (s, 0.0));
        let b = line(100, |s| (s, 1e-3 * s));
        let (max, l2) = shape_distance(&a, &b);
        assert!((max - 1e-3).abs() < 1e-18, "{max}");
        let exact = 1e-3 / 3f64.sqrt();
        assert!((l2 / exact - 1.0).abs() < 3e-5, "{l2} against {exact}");
        // On a grid of 3 cells against 5 (no common refinement): linear interpolation of a
        // linear field is exact to round-off (a few ulps of the coordinates, of order 1).
        let (max, _) = shape_distance(&line(3, |s| (s, 1e-3 * s)), &line(5, |s| (s, 1e-3 * s)));
        assert!(max < 4.0 * f64::EPSILON, "{max}");
    }

    #[test]
    fn labels_run_through_the_alphabet() {
        assert_eq!(
            (label(0), label(1), label(25), label(26)),
            ("A".into(), "B".into(), "Z".into(), "A2".into())
        );
    }
}
