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
//! The time series show the whole run on `step` and `time` (their time axis spans the whole
//! timeline instead of the viewer's default window around the cursor); legends sit where the curves are not (or are hidden for one series:
//! the view's title names it).  The per-iteration residuals live on the `inner` timeline only,
//! in a tab of their own, so that no view the `step`/`time` timelines drive draws 200,000
//! points.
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
use rerun::{AsComponents, RecordingStream, RecordingStreamBuilder, RecordingStreamResult, SerializedComponentBatch};

use crate::output::topics::APPLICATION_ID;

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
}

/// The names of the views of a layout, in order (for tests and the README).
pub fn view_names(l: &Layout) -> Vec<&'static str> {
    let mut v = vec!["Cable (y up)", "Stretch profile lam(S)", "Stretch lam min / max, lam = 0.5"];
    if l.loops {
        v.extend(["Loops alive", "Looping"]);
    }
    v.extend([
        "E_T (kinetic + strain)",
        "Work and dissipation",
        "Energy budget error / work done",
        "Inner iterations per step",
        "log10 final residual per step",
        "Step convergence: log10 residual / iteration",
    ]);
    if l.reference {
        v.push("L1 error against the reference");
    }
    v.push("Events");
    if l.residuals {
        v.push("All iterations: log10 residual (timeline inner)");
    }
    v
}

/// View properties gathered while the layout is built: (blueprint path, batches).
#[derive(Default)]
struct Props(Vec<(String, Vec<SerializedComponentBatch>)>);

impl Props {
    /// A view with its properties (archetype name, archetype).
    fn view(&mut self, v: impl Into<ContainerLike>, props: &[(&str, &dyn AsComponents)]) -> ContainerLike {
        let c = v.into();
        if let ContainerLike::View(view) = &c {
            for (name, a) in props {
                self.0.push((format!("{}/{name}", view.blueprint_path()), a.as_serialized_batches()));
            }
        }
        c
    }
}

fn axis_everything() -> bpa::TimeAxis {
    bpa::TimeAxis::new()
        .with_link(bpc::LinkAxis::Independent)
        .with_view_range(bpc::TimeRange(dt::TimeRange::EVERYTHING))
}

fn legend(corner: Option<bpc::Corner2D>) -> bpa::PlotLegend {
    match corner {
        Some(c) => bpa::PlotLegend::new().with_corner(c).with_visible(true),
        None => bpa::PlotLegend::new().with_visible(false),
    }
}

/// A time series over the whole run, legend in `corner` (hidden for `None`), y axis `range`.
fn series(
    p: &mut Props,
    name: &str,
    contents: &[&str],
    corner: Option<bpc::Corner2D>,
    range: Option<(f64, f64)>,
) -> ContainerLike {
    let v = TimeSeriesView::new(name).with_origin("/").with_contents(contents.iter().copied());
    let (axis, leg) = (axis_everything(), legend(corner));
    match range {
        Some((lo, hi)) => {
            let y = bpa::ScalarAxis::new().with_range(rerun::components::Range1D::new(lo, hi));
            p.view(v, &[("TimeAxis", &axis), ("PlotLegend", &leg), ("ScalarAxis", &y)])
        }
        None => p.view(v, &[("TimeAxis", &axis), ("PlotLegend", &leg)]),
    }
}

/// The layout as a blueprint, and the view properties to log with it.
fn build(l: &Layout) -> (Blueprint, Props) {
    use bpc::Corner2D::LeftTop;
    let mut p = Props::default();
    let [x0, x1, y0, y1] = l.frame;
    // The cable view's space is the root, where `cable` is mirrored (y up): the frame's y
    // range is the mirror of the paper's.
    let bounds = bpa::VisualBounds2D::new(bpc::VisualBounds2D(dt::Range2D {
        x_range: dt::Range1D([x0, x1]),
        y_range: dt::Range1D([-y1, -y0]),
    }));
    let cable = p.view(
        Spatial2DView::new(view_names(l)[0]).with_origin("/").with_contents(["/cable/**"]),
        &[("VisualBounds2D", &bounds)],
    );
    let profile = p.view(
        BarChartView::new("Stretch profile lam(S)").with_origin("/stretch/profile"),
        &[("PlotLegend", &legend(None))],
    );
    let mut log_tabs = vec![TextLogView::new("Events").with_origin("/events").into()];
    if l.residuals {
        log_tabs.push(series(
            &mut p,
            "All iterations: log10 residual (timeline inner)",
            &["/solver/log10_residual"],
            None,
            None,
        ));
    }
    let left = Vertical::new([cable, profile, Tabs::new(log_tabs).into()]).with_row_shares([3.2, 1.6, 1.2]);

    let stretch = series(
        &mut p,
        "Stretch lam min / max, lam = 0.5",
        &["/stretch/min", "/stretch/max", "/stretch/half"],
        Some(LeftTop),
        l.stretch_axis,
    );
    let mut stretch_row = vec![stretch];
    let mut shares = vec![2.0];
    if l.loops {
        stretch_row.push(series(&mut p, "Loops alive", &["/loops/count"], None, None));
        stretch_row.push(StateTimelineView::new("Looping").with_origin("/loops/state").into());
        shares.extend([1.0, 1.0]);
    }
    let energy = Horizontal::new([
        series(&mut p, "E_T (kinetic + strain)", &["/energy/E_T"], None, None),
        series(&mut p, "Work and dissipation", &["/energy/D", "/energy/W_p", "/energy/W_b"], Some(LeftTop), None),
        series(&mut p, "Energy budget error / work done", &["/energy/budget_relative"], None, None),
    ]);
    let solver = Horizontal::new([
        series(&mut p, "Inner iterations per step", &["/solver/iterations", "/solver/residual_evals"], Some(LeftTop), None),
        series(&mut p, "log10 final residual per step", &["/solver/log10_final_residual"], None, None),
        p.view(
            BarChartView::new("Step convergence: log10 residual / iteration").with_origin("/solver/convergence"),
            &[("PlotLegend", &legend(None))],
        ),
    ]);
    let mut right: Vec<ContainerLike> =
        vec![Horizontal::new(stretch_row).with_column_shares(shares).into(), energy.into(), solver.into()];
    let mut right_shares = vec![1.0, 1.0, 1.0];
    if l.reference {
        right.push(series(&mut p, "L1 error against the reference", &["/reference/l1_error"], None, None));
        right_shares.push(0.7);
    }
    let root = Horizontal::new([left.into(), Vertical::new(right).with_row_shares(right_shares).into()])
        .with_column_shares([1.0, 1.6]);
    let bp = Blueprint::new(root)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::new().with_state(bpc::PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(bpc::PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline("step")
                .with_state(bpc::PanelState::Collapsed),
        );
    (bp, p)
}

/// Sends the layout to the recording and activates it.  Call it once the recording has data
/// on the `step` timeline (the time panel names it; the viewer warns about a timeline it does
/// not know yet).
pub fn send(rec: &RecordingStream, l: &Layout) -> RecordingStreamResult<()> {
    let (bp, props) = build(l);
    // The SDK writes the layout into a blueprint store of its own; capture its messages, add
    // the view properties to the same store, then send them and the activation command.
    let (tmp, storage) = RecordingStreamBuilder::new(APPLICATION_ID).send_properties(false).memory()?;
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
    let Some(cmd) = activation else { return Ok(()) };
    let (bprec, bpstorage) = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(cmd.blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    bprec.set_time_sequence("blueprint", 0);
    for (path, batches) in props.0 {
        bprec.log_serialized_batches(path, false, batches)?;
    }
    msgs.extend(bpstorage.take().into_iter().filter(|m| matches!(m, LogMsg::ArrowMsg(..))));
    rec.send_blueprint(msgs, cmd);
    Ok(())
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
