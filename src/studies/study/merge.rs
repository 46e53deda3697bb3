//! Merging a study folder (`study merge`): one table of per-run parameters and quantities
//! of interest (`merged/table.parquet` and `merged/table.csv`, one row per published run,
//! manifest order), the failures (`merged/failures.json`: diverged runs with their diagnosis,
//! runs not published yet), the per-point ensemble statistics (`merged/stats.json`,
//! `merged/stats.csv`, see [`crate::study::stats`]) and the study file's plots
//! (`merged/plots/*.png`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use crate::study::exec::run_dir;
use crate::study::plan::PlannedRun;
use crate::study::qoi::RunQoi;
use crate::study::spec::{
    family_kind, qoi_columns, quantity_kind, time_label, PlotSpec, StudyFile, WINDOW_FAMILIES,
};
use crate::study::stats::{self, Stats, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, LEVEL};
use cablesim_output::plot::{self, Chart, Scale, Series};
use cablesim_run::Status;

/// Why a merge failed.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// A file operation.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// A plot.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
}

fn ferr(path: &Path, e: impl std::fmt::Display) -> MergeError {
    MergeError::File { path: path.display().to_string(), message: e.to_string() }
}

/// A column of the table.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// Floating point.
    F64(Vec<Option<f64>>),
    /// Signed integers.
    I64(Vec<Option<i64>>),
    /// Unsigned integers.
    U64(Vec<Option<u64>>),
    /// Text.
    Str(Vec<Option<String>>),
}

impl Column {
    /// The values as floats (integers converted; None for text): for readers that take a
    /// quantity whether the table holds it as integers or, as tables merged before the counts
    /// became integer columns do, as floats.
    pub fn as_f64(&self) -> Option<Vec<Option<f64>>> {
        match self {
            Column::F64(v) => Some(v.clone()),
            Column::I64(v) => Some(v.iter().map(|x| x.map(|x| x as f64)).collect()),
            Column::U64(v) => Some(v.iter().map(|x| x.map(|x| x as f64)).collect()),
            Column::Str(_) => None,
        }
    }
}

/// The merged table: named columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names.
    pub names: Vec<String>,
    /// Columns.
    pub columns: Vec<Column>,
}

impl Table {
    fn push(&mut self, name: impl Into<String>, c: Column) {
        self.names.push(name.into());
        self.columns.push(c);
    }

    /// The column of this name.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.names.iter().position(|n| n == name).map(|i| &self.columns[i])
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| match c {
            Column::F64(v) => v.len(),
            Column::I64(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::Str(v) => v.len(),
        })
    }

    /// The CSV text (RFC 4180 quoting; missing values empty; floats in their shortest
    /// round-trip form).
    pub fn csv(&self) -> String {
        fn quote(s: &str) -> String {
            if s.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", s.replace('"', "\"\""))
            } else {
                s.to_string()
            }
        }
        let mut out = self.names.iter().map(|n| quote(n)).collect::<Vec<_>>().join(",");
        out.push('\n');
        for i in 0..self.rows() {
            let cells: Vec<String> = self
                .columns
                .iter()
                .map(|c| match c {
                    Column::F64(v) => v[i].map(|x| format!("{x:?}")).unwrap_or_default(),
                    Column::I64(v) => v[i].map(|x| x.to_string()).unwrap_or_default(),
                    Column::U64(v) => v[i].map(|x| x.to_string()).unwrap_or_default(),
                    Column::Str(v) => v[i].as_deref().map(quote).unwrap_or_default(),
                })
                .collect();
            out += &cells.join(",");
            out.push('\n');
        }
        out
    }

    /// Writes the table as Parquet (zstd, one row group).
    pub fn write_parquet(&self, path: &Path) -> Result<(), MergeError> {
        use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray, UInt64Array};
        use arrow_schema::{DataType, Field, Schema};
        let fields: Vec<Field> = self
            .names
            .iter()
            .zip(&self.columns)
            .map(|(n, c)| {
                let t = match c {
                    Column::F64(_) => DataType::Float64,
                    Column::I64(_) => DataType::Int64,
                    Column::U64(_) => DataType::UInt64,
                    Column::Str(_) => DataType::Utf8,
                };
                Field::new(n, t, true)
            })
            .collect();
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|c| -> ArrayRef {
                match c {
                    Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
                    Column::I64(v) => Arc::new(Int64Array::from(v.clone())),
                    Column::U64(v) => Arc::new(UInt64Array::from(v.clone())),
                    Column::Str(v) => Arc::new(StringArray::from(v.clone())),
                }
            })
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(|e| ferr(path, e))?;
        let props = parquet::file::properties::WriterProperties::builder()
            .set_compression(parquet::basic::Compression::ZSTD(Default::default()))
            .build();
        let file = std::fs::File::create(path).map_err(|e| ferr(path, e))?;
        let mut w =
            parquet::arrow::ArrowWriter::try_new(file, schema, Some(props)).map_err(|e| ferr(path, e))?;
        w.write(&batch).map_err(|e| ferr(path, e))?;
        w.close().map_err(|e| ferr(path, e))?;
        Ok(())
    }

    /// Reads a table written by [`Table::write_parquet`] back.
    pub fn read_parquet(path: &Path) -> Result<Table, MergeError> {
        use arrow_array::cast::AsArray;
        use arrow_array::types::{Float64Type, Int64Type, UInt64Type};
        use arrow_schema::DataType;
        let file = std::fs::File::open(path).map_err(|e| ferr(path, e))?;
        let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
            .and_then(|b| b.build())
            .map_err(|e| ferr(path, e))?;
        let mut t = Table::default();
        for batch in reader {
            let batch = batch.map_err(|e| ferr(path, e))?;
            let schema = batch.schema();
            for (i, f) in schema.fields().iter().enumerate() {
                let a = batch.column(i);
                let c = match f.data_type() {
                    DataType::Float64 => Column::F64(a.as_primitive::<Float64Type>().iter().collect()),
                    DataType::Int64 => Column::I64(a.as_primitive::<Int64Type>().iter().collect()),
                    DataType::UInt64 => Column::U64(a.as_primitive::<UInt64Type>().iter().collect()),
                    DataType::Utf8 => {
                        Column::Str(a.as_string::<i32>().iter().map(|s| s.map(String::from)).collect())
                    }
                    other => return Err(ferr(path, format!("column {}: unexpected type {other}", f.name()))),
                };
                match t.names.iter().position(|n| n == f.name()) {
                    None => t.push(f.name().clone(), c),
                    Some(k) => match (&mut t.columns[k], c) {
                        (Column::F64(a), Column::F64(b)) => a.extend(b),
                        (Column::I64(a), Column::I64(b)) => a.extend(b),
                        (Column::U64(a), Column::U64(b)) => a.extend(b),
                        (Column::Str(a), Column::Str(b)) => a.extend(b),
                        _ => return Err(ferr(path, "a column changes type between batches")),
                    },
                }
            }
        }
        Ok(t)
    }
}

/// A run the table lacks or that failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// Manifest index.
    pub index: usize,
    /// Run id.
    pub id: String,
    /// The point's values.
    pub params: BTreeMap<String, serde_json::Value>,
    /// Replica.
    pub replica: u64,
    /// `diverged` (published, with its diagnosis) or `not run` (not published).
    pub status: String,
    /// The diagnosis.
    pub error: Option<String>,
}

/// One point's statistics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointStats {
    /// The point.
    pub point: usize,
    /// Its values.
    pub params: BTreeMap<String, serde_json::Value>,
    /// Published runs of the point.
    pub runs: usize,
    /// Of those, runs that did not complete.
    pub failed: usize,
    /// Statistics per quantity, over the completed runs.
    pub quantities: BTreeMap<String, Stats>,
}

/// `merged/stats.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatsFile {
    /// The study.
    pub study: String,
    /// cablesim's version.
    pub cablesim_version: String,
    /// The source commit the merging binary was told (`CABLESIM_COMMIT`, else `git rev-parse
    /// HEAD` in the working directory), if any.
    pub source_commit: Option<String>,
    /// Bootstrap settings.
    pub bootstrap: BTreeMap<String, serde_json::Value>,
    /// Runs in the manifest, published, completed.
    pub runs: BTreeMap<String, usize>,
    /// Per point.
    pub points: Vec<PointStats>,
}

/// What a merge produced.
#[derive(Debug)]
pub struct Merged {
    /// The table.
    pub table: Table,
    /// The failures.
    pub failures: Vec<Failure>,
    /// The statistics.
    pub stats: StatsFile,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The published quantities of each run of the manifest (None: not published).
pub fn published(dir: &Path, runs: &[PlannedRun]) -> Result<Vec<Option<RunQoi>>, MergeError> {
    runs.iter()
        .map(|r| {
            let p = run_dir(dir, &r.id).join("qoi.json");
            match std::fs::read_to_string(&p) {
                Ok(t) => serde_json::from_str(&t).map(Some).map_err(|e| ferr(&p, e)),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
                Err(e) => Err(ferr(&p, e)),
            }
        })
        .collect()
}

/// A run's value of a quantity column.
fn qoi_value(q: &RunQoi, col: &str) -> Option<f64> {
    let f = |x: f64| Some(x);
    match col {
        "steps" => f(q.steps as f64),
        "time" => f(q.time),
        "lambda_min" => f(q.lambda_min),
        "loops_total" => f(q.loops_total as f64),
        "distinct_total" => q.distinct_total.map(|d| d as f64),
        "final_energy" => f(q.final_energy),
        "budget_error_relative" => f(q.budget_error_relative),
        "inner_iterations_mean" => f(q.inner_iterations_mean),
        "inner_iterations_max" => f(f64::from(q.inner_iterations_max)),
        "wall_seconds" => f(q.wall_seconds),
        _ => {
            if let Some(t) = col.strip_prefix("E_T_at_") {
                return q.energy_at.iter().find(|e| time_label(e.t) == t).and_then(|e| e.e_t);
            }
            for fam in WINDOW_FAMILIES {
                if let Some(w) = col.strip_prefix(fam).and_then(|r| r.strip_prefix('_')) {
                    let w = q.windows.iter().find(|x| x.name == w)?;
                    return match fam {
                        "loops" => Some(w.loops as f64),
                        "formed" => w.lam_min.map(|_| f64::from(u8::from(w.loops > 0))),
                        "lam_min" => w.lam_min,
                        "lam_pre" => w.lam_pre,
                        "t_first" => w.t_first,
                        "lam_before" => w.lam_before,
                        "pre_below_half" => w.lam_before.map(|l| f64::from(u8::from(l < 0.5))),
                        "distinct" => w.distinct.map(|d| d as f64),
                        "loop_length" => w.loop_length,
                        _ => w.loop_area,
                    };
                }
            }
            None
        }
    }
}

fn param_column(values: Vec<Option<&serde_json::Value>>) -> Column {
    if values.iter().flatten().all(|v| v.is_i64()) {
        Column::I64(values.iter().map(|v| v.and_then(|v| v.as_i64())).collect())
    } else if values.iter().flatten().all(|v| v.is_number()) {
        Column::F64(values.iter().map(|v| v.and_then(|v| v.as_f64())).collect())
    } else {
        Column::Str(
            values
                .iter()
                .map(|v| v.map(|v| v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string())))
                .collect(),
        )
    }
}

/// The table of the published runs, in manifest order.
pub fn table(study: &StudyFile, runs: &[PlannedRun], qois: &[Option<RunQoi>]) -> Table {
    let rows: Vec<(&PlannedRun, &RunQoi)> =
        runs.iter().zip(qois).filter_map(|(r, q)| q.as_ref().map(|q| (r, q))).collect();
    let mut t = Table::default();
    t.push("index", Column::I64(rows.iter().map(|(r, _)| Some(r.index as i64)).collect()));
    t.push("id", Column::Str(rows.iter().map(|(r, _)| Some(r.id.clone())).collect()));
    t.push("point", Column::I64(rows.iter().map(|(r, _)| Some(r.point as i64)).collect()));
    t.push("replica", Column::U64(rows.iter().map(|(r, _)| Some(r.replica)).collect()));
    t.push("seed", Column::U64(rows.iter().map(|(r, _)| Some(r.seed)).collect()));
    let keys: Vec<String> = runs.first().map(|r| r.params.keys().cloned().collect()).unwrap_or_default();
    for k in &keys {
        t.push(k.clone(), param_column(rows.iter().map(|(r, _)| r.params.get(k)).collect()));
    }
    for k in &study.ensemble.perturb {
        t.push(
            format!("factor:{k}"),
            Column::F64(rows.iter().map(|(r, _)| r.perturbation.get(k).copied()).collect()),
        );
    }
    let status = |s: Status| serde_json::to_value(s).ok().and_then(|v| v.as_str().map(str::to_string));
    t.push("status", Column::Str(rows.iter().map(|(_, q)| status(q.status)).collect()));
    t.push("error", Column::Str(rows.iter().map(|(_, q)| q.error.clone()).collect()));
    for c in qoi_columns(&study.qoi) {
        let values = rows.iter().map(|(_, q)| qoi_value(q, &c));
        // Counts and 0/1 flags are integers (exact in the f64 of `qoi_value`: far below 2^53).
        let column = if quantity_kind(&c).is_some_and(|(_, integer)| integer) {
            Column::I64(values.map(|v| v.map(|x| x as i64)).collect())
        } else {
            Column::F64(values.collect())
        };
        t.push(c, column);
    }
    t
}

/// The per-point statistics of every quantity, over each point's completed runs.
pub fn point_stats(study: &StudyFile, runs: &[PlannedRun], qois: &[Option<RunQoi>]) -> Vec<PointStats> {
    let mut by_point: BTreeMap<usize, Vec<(&PlannedRun, Option<&RunQoi>)>> = BTreeMap::new();
    for (r, q) in runs.iter().zip(qois) {
        by_point.entry(r.point).or_default().push((r, q.as_ref()));
    }
    let cols = qoi_columns(&study.qoi);
    by_point
        .into_iter()
        .map(|(point, rs)| {
            let done: Vec<&RunQoi> = rs.iter().filter_map(|(_, q)| *q).collect();
            let ok: Vec<&RunQoi> = done.iter().copied().filter(|q| q.status == Status::Completed).collect();
            PointStats {
                point,
                params: rs[0].0.params.clone(),
                runs: done.len(),
                failed: done.len() - ok.len(),
                quantities: cols
                    .iter()
                    .map(|c| {
                        (c.clone(), stats::stats(&ok.iter().map(|q| qoi_value(q, c)).collect::<Vec<_>>()))
                    })
                    .collect(),
            }
        })
        .collect()
}

pub(crate) fn point_label(params: &BTreeMap<String, serde_json::Value>) -> String {
    if params.is_empty() {
        return "all runs".into();
    }
    params.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
}

/// A line's points and its band's (x, low, high) points.
type Line = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);

/// A panel of a plot: its chart and its lines.
type Panel = (Chart, Vec<Series>);

/// The y axis label of a quantity: its name and unit.
fn y_label(name: &str, unit: Option<&str>) -> String {
    unit.map_or(name.to_string(), |u| format!("{name} ({u})"))
}

/// Draws the study's plots into `out`: one panel per y column, each on its own y axis, over
/// the shared x axis.
fn plots(study: &StudyFile, points: &[PointStats], out: &Path) -> Result<Vec<PathBuf>, MergeError> {
    let mut files = Vec::new();
    if study.plots.is_empty() {
        return Ok(files);
    }
    std::fs::create_dir_all(out).map_err(|e| ferr(out, e))?;
    let replicas = study.ensemble.replicas;
    let band_note = format!("mean, {:.0} % bootstrap CI, R = {replicas}", 100.0 * LEVEL);
    for p in &study.plots {
        let ys = p.y.names();
        let stem =
            p.name.clone().unwrap_or_else(|| format!("{}_vs_{}", ys.join("+"), p.x).replace(['"', '/'], "_"));
        let path = out.join(format!("{stem}.png"));
        let (title, mut panels) = if p.x == "window" {
            let fam = &ys[0];
            let title = format!("{}: {fam} per window ({band_note})", study.study.name);
            (title, vec![window_panel(study, points, fam)])
        } else {
            (format!("{}: against {} ({band_note})", study.study.name, p.x), key_panels(points, p, &ys))
        };
        if p.log_x {
            for (chart, _) in &mut panels {
                chart.x_scale = Scale::Log;
            }
        }
        plot::draw_panels(&path, &title, &panels, plot::panels_size(panels.len()))?;
        files.push(path);
    }
    Ok(files)
}

/// The panel of a window family: one line per point against the windows' mid times.
fn window_panel(study: &StudyFile, points: &[PointStats], fam: &str) -> Panel {
    let mut series = Vec::new();
    for ps in points {
        let mut pts = Vec::new();
        let mut band = Vec::new();
        for w in &study.qoi.windows {
            let x = 0.5 * (w.start + w.end);
            if let Some(s) = ps.quantities.get(&format!("{fam}_{}", w.name)) {
                if let (Some(m), Some(lo), Some(hi)) = (s.mean, s.ci_low, s.ci_high) {
                    pts.push((x, m));
                    band.push((x, lo, hi));
                }
            }
        }
        series.push(Series { band, ..plot::marked(point_label(&ps.params), pts) });
    }
    let unit = family_kind(fam).map(|k| k.0);
    let chart = Chart::new("", "window mid time (t)", y_label(&format!("{fam} per window"), unit));
    (Chart { y_range: unit_range(unit), ..chart }, series)
}

/// The panels of a plot against a varied key: one per y column, with one line per
/// combination of the other varied keys (those zipped with x vary along the line).
fn key_panels(points: &[PointStats], p: &PlotSpec, ys: &[String]) -> Vec<Panel> {
    let params: Vec<&BTreeMap<String, serde_json::Value>> = points.iter().map(|p| &p.params).collect();
    let with_x = crate::study::converge::tied(&params, &p.x);
    ys.iter()
        .map(|y| {
            let mut groups: BTreeMap<String, Line> = BTreeMap::new();
            for ps in points {
                let Some(x) = ps.params.get(&p.x).and_then(|v| v.as_f64()) else { continue };
                let mut rest = ps.params.clone();
                rest.remove(&p.x);
                rest.retain(|k, _| !with_x.contains(k));
                let e = groups.entry(point_label(&rest)).or_default();
                if let Some(s) = ps.quantities.get(y) {
                    if let (Some(m), Some(lo), Some(hi)) = (s.mean, s.ci_low, s.ci_high) {
                        e.0.push((x, m));
                        e.1.push((x, lo, hi));
                    }
                }
            }
            let series = groups
                .into_iter()
                .map(|(rest, (mut pts, mut band))| {
                    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                    band.sort_by(|a, b| a.0.total_cmp(&b.0));
                    Series { band, ..plot::marked(rest, pts) }
                })
                .collect();
            let unit = quantity_kind(y).map(|k| k.0);
            (Chart { y_range: unit_range(unit), ..Chart::new("", p.x.as_str(), y_label(y, unit)) }, series)
        })
        .collect()
}

/// The y range of a quantity's unit where it has one: probabilities and fractions are drawn
/// on [0, 1] (padded), whatever their values, so that panels compare at a glance.
fn unit_range(unit: Option<&str>) -> Option<(f64, f64)> {
    matches!(unit, Some("probability" | "fraction")).then_some((-0.05, 1.05))
}

/// Merges a study folder into `dir/merged/`.
pub fn merge(
    dir: &Path,
    study: &StudyFile,
    runs: &[PlannedRun],
    source_commit: Option<String>,
) -> Result<Merged, MergeError> {
    let qois = published(dir, runs)?;
    let table = table(study, runs, &qois);
    let failures: Vec<Failure> = runs
        .iter()
        .zip(&qois)
        .filter_map(|(r, q)| {
            let (status, error) = match q {
                None => ("not run".to_string(), None),
                Some(q) if q.status == Status::Completed => return None,
                Some(q) => (serde_json::to_value(q.status).ok()?.as_str()?.to_string(), q.error.clone()),
            };
            Some(Failure {
                index: r.index,
                id: r.id.clone(),
                params: r.params.clone(),
                replica: r.replica,
                status,
                error,
            })
        })
        .collect();
    let points = point_stats(study, runs, &qois);
    let completed = qois.iter().flatten().filter(|q| q.status == Status::Completed).count();
    let stats_file = StatsFile {
        study: study.study.name.clone(),
        cablesim_version: env!("CARGO_PKG_VERSION").to_string(),
        source_commit,
        bootstrap: BTreeMap::from([
            ("resamples".to_string(), serde_json::json!(BOOTSTRAP_RESAMPLES)),
            ("level".to_string(), serde_json::json!(LEVEL)),
            ("seed".to_string(), serde_json::json!(BOOTSTRAP_SEED)),
            ("method".to_string(), serde_json::json!("percentile, type-7 quantiles of the resampled means")),
        ]),
        runs: BTreeMap::from([
            ("manifest".to_string(), runs.len()),
            ("published".to_string(), qois.iter().flatten().count()),
            ("completed".to_string(), completed),
        ]),
        points,
    };
    // Written into `merged.partial/`, then put in place of `merged/` whole: a merge that fails
    // (a full disk) leaves the earlier merge as it was, and no part of its own.
    let (out, partial) = (dir.join("merged"), dir.join("merged.partial"));
    let _ = std::fs::remove_dir_all(&partial);
    let written = write_merged(&partial, study, &table, &failures, &stats_file);
    let files = match written.and_then(|files| put_in_place(&partial, &out).map(|()| files)) {
        Ok(files) => files.into_iter().map(|f| out.join(f.strip_prefix(&partial).unwrap_or(&f))).collect(),
        Err(e) => {
            let _ = std::fs::remove_dir_all(&partial);
            return Err(e);
        }
    };
    Ok(Merged { table, failures, stats: stats_file, files })
}

/// The merge's files, into `out`.
fn write_merged(
    out: &Path,
    study: &StudyFile,
    table: &Table,
    failures: &[Failure],
    stats_file: &StatsFile,
) -> Result<Vec<PathBuf>, MergeError> {
    std::fs::create_dir_all(out).map_err(|e| ferr(out, e))?;
    let mut files = Vec::new();
    let write = |name: &str, text: String, files: &mut Vec<PathBuf>| -> Result<(), MergeError> {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| ferr(&p, e))?;
        files.push(p);
        Ok(())
    };
    write("table.csv", table.csv(), &mut files)?;
    let pq = out.join("table.parquet");
    table.write_parquet(&pq)?;
    files.push(pq);
    write("failures.json", serde_json::to_string_pretty(failures).expect("serialises") + "\n", &mut files)?;
    write("stats.json", serde_json::to_string_pretty(stats_file).expect("serialises") + "\n", &mut files)?;
    write("stats.csv", stats_csv(stats_file), &mut files)?;
    files.extend(plots(study, &stats_file.points, &out.join("plots"))?);
    Ok(files)
}

/// `partial` in place of `out`: the earlier `out` renamed aside, `partial` renamed to it,
/// the earlier one removed.
fn put_in_place(partial: &Path, out: &Path) -> Result<(), MergeError> {
    let old = out.with_extension("old");
    let _ = std::fs::remove_dir_all(&old);
    if out.exists() {
        std::fs::rename(out, &old).map_err(|e| ferr(out, e))?;
    }
    std::fs::rename(partial, out).map_err(|e| ferr(out, e))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// The statistics in long form: point, its values, quantity, n, mean, std, CI.
fn stats_csv(s: &StatsFile) -> String {
    let keys: Vec<String> = s.points.first().map(|p| p.params.keys().cloned().collect()).unwrap_or_default();
    let mut out = String::from("point");
    for k in &keys {
        out += &format!(",{k}");
    }
    out += ",quantity,n,mean,std,ci_low,ci_high\n";
    let f = |x: Option<f64>| x.map(|v| format!("{v:?}")).unwrap_or_default();
    for p in &s.points {
        for (q, st) in &p.quantities {
            out += &p.point.to_string();
            for k in &keys {
                let v =
                    p.params.get(k).map(|v| v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string()));
                out += &format!(",{}", v.unwrap_or_default());
            }
            out +=
                &format!(",{q},{},{},{},{},{}\n", st.n, f(st.mean), f(st.std), f(st.ci_low), f(st.ci_high));
        }
    }
    out
}
