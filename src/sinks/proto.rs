//! Protobuf messages of the MCAP archive and their self-describing schemas (binary
//! `FileDescriptorSet`s embedded in the file, so any MCAP reader can decode them).
//!
//! Foxglove's `foxglove.SceneUpdate` and `foxglove.Log` keep Foxglove's field numbers
//! (fields the archive does not use are left out of the descriptors, which decoders accept);
//! the project's own messages (`cablesim.*`) hold plain numeric fields.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto,
    FileDescriptorProto, FileDescriptorSet,
};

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

impl From<&crate::stepper::StepStats> for StepDiagnostics {
    fn from(st: &crate::stepper::StepStats) -> Self {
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
        }
    }
}

impl From<&crate::loops::LoopEvent> for LoopEvent {
    fn from(e: &crate::loops::LoopEvent) -> Self {
        LoopEvent {
            step: e.step,
            time: e.time,
            kind: match e.kind {
                crate::loops::LoopEventKind::Formed => 0,
                crate::loops::LoopEventKind::Closed => 1,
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

impl LoopEvent {
    /// Back to the library's event.
    pub fn to_event(&self) -> crate::loops::LoopEvent {
        crate::loops::LoopEvent {
            kind: if self.kind == 0 {
                crate::loops::LoopEventKind::Formed
            } else {
                crate::loops::LoopEventKind::Closed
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

/// Live loops of a stepper as node ranges (the nodes strictly inside each crossing).
pub fn loop_node_ranges(s: &crate::stepper::Stepper) -> Vec<u32> {
    let mut v = Vec::new();
    if let Some(t) = s.loop_tracker() {
        for (_, c) in t.live() {
            v.push(c.seg_a as u32 + 1);
            v.push(c.seg_b as u32);
        }
    }
    v
}

fn fld(name: &str, n: i32, t: Type, type_name: Option<&str>) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.into()),
        number: Some(n),
        label: Some(Label::Optional as i32),
        r#type: Some(t as i32),
        type_name: type_name.map(Into::into),
        ..Default::default()
    }
}

fn rep(mut f: FieldDescriptorProto) -> FieldDescriptorProto {
    f.label = Some(Label::Repeated as i32);
    f
}

fn msg(name: &str, field: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto { name: Some(name.into()), field, ..Default::default() }
}

fn enm(name: &str, values: &[&str]) -> EnumDescriptorProto {
    EnumDescriptorProto {
        name: Some(name.into()),
        value: values
            .iter()
            .enumerate()
            .map(|(i, v)| EnumValueDescriptorProto {
                name: Some((*v).into()),
                number: Some(i as i32),
                options: None,
            })
            .collect(),
        ..Default::default()
    }
}

fn file(name: &str, package: &str, deps: &[&str], message_type: Vec<DescriptorProto>) -> FileDescriptorProto {
    FileDescriptorProto {
        name: Some(name.into()),
        package: Some(package.into()),
        dependency: deps.iter().map(|d| (*d).into()).collect(),
        message_type,
        syntax: Some("proto3".into()),
        ..Default::default()
    }
}

fn timestamp_file() -> FileDescriptorProto {
    file(
        "google/protobuf/timestamp.proto",
        "google.protobuf",
        &[],
        vec![msg(
            "Timestamp",
            vec![fld("seconds", 1, Type::Int64, None), fld("nanos", 2, Type::Int32, None)],
        )],
    )
}

/// Schema of `foxglove.SceneUpdate`.
pub fn scene_update_schema() -> Vec<u8> {
    use Type::*;
    let xyz = |n: &str| {
        msg(n, vec![fld("x", 1, Double, None), fld("y", 2, Double, None), fld("z", 3, Double, None)])
    };
    let mut line = msg(
        "LinePrimitive",
        vec![
            fld("type", 1, Enum, Some(".foxglove.LinePrimitive.Type")),
            fld("thickness", 3, Double, None),
            fld("scale_invariant", 4, Bool, None),
            rep(fld("points", 5, Message, Some(".foxglove.Point3"))),
            fld("color", 6, Message, Some(".foxglove.Color")),
            rep(fld("colors", 7, Message, Some(".foxglove.Color"))),
        ],
    );
    line.enum_type = vec![enm("Type", &["LINE_STRIP", "LINE_LOOP", "LINE_LIST"])];
    let rgba = msg(
        "Color",
        vec![
            fld("r", 1, Double, None),
            fld("g", 2, Double, None),
            fld("b", 3, Double, None),
            fld("a", 4, Double, None),
        ],
    );
    FileDescriptorSet {
        file: vec![
            timestamp_file(),
            file(
                "google/protobuf/duration.proto",
                "google.protobuf",
                &[],
                vec![msg("Duration", vec![fld("seconds", 1, Int64, None), fld("nanos", 2, Int32, None)])],
            ),
            file("foxglove/Point3.proto", "foxglove", &[], vec![xyz("Point3")]),
            file("foxglove/Color.proto", "foxglove", &[], vec![rgba]),
            file(
                "foxglove/LinePrimitive.proto",
                "foxglove",
                &["foxglove/Color.proto", "foxglove/Point3.proto"],
                vec![line],
            ),
            file(
                "foxglove/SceneEntity.proto",
                "foxglove",
                &[
                    "foxglove/LinePrimitive.proto",
                    "google/protobuf/duration.proto",
                    "google/protobuf/timestamp.proto",
                ],
                vec![msg(
                    "SceneEntity",
                    vec![
                        fld("timestamp", 1, Message, Some(".google.protobuf.Timestamp")),
                        fld("frame_id", 2, String, None),
                        fld("id", 3, String, None),
                        fld("lifetime", 4, Message, Some(".google.protobuf.Duration")),
                        fld("frame_locked", 5, Bool, None),
                        rep(fld("lines", 11, Message, Some(".foxglove.LinePrimitive"))),
                    ],
                )],
            ),
            file(
                "foxglove/SceneUpdate.proto",
                "foxglove",
                &["foxglove/SceneEntity.proto"],
                vec![msg(
                    "SceneUpdate",
                    vec![rep(fld("entities", 2, Message, Some(".foxglove.SceneEntity")))],
                )],
            ),
        ],
    }
    .encode_to_vec()
}

/// Schema of `foxglove.Log`.
pub fn log_schema() -> Vec<u8> {
    use Type::*;
    let mut log = msg(
        "Log",
        vec![
            fld("timestamp", 1, Message, Some(".google.protobuf.Timestamp")),
            fld("level", 2, Enum, Some(".foxglove.Log.Level")),
            fld("message", 3, String, None),
            fld("name", 4, String, None),
            fld("file", 5, String, None),
            fld("line", 6, Fixed32, None),
        ],
    );
    log.enum_type = vec![enm("Level", &["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"])];
    FileDescriptorSet {
        file: vec![
            timestamp_file(),
            file("foxglove/Log.proto", "foxglove", &["google/protobuf/timestamp.proto"], vec![log]),
        ],
    }
    .encode_to_vec()
}

/// Schema of the project's messages (one file declares them all; each message's schema
/// record carries the same set).
pub fn cablesim_schema() -> Vec<u8> {
    use Type::*;
    let d = |n: &str, k: i32| fld(n, k, Double, None);
    let u32f = |n: &str, k: i32| fld(n, k, Uint32, None);
    let step = || fld("step", 1, Uint64, None);
    FileDescriptorSet {
        file: vec![file(
            "cablesim/messages.proto",
            "cablesim",
            &[],
            vec![
                msg(
                    "CableState",
                    vec![
                        step(),
                        d("time", 2),
                        rep(d("x", 3)),
                        rep(d("y", 4)),
                        rep(d("vx", 5)),
                        rep(d("vy", 6)),
                        rep(d("stretch", 7)),
                        rep(d("history", 8)),
                        d("dt", 9),
                        rep(u32f("loop_ranges", 10)),
                    ],
                ),
                msg(
                    "StepDiagnostics",
                    vec![
                        step(),
                        d("time", 2),
                        d("lambda_min", 3),
                        d("lambda_max", 4),
                        u32f("lambda_min_cell", 5),
                        d("kinetic", 6),
                        d("elastic", 7),
                        d("total_energy", 8),
                        d("dissipated", 9),
                        d("pressure_work", 10),
                        d("boundary_work", 11),
                        d("source_work", 12),
                        d("budget_error", 13),
                        u32f("inner_iterations", 14),
                        u32f("residual_evals", 15),
                        d("final_residual", 16),
                        d("dt_star", 17),
                        u32f("loops", 18),
                    ],
                ),
                msg("InnerResidual", vec![step(), d("time", 2), u32f("iteration", 3), d("residual", 4)]),
                msg(
                    "LoopEvent",
                    vec![
                        step(),
                        d("time", 2),
                        u32f("kind", 3),
                        u32f("id", 4),
                        d("s_start", 5),
                        d("s_end", 6),
                        d("x", 7),
                        d("y", 8),
                        u32f("loops_now", 9),
                    ],
                ),
            ],
        )],
    }
    .encode_to_vec()
}
