//! The default Rerun layout of a run, built from what the scene logs: no view is empty (no
//! reference view without a reference solution, no loop views without loop detection, no
//! per-iteration view without per-iteration residuals), and at 1600x1000 the shape, the
//! stretch, the energy and the solver's convergence are all readable without maximising.
//!
//! ```text
//! +-------------------------+---------------------------------------------+
//! | Cable (y up, framed)    | lam min / max, lam = 0.5 | loops (count, state)|
//! |                         | E_T | D, W_p, W_b | budget error / work done |
//! +-------------------------+ inner iterations | log10 final residual |    |
//! | lam(S) (bar chart)      |   this step's convergence (bar chart)       |
//! +-------------------------+ [reference error]                           |
//! | Events | all iterations |                                             |
//! +-------------------------+---------------------------------------------+
//! ```
//!
//! The per-step plots show a window of +- 1000 steps around the time cursor on `step`, and
//! the same simulated span (+- 1000 dt) on `time` ([`WINDOW_STEPS`]): that is Rerun's own
//! default on a sequence timeline, kept on purpose, and now also on `time`, where the default
//! (the whole timeline below 60 s) froze the viewer.  Measured in the web viewer on the
//! paper's run (100,000 steps, software rendering): with every plot showing the whole run,
//! each frame collects and aggregates 1.1 million points and playback ran at 0.4 frames/s;
//! the window keeps it interactive (docs/viewer.md's measurements).  Zoom out in a plot (or set
//! its visible range) to see more of the run.  Legends are hidden (they covered the curves)
//! and the titles name the colours.  Once the run is over the cable is framed to the bounding
//! box of every logged shape, and the stretch and budget-error axes are fixed to the run's
//! range (the budget's with 0), clipped where a short spike (the impulsive start) would
//! flatten the rest ([`robust_axis`]): they do not jump while the cursor moves, the lam = 0.5
//! line stays in view, and a near-constant budget error is not zoomed into its round-off.  The per-iteration
//! residuals live on the `inner` timeline only, in a tab of their own, so that no view the
//! `step`/`time` timelines drive draws 200,000 points.
//!
//! The Rust SDK's blueprint API has no setters for view properties (visual bounds, axes,
//! legends, visible ranges); they are logged into the same blueprint store here, before its
//! activation command.

use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintActivation, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial2DView, StateTimelineView, Tabs, TextLogView, TimePanel, TimeSeriesView, Vertical,
};
use rerun::external::re_log_types::LogMsg;
use rerun::external::re_sdk_types::blueprint::archetypes as bpa;
use rerun::external::re_sdk_types::blueprint::components as bpc;
use rerun::external::re_sdk_types::datatypes as dt;
use rerun::{
    AsComponents, RecordingStream, RecordingStreamBuilder, RecordingStreamResult, SerializedComponentBatch,
};

use cablesim_archive::topics::APPLICATION_ID;

/// What the scene logs and the extent of what it logged, the inputs of the layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The scene has a reference solution (`cable/reference`, `reference/l1_error`).
    pub reference: bool,
    /// Loop detection is on (`loops/*`, `cable/loops`).
    pub loops: bool,
    /// Per-iteration residuals are logged (`solver/log10_residual` on `inner`).
    pub residuals: bool,
    /// The frame of the cable view in paper coordinates: x min, x max, y min, y max.
    pub frame: [f64; 4],
    /// The stretch axis (min, max); `None`: automatic.
    pub stretch_axis: Option<(f64, f64)>,
    /// The budget error axis (min, max), fixed to the run's range and 0 (in a window, an
    /// automatic axis zooms into round-off); `None`: automatic.
    pub budget_axis: Option<(f64, f64)>,
    /// The time step, s (the window of the per-step plots on `time`).
    pub dt: f64,
    /// An end is prescribed to move, so the ends do work (`W_b` is logged and shown).
    pub end_work: bool,
    /// An inner solver runs (an implicit scheme): its iterations, final residuals and each
    /// step's convergence are logged and shown; the explicit leapfrog has none.
    pub solver: bool,
    /// The steps are chosen from a tolerance: their size is logged and shown.
    pub adaptive: bool,
}

impl Layout {
    /// The layout of a scene before its run: what it logs, a frame and automatic axes.
    pub fn new(reference: bool, loops: bool, residuals: bool, dt: f64) -> Self {
        Layout {
            reference,
            loops,
            residuals,
            frame: [-1.0, 1.0, -1.0, 1.0],
            stretch_axis: None,
            budget_axis: None,
            dt,
            end_work: true,
            solver: true,
            adaptive: false,
        }
    }
}

/// View titles (the legends are hidden: they covered the curves; the titles name the colours).
mod title {
    pub const CABLE: &str = "Cable (y up), coloured by stretch; loops yellow";
    pub const PROFILE: &str = "Stretch profile lam(S)";
    pub const STRETCH: &str = "lam min (blue), lam max (red), lam = 0.5 (grey)";
    pub const LOOPS: &str = "Loops alive";
    pub const LOOPING: &str = "Looping";
    pub const E_T: &str = "E_T (kinetic + strain)";
    pub const WORK: &str = "D (orange), W_p (green), W_b (teal)";
    pub const WORK_NO_ENDS: &str = "D dissipated (orange), W_p (green)";
    pub const BUDGET: &str = "Energy budget error / work done";
    pub const ITERATIONS: &str = "Inner iterations per step";
    pub const FINAL: &str = "log10 residual (pink), error (teal)";
    pub const ERROR: &str = "log10 local error estimate per step";
    pub const STEP_SIZE: &str = "log10 dt (adaptive)";
    pub const STEP: &str = "This step: log10 residual per iteration";
    pub const REFERENCE: &str = "L1 error against the reference";
    pub const EVENTS: &str = "Events";
    pub const ALL: &str = "All iterations: log10 residual (timeline inner)";
}

/// The titles of the views of a layout, in order (for tests and docs/viewer.md).
pub fn view_names(l: &Layout) -> Vec<&'static str> {
    let mut v = vec![title::CABLE, title::PROFILE, title::STRETCH];
    if l.loops {
        v.extend([title::LOOPS, title::LOOPING]);
    }
    v.extend([title::E_T, if l.end_work { title::WORK } else { title::WORK_NO_ENDS }, title::BUDGET]);
    if l.solver {
        v.extend([title::ITERATIONS, title::FINAL, title::STEP]);
    } else {
        v.push(title::ERROR);
    }
    if l.adaptive {
        v.push(title::STEP_SIZE);
    }
    if l.reference {
        v.push(title::REFERENCE);
    }
    v.push(title::EVENTS);
    if l.residuals {
        v.push(title::ALL);
    }
    v
}

/// View properties gathered while the layout is built: (blueprint path, batches).
#[derive(Default)]
pub(crate) struct Props(Vec<(String, Vec<SerializedComponentBatch>)>);

impl Props {
    /// A view with its properties (archetype name, archetype).
    pub(crate) fn view(
        &mut self,
        v: impl Into<ContainerLike>,
        props: &[(&str, &dyn AsComponents)],
    ) -> ContainerLike {
        let c = v.into();
        if let ContainerLike::View(view) = &c {
            for (name, a) in props {
                self.0.push((format!("{}/{name}", view.blueprint_path()), a.as_serialized_batches()));
            }
        }
        c
    }
}

/// Steps each side of the time cursor the per-step plots show (see the module notes).
pub const WINDOW_STEPS: i64 = 1000;

/// The per-step plots' window on `step` and `time`: the cursor +- [`WINDOW_STEPS`] steps
/// (+- that many time steps of simulated time).
pub(crate) fn window(dt_s: f64) -> bpa::VisibleTimeRanges {
    let around = |timeline: &str, half: i64| {
        bpc::VisibleTimeRange(dt::VisibleTimeRange {
            timeline: timeline.into(),
            range: dt::TimeRange::from_cursor_plus_minus(half),
        })
    };
    let half_ns = (WINDOW_STEPS as f64 * dt_s * 1e9).round().max(1.0) as i64;
    bpa::VisibleTimeRanges::new([around("step", WINDOW_STEPS), around("time", half_ns)])
}

pub(crate) fn no_legend() -> bpa::PlotLegend {
    bpa::PlotLegend::new().with_visible(false)
}

/// A time series without legend, its window `range` (`None`: the viewer's default), its y
/// axis `y` (`None`: automatic).
pub(crate) fn series(
    p: &mut Props,
    name: &str,
    contents: &[&str],
    range: Option<&bpa::VisibleTimeRanges>,
    y: Option<(f64, f64)>,
) -> ContainerLike {
    let v = TimeSeriesView::new(name).with_origin("/").with_contents(contents.iter().copied());
    let leg = no_legend();
    let y = y.map(|(lo, hi)| bpa::ScalarAxis::new().with_range(rerun::components::Range1D::new(lo, hi)));
    let mut props: Vec<(&str, &dyn AsComponents)> = vec![("PlotLegend", &leg)];
    if let Some(r) = range {
        props.push(("VisibleTimeRanges", r));
    }
    if let Some(y) = &y {
        props.push(("ScalarAxis", y));
    }
    p.view(v, &props)
}

/// A 2D view of the cables under `/cable` (mirrored there: y up), framed to `frame` (paper
/// coordinates: x min, x max, y min, y max).
pub(crate) fn cable_view(p: &mut Props, name: &str, contents: &[&str], frame: [f64; 4]) -> ContainerLike {
    let [x0, x1, y0, y1] = frame;
    // The view's space is the root, where `cable` is mirrored (y up): the frame's y range is
    // the mirror of the paper's.
    let bounds = bpa::VisualBounds2D::new(bpc::VisualBounds2D(dt::Range2D {
        x_range: dt::Range1D([x0, x1]),
        y_range: dt::Range1D([-y1, -y0]),
    }));
    p.view(
        Spatial2DView::new(name).with_origin("/").with_contents(contents.iter().copied()),
        &[("VisualBounds2D", &bounds)],
    )
}

/// A layout's blueprint: no automatic views, the side panels collapsed, the time panel
/// collapsed on `timeline`.
pub(crate) fn blueprint_of(root: impl Into<ContainerLike>, timeline: &str) -> Blueprint {
    Blueprint::new(root)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(bpc::PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(bpc::PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_timeline(timeline).with_state(bpc::PanelState::Collapsed))
}

/// The layout as a blueprint, and the view properties to log with it.
fn build(l: &Layout) -> (Blueprint, Props) {
    let mut p = Props::default();
    let w = window(l.dt);
    let w = Some(&w);
    let cable = cable_view(&mut p, title::CABLE, &["/cable/**"], l.frame);
    let profile = p.view(
        BarChartView::new(title::PROFILE).with_origin("/stretch/profile"),
        &[("PlotLegend", &no_legend())],
    );
    let mut log_tabs = vec![TextLogView::new(title::EVENTS).with_origin("/events").into()];
    if l.residuals {
        // The viewer's default window on `inner` (+- 1000 iterations).
        log_tabs.push(series(&mut p, title::ALL, &["/solver/log10_residual"], None, None));
    }
    let left = Vertical::new([cable, profile, Tabs::new(log_tabs).into()]).with_row_shares([3.2, 1.6, 1.2]);

    let stretch =
        series(&mut p, title::STRETCH, &["/stretch/min", "/stretch/max", "/stretch/half"], w, l.stretch_axis);
    let mut stretch_row = vec![stretch];
    let mut shares = vec![2.0];
    if l.loops {
        stretch_row.push(series(&mut p, title::LOOPS, &["/loops/count"], w, None));
        stretch_row.push(StateTimelineView::new(title::LOOPING).with_origin("/loops/state").into());
        shares.extend([1.0, 1.0]);
    }
    let work: &[&str] =
        if l.end_work { &["/energy/D", "/energy/W_p", "/energy/W_b"] } else { &["/energy/D", "/energy/W_p"] };
    let energy = Horizontal::new([
        series(&mut p, title::E_T, &["/energy/E_T"], w, None),
        series(&mut p, if l.end_work { title::WORK } else { title::WORK_NO_ENDS }, work, w, None),
        series(&mut p, title::BUDGET, &["/energy/budget_relative"], w, l.budget_axis),
    ]);
    let mut right: Vec<ContainerLike> =
        vec![Horizontal::new(stretch_row).with_column_shares(shares).into(), energy.into()];
    let mut right_shares = vec![1.0, 1.0];
    if l.solver {
        let mut views = vec![
            series(&mut p, title::ITERATIONS, &["/solver/iterations"], w, None),
            series(
                &mut p,
                title::FINAL,
                &["/solver/log10_final_residual", "/accuracy/log10_local_error"],
                w,
                None,
            ),
            p.view(
                BarChartView::new(title::STEP).with_origin("/solver/convergence"),
                &[("PlotLegend", &no_legend())],
            ),
        ];
        if l.adaptive {
            views.push(series(&mut p, title::STEP_SIZE, &["/accuracy/log10_dt"], w, None));
        }
        right.push(Horizontal::new(views).into());
        right_shares.push(1.0);
    } else {
        // An explicit scheme has no inner solve: its row is the local error estimate (and
        // the step size of adaptive steps).
        let mut views = vec![series(&mut p, title::ERROR, &["/accuracy/log10_local_error"], w, None)];
        if l.adaptive {
            views.push(series(&mut p, title::STEP_SIZE, &["/accuracy/log10_dt"], w, None));
        }
        right.push(Horizontal::new(views).into());
        right_shares.push(0.7);
    }
    if l.reference {
        right.push(series(&mut p, title::REFERENCE, &["/reference/l1_error"], w, None));
        right_shares.push(0.7);
    }
    let root = Horizontal::new([left.into(), Vertical::new(right).with_row_shares(right_shares).into()])
        .with_column_shares([1.0, 1.6]);
    (blueprint_of(root, "step"), p)
}

/// Sends the layout to the recording and activates it.  Call it once the recording has data
/// on the `step` timeline (the time panel names it; the viewer warns about a timeline it does
/// not know yet).
pub fn send(rec: &RecordingStream, l: &Layout) -> RecordingStreamResult<()> {
    let (bp, props) = build(l);
    send_built(rec, APPLICATION_ID, bp, props)
}

/// Sends a blueprint and its view properties to the recording and activates it (the
/// layouts of `compare`, `study view` and the Lyapunov recording use it too).
pub(crate) fn send_built(
    rec: &RecordingStream,
    app: &'static str,
    bp: Blueprint,
    props: Props,
) -> RecordingStreamResult<()> {
    // The SDK writes the layout into a blueprint store of its own; capture its messages, add
    // the view properties to the same store, then send them and the activation command.
    let (tmp, storage) = RecordingStreamBuilder::new(app).send_properties(false).memory()?;
    bp.send(&tmp, BlueprintActivation { make_active: true, make_default: true })?;
    let mut msgs = Vec::new();
    let mut activation = None;
    for m in storage.take() {
        match m {
            LogMsg::BlueprintActivationCommand(c) => activation = Some(c),
            m if m.store_id().is_blueprint() => msgs.push(m),
            _ => {}
        }
    }
    // A memory sink holds its own stream (and the stream its sink): the cycle would keep the
    // stream's two threads alive for the life of the process, two more with every layout
    // sent (a study of many runs in one process ran out of threads; found by
    // cablesim-fuzz).  Swapping the sink out breaks it.
    tmp.disconnect();
    let Some(cmd) = activation else { return Ok(()) };
    let (bprec, bpstorage) = RecordingStreamBuilder::new(app)
        .recording_id(cmd.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    bprec.set_time_sequence("blueprint", 0);
    for (path, batches) in props.0 {
        bprec.log_serialized_batches(path, false, batches)?;
    }
    msgs.extend(bpstorage.take().into_iter().filter(|m| matches!(m, LogMsg::ArrowMsg(..))));
    bprec.disconnect();
    rec.send_blueprint(msgs, cmd);
    Ok(())
}

/// Values kept for framing an axis before thinning starts: a series keeps at most twice
/// this many.
const AXIS_SAMPLE: usize = 1 << 16;

/// A series' values for framing an axis, in bounded memory: every value up to
/// `2 * AXIS_SAMPLE`, then every other, every fourth, ... (a uniform thinning that depends on
/// the step count alone: a run and its replay keep the same values), with the exact extremes
/// beside.  (Kept whole, two series cost 8 bytes a step: a long run's memory grew with its
/// steps.)
#[derive(Debug, Clone, Default)]
pub struct AxisSample {
    values: Vec<f32>,
    stride: u64,
    seen: u64,
    extremes: Option<(f32, f32)>,
}

impl AxisSample {
    /// The next value of the series.
    pub fn push(&mut self, x: f32) {
        self.extremes = Some(self.extremes.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))));
        self.stride = self.stride.max(1);
        if self.seen.is_multiple_of(self.stride) {
            self.values.push(x);
            if self.values.len() >= 2 * AXIS_SAMPLE {
                let kept: Vec<f32> = self.values.iter().copied().step_by(2).collect();
                self.values = kept;
                self.stride *= 2;
            }
        }
        self.seen += 1;
    }

    /// The values kept.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// The smallest and largest value of the whole series (NaN ignored once a number came;
    /// (0, 0) for none).
    pub fn extremes(&self) -> (f32, f32) {
        self.extremes.unwrap_or((0.0, 0.0))
    }
}

/// The axis of a series of `values` (one per step), clipped when a short spike (an impulsive
/// start, a pressure pulse) would flatten the rest: from the 1st to the 99th percentile
/// (with `floor` as the bottom where given, and always including 0 when `zero`), with a 5 %
/// margin, when the full range is more than twice that; `None` (automatic) otherwise.
pub fn robust_axis(values: &[f32], floor: Option<f64>, zero: bool) -> Option<(f64, f64)> {
    let mut v: Vec<f32> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 100 {
        return None;
    }
    // The two order statistics and the extremes by selection, not a sort: this runs once
    // the run has finished, on the output thread, over every step (a sort was a visible
    // serial pause at the end of the run: `bench/results/README.md`, "robust axis").
    let at = |p: f64| ((v.len() - 1) as f64 * p) as usize;
    let (i01, i99) = (at(0.01), at(0.99));
    let (below, &mut q99, above) = v.select_nth_unstable_by(i99, f32::total_cmp);
    let max = above.iter().copied().fold(q99, f32::max);
    let (below, &mut q01, _) = below.select_nth_unstable_by(i01, f32::total_cmp);
    let min = below.iter().copied().fold(q01, f32::min);
    clipped_axis([min, q01, q99, max].map(f64::from), floor, zero)
}

/// [`robust_axis`] from the series' minimum, 1st and 99th percentiles and maximum.
fn clipped_axis([min, q01, q99, max]: [f64; 4], floor: Option<f64>, zero: bool) -> Option<(f64, f64)> {
    let mut lo = floor.unwrap_or(q01);
    let mut hi = q99;
    if zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    let full = max.max(hi) - min.min(lo);
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) || full <= 2.0 * (hi - lo) {
        return None;
    }
    let pad = 0.05 * (hi - lo);
    Some((if floor.is_some() { lo } else { lo - pad }, hi + pad))
}

/// The frame of the cable view around a bounding box (x min, x max, y min, y max): a margin
/// of 6 % of the larger side, and never thinner than a quarter of the width (a straight cable
/// at the start is a line).
pub fn frame_around(b: [f64; 4]) -> [f64; 4] {
    let (w, h) = (b[1] - b[0], b[3] - b[2]);
    let side = w.max(h).max(1e-6);
    let m = 0.06 * side;
    let (cy, hh) = (0.5 * (b[2] + b[3]), (0.5 * h).max(0.125 * w));
    [b[0] - m, b[1] + m, cy - hh - m, cy + hh + m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_sample_stays_bounded_thins_uniformly_and_keeps_the_extremes() {
        let mut a = AxisSample::default();
        let n = 10 * AXIS_SAMPLE as u64 + 7;
        for k in 0..n {
            a.push(if k == 12_345 { 1e6 } else { (k % 1000) as f32 });
        }
        assert!(a.values().len() < 2 * AXIS_SAMPLE, "{}", a.values().len());
        assert!(a.values().len() >= AXIS_SAMPLE / 2);
        // Every stride-th value from the first: the sample is the series at a uniform stride.
        let stride = a.stride as usize;
        assert!(a
            .values()
            .iter()
            .zip((0..n).step_by(stride))
            .all(|(&v, k)| v == if k == 12_345 { 1e6 } else { (k % 1000) as f32 }));
        assert_eq!(a.extremes(), (0.0, 1e6), "the spike is kept in the extremes even when thinned away");
        // Below the cap, every value.
        let mut b = AxisSample::default();
        (0..100).for_each(|k| b.push(k as f32));
        assert_eq!(b.values().len(), 100);
    }

    #[test]
    fn a_short_spike_is_clipped_and_a_steady_series_is_not() {
        // 1000 steps near 1.2 after a 10-step spike to 30 (the impulsive start).
        let mut v = vec![30.0f32; 10];
        v.extend((0..1000).map(|k| 1.2 + 0.01 * (k % 7) as f32));
        let (lo, hi) = robust_axis(&v, Some(0.45), false).unwrap();
        assert_eq!(lo, 0.45);
        assert!(hi > 1.2 && hi < 1.4, "{hi}");
        let steady: Vec<f32> = (0..1000).map(|k| 1.0 + (k as f32) * 1e-3).collect();
        assert_eq!(robust_axis(&steady, Some(0.45), false), None);
        assert_eq!(robust_axis(&v[..50], Some(0.45), false), None, "too few steps to tell");
    }

    #[test]
    fn the_selected_quantiles_give_the_axis_the_sort_gave() {
        // Spiky series of many lengths (both quantile indices land on every residue), with
        // repeated values, NaN and infinities mixed in, both signs, with and without floor;
        // the reference takes the order statistics from the sorted series.
        let mut rng = cablesim_core::rng::SplitMix64(7);
        let mut clipped = 0;
        for len in (100..700).step_by(7) {
            let v: Vec<f32> = (0..len)
                .map(|_| match rng.below(50) {
                    0 => f32::NAN,
                    1 => f32::INFINITY,
                    2 => 1e3 * rng.below(100) as f32,
                    3 => -5.0,
                    r => 1.0 + 0.01 * (r % 9) as f32 + 1e-4 * rng.below(10) as f32,
                })
                .collect();
            let mut sorted: Vec<f32> = v.iter().copied().filter(|x| x.is_finite()).collect();
            sorted.sort_unstable_by(f32::total_cmp);
            let q = |p: f64| f64::from(sorted[((sorted.len() - 1) as f64 * p) as usize]);
            let stats = [q(0.0), q(0.01), q(0.99), q(1.0)];
            for (floor, zero) in [(Some(0.45), false), (None, true), (None, false)] {
                let got = robust_axis(&v, floor, zero);
                let want = (sorted.len() >= 100).then(|| clipped_axis(stats, floor, zero)).flatten();
                assert_eq!(got, want, "{len} {floor:?} {zero}");
                clipped += usize::from(got.is_some());
            }
        }
        assert!(clipped > 100, "the spikes are clipped in most cases: {clipped}");
    }

    #[test]
    fn a_straight_cable_gets_a_frame_with_height() {
        let [x0, x1, y0, y1] = frame_around([-0.5, 0.5, 0.0, 0.0]);
        assert!(x0 < -0.5 && x1 > 0.5);
        assert!(y1 - y0 >= 0.25, "{y0} {y1}");
        assert!((y0 + y1).abs() < 1e-12, "centred on the cable");
    }

    #[test]
    fn the_views_follow_what_the_scene_logs() {
        let all = view_names(&Layout::new(true, true, true, 1e-3));
        let none = view_names(&Layout { end_work: false, ..Layout::new(false, false, false, 1e-3) });
        assert!(all.contains(&title::REFERENCE) && all.contains(&title::LOOPS) && all.contains(&title::ALL));
        for t in [title::REFERENCE, title::LOOPS, title::LOOPING, title::ALL, title::WORK] {
            assert!(!none.contains(&t), "{t}");
        }
        assert!(none.contains(&title::WORK_NO_ENDS) && none.contains(&title::STEP));
        let explicit = view_names(&Layout { solver: false, ..Layout::new(true, true, false, 1e-3) });
        for t in [title::ITERATIONS, title::FINAL, title::STEP, title::ALL] {
            assert!(!explicit.contains(&t), "an explicit scheme has no inner solver: {t}");
        }
    }
}
