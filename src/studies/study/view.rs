//! `cablesim study view`: a study folder's points as [`cablesim_output::ensemble`] draws them,
//! each replica's archive and, once merged, the per-window loop probability and crossings
//! with their bootstrap intervals (`merged/stats.json`).

use std::collections::BTreeMap;
use std::path::Path;

use cablesim_output::ensemble::{Point, Replica, WindowStat};

use crate::study::exec::run_dir;
use crate::study::merge::point_label;
use crate::study::plan::{read_folder, FolderError};

/// The window families drawn from the merged statistics: the loop probability and the
/// crossings per window.
pub const FAMILIES: [&str; 2] = ["formed", "loops"];

/// A study folder as the viewer draws it.
pub type Ensemble = (String, Vec<Point>, Result<(), String>);

/// The study's name and its points, in point order, and whether `merged/stats.json` was read
/// (its bands are drawn) or, if not, why.
pub fn points(dir: &Path) -> Result<Ensemble, FolderError> {
    let (file, runs) = read_folder(dir)?;
    let stats_path = dir.join("merged").join("stats.json");
    let stats: Result<serde_json::Value, String> = std::fs::read_to_string(&stats_path)
        .map_err(|e| {
            format!("{}: {e} (run `cablesim study merge` for the window bands)", stats_path.display())
        })
        .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("{}: {e}", stats_path.display())));
    let mut by_point: BTreeMap<usize, Point> = BTreeMap::new();
    for r in &runs {
        let p = by_point.entry(r.point).or_insert_with(|| Point {
            label: point_label(&r.params),
            replicas: Vec::new(),
            windows: Vec::new(),
        });
        p.replicas
            .push(Replica { replica: r.replica, path: run_dir(dir, &r.id).join(format!("{}.mcap", r.id)) });
    }
    if let Ok(s) = &stats {
        let merged = s["points"].as_array().cloned().unwrap_or_default();
        for (k, p) in by_point.iter_mut() {
            let Some(q) = merged.iter().find(|m| m["point"].as_u64() == Some(*k as u64)) else { continue };
            for fam in FAMILIES {
                let vals: Vec<WindowStat> = file
                    .qoi
                    .windows
                    .iter()
                    .filter_map(|w| {
                        let x = &q["quantities"][format!("{fam}_{}", w.name)];
                        Some(WindowStat {
                            t: 0.5 * (w.start + w.end),
                            mean: x["mean"].as_f64()?,
                            ci: (x["ci_low"].as_f64()?, x["ci_high"].as_f64()?),
                        })
                    })
                    .collect();
                if !vals.is_empty() {
                    p.windows.push((fam.to_string(), vals));
                }
            }
        }
    }
    Ok((file.study.name.clone(), by_point.into_values().collect(), stats.map(|_| ())))
}
