//! A few scalar series as a Rerun recording of their own (the Lyapunov exponent's, beside a
//! run's recording): each entity sent in one `send_columns` call on the `time` timeline, and
//! a layout of one plot per panel, each with its own axis.

use std::path::Path;

use rerun::blueprint::{ContainerLike, Vertical};

use crate::blueprint::{self, Props};

/// One plot of the layout: its title, the entities it shows, its y axis (`None`: automatic).
#[derive(Debug, Clone)]
pub struct Panel {
    /// The title (the legend is hidden: it names the colours).
    pub title: String,
    /// Entity paths (`lyapunov/ftle`).
    pub entities: Vec<String>,
    /// The y range.
    pub y: Option<(f64, f64)>,
}

/// Writes `series` (entity path, its (time, value) points) into the recording file `path`,
/// with application id `app` and recording name `name`, and a layout of `panels` stacked
/// (none: the viewer's own).  Each plot shows the whole run.
pub fn write(
    path: &Path,
    app: &'static str,
    name: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    panels: &[Panel],
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let rec = rerun::RecordingStreamBuilder::new(app).recording_name(name).save(path).map_err(|e| err(&e))?;
    for (entity, points) in series {
        let time = [rerun::TimeColumn::new_duration_secs("time", points.iter().map(|p| p.0))];
        let columns =
            rerun::Scalars::new(points.iter().map(|p| p.1)).columns_of_unit_batches().map_err(|e| err(&e))?;
        rec.send_columns(*entity, time, columns).map_err(|e| err(&e))?;
    }
    if !panels.is_empty() {
        let mut p = Props::default();
        let views: Vec<ContainerLike> = panels
            .iter()
            .map(|x| {
                let c: Vec<String> = x.entities.iter().map(|e| format!("/{e}")).collect();
                let c: Vec<&str> = c.iter().map(String::as_str).collect();
                blueprint::series(&mut p, &x.title, &c, None, x.y)
            })
            .collect();
        let bp = blueprint::blueprint_of(Vertical::new(views), "time");
        blueprint::send_built(&rec, app, bp, p).map_err(|e| err(&e))?;
    }
    rec.flush_blocking().map_err(|e| err(&e))
}
