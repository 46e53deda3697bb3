//! Studies at scale (`cablesim study`, `docs/studies.md`): a study file ([`spec`]) is
//! planned into a manifest of fully resolved runs ([`plan`]), whose runs are run and
//! published atomically into the study folder, locally or as Slurm array tasks ([`exec`],
//! [`slurm`]), with each run's quantities of interest ([`qoi`]), then merged into one table
//! with per-point ensemble statistics and plots ([`merge`], [`stats`]), and the trend of
//! every statistic along a refined key, with its verdict ([`converge`]).
//!
//! The study folder:
//!
//! ```text
//! DIR/study.toml          the study file (a copy)
//! DIR/manifest.jsonl      one run per line: index, id, point, replica, seed, params, scene
//! DIR/runs/<id>/          a published run: scene.toml, summary.json, qoi.json, <id>.rrd, <id>.mcap
//! DIR/runs/<id>.partial/  a run being written (or killed while it was)
//! DIR/runs/<id>.lock      the lock of a run being written
//! DIR/slurm/              array.sh, merge.sh, logs/
//! DIR/merged/             table.parquet, table.csv, failures.json, stats.json, stats.csv, plots/
//! ```

pub mod converge;
pub mod exec;
pub mod merge;
pub mod plan;
pub mod qoi;
pub mod slurm;
pub mod spec;
pub mod stats;
pub mod view;
