//! Protobuf messages of the MCAP archive and their self-describing schemas (binary
//! `FileDescriptorSet`s embedded in the file, so any MCAP reader can decode them).
//!
//! Foxglove's `foxglove.SceneUpdate` and `foxglove.Log` keep Foxglove's field numbers
//! (fields the archive does not use are left out of the descriptors, which decoders accept);
//! the project's own messages (`cablesim.*`) hold plain numeric fields.
//!
//! The descriptors are in [`schema`]; its tests check every struct here against them.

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
    /// The outputs were flushed after this step (the run's wall-time cadence): a replay
    /// flushes its recording at the same steps, so it has the same chunks.
    #[prost(bool, tag = "19")]
    pub flushed: bool,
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

impl From<&cablesim_core::stepper::StepStats> for StepDiagnostics {
    fn from(st: &cablesim_core::stepper::StepStats) -> Self {
        let e = st.energy;
        StepDiagnostics {
            step: st.step,
            time: st.time,
            lambda_min: st.lambda_min,
            lambda_max: st.lambda_max,
            lambda_min_cell: st.lambda_min_cell as u32,
            kinetic: e.kinetic,
            elastic: e.elastic,
            total_energy: e.total,
            dissipated: e.dissipated,
            pressure_work: e.pressure_work,
            boundary_work: e.boundary_work,
            source_work: e.source_work,
            budget_error: e.budget_error,
            inner_iterations: st.inner_iterations,
            residual_evals: st.residual_evals,
            final_residual: st.final_residual,
            dt_star: st.dt_star.unwrap_or(0.0),
            loops: st.loops as u32,
            // A record's flag, not a figure of the step: set by the MCAP sink.
            flushed: false,
        }
    }
}

impl From<&cablesim_core::loops::LoopEvent> for LoopEvent {
    fn from(e: &cablesim_core::loops::LoopEvent) -> Self {
        LoopEvent {
            step: e.step,
            time: e.time,
            kind: match e.kind {
                cablesim_core::loops::LoopEventKind::Formed => 0,
                cablesim_core::loops::LoopEventKind::Closed => 1,
            },
            id: e.id,
            s_start: e.s_start,
            s_end: e.s_end,
            x: e.position[0],
            y: e.position[1],
            loops_now: e.loops_now as u32,
        }
    }
}

impl StepDiagnostics {
    /// Back to the step figures (the inverse of `From<&StepStats>`; a zero `dt_star` is
    /// no pseudo-time step).
    pub fn to_stats(&self) -> cablesim_core::stepper::StepStats {
        cablesim_core::stepper::StepStats {
            step: self.step,
            time: self.time,
            inner_iterations: self.inner_iterations,
            residual_evals: self.residual_evals,
            final_residual: self.final_residual,
            dt_star: (self.dt_star != 0.0).then_some(self.dt_star),
            lambda_min: self.lambda_min,
            lambda_min_cell: self.lambda_min_cell as usize,
            lambda_max: self.lambda_max,
            energy: cablesim_core::energy::EnergySnapshot {
                kinetic: self.kinetic,
                elastic: self.elastic,
                total: self.total_energy,
                dissipated: self.dissipated,
                pressure_work: self.pressure_work,
                boundary_work: self.boundary_work,
                source_work: self.source_work,
                budget_error: self.budget_error,
            },
            loops: self.loops as usize,
        }
    }
}

impl LoopEvent {
    /// Back to the library's event.
    pub fn to_event(&self) -> cablesim_core::loops::LoopEvent {
        cablesim_core::loops::LoopEvent {
            kind: if self.kind == 0 {
                cablesim_core::loops::LoopEventKind::Formed
            } else {
                cablesim_core::loops::LoopEventKind::Closed
            },
            id: self.id,
            step: self.step,
            time: self.time,
            s_start: self.s_start,
            s_end: self.s_end,
            position: [self.x, self.y],
            loops_now: self.loops_now as usize,
        }
    }
}

fn flat(v: &[cablesim_core::model::V2]) -> Vec<f64> {
    v.iter().flat_map(|q| [q.x, q.y]).collect()
}

fn powers_of(p: &cablesim_core::energy::Powers) -> Powers {
    Powers {
        kinetic: Some(p.kinetic),
        elastic: Some(p.elastic),
        dissipation: Some(p.dissipation),
        pressure: Some(p.pressure),
        boundary: Some(p.boundary),
        source: Some(p.source),
    }
}

fn energy_of(e: &cablesim_core::energy::EnergySnapshot) -> Energy {
    Energy {
        kinetic: Some(e.kinetic),
        elastic: Some(e.elastic),
        total: Some(e.total),
        dissipated: Some(e.dissipated),
        pressure_work: Some(e.pressure_work),
        boundary_work: Some(e.boundary_work),
        source_work: Some(e.source_work),
        budget_error: Some(e.budget_error),
    }
}

/// A number of the restart state, which every checkpoint writes.
fn num(v: Option<f64>, what: &str) -> Result<f64, String> {
    v.ok_or_else(|| format!("the restart state has no {what}"))
}

impl Powers {
    fn to_powers(&self) -> Result<cablesim_core::energy::Powers, String> {
        Ok(cablesim_core::energy::Powers {
            kinetic: num(self.kinetic, "kinetic power")?,
            elastic: num(self.elastic, "elastic power")?,
            dissipation: num(self.dissipation, "dissipation")?,
            pressure: num(self.pressure, "pressure power")?,
            boundary: num(self.boundary, "boundary power")?,
            source: num(self.source, "source power")?,
        })
    }
}

impl Energy {
    /// Back to the energies of a level (`None`: a number is missing).
    pub fn to_snapshot(&self) -> Result<cablesim_core::energy::EnergySnapshot, String> {
        Ok(cablesim_core::energy::EnergySnapshot {
            kinetic: num(self.kinetic, "kinetic energy")?,
            elastic: num(self.elastic, "elastic energy")?,
            total: num(self.total, "total energy")?,
            dissipated: num(self.dissipated, "dissipated energy")?,
            pressure_work: num(self.pressure_work, "pressure work")?,
            boundary_work: num(self.boundary_work, "boundary work")?,
            source_work: num(self.source_work, "source work")?,
            budget_error: num(self.budget_error, "budget error")?,
        })
    }
}

impl From<&cablesim_core::stepper::Restart> for RestartState {
    fn from(r: &cablesim_core::stepper::Restart) -> Self {
        let (acceleration, acceleration_prev) =
            r.acceleration.as_ref().map(|(a, b)| (flat(a), flat(b))).unwrap_or_default();
        let (lmin, at, lmax) = r.stretch_range;
        let loops = r.loops.as_ref();
        RestartState {
            acceleration,
            acceleration_prev,
            generalized_alpha: r.acceleration.is_some(),
            e0: Some(r.budget.e0),
            prev: Some(powers_of(&r.budget.prev)),
            prev2: r.budget.prev2.as_ref().map(powers_of),
            energy: Some(energy_of(&r.budget.snap)),
            initial_energy: Some(energy_of(&r.initial_energy)),
            loops_on: loops.is_some(),
            live_loops: loops
                .map(|l| {
                    l.live
                        .iter()
                        .map(|(id, c)| LiveLoop {
                            id: *id,
                            seg_a: c.seg_a as u32,
                            seg_b: c.seg_b as u32,
                            s_start: Some(c.s_start),
                            s_end: Some(c.s_end),
                            x: Some(c.position[0]),
                            y: Some(c.position[1]),
                        })
                        .collect()
                })
                .unwrap_or_default(),
            next_loop_id: loops.map_or(0, |l| l.next_id),
            loops: loops
                .map(|l| {
                    l.records
                        .iter()
                        .map(|r| LoopLife {
                            id: r.id,
                            formed_step: r.formed_step,
                            formed_time: Some(r.formed_time),
                            closed: r.closed_step.is_some(),
                            closed_step: r.closed_step.unwrap_or(0),
                            closed_time: r.closed_time,
                            s_start: Some(r.s_start),
                            s_end: Some(r.s_end),
                            x: Some(r.position[0]),
                            y: Some(r.position[1]),
                            max_s_length: Some(r.max_s_length),
                            max_area: Some(r.max_area),
                            min_stretch: Some(r.min_stretch),
                        })
                        .collect()
                })
                .unwrap_or_default(),
            has_last: r.last.is_some(),
            lambda_min: Some(lmin),
            lambda_min_cell: at as u32,
            lambda_max: Some(lmax),
            total_residual_evals: r.total_residual_evals,
            total_inner_iterations: r.total_inner_iterations,
            last_inner_iterations: r.last.map_or(0, |l| l.inner_iterations),
            last_residual_evals: r.last.map_or(0, |l| l.residual_evals),
            last_final_residual: r.last.map(|l| l.final_residual),
            last_dt_star: r.last.and_then(|l| l.dt_star),
            jacobian_level: r.jacobian.as_ref().map(|j| j.level),
            jacobian_iterate: r.jacobian.as_ref().map_or_else(Vec::new, |j| flat(&j.iterate)),
        }
    }
}

impl RestartState {
    /// Back to the stepper's restart state at `step` of a run with time step `dt` (the
    /// inverse of `From<&Restart>`); the stepper checks what it depends on when it is
    /// restored.  An error names a missing or malformed part.
    pub fn to_restart(&self, step: u64, dt: f64) -> Result<cablesim_core::stepper::Restart, String> {
        use cablesim_core::model::V2;
        let pairs = |v: &[f64], what: &str| -> Result<Vec<V2>, String> {
            if v.len() % 2 == 1 {
                return Err(format!("{what} has an odd number of values ({})", v.len()));
            }
            Ok(v.chunks_exact(2).map(|p| V2::new(p[0], p[1])).collect())
        };
        let missing = |what: &str| format!("the restart state has no {what}");
        let acceleration = if self.generalized_alpha {
            Some((
                pairs(&self.acceleration, "acceleration")?,
                pairs(&self.acceleration_prev, "acceleration_prev")?,
            ))
        } else {
            None
        };
        let loops = if self.loops_on {
            let mut live = Vec::with_capacity(self.live_loops.len());
            for l in &self.live_loops {
                let c = cablesim_core::loops::Crossing {
                    seg_a: l.seg_a as usize,
                    seg_b: l.seg_b as usize,
                    s_start: num(l.s_start, "loop s_start")?,
                    s_end: num(l.s_end, "loop s_end")?,
                    position: [num(l.x, "loop x")?, num(l.y, "loop y")?],
                };
                live.push((l.id, c));
            }
            let mut records = Vec::with_capacity(self.loops.len());
            for r in &self.loops {
                records.push(cablesim_core::loops::LoopRecord {
                    id: r.id,
                    formed_step: r.formed_step,
                    formed_time: num(r.formed_time, "loop formed_time")?,
                    closed_step: r.closed.then_some(r.closed_step),
                    closed_time: if r.closed { Some(num(r.closed_time, "loop closed_time")?) } else { None },
                    s_start: num(r.s_start, "loop s_start")?,
                    s_end: num(r.s_end, "loop s_end")?,
                    position: [num(r.x, "loop x")?, num(r.y, "loop y")?],
                    max_s_length: num(r.max_s_length, "loop max_s_length")?,
                    max_area: num(r.max_area, "loop max_area")?,
                    min_stretch: num(r.min_stretch, "loop min_stretch")?,
                });
            }
            Some(cablesim_core::loops::LoopState { live, next_id: self.next_loop_id, records })
        } else {
            None
        };
        let snap = self.energy.as_ref().ok_or_else(|| missing("energies"))?.to_snapshot()?;
        let range = (
            num(self.lambda_min, "lambda_min")?,
            self.lambda_min_cell as usize,
            num(self.lambda_max, "lambda_max")?,
        );
        // The last step's figures: its energies and stretch range are the level's.
        let last = if self.has_last {
            Some(cablesim_core::stepper::StepStats {
                step,
                time: step as f64 * dt,
                inner_iterations: self.last_inner_iterations,
                residual_evals: self.last_residual_evals,
                final_residual: num(self.last_final_residual, "last final residual")?,
                dt_star: self.last_dt_star,
                lambda_min: range.0,
                lambda_min_cell: range.1,
                lambda_max: range.2,
                energy: snap,
                loops: loops.as_ref().map_or(0, |l| l.live.len()),
            })
        } else {
            None
        };
        Ok(cablesim_core::stepper::Restart {
            step,
            acceleration,
            budget: cablesim_core::energy::EnergyBudget {
                e0: num(self.e0, "e0")?,
                prev: self.prev.as_ref().ok_or_else(|| missing("powers"))?.to_powers()?,
                prev2: self.prev2.as_ref().map(Powers::to_powers).transpose()?,
                snap,
            },
            initial_energy: self
                .initial_energy
                .as_ref()
                .ok_or_else(|| missing("initial energies"))?
                .to_snapshot()?,
            loops,
            last,
            stretch_range: range,
            total_residual_evals: self.total_residual_evals,
            total_inner_iterations: self.total_inner_iterations,
            jacobian: match self.jacobian_level {
                Some(level) => Some(cablesim_core::inner::newton::JacobianBase {
                    level,
                    iterate: pairs(&self.jacobian_iterate, "jacobian_iterate")?,
                }),
                None if !self.jacobian_iterate.is_empty() => {
                    return Err(missing("level of its Newton matrix"))
                }
                None => None,
            },
        })
    }
}
