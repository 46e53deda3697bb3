//! `cablesim inspect`: an archive's channels, metadata, loop events, outcome and inner
//! convergence, as a text report, from one pass of the archive reader ([`crate::steps::read_steps`]).

use std::collections::BTreeMap;
use std::path::Path;

use crate::archive::ArchiveError;
use crate::proto;
use crate::steps::{read_steps, Item};
use cablesim_core::loops::{LoopEvent, LoopEventKind};

/// The `inspect` report of an archive, as text (an unfinished archive's report says what was
/// recovered; see [`inspect_archive`] for that statement on its own).
pub fn inspect(path: &Path) -> Result<String, ArchiveError> {
    Ok(inspect_archive(path)?.text)
}

/// The `inspect` report, and for an unfinished archive what was recovered.
#[derive(Debug, Clone)]
pub struct Inspection {
    /// The report.
    pub text: String,
    /// Where the archive was cut and what was read, `None` when it is complete.
    pub recovery: Option<String>,
}

/// The `inspect` report of an archive.
pub fn inspect_archive(path: &Path) -> Result<Inspection, ArchiveError> {
    use std::fmt::Write as _;
    let mut meta: Vec<(String, BTreeMap<String, String>)> = Vec::new();
    let mut conv = Convergence::default();
    let mut events: Vec<LoopEvent> = Vec::new();
    // The largest local error estimate (value, step, time), the sum and the count.
    let mut est: Option<(f64, u64, f64)> = None;
    let (mut est_sum, mut est_n) = (0.0, 0u64);
    let read = read_steps(
        path,
        |name, m| meta.push((name.to_string(), m.clone())),
        |item| {
            if let Item::Step(s) = item {
                if let Some(e) = s.diag.error_estimate.filter(|e| !e.is_nan()) {
                    if est.is_none_or(|(m, _, _)| e > m) {
                        est = Some((e, s.diag.step, s.diag.time));
                    }
                    est_sum += e;
                    est_n += 1;
                }
                conv.step(&s.diag);
                conv.residuals(s.step(), &s.residuals);
                events.extend(s.events);
            }
            Ok(true)
        },
    )?;
    let channels = &read.channels;
    let recovery = read.recovery();
    let mut out = String::new();
    let _ = writeln!(out, "archive {} (format {})", path.display(), read.format);
    if let Some(r) = &recovery {
        let _ = writeln!(out, "recovered: {r}");
    }
    for (name, m) in &meta {
        let _ = writeln!(out, "metadata {name}:");
        for (k, v) in m {
            let _ = writeln!(out, "  {k} = {v}");
        }
    }
    let clock = if read.log_time_base > 0 {
        "log time = log_time_base_ns + simulated time"
    } else {
        "log time = simulated time"
    };
    let _ = writeln!(out, "channels ({clock}; first t, last t: simulated s):");
    let _ = writeln!(
        out,
        "  {:<18} {:<26} {:>9} {:>12} {:>12}  increasing",
        "topic", "schema", "messages", "first t", "last t"
    );
    for (topic, c) in channels {
        let _ = writeln!(
            out,
            "  {topic:<18} {:<26} {:>9} {:>12.6} {:>12.6}  {}",
            c.schema,
            c.count,
            read.simulated(c.first_ns),
            read.simulated(c.last_ns),
            if c.monotonic { "yes" } else { "NO" }
        );
    }
    let formed = events.iter().filter(|e| e.kind == LoopEventKind::Formed).count();
    let _ =
        writeln!(out, "loop events: {} ({} formed, {} closed)", events.len(), formed, events.len() - formed);
    for e in events.iter().take(12) {
        let _ = writeln!(out, "  {}", crate::style::loop_event_text(e));
    }
    if events.len() > 12 {
        let _ = writeln!(out, "  ... {} more", events.len() - 12);
    }
    match &read.outcome {
        Some(o) => {
            let _ = writeln!(out, "outcome: {}", o.describe());
        }
        None => {
            let _ = writeln!(out, "outcome: none recorded (the run did not end: killed, or its archive cut)");
        }
    }
    match est {
        Some((m, step, time)) => {
            let _ = writeln!(
                out,
                "local error estimate: largest {m:.3e} at step {step} (t = {time:.6}); sum {est_sum:.3e} over {est_n} steps"
            );
        }
        None => {
            let _ =
                writeln!(out, "local error estimate: none archived (an archive written before the estimate)");
        }
    }
    conv.write(&mut out);
    Ok(Inspection { text: out, recovery })
}

/// The inner solver's convergence over a run: iterations per step, their histogram, the
/// contraction of the residual per iteration (overall and per step).
#[derive(Default)]
struct Convergence {
    /// Step, time, iterations, final residual.
    iters: Vec<(u64, f64, u32, f64)>,
    hist: [u64; 12],
    contraction_log_sum: f64,
    contraction_n: u64,
    step_rates: BTreeMap<u64, (f64, u32)>,
    prev_res: Option<(u64, f64)>,
}

impl Convergence {
    fn step(&mut self, d: &proto::StepDiagnostics) {
        self.hist[(d.inner_iterations as usize).min(11)] += 1;
        self.iters.push((d.step, d.time, d.inner_iterations, d.final_residual));
    }

    /// The residuals of step `step`'s inner iterations, in order.
    fn residuals(&mut self, step: u64, residuals: &[f64]) {
        for &r in residuals {
            self.iteration(step, r);
        }
    }

    fn iteration(&mut self, r_step: u64, residual: f64) {
        if let Some((step, prev)) = self.prev_res {
            if step == r_step && prev > 0.0 && residual > 0.0 {
                let q = residual / prev;
                self.contraction_log_sum += q.ln();
                self.contraction_n += 1;
                let e = self.step_rates.entry(step).or_insert((0.0, 0));
                e.0 += q.ln();
                e.1 += 1;
            }
        }
        self.prev_res = Some((r_step, residual));
    }

    /// The report's `residual convergence` section.
    fn write(&self, out: &mut String) {
        use std::fmt::Write as _;
        if !self.iters.is_empty() && self.iters.iter().all(|x| x.2 == 0) {
            // An explicit scheme: no inner solve, nothing converged.
            let _ = writeln!(
                out,
                "residual convergence: none ({} steps, an explicit scheme: no inner solver)",
                self.iters.len()
            );
            return;
        }
        let _ = writeln!(out, "residual convergence:");
        if !self.iters.is_empty() {
            let n = self.iters.len() as f64;
            let mean = self.iters.iter().map(|x| x.2 as f64).sum::<f64>() / n;
            let max = self.iters.iter().map(|x| x.2).max().unwrap_or(0);
            let _ = writeln!(
                out,
                "  steps {}; inner iterations per step: mean {mean:.3}, max {max}",
                self.iters.len()
            );
            let _ = write!(out, "  histogram (iterations: steps):");
            for (k, c) in self.hist.iter().enumerate() {
                if *c > 0 {
                    let label = if k == 11 { ">=11".to_string() } else { k.to_string() };
                    let _ = write!(out, " {label}: {c}");
                }
            }
            let _ = writeln!(out);
        }
        if self.contraction_n > 0 {
            let _ = writeln!(
                out,
                "  mean contraction factor per iteration (geometric): {:.4e} over {} iterations",
                (self.contraction_log_sum / self.contraction_n as f64).exp(),
                self.contraction_n
            );
        }
        let mut worst = self.iters.clone();
        worst.sort_by(|a, b| b.2.cmp(&a.2).then(b.3.total_cmp(&a.3)));
        let _ = writeln!(out, "  worst-converging steps:");
        let _ = writeln!(
            out,
            "  {:>8} {:>12} {:>10} {:>14} {:>14}",
            "step", "time", "iterations", "final resid", "contraction"
        );
        for (step, time, it, res) in worst.iter().take(8) {
            let rate = self.step_rates.get(step).map(|(s, n)| (s / *n as f64).exp()).unwrap_or(f64::NAN);
            let _ = writeln!(out, "  {step:>8} {time:>12.6} {it:>10} {res:>14.3e} {rate:>14.3e}");
        }
    }
}
