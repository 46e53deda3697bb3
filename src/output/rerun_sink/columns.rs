//! The buffered shapes and scalar series of a Rerun recording, sent as columns: one
//! `send_columns` per entity and batch instead of one `log` call per row.

use super::*;

/// Shapes sent in one batch of columns (or fewer, when a flush cuts the batch short): one
/// `send_columns` per entity and batch instead of three `log` calls per shape, each of which
/// the SDK serialises, sizes and batches row by row (as rows, the shapes were most of the
/// logging's CPU on the main job: `bench/results/HISTORY.md`).  128 is the row count the file's batcher cut those
/// rows into, so the recording keeps its chunk count (the web viewer's load time follows it).
pub(super) const SHAPE_BATCH: usize = 128;

/// The `step` and `time` timelines of rows sent in columns.
fn time_columns(steps: &[i64], times: &[f64]) -> [TimeColumn; 2] {
    [
        TimeColumn::new_sequence("step", steps.iter().copied()),
        TimeColumn::new_duration_secs("time", times.iter().copied()),
    ]
}

/// The buffered shapes: the cable's segments and their colours, the live loops' strips and
/// the stretch profiles, with their steps and times.
#[derive(Default)]
pub(super) struct Shapes {
    pub(super) steps: Vec<i64>,
    pub(super) times: Vec<f64>,
    /// The cable's segments, two points each, flat: x0 y0 x1 y1 per segment.
    pub(super) segments: Vec<f32>,
    pub(super) colors: Vec<rerun::Color>,
    /// Segments (= colours) per shape.
    pub(super) counts: Vec<usize>,
    pub(super) loops: Vec<Vec<[f32; 2]>>,
    /// Loop strips per shape (0: none alive, which clears the previous ones).
    pub(super) loop_counts: Vec<usize>,
    pub(super) profiles: Vec<rerun::components::TensorData>,
}

/// The `LineStrips2D:strips` batch of two-point segments given flat (x0 y0 x1 y1 per
/// segment), built as the Arrow array the SDK's `LineStrip2D` conversion builds (a list of
/// fixed-size lists of two `f32`, every list two points long) without its per-strip `Vec`,
/// which made that conversion a visible part of a logged run's profile.
fn segment_strips(flat: &[f32]) -> rerun::SerializedComponentBatch {
    use rerun::external::arrow::array::{FixedSizeListArray, Float32Array, ListArray};
    use rerun::external::arrow::buffer::OffsetBuffer;
    use rerun::external::arrow::datatypes::{DataType, Field};
    use rerun::Loggable as _;
    debug_assert_eq!(flat.len() % 4, 0, "two points of two coordinates per segment");
    let segments = flat.len() / 4;
    let point = Arc::new(Field::new("item", DataType::Float32, false));
    let points = FixedSizeListArray::new(point, 2, Arc::new(Float32Array::from(flat.to_vec())), None);
    let strip = Arc::new(Field::new("item", rerun::datatypes::Vec2D::arrow_datatype(), false));
    let strips = ListArray::new(
        strip,
        OffsetBuffer::from_lengths(std::iter::repeat_n(2, segments)),
        Arc::new(points),
        None,
    );
    rerun::SerializedComponentBatch::new(Arc::new(strips), rerun::LineStrips2D::descriptor_strips())
}

impl Shapes {
    pub(super) fn len(&self) -> usize {
        self.steps.len()
    }

    pub(super) fn clear(&mut self) {
        self.steps.clear();
        self.times.clear();
        self.segments.clear();
        self.colors.clear();
        self.counts.clear();
        self.loops.clear();
        self.loop_counts.clear();
        self.profiles.clear();
    }
}

impl RerunLogger {
    /// Sends what is buffered and has the recording written through to its targets, without
    /// waiting (bounded loss: the runner flags a step for this at least every
    /// `--flush-every`).  The chunks are cut here; the flag is archived, so a replay cuts
    /// them at the same steps and rebuilds the same chunks.
    pub(super) fn flush(&mut self) -> Result<(), SinkError> {
        self.flush_series()?;
        self.flush_shapes()?;
        self.rec.flush_async().map_err(err)
    }

    pub(super) fn flush_series(&mut self) -> Result<(), SinkError> {
        if !self.steps.is_empty() {
            let times = || time_columns(&self.steps, &self.times);
            for (k, path) in SERIES.iter().enumerate() {
                if (k == LOOPS_COUNT && !self.layout.loops)
                    || (k == END_WORK && !self.layout.end_work)
                    || (k == STEP_SIZE && !self.layout.adaptive)
                    || (SOLVER.contains(&k) && !self.layout.solver)
                {
                    continue;
                }
                self.rec
                    .send_columns(
                        *path,
                        times(),
                        rerun::Scalars::new(self.rows.iter().map(|r| r[k]))
                            .columns_of_unit_batches()
                            .map_err(err)?,
                    )
                    .map_err(err)?;
            }
            if self.layout.solver {
                self.rec
                    .send_columns(
                        "solver/convergence",
                        times(),
                        rerun::BarChart::update_fields()
                            .with_many_values(self.conv.drain(..))
                            .columns_of_unit_batches()
                            .map_err(err)?,
                    )
                    .map_err(err)?;
            }
        }
        if !self.res_values.is_empty() {
            self.rec
                .send_columns(
                    "solver/log10_residual",
                    [TimeColumn::new_sequence("inner", self.res_inner.iter().copied())],
                    rerun::Scalars::new(self.res_values.iter().copied())
                        .columns_of_unit_batches()
                        .map_err(err)?,
                )
                .map_err(err)?;
        }
        self.steps.clear();
        self.times.clear();
        self.rows.clear();
        self.conv.clear();
        self.res_inner.clear();
        self.res_values.clear();
        Ok(())
    }

    /// Sends the buffered shapes, one chunk per entity (the buffers are empty afterwards,
    /// whatever the outcome).
    pub(super) fn flush_shapes(&mut self) -> Result<(), SinkError> {
        if self.shapes.len() == 0 {
            return Ok(());
        }
        let sent = if self.live { self.log_shape_rows() } else { self.send_shape_columns() };
        self.shapes.clear();
        sent
    }

    /// The buffered shapes as columns: one `send_columns` per entity (a file's chunks).
    pub(super) fn send_shape_columns(&mut self) -> Result<(), SinkError> {
        let sh = &mut self.shapes;
        let (steps, times) = (&sh.steps, &sh.times);
        let times = || time_columns(steps, times);
        self.rec
            .send_columns(
                "cable",
                times(),
                rerun::LineStrips2D { strips: Some(segment_strips(&sh.segments)), ..Default::default() }
                    .with_colors(sh.colors.drain(..))
                    .columns(sh.counts.iter().copied())
                    .map_err(err)?,
            )
            .map_err(err)?;
        if self.layout.loops {
            self.rec
                .send_columns(
                    "cable/loops",
                    times(),
                    rerun::LineStrips2D::update_fields()
                        .with_strips(sh.loops.drain(..))
                        .columns(sh.loop_counts.iter().copied())
                        .map_err(err)?,
                )
                .map_err(err)?;
        }
        self.rec
            .send_columns(
                "stretch/profile",
                times(),
                rerun::BarChart::update_fields()
                    .with_many_values(sh.profiles.drain(..))
                    .columns_of_unit_batches()
                    .map_err(err)?,
            )
            .map_err(err)
    }

    /// The one buffered shape as rows at its step, for a live viewer: its low-latency
    /// batcher merges the rows of a few milliseconds into one chunk (of the live stream and
    /// of a file written beside it), as columns of one row each would not.
    pub(super) fn log_shape_rows(&mut self) -> Result<(), SinkError> {
        let sh = &mut self.shapes;
        debug_assert_eq!(sh.len(), 1, "a live viewer's shapes are sent one at a time");
        self.rec.set_time_sequence("step", sh.steps[0]);
        self.rec.set_duration_secs("time", sh.times[0]);
        self.rec
            .log(
                "cable",
                &rerun::LineStrips2D { strips: Some(segment_strips(&sh.segments)), ..Default::default() }
                    .with_colors(sh.colors.drain(..)),
            )
            .map_err(err)?;
        if self.layout.loops {
            self.rec
                .log("cable/loops", &rerun::LineStrips2D::update_fields().with_strips(sh.loops.drain(..)))
                .map_err(err)?;
        }
        let profile = sh.profiles.pop().expect("one shape");
        self.rec.log("stretch/profile", &rerun::BarChart::update_fields().with_values(profile)).map_err(err)
    }
}
