//! `cablesim sweep`: the looping study of the pressure impact against the viscosity, as a
//! shorthand for a study ([`crate::study`]) of one unperturbed run per mu.
//!
//! Loops are binned by formation time: the load phase (t < 0.1), the first interaction
//! `[0.1, 1.5)`, then the window `[k - 1/2, k + 1/2)` around the k-th interaction at the
//! middle (t = k for Hooke's longitudinal speed 1, see [`crate::figures`]).

use std::fmt::Write as _;

use crate::study::merge::{Column, Merged};

/// The study file of a sweep over `mus` with `steps` steps per run (no .rrd or .mcap: the
/// sweep reports loop statistics only).
pub fn study_text(mus: &[f64], steps: u64) -> String {
    let t_end = steps as f64 * cablesim_scenes::Scene::paper("pressure-impact").numerics.dt;
    let mut s = String::from(
        "# Written by `cablesim sweep`.\n[study]\nname = \"sweep\"\nscene = \"pressure-impact\"\n",
    );
    let _ = writeln!(s, "set = [\"numerics.steps={steps}\", \"outputs.rrd=false\", \"outputs.mcap=false\"]");
    let mus: Vec<String> = mus.iter().map(|m| format!("{m:?}")).collect();
    let _ = writeln!(s, "\n[grid]\n\"cable.mu\" = [{}]", mus.join(", "));
    s += "\n[[qoi.windows]]\nname = \"load\"\nstart = 0.0\nend = 0.1\n";
    s += "\n[[qoi.windows]]\nname = \"i1\"\nstart = 0.1\nend = 1.5\n";
    let last = t_end.ceil().max(1.0) as u64;
    for k in 2..=last {
        let _ = write!(
            s,
            "\n[[qoi.windows]]\nname = \"i{k}\"\nstart = {:?}\nend = {:?}\n",
            k as f64 - 0.5,
            k as f64 + 0.5
        );
    }
    s += "\n[[plots]]\nname = \"sweep\"\nx = \"window\"\ny = \"loops\"\n";
    s
}

/// A text table of a merged sweep: per mu, the run's figures and its windows with loops.
pub fn table(m: &Merged) -> String {
    let f = |name: &str| m.table.column(name).and_then(Column::as_f64).unwrap_or_default();
    let mu = f("cable.mu");
    let (steps, loops, lmin, e, wall) =
        (f("steps"), f("loops_total"), f("lambda_min"), f("final_energy"), f("wall_seconds"));
    let status = match m.table.column("status") {
        Some(Column::Str(v)) => v.clone(),
        _ => Vec::new(),
    };
    let windows: Vec<(String, Vec<Option<f64>>)> = m
        .table
        .names
        .iter()
        .filter_map(|n| n.strip_prefix("loops_").filter(|w| *w != "total").map(|w| (w.to_string(), f(n))))
        .collect();
    let mut s = String::new();
    let g = |v: &[Option<f64>], i: usize| v.get(i).copied().flatten().unwrap_or(f64::NAN);
    for i in 0..m.table.rows() {
        let _ = writeln!(
            s,
            "mu = {:e}: {} steps, {} loops, min stretch {:.4}, final E_T {:.4e}, {:.1} s{}",
            g(&mu, i),
            g(&steps, i),
            g(&loops, i),
            g(&lmin, i),
            g(&e, i),
            g(&wall, i),
            match status.get(i).cloned().flatten() {
                Some(st) if st != "completed" => format!("  STOPPED ({st})"),
                _ => String::new(),
            }
        );
        let with: Vec<String> =
            windows.iter().filter(|(_, v)| g(v, i) > 0.0).map(|(w, v)| format!("{w}: {}", g(v, i))).collect();
        let _ = writeln!(
            s,
            "  windows with loops: {}",
            if with.is_empty() { "none".into() } else { with.join(", ") }
        );
    }
    for fl in &m.failures {
        let _ = writeln!(s, "run {} ({}): {}", fl.id, fl.status, fl.error.clone().unwrap_or_default());
    }
    s
}
