//! A few scalar series as a Rerun recording of their own (the Lyapunov exponent's, beside a
//! run's recording): each entity sent in one `send_columns` call on the `time` timeline.

use std::path::Path;

/// Writes `series` (entity path, its (time, value) points) into the recording file `path`,
/// with application id `app` and recording name `name`.
pub fn write(path: &Path, app: &str, name: &str, series: &[(&str, Vec<(f64, f64)>)]) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let app = rerun::ApplicationId::try_new(app).map_err(|e| err(&e))?;
    let rec = rerun::RecordingStreamBuilder::new(app).recording_name(name).save(path).map_err(|e| err(&e))?;
    for (entity, points) in series {
        let time = [rerun::TimeColumn::new_duration_secs("time", points.iter().map(|p| p.0))];
        let columns =
            rerun::Scalars::new(points.iter().map(|p| p.1)).columns_of_unit_batches().map_err(|e| err(&e))?;
        rec.send_columns(*entity, time, columns).map_err(|e| err(&e))?;
    }
    rec.flush_blocking().map_err(|e| err(&e))
}
