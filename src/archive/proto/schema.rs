//! The self-describing schemas of the archive's messages (binary `FileDescriptorSet`s
//! embedded in the file), written out by hand beside the structs of [`super`]; the tests
//! below encode every struct and check its wire form against these descriptors.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto,
    FileDescriptorProto, FileDescriptorSet,
};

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
    let mut messages = state_messages();
    messages.push(controller_message());
    messages.extend(step_messages());
    FileDescriptorSet { file: vec![file("cablesim/messages.proto", "cablesim", &[], messages)] }
        .encode_to_vec()
}

fn dbl(name: &str, n: i32) -> FieldDescriptorProto {
    fld(name, n, Type::Double, None)
}

fn u32f(name: &str, n: i32) -> FieldDescriptorProto {
    fld(name, n, Type::Uint32, None)
}

fn step_field() -> FieldDescriptorProto {
    fld("step", 1, Type::Uint64, None)
}

/// The state and restart messages (in the file's order: first).
/// `cablesim.Controller`, an adaptive run's step controller in a checkpoint.
fn controller_message() -> DescriptorProto {
    use Type::*;
    msg(
        "Controller",
        vec![
            dbl("time", 1),
            dbl("dt_next", 2),
            dbl("dt_last", 3),
            dbl("ratio_last", 4),
            u32f("hold", 5),
            fld("rejected", 6, Uint64, None),
        ],
    )
}

fn state_messages() -> Vec<DescriptorProto> {
    use Type::*;
    vec![
        msg(
            "CableState",
            vec![
                step_field(),
                dbl("time", 2),
                rep(dbl("x", 3)),
                rep(dbl("y", 4)),
                rep(dbl("vx", 5)),
                rep(dbl("vy", 6)),
                rep(dbl("stretch", 7)),
                rep(dbl("history", 8)),
                dbl("dt", 9),
                rep(u32f("loop_ranges", 10)),
                dbl("reference_l1", 11),
                fld("restart", 12, Message, Some(".cablesim.RestartState")),
            ],
        ),
        msg(
            "Powers",
            vec![
                dbl("kinetic", 1),
                dbl("elastic", 2),
                dbl("dissipation", 3),
                dbl("pressure", 4),
                dbl("boundary", 5),
                dbl("source", 6),
            ],
        ),
        msg(
            "Energy",
            vec![
                dbl("kinetic", 1),
                dbl("elastic", 2),
                dbl("total", 3),
                dbl("dissipated", 4),
                dbl("pressure_work", 5),
                dbl("boundary_work", 6),
                dbl("source_work", 7),
                dbl("budget_error", 8),
            ],
        ),
        msg(
            "LiveLoop",
            vec![
                u32f("id", 1),
                u32f("seg_a", 2),
                u32f("seg_b", 3),
                dbl("s_start", 4),
                dbl("s_end", 5),
                dbl("x", 6),
                dbl("y", 7),
            ],
        ),
        msg(
            "LoopLife",
            vec![
                u32f("id", 1),
                fld("formed_step", 2, Uint64, None),
                dbl("formed_time", 3),
                fld("closed", 4, Bool, None),
                fld("closed_step", 5, Uint64, None),
                dbl("closed_time", 6),
                dbl("s_start", 7),
                dbl("s_end", 8),
                dbl("x", 9),
                dbl("y", 10),
                dbl("max_s_length", 11),
                dbl("max_area", 12),
                dbl("min_stretch", 13),
                u32f("parent", 14),
            ],
        ),
        msg(
            "RestartState",
            vec![
                rep(dbl("acceleration", 1)),
                rep(dbl("acceleration_prev", 2)),
                fld("generalized_alpha", 3, Bool, None),
                dbl("e0", 4),
                fld("prev", 5, Message, Some(".cablesim.Powers")),
                fld("prev2", 6, Message, Some(".cablesim.Powers")),
                fld("energy", 7, Message, Some(".cablesim.Energy")),
                fld("initial_energy", 8, Message, Some(".cablesim.Energy")),
                fld("loops_on", 9, Bool, None),
                rep(fld("live_loops", 10, Message, Some(".cablesim.LiveLoop"))),
                u32f("next_loop_id", 11),
                rep(fld("loops", 12, Message, Some(".cablesim.LoopLife"))),
                fld("has_last", 13, Bool, None),
                dbl("lambda_min", 14),
                u32f("lambda_min_cell", 15),
                dbl("lambda_max", 16),
                fld("total_residual_evals", 17, Uint64, None),
                fld("total_inner_iterations", 18, Uint64, None),
                u32f("last_inner_iterations", 19),
                u32f("last_residual_evals", 20),
                dbl("last_final_residual", 21),
                dbl("last_dt_star", 22),
                fld("jacobian_level", 23, Uint64, None),
                rep(dbl("jacobian_iterate", 24)),
                rep(dbl("fourth_difference", 25)),
                dbl("last_error_estimate", 26),
                fld("controller", 27, Message, Some(".cablesim.Controller")),
                dbl("jacobian_time", 28),
                u32f("last_rejected", 29),
            ],
        ),
    ]
}

/// The per-step messages: diagnostics, residuals, loop events.
fn step_messages() -> Vec<DescriptorProto> {
    vec![
        msg(
            "StepDiagnostics",
            vec![
                step_field(),
                dbl("time", 2),
                dbl("lambda_min", 3),
                dbl("lambda_max", 4),
                u32f("lambda_min_cell", 5),
                dbl("kinetic", 6),
                dbl("elastic", 7),
                dbl("total_energy", 8),
                dbl("dissipated", 9),
                dbl("pressure_work", 10),
                dbl("boundary_work", 11),
                dbl("source_work", 12),
                dbl("budget_error", 13),
                u32f("inner_iterations", 14),
                u32f("residual_evals", 15),
                dbl("final_residual", 16),
                dbl("dt_star", 17),
                u32f("loops", 18),
                fld("flushed", 19, Type::Bool, None),
                dbl("error_estimate", 20),
                dbl("dt", 21),
                u32f("rejected", 22),
            ],
        ),
        msg("InnerResidual", vec![step_field(), dbl("time", 2), u32f("iteration", 3), dbl("residual", 4)]),
        msg(
            "LoopEvent",
            vec![
                step_field(),
                dbl("time", 2),
                u32f("kind", 3),
                u32f("id", 4),
                dbl("s_start", 5),
                dbl("s_end", 6),
                dbl("x", 7),
                dbl("y", 8),
                u32f("loops_now", 9),
            ],
        ),
    ]
}

#[cfg(test)]
mod tests {
    //! Each message is declared twice, as a prost struct and as a descriptor: these tests
    //! encode a sample of every struct with every field set and check its wire form against
    //! the embedded descriptor, field by field (number and wire type, nested messages too).

    use super::super::*;
    use super::*;

    /// (field number, wire type, payload of a length-delimited field).
    fn walk(mut b: &[u8]) -> Vec<(u32, u8, Vec<u8>)> {
        fn varint(b: &mut &[u8]) -> u64 {
            let mut v = 0u64;
            for shift in (0..64).step_by(7) {
                let byte = b[0];
                *b = &b[1..];
                v |= u64::from(byte & 0x7f) << shift;
                if byte & 0x80 == 0 {
                    break;
                }
            }
            v
        }
        let mut out = Vec::new();
        while !b.is_empty() {
            let tag = varint(&mut b);
            let (num, wt) = ((tag >> 3) as u32, (tag & 7) as u8);
            let payload = match wt {
                0 => {
                    varint(&mut b);
                    Vec::new()
                }
                1 => {
                    b = &b[8..];
                    Vec::new()
                }
                5 => {
                    b = &b[4..];
                    Vec::new()
                }
                2 => {
                    let n = varint(&mut b) as usize;
                    let p = b[..n].to_vec();
                    b = &b[n..];
                    p
                }
                _ => panic!("unexpected wire type {wt}"),
            };
            out.push((num, wt, payload));
        }
        out
    }

    fn messages(set: &[u8]) -> Vec<(String, DescriptorProto)> {
        let set = FileDescriptorSet::decode(set).unwrap();
        let mut out = Vec::new();
        for f in set.file {
            let pkg = f.package.unwrap_or_default();
            for m in f.message_type {
                out.push((format!(".{pkg}.{}", m.name.clone().unwrap()), m));
            }
        }
        out
    }

    /// Checks the wire form `bytes` against the descriptor `name` of `all`, recursively.
    fn check(all: &[(String, DescriptorProto)], name: &str, bytes: &[u8]) {
        check_partial(all, name, bytes, &[]);
    }

    /// [`check`], where the fields (or the messages) named in `unset` may be left out.
    fn check_partial(all: &[(String, DescriptorProto)], name: &str, bytes: &[u8], unset: &[&str]) {
        let d = &all.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("{name} not declared")).1;
        let wire = walk(bytes);
        for (num, wt, payload) in &wire {
            let f = d
                .field
                .iter()
                .find(|f| f.number == Some(*num as i32))
                .unwrap_or_else(|| panic!("{name}: field {num} is encoded but not in the descriptor"));
            let repeated = f.label == Some(Label::Repeated as i32);
            let t = Type::try_from(f.r#type.unwrap()).unwrap();
            let expected = match t {
                Type::String | Type::Message | Type::Bytes => 2,
                _ if repeated => 2, // packed
                Type::Double | Type::Fixed64 | Type::Sfixed64 => 1,
                Type::Float | Type::Fixed32 | Type::Sfixed32 => 5,
                _ => 0,
            };
            assert_eq!(*wt, expected, "{name}.{}: wire type {wt}, descriptor says {t:?}", f.name());
            if t == Type::Message {
                check_partial(all, f.type_name(), payload, unset);
            }
        }
        if unset.iter().any(|u| name.ends_with(u)) {
            return;
        }
        for f in d.field.iter().filter(|f| !unset.contains(&f.name())) {
            assert!(
                wire.iter().any(|(n, ..)| Some(*n as i32) == f.number),
                "{name}.{} is declared but the struct does not encode it",
                f.name()
            );
        }
    }

    fn all_of(sets: &[Vec<u8>]) -> Vec<(String, DescriptorProto)> {
        sets.iter().flat_map(|s| messages(s)).collect()
    }

    /// A restart state with every field set.
    fn sample_restart() -> RestartState {
        let one = Some(1.0);
        let p = Powers {
            kinetic: one,
            elastic: one,
            dissipation: one,
            pressure: one,
            boundary: one,
            source: one,
        };
        let e = Energy {
            kinetic: one,
            elastic: one,
            total: one,
            dissipated: one,
            pressure_work: one,
            boundary_work: one,
            source_work: one,
            budget_error: one,
        };
        let life = LoopLife {
            id: 1,
            formed_step: 1,
            formed_time: one,
            closed: true,
            closed_step: 2,
            closed_time: one,
            s_start: one,
            s_end: one,
            x: one,
            y: one,
            max_s_length: one,
            max_area: one,
            min_stretch: one,
            parent: Some(0),
        };
        RestartState {
            acceleration: vec![1.0, 2.0],
            acceleration_prev: vec![1.0, 2.0],
            generalized_alpha: true,
            e0: one,
            prev: Some(p.clone()),
            prev2: Some(p),
            energy: Some(e.clone()),
            initial_energy: Some(e),
            loops_on: true,
            live_loops: vec![LiveLoop {
                id: 1,
                seg_a: 1,
                seg_b: 3,
                s_start: one,
                s_end: one,
                x: one,
                y: one,
            }],
            next_loop_id: 2,
            loops: vec![life],
            has_last: true,
            lambda_min: one,
            lambda_min_cell: 1,
            lambda_max: one,
            total_residual_evals: 1,
            total_inner_iterations: 1,
            last_inner_iterations: 1,
            last_residual_evals: 1,
            last_final_residual: one,
            last_dt_star: one,
            jacobian_level: Some(1),
            jacobian_iterate: vec![1.0, 1.0],
            fourth_difference: vec![1.0, 2.0],
            last_error_estimate: one,
            controller: Some(Controller {
                time: one,
                dt_next: one,
                dt_last: one,
                ratio_last: one,
                hold: 1,
                rejected: 1,
            }),
            jacobian_time: one,
            last_rejected: 1,
        }
    }

    #[test]
    fn the_cablesim_messages_match_their_descriptor() {
        let all = all_of(&[cablesim_schema()]);
        let state = CableState {
            step: 3,
            time: 0.5,
            x: vec![1.0, 2.0],
            y: vec![1.0, 2.0],
            vx: vec![1.0, 2.0],
            vy: vec![1.0, 2.0],
            stretch: vec![1.0],
            history: vec![1.0, 2.0],
            dt: 1e-3,
            loop_ranges: vec![1, 2],
            reference_l1: 1e-4,
            restart: None,
        };
        check_partial(&all, ".cablesim.CableState", &state.encode_to_vec(), &["restart"]);
        let restart = sample_restart();
        // A negative zero comes back as itself (explicit presence).
        let z = RestartState { e0: Some(-0.0), ..restart.clone() };
        let back = RestartState::decode(&z.encode_to_vec()[..]).unwrap();
        assert!(back.e0.unwrap().is_sign_negative());
        let checkpoint = CableState { restart: Some(restart), ..state };
        check(&all, ".cablesim.CableState", &checkpoint.encode_to_vec());
        let d = StepDiagnostics {
            step: 1,
            time: 1.0,
            lambda_min: 1.0,
            lambda_max: 1.0,
            lambda_min_cell: 1,
            kinetic: 1.0,
            elastic: 1.0,
            total_energy: 1.0,
            dissipated: 1.0,
            pressure_work: 1.0,
            boundary_work: 1.0,
            source_work: 1.0,
            budget_error: 1.0,
            inner_iterations: 1,
            residual_evals: 1,
            final_residual: 1.0,
            dt_star: 1.0,
            loops: 1,
            flushed: true,
            error_estimate: Some(1.0),
            dt: Some(1e-3),
            rejected: 1,
        };
        check(&all, ".cablesim.StepDiagnostics", &d.encode_to_vec());
        let r = InnerResidual { step: 1, time: 1.0, iteration: 1, residual: 1.0 };
        check(&all, ".cablesim.InnerResidual", &r.encode_to_vec());
        let e = LoopEvent {
            step: 1,
            time: 1.0,
            kind: 1,
            id: 1,
            s_start: 1.0,
            s_end: 1.0,
            x: 1.0,
            y: 1.0,
            loops_now: 1,
        };
        check(&all, ".cablesim.LoopEvent", &e.encode_to_vec());
        // The inverse conversion keeps every figure.
        assert_eq!(StepDiagnostics::from(&d.to_stats(0.0)), StepDiagnostics { flushed: false, ..d });
    }

    #[test]
    fn the_foxglove_messages_match_their_descriptors() {
        let all = all_of(&[scene_update_schema(), log_schema()]);
        let c = Color { r: 1.0, g: 1.0, b: 1.0, a: 1.0 };
        let ts = prost_types::Timestamp { seconds: 1, nanos: 1 };
        let scene = SceneUpdate {
            entities: vec![SceneEntity {
                timestamp: Some(ts),
                frame_id: "f".into(),
                id: "i".into(),
                lifetime: Some(prost_types::Duration { seconds: 1, nanos: 1 }),
                frame_locked: true,
                lines: vec![LinePrimitive {
                    r#type: 1,
                    thickness: 1.0,
                    scale_invariant: true,
                    points: vec![Point3 { x: 1.0, y: 1.0, z: 1.0 }],
                    color: Some(c.clone()),
                    colors: vec![c],
                }],
            }],
        };
        check(&all, ".foxglove.SceneUpdate", &scene.encode_to_vec());
        let log = Log {
            timestamp: Some(ts),
            level: 2,
            message: "m".into(),
            name: "n".into(),
            file: "f".into(),
            line: 1,
        };
        check(&all, ".foxglove.Log", &log.encode_to_vec());
    }

    #[test]
    fn the_checker_catches_a_field_the_descriptor_lacks() {
        // A message with a field number the descriptor does not know must fail the check.
        let all = all_of(&[cablesim_schema()]);
        let right = InnerResidual { step: 1, time: 1.0, iteration: 1, residual: 1.0 }.encode_to_vec();
        check(&all, ".cablesim.InnerResidual", &right);
        // Field 10, varint: not an InnerResidual field.
        let r = std::panic::catch_unwind(|| {
            check(&all, ".cablesim.InnerResidual", &[right.clone(), vec![0x50, 1]].concat())
        });
        assert!(r.is_err());
    }
}
