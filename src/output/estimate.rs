//! How much a run will write, before it starts: the archive and the recording, from the
//! run's step count, cells and logging settings.
//!
//! A linear model of the files' sizes: bytes per step (the diagnostics, the inner residuals
//! and the scalar series), per node of each logged shape, and per node of each checkpoint,
//! for a run with inner iterations (the implicit schemes, residuals logged) and one
//! without.  The coefficients were fitted to runs of the pressure impact (500 and 2,000
//! cells, shapes every 10 to every 10^9 steps, both kinds of scheme); `bench/memory_and_sizes.py`
//! checks the estimate against the files of such runs (`bench/results/memory_and_sizes.json`).
//! Compression makes it an estimate: loops, iterations per step and the shapes' smoothness
//! move the sizes.

use cablesim_scenes::Scene;

/// Bytes per step: (archive, recording), with and without inner residuals.
const PER_STEP_ITERATED: (f64, f64) = (245.0, 373.0);
const PER_STEP_EXPLICIT: (f64, f64) = (111.0, 218.0);
/// Bytes per node of a logged shape: (archive, recording).
const PER_SHAPE_NODE: (f64, f64) = (48.0, 19.0);
/// Bytes per node of a checkpoint (four levels, velocities, stretches), archive only.
const PER_CHECKPOINT_NODE: f64 = 88.0;
/// The files' fixed part (metadata, schemas, layout, summary section): (archive, recording).
const FIXED: (f64, f64) = (40_000.0, 60_000.0);

/// What a run will write, in bytes (`None` for a file it does not write).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The MCAP archive.
    pub archive: Option<u64>,
    /// The Rerun recording.
    pub recording: Option<u64>,
}

/// The estimate for `cfg` run for `steps` steps, shapes every `log_every` and checkpoints
/// every `checkpoint_every` steps.
pub fn estimate(cfg: &Scene, steps: u64, log_every: u64, checkpoint_every: u64) -> Estimate {
    let nodes = cfg.cable.cells as f64 + 1.0;
    let iterated = !cfg.numerics.scheme.is_explicit() && cfg.outputs.residuals;
    let per_step = if iterated { PER_STEP_ITERATED } else { PER_STEP_EXPLICIT };
    let n = steps as f64;
    let shapes = (n / log_every.max(1) as f64).floor() + 2.0;
    let checkpoints = (n / checkpoint_every.max(1) as f64).floor() + 2.0;
    let archive = FIXED.0
        + n * per_step.0
        + shapes * nodes * PER_SHAPE_NODE.0
        + checkpoints * nodes * PER_CHECKPOINT_NODE;
    let recording = FIXED.1 + n * per_step.1 + shapes * nodes * PER_SHAPE_NODE.1;
    Estimate {
        archive: cfg.outputs.mcap.then_some(archive as u64),
        recording: cfg.outputs.rrd.then_some(recording as u64),
    }
}

/// Bytes as a person reads them: `66 MB`, `1.2 GB`, `540 kB`.
pub fn human(bytes: u64) -> String {
    let b = bytes as f64;
    match b {
        _ if b >= 1e9 => format!("{:.1} GB", b / 1e9),
        _ if b >= 1e7 => format!("{:.0} MB", b / 1e6),
        _ if b >= 1e6 => format!("{:.1} MB", b / 1e6),
        _ => format!("{:.0} kB", b / 1e3),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_grows_with_each_setting_and_drops_files_not_written() {
        let mut cfg = Scene::paper("pressure-impact");
        let base = estimate(&cfg, 100_000, 50, 10_000);
        let (a, r) = (base.archive.unwrap(), base.recording.unwrap());
        // The main job's files, within the spread bench/memory_and_sizes.py measures.
        assert!((55e6..80e6).contains(&(a as f64)) && (40e6..60e6).contains(&(r as f64)), "{base:?}");
        assert!(estimate(&cfg, 100_000, 10, 10_000).archive.unwrap() > a);
        assert!(estimate(&cfg, 200_000, 50, 10_000).recording.unwrap() > r);
        cfg.cable.cells = 2000;
        assert!(estimate(&cfg, 100_000, 50, 10_000).archive.unwrap() > a);
        cfg.outputs.rrd = false;
        assert_eq!(estimate(&cfg, 100_000, 50, 10_000).recording, None);
        assert_eq!(human(66_000_000), "66 MB");
        assert_eq!(human(1_234_000_000), "1.2 GB");
    }
}
