//! `cablesim compare`: the flags checked, the archives read and compared, the recording,
//! the report and the distances written beside each other, whole or not at all.

use std::process::ExitCode;

use anyhow::Context;

use cablesim::output::compare;

use super::{args, convert, refused};

/// `cablesim compare`: the archives read, compared against the first, written as one
/// recording and its report.
pub fn command(a: &args::CompareArgs) -> anyhow::Result<ExitCode> {
    if !(a.threshold.is_finite() && a.threshold > 0.0) {
        return Ok(refused(format!(
            "--threshold {}: expected a positive distance (cable lengths)",
            a.threshold
        )));
    }
    if let Some(rrd) = &a.rrd {
        if rrd.extension().and_then(|e| e.to_str()) != Some("rrd") || rrd.is_dir() {
            return Ok(refused(format!("--rrd {}: expected a file path ending in .rrd", rrd.display())));
        }
    }
    let window = (a.from, a.until.unwrap_or(f64::INFINITY));
    if !(window.0.is_finite() && window.0 >= 0.0 && window.1 > window.0) {
        return Ok(refused(format!(
            "--from {} --until {}: expected 0 <= from < until",
            a.from,
            a.until.map_or("(the end)".into(), |u| u.to_string())
        )));
    }
    for f in &a.files {
        if let Err(e) = convert::archive_file(f) {
            return Ok(refused(e));
        }
    }
    let mut runs = Vec::new();
    for (i, f) in a.files.iter().enumerate() {
        let r = compare::read_run(f, &compare::label(i), window)
            .with_context(|| format!("reading {}", f.display()))?;
        if let Some(w) = &r.recovery {
            eprintln!("warning: {}: {w}", f.display());
        }
        runs.push(r);
    }
    let o = compare::CompareOptions { threshold: a.threshold, any_scene: a.any_scene };
    let (report, distances) = match compare::compare(&runs, &o) {
        Ok(x) => x,
        Err(e) => return Ok(refused(e)),
    };
    let rrd = a.rrd.clone().unwrap_or_else(|| {
        let stem = |r: &compare::ArchivedRun| r.name.replace(['/', '\\'], "_");
        std::path::Path::new("recordings").join(format!(
            "{}-vs-{}.compare.rrd",
            stem(&runs[0]),
            stem(&runs[1])
        ))
    });
    if let Some(dir) = rrd.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    // Written beside their places and renamed into them once whole: a comparison that fails
    // leaves an earlier one as it was, and no part.
    let part = |p: &std::path::Path| {
        let mut s = p.as_os_str().to_owned();
        s.push(".part");
        std::path::PathBuf::from(s)
    };
    let (json, csv) = (rrd.with_extension("json"), rrd.with_extension("csv"));
    let parts = [part(&rrd), part(&json), part(&csv)];
    let written = compare::write_recording(&parts[0], &runs, &report, &distances)
        .map_err(anyhow::Error::msg)
        .and_then(|()| {
            let text = serde_json::to_string_pretty(&report)? + "\n";
            std::fs::write(&parts[1], text).with_context(|| format!("writing {}", parts[1].display()))?;
            let text = compare::distances_csv(&report, &distances);
            std::fs::write(&parts[2], text).with_context(|| format!("writing {}", parts[2].display()))
        })
        .and_then(|()| {
            for (p, f) in parts.iter().zip([&rrd, &json, &csv]) {
                std::fs::rename(p, f).with_context(|| format!("replacing {}", f.display()))?;
            }
            Ok(())
        });
    if let Err(e) = written {
        for p in &parts {
            let _ = std::fs::remove_file(p);
        }
        return Err(e);
    }
    print!("{}", compare::report_text(&report));
    println!("wrote {}, {} and {}", rrd.display(), json.display(), csv.display());
    Ok(ExitCode::SUCCESS)
}
