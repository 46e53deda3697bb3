//! A few scalar series as a Rerun recording of their own (the Lyapunov exponent's, beside a
//! run's recording): each entity sent in one `send_columns` call on the `time` timeline.

use std::path::Path;

/// Writes `series` (entity path, one value per time) against `times` into the recording file
/// `path`, with application id `app` and recording name `name`.
pub fn write(
    path: &Path,
    app: &str,
    name: &str,
    times: &[f64],
    series: &[(&str, Vec<f64>)],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    if let Some((entity, v)) = series.iter().find(|(_, v)| v.len() != times.len()) {
        return Err(format!("{entity}: {} values for {} times", v.len(), times.len()));
    }
    let app = rerun::ApplicationId::try_new(app).map_err(|e| err(&e))?;
    let rec = rerun::RecordingStreamBuilder::new(app).recording_name(name).save(path).map_err(|e| err(&e))?;
    for (entity, values) in series {
        let time = [rerun::TimeColumn::new_duration_secs("time", times.iter().copied())];
        let columns =
            rerun::Scalars::new(values.iter().copied()).columns_of_unit_batches().map_err(|e| err(&e))?;
        rec.send_columns(*entity, time, columns).map_err(|e| err(&e))?;
    }
    rec.flush_blocking().map_err(|e| err(&e))
}
