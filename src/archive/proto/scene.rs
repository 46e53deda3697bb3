//! The archive's `/cable/scene` message (`foxglove.SceneUpdate`: one entity `cable`, one
//! line strip coloured per point), encoded directly into the batch's bytes.
//!
//! Built as [`super::SceneUpdate`] and encoded by prost, a 500-cell shape is 1,002 small messages
//! (a `Point3` and a `Color` per point) allocated, and their lengths computed again at
//! every level of nesting.  This writes the same bytes in one pass (test
//! `the_direct_encoding_is_prosts_byte_for_byte`); the archive reads them back as
//! [`super::SceneUpdate`].

use prost::encoding::{encode_varint, encoded_len_varint};

use cablesim_core::model::V2;

#[cfg(test)]
use super::{Color, LinePrimitive, Point3, SceneEntity, SceneUpdate};

/// The entity's frame and id.
const CABLE: &str = "cable";
/// The line's width in pixels (scale invariant).
const THICKNESS: f64 = 4.0;
/// The line's colour where a point has none: grey.
const GREY: [f64; 4] = [0.6, 0.6, 0.6, 1.0];

/// Wire type of a 64-bit field.
const FIXED64: u8 = 1;
/// Wire type of a length-delimited field.
const LEN: u8 = 2;

const fn key(field: u8, wire: u8) -> u8 {
    (field << 3) | wire
}

/// A proto3 double field: left out when zero, as prost does (`-0.0` included).
fn double(buf: &mut Vec<u8>, field: u8, v: f64) {
    if v != 0.0 {
        buf.push(key(field, FIXED64));
        buf.extend_from_slice(&v.to_le_bytes());
    }
}

/// A message of doubles (fields 1, 2, ...) as field `field`: `Point3`, `Color`.
fn doubles(buf: &mut Vec<u8>, field: u8, v: &[f64]) {
    let len = 9 * v.iter().filter(|&&x| x != 0.0).count();
    buf.push(key(field, LEN));
    buf.push(len as u8);
    for (i, &x) in (1u8..).zip(v) {
        double(buf, i, x);
    }
}

fn varint_field(buf: &mut Vec<u8>, field: u8, v: u64) {
    if v != 0 {
        buf.push(key(field, 0));
        encode_varint(v, buf);
    }
}

fn bytes_field(buf: &mut Vec<u8>, field: u8, b: &[u8]) {
    buf.push(key(field, LEN));
    encode_varint(b.len() as u64, buf);
    buf.extend_from_slice(b);
}

/// Appends the scene of one shape to `buf`: the cable's `points` at f32 precision (the
/// viewers draw in f32; the full positions are in `/cable/state`), point `i` coloured
/// `rgb[i]` (8-bit), stamped `seconds`/`nanos`.  `line` is scratch space (kept between
/// calls so that it is allocated once).
pub fn encode_cable_scene(
    buf: &mut Vec<u8>,
    line: &mut Vec<u8>,
    (seconds, nanos): (i64, i32),
    points: &[V2],
    rgb: impl Iterator<Item = [u8; 3]>,
) {
    // LinePrimitive: type 0 (LINE_STRIP, left out), thickness, scale_invariant, points,
    // color, colors.
    line.clear();
    line.reserve(60 * points.len() + 64);
    double(line, 3, THICKNESS);
    line.extend_from_slice(&[key(4, 0), 1]);
    for q in points {
        doubles(line, 5, &[f64::from(q.x as f32), f64::from(q.y as f32)]);
    }
    doubles(line, 6, &GREY);
    for c in rgb {
        let [r, g, b] = c.map(|c| f64::from(c) / 255.0);
        doubles(line, 7, &[r, g, b, 1.0]);
    }
    // Timestamp { seconds, nanos } (int64, int32: varints, a negative int32 sign-extended).
    let (seconds, nanos) = (seconds as u64, i64::from(nanos) as u64);
    let varint_len = |v: u64| if v == 0 { 0 } else { 1 + encoded_len_varint(v) };
    let stamp = varint_len(seconds) + varint_len(nanos);
    // SceneEntity: timestamp, frame_id, id, lines (lifetime and frame_locked left out).
    let string = 1 + 1 + CABLE.len();
    let entity = (1 + 1 + stamp) + 2 * string + 1 + encoded_len_varint(line.len() as u64) + line.len();
    // SceneUpdate: entities.
    buf.reserve(entity + 8);
    buf.push(key(2, LEN));
    encode_varint(entity as u64, buf);
    buf.extend_from_slice(&[key(1, LEN), stamp as u8]);
    varint_field(buf, 1, seconds);
    varint_field(buf, 2, nanos);
    bytes_field(buf, 2, CABLE.as_bytes());
    bytes_field(buf, 3, CABLE.as_bytes());
    bytes_field(buf, 11, line);
}

/// The same scene as prost's message (the reference of the test).
#[cfg(test)]
fn cable_scene(stamp: (i64, i32), points: &[V2], rgb: &[[u8; 3]]) -> SceneUpdate {
    let color = |[r, g, b, a]: [f64; 4]| Color { r, g, b, a };
    SceneUpdate {
        entities: vec![SceneEntity {
            timestamp: Some(prost_types::Timestamp { seconds: stamp.0, nanos: stamp.1 }),
            frame_id: CABLE.into(),
            id: CABLE.into(),
            lifetime: None,
            frame_locked: false,
            lines: vec![LinePrimitive {
                r#type: 0,
                thickness: THICKNESS,
                scale_invariant: true,
                points: points
                    .iter()
                    .map(|q| Point3 { x: f64::from(q.x as f32), y: f64::from(q.y as f32), z: 0.0 })
                    .collect(),
                color: Some(color(GREY)),
                colors: rgb
                    .iter()
                    .map(|c| color([c[0], c[1], c[2], 255].map(|c| f64::from(c) / 255.0)))
                    .collect(),
            }],
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    #[test]
    fn the_direct_encoding_is_prosts_byte_for_byte() {
        let mut rng = cablesim_core::rng::SplitMix64(11);
        let (mut buf, mut line) = (Vec::new(), Vec::new());
        // Coordinates that are zero (left out), negative zero, tiny (zero in f32), huge
        // (infinite in f32), NaN; colours with zero channels (left out) and 255; lengths
        // whose line crosses the varint boundaries (128, 16,384 bytes); stamps with zero and
        // negative parts.
        let specials = [0.0, -0.0, 1e-50, 1e50, f64::NAN, -0.5, 0.25];
        for (n, stamp) in
            [(0, (0, 0)), (1, (5, 0)), (2, (0, 7)), (3, (-3, -2)), (200, (1_797_578_980, 48_389_000))]
                .into_iter()
                .chain([301, 501, 2001].map(|n| (n, (1_765_670_400, 999_999_999))))
        {
            let points: Vec<V2> = (0..n)
                .map(|_| {
                    let mut c = || match rng.below(4) {
                        0 => specials[rng.below(specials.len())],
                        _ => rng.unit() * 2.0 - 1.0,
                    };
                    V2::new(c(), c())
                })
                .collect();
            let rgb: Vec<[u8; 3]> =
                (0..n).map(|_| [0, 1, 2].map(|_| [0, 255, rng.below(256) as u8][rng.below(3)])).collect();
            let want = cable_scene(stamp, &points, &rgb).encode_to_vec();
            buf.clear();
            buf.extend_from_slice(b"before");
            encode_cable_scene(&mut buf, &mut line, stamp, &points, rgb.iter().copied());
            assert!(buf[..6] == *b"before" && buf[6..] == want[..], "{n} points, stamp {stamp:?}");
            // And it reads back as the message.
            let back = SceneUpdate::decode(&buf[6..]).unwrap();
            assert_eq!(back.entities[0].lines[0].points.len(), n);
        }
    }
}
