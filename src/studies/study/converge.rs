//! Convergence of a study's statistics along one of its varied keys (`cablesim study
//! converge DIR --along KEY`): for every quantity, the ensemble mean and its interval at each
//! level of the key (the grid, `cable.cells`, in a refinement study), the trend, a verdict
//! and, where the trend allows one, a Richardson estimate of the limit.
//!
//! The points of the merged statistics (`merged/stats.json`) are grouped by the values of the
//! other varied keys (those zipped with the key, each of their values paired with one of its
//! at every point, belong to the levels: `numerics.dt` refined with `cable.cells`); within a
//! group the levels are in order of refinement: increasing
//! values of the key (`cable.cells`), or decreasing ones where the key shrinks as it refines
//! (`numerics.dt`, `decreasing`).  With
//! means `m_k` and 95 % intervals `[lo_k, hi_k]` (the merge's bootstrap intervals), the
//! differences `d_k = m_{k+1} - m_k` and the last three levels (a, b, c):
//!
//! * **converged**: the intervals of the last two levels overlap and the differences shrink
//!   (`|d_c| < |d_b|`), or the last three levels' intervals overlap pairwise (no trend above
//!   the ensemble's noise);
//! * **growing**: the last three means move the same way, the last two intervals are
//!   disjoint and the differences do not shrink (`|d_c| >= |d_b|`): refinement changes the
//!   quantity at least as much as it did the level before, no limit in sight;
//! * **not yet converged**: neither (the intervals are disjoint but the differences shrink,
//!   or the trend changes direction);
//! * **insufficient**: fewer than two levels with values (a window no run reached, a loop
//!   size where no loop formed).
//!
//! Richardson: where the last three means are monotone and the differences shrink,
//! `r = d_c / d_b` in (0, 1), the levels' ratio `q` (2 for grids of N, 2N, 4N) gives the
//! observed order `p = ln(1/r) / ln q` and the limit `m_c + d_c r / (1 - r)` (the geometric
//! tail of the differences).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::study::spec::QUANTITY_DOCS;
use crate::study::stats::Stats;

/// One point of `merged/stats.json`, as far as convergence reads it.
#[derive(Debug, Clone, Deserialize)]
struct PointIn {
    params: BTreeMap<String, serde_json::Value>,
    quantities: BTreeMap<String, Stats>,
}

#[derive(Debug, Clone, Deserialize)]
struct StatsIn {
    study: String,
    #[serde(default)]
    source_commit: Option<String>,
    points: Vec<PointIn>,
}

/// The trend of a quantity along the key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// The last levels agree within their intervals, or the differences shrink with them.
    Converged,
    /// Not converged yet: disjoint intervals with shrinking differences, or no clear trend.
    NotYetConverged,
    /// The differences do not shrink and the last intervals are disjoint.
    Growing,
    /// Fewer than two levels with values.
    Insufficient,
}

impl Verdict {
    /// The words the tables use.
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Converged => "converged",
            Verdict::NotYetConverged => "not yet converged",
            Verdict::Growing => "growing",
            Verdict::Insufficient => "insufficient",
        }
    }
}

/// One quantity along the key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trend {
    /// The statistics at each level (in the group's level order).
    pub levels: Vec<Stats>,
    /// Differences of successive means (absent where either is).
    pub differences: Vec<Option<f64>>,
    /// Whether the intervals of successive levels overlap.
    pub overlap: Vec<Option<bool>>,
    /// The verdict.
    pub verdict: Verdict,
    /// Richardson estimate of the limit, where the trend allows one.
    pub limit: Option<f64>,
    /// The observed order of that estimate.
    pub order: Option<f64>,
}

/// The quantities of one group of points (the other varied keys fixed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Group {
    /// The values of the other varied keys.
    pub fixed: BTreeMap<String, serde_json::Value>,
    /// The key's values, in refinement order.
    pub values: Vec<serde_json::Value>,
    /// The values, level by level, of the keys varied with it in one zip.
    pub with: BTreeMap<String, Vec<serde_json::Value>>,
    /// Every quantity.
    pub quantities: BTreeMap<String, Trend>,
}

/// `merged/convergence.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Convergence {
    /// The study.
    pub study: String,
    /// The source commit of the merged statistics.
    pub source_commit: Option<String>,
    /// The key the levels are along.
    pub along: String,
    /// The levels refine as the key decreases.
    pub decreasing: bool,
    /// The rules, in words (the module's documentation).
    pub rules: String,
    /// One per combination of the other varied keys.
    pub groups: Vec<Group>,
}

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum ConvergeError {
    /// The merged statistics cannot be read.
    #[error("{0}")]
    Read(String),
    /// The key is not one the study varies.
    #[error("{0}")]
    Key(String),
}

fn overlaps(a: &Stats, b: &Stats) -> Option<bool> {
    Some(a.ci_low? <= b.ci_high? && b.ci_low? <= a.ci_high?)
}

/// The trend of one quantity over its levels, `ratio` the levels' common ratio (for the
/// order), if they have one.
pub fn trend(levels: Vec<Stats>, ratio: Option<f64>) -> Trend {
    let pairs: Vec<(&Stats, &Stats)> = levels.iter().zip(levels.iter().skip(1)).collect();
    let differences: Vec<Option<f64>> = pairs.iter().map(|(a, b)| Some(b.mean? - a.mean?)).collect();
    let overlap: Vec<Option<bool>> = pairs.iter().map(|(a, b)| overlaps(a, b)).collect();
    // The last levels that have values, with the differences and overlaps between them.
    let at: Vec<usize> = (0..levels.len()).filter(|&k| levels[k].mean.is_some()).collect();
    let (mut verdict, mut limit, mut order) = (Verdict::Insufficient, None, None);
    if at.len() >= 2 {
        let (b, c) = (&levels[at[at.len() - 2]], &levels[at[at.len() - 1]]);
        let last_overlap = overlaps(b, c).unwrap_or(false);
        let dc = c.mean.unwrap() - b.mean.unwrap();
        verdict = if last_overlap { Verdict::Converged } else { Verdict::NotYetConverged };
        if at.len() >= 3 {
            let a = &levels[at[at.len() - 3]];
            let db = b.mean.unwrap() - a.mean.unwrap();
            let shrinking = dc.abs() < db.abs();
            let monotone = dc * db > 0.0;
            let agree = last_overlap && overlaps(a, b).unwrap_or(false) && overlaps(a, c).unwrap_or(false);
            verdict = if (last_overlap && shrinking) || agree {
                Verdict::Converged
            } else if monotone && !last_overlap && !shrinking {
                Verdict::Growing
            } else {
                Verdict::NotYetConverged
            };
            if monotone && shrinking {
                let r = dc / db;
                limit = Some(c.mean.unwrap() + dc * r / (1.0 - r));
                order = ratio.filter(|q| *q > 1.0).map(|q| (1.0 / r).ln() / q.ln());
            }
        }
    }
    Trend { levels, differences, overlap, verdict, limit, order }
}

/// The common ratio of successive positive values, if they have one (to 1e-9).
fn common_ratio(xs: &[f64]) -> Option<f64> {
    let r: Vec<f64> = xs.windows(2).map(|w| w[1] / w[0]).collect();
    let q = *r.first()?;
    (xs.iter().all(|x| *x > 0.0) && r.iter().all(|x| (x - q).abs() <= 1e-9 * q)).then_some(q)
}

fn sort_key(v: &serde_json::Value) -> (f64, String) {
    (v.as_f64().unwrap_or(f64::NAN), v.to_string())
}

/// The keys varied with `along` in one zip: each of `along`'s values paired with one of
/// theirs at every point (`numerics.dt` refined with `cable.cells` at a fixed Courant
/// number).  They belong to the levels of `along`, not to the groups of the other keys.
pub fn tied(points: &[&BTreeMap<String, serde_json::Value>], along: &str) -> Vec<String> {
    let Some(first) = points.first() else { return Vec::new() };
    first
        .keys()
        .filter(|k| *k != along)
        .filter(|k| {
            let mut pairs: BTreeMap<String, Option<&serde_json::Value>> = BTreeMap::new();
            points.iter().all(|p| {
                let v = p.get(*k);
                *pairs.entry(p.get(along).map(|a| a.to_string()).unwrap_or_default()).or_insert(v) == v
            })
        })
        .cloned()
        .collect()
}

/// The convergence of every quantity of the merged statistics `stats_json` along `along`,
/// refined as it increases (or as it decreases, `decreasing`).
pub fn converge(stats_json: &str, along: &str, decreasing: bool) -> Result<Convergence, ConvergeError> {
    let s: StatsIn = serde_json::from_str(stats_json).map_err(|e| ConvergeError::Read(e.to_string()))?;
    if s.points.is_empty() {
        return Err(ConvergeError::Read("the merged statistics hold no point".into()));
    }
    let keys: Vec<&String> = s.points[0].params.keys().collect();
    if !keys.iter().any(|k| *k == along) {
        let varied: Vec<&str> = keys.iter().map(|k| k.as_str()).collect();
        return Err(ConvergeError::Key(format!(
            "--along {along:?}: the study does not vary it (it varies: {})",
            if varied.is_empty() { "nothing".to_string() } else { varied.join(", ") }
        )));
    }
    let params: Vec<&BTreeMap<String, serde_json::Value>> = s.points.iter().map(|p| &p.params).collect();
    let tied_keys = tied(&params, along);
    let tied: Vec<&String> = tied_keys.iter().collect();
    let mut groups: BTreeMap<String, (BTreeMap<String, serde_json::Value>, Vec<&PointIn>)> = BTreeMap::new();
    for p in &s.points {
        let fixed: BTreeMap<String, serde_json::Value> = p
            .params
            .iter()
            .filter(|(k, _)| *k != along && !tied.contains(k))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        let id = serde_json::to_string(&fixed).unwrap_or_default();
        groups.entry(id).or_insert_with(|| (fixed, Vec::new())).1.push(p);
    }
    let mut out = Vec::new();
    for (_, (fixed, mut points)) in groups {
        points.sort_by(|a, b| {
            let (ka, kb) = (sort_key(&a.params[along]), sort_key(&b.params[along]));
            ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1))
        });
        if decreasing {
            points.reverse();
        }
        let values: Vec<serde_json::Value> = points.iter().map(|p| p.params[along].clone()).collect();
        let with: BTreeMap<String, Vec<serde_json::Value>> = tied
            .iter()
            .map(|k| (k.to_string(), points.iter().map(|p| p.params[*k].clone()).collect()))
            .collect();
        let xs: Option<Vec<f64>> = values.iter().map(|v| v.as_f64()).collect();
        let ratio = xs.as_deref().and_then(common_ratio);
        let names: Vec<&String> = points[0].quantities.keys().collect();
        let empty = Stats { n: 0, mean: None, std: None, ci_low: None, ci_high: None };
        let quantities = names
            .into_iter()
            .map(|q| {
                let levels =
                    points.iter().map(|p| p.quantities.get(q).cloned().unwrap_or(empty.clone())).collect();
                (q.clone(), trend(levels, ratio))
            })
            .collect();
        out.push(Group { fixed, values, with, quantities });
    }
    Ok(Convergence {
        study: s.study,
        source_commit: s.source_commit,
        along: along.to_string(),
        decreasing,
        rules: "converged: the last two levels' 95 % intervals overlap and the differences shrink, or the \
                last three agree pairwise; growing: the last three means move one way, the last two intervals \
                are disjoint and the differences do not shrink; not yet converged: otherwise; Richardson limit \
                m_c + d_c r/(1-r), r = d_c/d_b, where the last three are monotone and the differences shrink"
            .into(),
        groups: out,
    })
}

/// Reads `DIR/merged/stats.json` and writes `DIR/merged/convergence.json`.  A name of `show`
/// (the quantities the command prints) that is not a quantity of the statistics is refused
/// before anything is written.
pub fn write(
    dir: &Path,
    along: &str,
    decreasing: bool,
    show: &[String],
) -> Result<(Convergence, std::path::PathBuf), ConvergeError> {
    let p = dir.join("merged").join("stats.json");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        ConvergeError::Read(format!("{}: {e} (run `cablesim study merge` first)", p.display()))
    })?;
    let c = converge(&text, along, decreasing)?;
    let known: std::collections::BTreeSet<&str> =
        c.groups.iter().flat_map(|g| g.quantities.keys().map(String::as_str)).collect();
    if let Some(q) = show.iter().find(|q| !known.contains(q.as_str())) {
        return Err(ConvergeError::Key(format!(
            "--show {q:?}: not a quantity of the merged statistics ({}; see {QUANTITY_DOCS})",
            known.into_iter().collect::<Vec<_>>().join(", ")
        )));
    }
    let out = dir.join("merged").join("convergence.json");
    let json = serde_json::to_string_pretty(&c).map_err(|e| ConvergeError::Read(e.to_string()))?;
    let tmp = out.with_extension("json.tmp");
    std::fs::write(&tmp, json + "\n")
        .and_then(|()| std::fs::rename(&tmp, &out))
        .map_err(|e| ConvergeError::Read(format!("writing {}: {e}", out.display())))?;
    Ok((c, out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(mean: f64, half: f64) -> Stats {
        Stats {
            n: 32,
            mean: Some(mean),
            std: Some(half),
            ci_low: Some(mean - half),
            ci_high: Some(mean + half),
        }
    }

    #[test]
    fn the_verdicts_follow_their_rules() {
        // Second-order convergence on N, 2N, 4N, 8N: differences 4, 1, 0.25 with tight
        // intervals.  The last two overlap (0.2 half-widths), the differences shrink: converged;
        // Richardson on the last three gives the geometric tail's limit 9.25 + 0.25/3 and the
        // order 2, to round-off.
        let t = trend(vec![st(4.0, 0.2), st(8.0, 0.2), st(9.0, 0.2), st(9.25, 0.2)], Some(2.0));
        assert_eq!(t.verdict, Verdict::Converged);
        assert!((t.limit.unwrap() - 9.333_333_333_333_334).abs() < 1e-12, "{t:?}");
        assert!((t.order.unwrap() - 2.0).abs() < 1e-12);
        // Each halving adds as much as the last, intervals disjoint: growing, no limit.
        let g = trend(vec![st(1.0, 0.1), st(2.0, 0.1), st(3.0, 0.1)], Some(2.0));
        assert_eq!((g.verdict, g.limit), (Verdict::Growing, None));
        // Shrinking differences still above the noise: not yet converged, but a limit.
        let n = trend(vec![st(1.0, 0.1), st(3.0, 0.1), st(4.0, 0.1)], Some(2.0));
        assert_eq!(n.verdict, Verdict::NotYetConverged);
        assert!((n.limit.unwrap() - 5.0).abs() < 1e-12);
        // Noise only: the three agree pairwise although the differences grow.
        let z = trend(vec![st(1.0, 0.5), st(1.1, 0.5), st(0.8, 0.5)], Some(2.0));
        assert_eq!(z.verdict, Verdict::Converged);
        // A turn in the trend with disjoint intervals: not yet converged, no limit.
        let u = trend(vec![st(1.0, 0.1), st(3.0, 0.1), st(0.0, 0.1)], Some(2.0));
        assert_eq!((u.verdict, u.limit), (Verdict::NotYetConverged, None));
        // One level with values: insufficient.
        let none = Stats { n: 0, mean: None, std: None, ci_low: None, ci_high: None };
        assert_eq!(trend(vec![none.clone(), st(1.0, 0.1)], None).verdict, Verdict::Insufficient);
        // A level without values in the middle is skipped, not read as a trend.
        let gap = trend(vec![st(1.0, 0.1), none, st(1.05, 0.1)], None);
        assert_eq!(gap.verdict, Verdict::Converged);
    }

    #[test]
    fn points_group_by_the_other_keys_and_sort_along_the_key() {
        // numerics.dt is zipped with cable.cells: part of the levels, not a group of its own.
        let point = |cells: u64, mu: f64, m: f64| {
            serde_json::json!({"point": 0, "params": {"cable.cells": cells, "cable.mu": mu, "numerics.dt": 0.25 / cells as f64}, "runs": 1, "failed": 0,
                "quantities": {"loops_i1": {"n": 4, "mean": m, "std": 0.1, "ci_low": m - 0.1, "ci_high": m + 0.1}}})
        };
        let stats = serde_json::json!({"study": "s", "source_commit": "abc", "points": [
            point(1000, 1e-3, 3.0), point(250, 1e-3, 1.0), point(500, 1e-3, 2.0),
            point(250, 2.5e-4, 5.0), point(500, 2.5e-4, 5.05), point(1000, 2.5e-4, 5.0)]});
        let c = converge(&stats.to_string(), "cable.cells", false).unwrap();
        assert_eq!(c.groups.len(), 2);
        let g = c.groups.iter().find(|g| g.fixed["cable.mu"] == 1e-3).unwrap();
        assert_eq!(g.values, [250, 500, 1000]);
        assert_eq!(g.with["numerics.dt"], [1e-3, 5e-4, 2.5e-4]);
        assert_eq!(g.quantities["loops_i1"].verdict, Verdict::Growing);
        let h = c.groups.iter().find(|g| g.fixed["cable.mu"] == 2.5e-4).unwrap();
        assert_eq!(h.quantities["loops_i1"].verdict, Verdict::Converged);
        // Refined as the key decreases: the same levels the other way round.
        let d = converge(&stats.to_string(), "cable.cells", true).unwrap();
        let g = d.groups.iter().find(|g| g.fixed["cable.mu"] == 1e-3).unwrap();
        assert_eq!(g.values, [1000, 500, 250]);
        assert_eq!(g.quantities["loops_i1"].levels[0].mean, Some(3.0));
        let e = converge(&stats.to_string(), "cable.cels", false).unwrap_err().to_string();
        assert!(e.contains("\"cable.cels\"") && e.contains("cable.cells, cable.mu, numerics.dt"), "{e}");
        assert!(converge("{}", "cable.cells", false).is_err());
    }
}
