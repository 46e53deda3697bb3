//! Protobuf messages of the MCAP archive and their self-describing schemas (binary
//! `FileDescriptorSet`s embedded in the file, so any MCAP reader can decode them).
//!
//! Foxglove's `foxglove.SceneUpdate` and `foxglove.Log` keep Foxglove's field numbers
//! (fields the archive does not use are left out of the descriptors, which decoders accept);
//! the project's own messages (`cablesim.*`) hold plain numeric fields.
//!
//! The descriptors are in [`schema`]; its tests check every struct here against them.

mod convert;
pub mod scene;
pub mod schema;

pub use schema::{cablesim_schema, log_schema, scene_update_schema};

/// `foxglove.Point3`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Point3 {
    /// x, lengths in L.
    #[prost(double, tag = "1")]
    pub x: f64,
    /// y.
    #[prost(double, tag = "2")]
    pub y: f64,
    /// z (0: the cable is planar).
    #[prost(double, tag = "3")]
    pub z: f64,
}

/// `foxglove.Color` (components in 0..1).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Color {
    /// Red, 0..1.
    #[prost(double, tag = "1")]
    pub r: f64,
    /// Green, 0..1.
    #[prost(double, tag = "2")]
    pub g: f64,
    /// Blue, 0..1.
    #[prost(double, tag = "3")]
    pub b: f64,
    /// Opacity, 0..1.
    #[prost(double, tag = "4")]
    pub a: f64,
}

/// `foxglove.LinePrimitive` (type 0 = LINE_STRIP).
#[derive(Clone, PartialEq, prost::Message)]
pub struct LinePrimitive {
    /// The primitive's kind: 0, a line strip (the only one written).
    #[prost(int32, tag = "1")]
    pub r#type: i32,
    /// Line width, px.
    #[prost(double, tag = "3")]
    pub thickness: f64,
    /// The width is in screen pixels (true).
    #[prost(bool, tag = "4")]
    pub scale_invariant: bool,
    /// The nodes, in order along the cable.
    #[prost(message, repeated, tag = "5")]
    pub points: Vec<Point3>,
    /// Grey: the colour where a point has none (every point has its own).
    #[prost(message, optional, tag = "6")]
    pub color: Option<Color>,
    /// One colour per node: the stretch colour map, loops in yellow.
    #[prost(message, repeated, tag = "7")]
    pub colors: Vec<Color>,
}

/// `foxglove.SceneEntity`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SceneEntity {
    /// The log time, as a timestamp.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<prost_types::Timestamp>,
    /// The frame (`cable`).
    #[prost(string, tag = "2")]
    pub frame_id: String,
    /// The entity (`cable`).
    #[prost(string, tag = "3")]
    pub id: String,
    /// Unset: until replaced by the next shape.
    #[prost(message, optional, tag = "4")]
    pub lifetime: Option<prost_types::Duration>,
    /// False.
    #[prost(bool, tag = "5")]
    pub frame_locked: bool,
    /// One line strip: the cable.
    #[prost(message, repeated, tag = "11")]
    pub lines: Vec<LinePrimitive>,
}

/// `foxglove.SceneUpdate`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SceneUpdate {
    /// One entity, the cable.
    #[prost(message, repeated, tag = "2")]
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.Log` (level: 0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Log {
    /// The log time, as a timestamp.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<prost_types::Timestamp>,
    /// 2 info (a completed run), 3 warning (a loop event, an interrupted run), 4 error (a diverged or output-failed run).
    #[prost(int32, tag = "2")]
    pub level: i32,
    /// The text: a loop event, or the run's last line (format 1 reads the outcome from it).
    #[prost(string, tag = "3")]
    pub message: String,
    /// `cablesim` for the outcome entry, `cablesim.loops` for loop events.
    #[prost(string, tag = "4")]
    pub name: String,
    /// Empty.
    #[prost(string, tag = "5")]
    pub file: String,
    /// 0.
    #[prost(fixed32, tag = "6")]
    pub line: u32,
}

/// `cablesim.CableState`: the full state of a logged step in double precision, with the
/// three older levels the 5-level scheme needs to restart exactly.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CableState {
    /// Step number (0: the initial level).
    #[prost(uint64, tag = "1")]
    pub step: u64,
    /// Simulated time t = step dt.
    #[prost(double, tag = "2")]
    pub time: f64,
    /// Node x positions, N + 1 values.
    #[prost(double, repeated, tag = "3")]
    pub x: Vec<f64>,
    /// Node y positions, N + 1 values.
    #[prost(double, repeated, tag = "4")]
    pub y: Vec<f64>,
    /// Node x velocities, N + 1 values.
    #[prost(double, repeated, tag = "5")]
    pub vx: Vec<f64>,
    /// Node y velocities, N + 1 values.
    #[prost(double, repeated, tag = "6")]
    pub vy: Vec<f64>,
    /// Stretch lambda of each cell, N values.
    #[prost(double, repeated, tag = "7")]
    pub stretch: Vec<f64>,
    /// Levels n-1, n-2, n-3, each as x0, y0, x1, y1, ...
    #[prost(double, repeated, tag = "8")]
    pub history: Vec<f64>,
    /// The step size.
    #[prost(double, tag = "9")]
    pub dt: f64,
    /// Live loops as node ranges: first, last, first, last, ... (the loop's own nodes).
    #[prost(uint32, repeated, tag = "10")]
    pub loop_ranges: Vec<u32>,
    /// L1 profile error against the scene's reference at this step (0 where the scene has
    /// no reference; checkpoints carry 0).
    #[prost(double, tag = "11")]
    pub reference_l1: f64,
    /// Checkpoints only: the rest of the stepper's state, so `cablesim resume` continues the
    /// run bit for bit.
    #[prost(message, optional, tag = "12")]
    pub restart: Option<RestartState>,
}

/// `cablesim.Powers`: energies and rates of one level (the budget's quadrature nodes).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Powers {
    /// Kinetic energy of the interior nodes.
    #[prost(double, optional, tag = "1")]
    pub kinetic: Option<f64>,
    /// Strain energy.
    #[prost(double, optional, tag = "2")]
    pub elastic: Option<f64>,
    /// Viscous dissipation rate (>= 0).
    #[prost(double, optional, tag = "3")]
    pub dissipation: Option<f64>,
    /// Power of the follower pressure.
    #[prost(double, optional, tag = "4")]
    pub pressure: Option<f64>,
    /// Power of the prescribed ends.
    #[prost(double, optional, tag = "5")]
    pub boundary: Option<f64>,
    /// Power of body forces.
    #[prost(double, optional, tag = "6")]
    pub source: Option<f64>,
}

/// `cablesim.Energy`: the energies and accumulated budget terms of one level.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Energy {
    /// Kinetic energy.
    #[prost(double, optional, tag = "1")]
    pub kinetic: Option<f64>,
    /// Strain energy.
    #[prost(double, optional, tag = "2")]
    pub elastic: Option<f64>,
    /// E_T = kinetic + strain energy.
    #[prost(double, optional, tag = "3")]
    pub total: Option<f64>,
    /// Viscous dissipation D so far.
    #[prost(double, optional, tag = "4")]
    pub dissipated: Option<f64>,
    /// Pressure work W_p so far.
    #[prost(double, optional, tag = "5")]
    pub pressure_work: Option<f64>,
    /// Work of the prescribed ends W_b so far.
    #[prost(double, optional, tag = "6")]
    pub boundary_work: Option<f64>,
    /// Work of body forces W_s so far.
    #[prost(double, optional, tag = "7")]
    pub source_work: Option<f64>,
    /// E_T + D - W_p - W_b - W_s - E_T(0).
    #[prost(double, optional, tag = "8")]
    pub budget_error: Option<f64>,
}

/// `cablesim.LiveLoop`: a loop alive at a checkpoint, with the crossing that closes it.
#[derive(Clone, PartialEq, prost::Message)]
pub struct LiveLoop {
    /// The loop's id.
    #[prost(uint32, tag = "1")]
    pub id: u32,
    /// First crossing segment (cell index).
    #[prost(uint32, tag = "2")]
    pub seg_a: u32,
    /// Second crossing segment.
    #[prost(uint32, tag = "3")]
    pub seg_b: u32,
    /// Material coordinate of the crossing on the first strand.
    #[prost(double, optional, tag = "4")]
    pub s_start: Option<f64>,
    /// On the second strand.
    #[prost(double, optional, tag = "5")]
    pub s_end: Option<f64>,
    /// Crossing point x.
    #[prost(double, optional, tag = "6")]
    pub x: Option<f64>,
    /// Crossing point y.
    #[prost(double, optional, tag = "7")]
    pub y: Option<f64>,
}

/// `cablesim.LoopLife`: one loop's record so far.
#[derive(Clone, PartialEq, prost::Message)]
pub struct LoopLife {
    /// The loop's id.
    #[prost(uint32, tag = "1")]
    pub id: u32,
    /// Step at which it formed.
    #[prost(uint64, tag = "2")]
    pub formed_step: u64,
    /// Time at which it formed.
    #[prost(double, optional, tag = "3")]
    pub formed_time: Option<f64>,
    /// It has closed.
    #[prost(bool, tag = "4")]
    pub closed: bool,
    /// Step at which it closed (if closed).
    #[prost(uint64, tag = "5")]
    pub closed_step: u64,
    /// Time at which it closed (if closed).
    #[prost(double, optional, tag = "6")]
    pub closed_time: Option<f64>,
    /// Material range at formation: start.
    #[prost(double, optional, tag = "7")]
    pub s_start: Option<f64>,
    /// Material range at formation: end.
    #[prost(double, optional, tag = "8")]
    pub s_end: Option<f64>,
    /// Crossing point at formation, x.
    #[prost(double, optional, tag = "9")]
    pub x: Option<f64>,
    /// Crossing point at formation, y.
    #[prost(double, optional, tag = "10")]
    pub y: Option<f64>,
    /// Largest material length s_end - s_start over its life.
    #[prost(double, optional, tag = "11")]
    pub max_s_length: Option<f64>,
    /// Largest enclosed area over its life.
    #[prost(double, optional, tag = "12")]
    pub max_area: Option<f64>,
    /// Smallest stretch inside the loop over its life.
    #[prost(double, optional, tag = "13")]
    pub min_stretch: Option<f64>,
    /// The loop present at its formation whose material range it overlapped (absent: a
    /// distinct loop; archives before this field read as distinct).
    #[prost(uint32, optional, tag = "14")]
    pub parent: Option<u32>,
}

/// `cablesim.RestartState`: what a checkpoint carries besides the levels, velocities and
/// stretches (see `core::stepper::Restart`).  Its numbers are written with explicit presence
/// (`optional`): a proto3 scalar equal to zero is not written, and `-0.0` would come back as
/// `+0.0`; here every bit comes back.
#[derive(Clone, PartialEq, prost::Message)]
pub struct RestartState {
    /// Generalized-alpha only: accelerations of the newest level, x0, y0, x1, y1, ...
    #[prost(double, repeated, tag = "1")]
    pub acceleration: Vec<f64>,
    /// Generalized-alpha only: accelerations of the level before.
    #[prost(double, repeated, tag = "2")]
    pub acceleration_prev: Vec<f64>,
    /// The accelerations above are generalized-alpha's (or the leapfrog's).
    #[prost(bool, tag = "3")]
    pub generalized_alpha: bool,
    /// The budget: E_T(0), the powers of the newest two levels, the newest level's energies.
    #[prost(double, optional, tag = "4")]
    pub e0: Option<f64>,
    /// Powers of the newest level.
    #[prost(message, optional, tag = "5")]
    pub prev: Option<Powers>,
    /// Powers of the level before.
    #[prost(message, optional, tag = "6")]
    pub prev2: Option<Powers>,
    /// The newest level's energies and budget terms.
    #[prost(message, optional, tag = "7")]
    pub energy: Option<Energy>,
    /// The initial level's energies.
    #[prost(message, optional, tag = "8")]
    pub initial_energy: Option<Energy>,
    /// Loop detection on.
    #[prost(bool, tag = "9")]
    pub loops_on: bool,
    /// The loops alive at this level.
    #[prost(message, repeated, tag = "10")]
    pub live_loops: Vec<LiveLoop>,
    /// The id the next loop gets.
    #[prost(uint32, tag = "11")]
    pub next_loop_id: u32,
    /// Every loop so far, alive or closed.
    #[prost(message, repeated, tag = "12")]
    pub loops: Vec<LoopLife>,
    /// The last step took place (false at the initial level); its figures besides the
    /// stretch range and the energies (which are the level's, above) follow.
    #[prost(bool, tag = "13")]
    pub has_last: bool,
    /// The last step's smallest stretch.
    #[prost(double, optional, tag = "14")]
    pub lambda_min: Option<f64>,
    /// Its cell.
    #[prost(uint32, tag = "15")]
    pub lambda_min_cell: u32,
    /// The last step's largest stretch.
    #[prost(double, optional, tag = "16")]
    pub lambda_max: Option<f64>,
    /// Residual evaluations so far.
    #[prost(uint64, tag = "17")]
    pub total_residual_evals: u64,
    /// Inner iterations so far.
    #[prost(uint64, tag = "18")]
    pub total_inner_iterations: u64,
    /// The last step's inner iterations.
    #[prost(uint32, tag = "19")]
    pub last_inner_iterations: u32,
    /// The last step's residual evaluations.
    #[prost(uint32, tag = "20")]
    pub last_residual_evals: u32,
    /// The last step's final residual.
    #[prost(double, optional, tag = "21")]
    pub last_final_residual: Option<f64>,
    /// RK only: the last step's pseudo-time step.
    #[prost(double, optional, tag = "22")]
    pub last_dt_star: Option<f64>,
    /// A lagged Newton iteration's stored matrix: the level whose solve made it (absent:
    /// none is stored) and the iterate it was made at (x, y per node).
    #[prost(uint64, optional, tag = "23")]
    pub jacobian_level: Option<u64>,
    /// The iterate the stored matrix was made at, x, y per node.
    #[prost(double, repeated, tag = "24")]
    pub jacobian_iterate: Vec<f64>,
    /// The paper's scheme: the fourth backward difference of the newest level, x, y per node
    /// (what the next step's error estimate differences); empty when not known.
    #[prost(double, repeated, tag = "25")]
    pub fourth_difference: Vec<f64>,
    /// The last step's local error estimate (absent: none).
    #[prost(double, optional, tag = "26")]
    pub last_error_estimate: Option<f64>,
    /// An adaptive run's step controller (absent: fixed steps).
    #[prost(message, optional, tag = "27")]
    pub controller: Option<Controller>,
    /// The time the stored Newton matrix's loads were taken at (absent in archives written
    /// before adaptive steps: the level's time at the fixed step).
    #[prost(double, optional, tag = "28")]
    pub jacobian_time: Option<f64>,
    /// The last step's rejected attempts.
    #[prost(uint32, tag = "29")]
    pub last_rejected: u32,
}

/// `cablesim.Controller`: an adaptive run's step controller at a checkpoint.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Controller {
    /// Time of the level.
    #[prost(double, optional, tag = "1")]
    pub time: Option<f64>,
    /// The step proposed next.
    #[prost(double, optional, tag = "2")]
    pub dt_next: Option<f64>,
    /// The last accepted step (0 before the first).
    #[prost(double, optional, tag = "3")]
    pub dt_last: Option<f64>,
    /// The last accepted step's estimate over the tolerance.
    #[prost(double, optional, tag = "4")]
    pub ratio_last: Option<f64>,
    /// Steps to keep before the next change (the paper's scheme).
    #[prost(uint32, tag = "5")]
    pub hold: u32,
    /// Steps rejected so far.
    #[prost(uint64, tag = "6")]
    pub rejected: u64,
}

/// `cablesim.StepDiagnostics`: every step's figures.
#[derive(Clone, PartialEq, prost::Message)]
pub struct StepDiagnostics {
    /// Step number.
    #[prost(uint64, tag = "1")]
    pub step: u64,
    /// Simulated time.
    #[prost(double, tag = "2")]
    pub time: f64,
    /// Smallest stretch of the level.
    #[prost(double, tag = "3")]
    pub lambda_min: f64,
    /// Largest stretch of the level.
    #[prost(double, tag = "4")]
    pub lambda_max: f64,
    /// The cell of the smallest stretch.
    #[prost(uint32, tag = "5")]
    pub lambda_min_cell: u32,
    /// Kinetic energy.
    #[prost(double, tag = "6")]
    pub kinetic: f64,
    /// Strain energy.
    #[prost(double, tag = "7")]
    pub elastic: f64,
    /// E_T.
    #[prost(double, tag = "8")]
    pub total_energy: f64,
    /// Viscous dissipation D so far.
    #[prost(double, tag = "9")]
    pub dissipated: f64,
    /// Pressure work W_p so far.
    #[prost(double, tag = "10")]
    pub pressure_work: f64,
    /// Work of the prescribed ends W_b so far.
    #[prost(double, tag = "11")]
    pub boundary_work: f64,
    /// Work of body forces W_s so far.
    #[prost(double, tag = "12")]
    pub source_work: f64,
    /// E_T + D - W_p - W_b - W_s - E_T(0).
    #[prost(double, tag = "13")]
    pub budget_error: f64,
    /// Inner iterations of the step (0: the explicit scheme).
    #[prost(uint32, tag = "14")]
    pub inner_iterations: u32,
    /// Residual evaluations of the step.
    #[prost(uint32, tag = "15")]
    pub residual_evals: u32,
    /// The position-equivalent residual the step stopped at.
    #[prost(double, tag = "16")]
    pub final_residual: f64,
    /// The RK pseudo-time step (0 for Newton and the leapfrog).
    #[prost(double, tag = "17")]
    pub dt_star: f64,
    /// Loops alive after the step.
    #[prost(uint32, tag = "18")]
    pub loops: u32,
    /// Archives of earlier builds: the outputs were flushed after this step (the run's
    /// wall-time cadence) and a checkpoint was archived with it.  Always false now: where
    /// the flushes fall depends on the machine's speed and is not archived.
    #[prost(bool, tag = "19")]
    pub flushed: bool,
    /// An estimate of the step's local error in the positions, the largest over the nodes,
    /// cable lengths (NaN: the step has none, the paper's first step from given levels;
    /// absent in archives written before the estimate).
    #[prost(double, optional, tag = "20")]
    pub error_estimate: Option<f64>,
    /// The step's size (absent in archives written before adaptive steps: the scene's dt).
    #[prost(double, optional, tag = "21")]
    pub dt: Option<f64>,
    /// Attempts of the step rejected before it was accepted (adaptive steps).
    #[prost(uint32, tag = "22")]
    pub rejected: u32,
}

/// `cablesim.InnerResidual`: one inner iteration (iteration 0 is the predictor).
#[derive(Clone, PartialEq, prost::Message)]
pub struct InnerResidual {
    /// Step number.
    #[prost(uint64, tag = "1")]
    pub step: u64,
    /// Simulated time of the step.
    #[prost(double, tag = "2")]
    pub time: f64,
    /// Inner iteration, from 1.
    #[prost(uint32, tag = "3")]
    pub iteration: u32,
    /// The position-equivalent residual after it.
    #[prost(double, tag = "4")]
    pub residual: f64,
}

/// `cablesim.LoopEvent`: a loop formed (kind 0) or closed (kind 1).
#[derive(Clone, PartialEq, prost::Message)]
pub struct LoopEvent {
    /// Step of the event.
    #[prost(uint64, tag = "1")]
    pub step: u64,
    /// Its time.
    #[prost(double, tag = "2")]
    pub time: f64,
    /// 0 formed, 1 closed.
    #[prost(uint32, tag = "3")]
    pub kind: u32,
    /// The loop's id.
    #[prost(uint32, tag = "4")]
    pub id: u32,
    /// Material coordinate of the crossing on the first strand.
    #[prost(double, tag = "5")]
    pub s_start: f64,
    /// On the second strand.
    #[prost(double, tag = "6")]
    pub s_end: f64,
    /// Crossing point x.
    #[prost(double, tag = "7")]
    pub x: f64,
    /// Crossing point y.
    #[prost(double, tag = "8")]
    pub y: f64,
    /// Loops alive after the event.
    #[prost(uint32, tag = "9")]
    pub loops_now: u32,
}
