//! Protobuf messages of the MCAP archive and their self-describing schemas (binary
//! `FileDescriptorSet`s embedded in the file, so any MCAP reader can decode them).
//!
//! Foxglove's `foxglove.SceneUpdate` and `foxglove.Log` keep Foxglove's field numbers
//! (fields the archive does not use are left out of the descriptors, which decoders accept);
//! the project's own messages (`cablesim.*`) hold plain numeric fields.
//!
//! The descriptors are in [`schema`]; its tests check every struct here against them.

pub mod schema;

pub use schema::{cablesim_schema, log_schema, scene_update_schema};

/// `foxglove.Point3`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Point3 {
    #[prost(double, tag = "1")]
    pub x: f64,
    #[prost(double, tag = "2")]
    pub y: f64,
    #[prost(double, tag = "3")]
    pub z: f64,
}

/// `foxglove.Color` (components in 0..1).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Color {
    #[prost(double, tag = "1")]
    pub r: f64,
    #[prost(double, tag = "2")]
    pub g: f64,
    #[prost(double, tag = "3")]
    pub b: f64,
    #[prost(double, tag = "4")]
    pub a: f64,
}

/// `foxglove.LinePrimitive` (type 0 = LINE_STRIP).
#[derive(Clone, PartialEq, prost::Message)]
pub struct LinePrimitive {
    #[prost(int32, tag = "1")]
    pub r#type: i32,
    #[prost(double, tag = "3")]
    pub thickness: f64,
    #[prost(bool, tag = "4")]
    pub scale_invariant: bool,
    #[prost(message, repeated, tag = "5")]
    pub points: Vec<Point3>,
    #[prost(message, optional, tag = "6")]
    pub color: Option<Color>,
    #[prost(message, repeated, tag = "7")]
    pub colors: Vec<Color>,
}

/// `foxglove.SceneEntity`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SceneEntity {
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<prost_types::Timestamp>,
    #[prost(string, tag = "2")]
    pub frame_id: String,
    #[prost(string, tag = "3")]
    pub id: String,
    #[prost(message, optional, tag = "4")]
    pub lifetime: Option<prost_types::Duration>,
    #[prost(bool, tag = "5")]
    pub frame_locked: bool,
    #[prost(message, repeated, tag = "11")]
    pub lines: Vec<LinePrimitive>,
}

/// `foxglove.SceneUpdate`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct SceneUpdate {
    #[prost(message, repeated, tag = "2")]
    pub entities: Vec<SceneEntity>,
}

/// `foxglove.Log` (level: 0 unknown, 1 debug, 2 info, 3 warning, 4 error, 5 fatal).
#[derive(Clone, PartialEq, prost::Message)]
pub struct Log {
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<prost_types::Timestamp>,
    #[prost(int32, tag = "2")]
    pub level: i32,
    #[prost(string, tag = "3")]
    pub message: String,
    #[prost(string, tag = "4")]
    pub name: String,
    #[prost(string, tag = "5")]
    pub file: String,
    #[prost(fixed32, tag = "6")]
    pub line: u32,
}

/// `cablesim.CableState`: the full state of a logged step in double precision, with the
/// three older levels the 5-level scheme needs to restart exactly.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CableState {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time: f64,
    #[prost(double, repeated, tag = "3")]
    pub x: Vec<f64>,
    #[prost(double, repeated, tag = "4")]
    pub y: Vec<f64>,
    #[prost(double, repeated, tag = "5")]
    pub vx: Vec<f64>,
    #[prost(double, repeated, tag = "6")]
    pub vy: Vec<f64>,
    #[prost(double, repeated, tag = "7")]
    pub stretch: Vec<f64>,
    /// Levels n-1, n-2, n-3, each as x0, y0, x1, y1, ...
    #[prost(double, repeated, tag = "8")]
    pub history: Vec<f64>,
    #[prost(double, tag = "9")]
    pub dt: f64,
    /// Live loops as node ranges: first, last, first, last, ... (the loop's own nodes).
    #[prost(uint32, repeated, tag = "10")]
    pub loop_ranges: Vec<u32>,
    /// L1 profile error against the scene's reference at this step (0 where the scene has
    /// no reference; checkpoints carry 0).
    #[prost(double, tag = "11")]
    pub reference_l1: f64,
}

/// `cablesim.StepDiagnostics`: every step's figures.
#[derive(Clone, PartialEq, prost::Message)]
pub struct StepDiagnostics {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time: f64,
    #[prost(double, tag = "3")]
    pub lambda_min: f64,
    #[prost(double, tag = "4")]
    pub lambda_max: f64,
    #[prost(uint32, tag = "5")]
    pub lambda_min_cell: u32,
    #[prost(double, tag = "6")]
    pub kinetic: f64,
    #[prost(double, tag = "7")]
    pub elastic: f64,
    #[prost(double, tag = "8")]
    pub total_energy: f64,
    #[prost(double, tag = "9")]
    pub dissipated: f64,
    #[prost(double, tag = "10")]
    pub pressure_work: f64,
    #[prost(double, tag = "11")]
    pub boundary_work: f64,
    #[prost(double, tag = "12")]
    pub source_work: f64,
    #[prost(double, tag = "13")]
    pub budget_error: f64,
    #[prost(uint32, tag = "14")]
    pub inner_iterations: u32,
    #[prost(uint32, tag = "15")]
    pub residual_evals: u32,
    #[prost(double, tag = "16")]
    pub final_residual: f64,
    #[prost(double, tag = "17")]
    pub dt_star: f64,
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
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time: f64,
    #[prost(uint32, tag = "3")]
    pub iteration: u32,
    #[prost(double, tag = "4")]
    pub residual: f64,
}

/// `cablesim.LoopEvent`: a loop formed (kind 0) or closed (kind 1).
#[derive(Clone, PartialEq, prost::Message)]
pub struct LoopEvent {
    #[prost(uint64, tag = "1")]
    pub step: u64,
    #[prost(double, tag = "2")]
    pub time: f64,
    #[prost(uint32, tag = "3")]
    pub kind: u32,
    #[prost(uint32, tag = "4")]
    pub id: u32,
    #[prost(double, tag = "5")]
    pub s_start: f64,
    #[prost(double, tag = "6")]
    pub s_end: f64,
    #[prost(double, tag = "7")]
    pub x: f64,
    #[prost(double, tag = "8")]
    pub y: f64,
    #[prost(uint32, tag = "9")]
    pub loops_now: u32,
}

impl From<&crate::core::stepper::StepStats> for StepDiagnostics {
    fn from(st: &crate::core::stepper::StepStats) -> Self {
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

impl From<&crate::core::loops::LoopEvent> for LoopEvent {
    fn from(e: &crate::core::loops::LoopEvent) -> Self {
        LoopEvent {
            step: e.step,
            time: e.time,
            kind: match e.kind {
                crate::core::loops::LoopEventKind::Formed => 0,
                crate::core::loops::LoopEventKind::Closed => 1,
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
    pub fn to_stats(&self) -> crate::core::stepper::StepStats {
        crate::core::stepper::StepStats {
            step: self.step,
            time: self.time,
            inner_iterations: self.inner_iterations,
            residual_evals: self.residual_evals,
            final_residual: self.final_residual,
            dt_star: (self.dt_star != 0.0).then_some(self.dt_star),
            lambda_min: self.lambda_min,
            lambda_min_cell: self.lambda_min_cell as usize,
            lambda_max: self.lambda_max,
            energy: crate::core::energy::EnergySnapshot {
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
    pub fn to_event(&self) -> crate::core::loops::LoopEvent {
        crate::core::loops::LoopEvent {
            kind: if self.kind == 0 {
                crate::core::loops::LoopEventKind::Formed
            } else {
                crate::core::loops::LoopEventKind::Closed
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
