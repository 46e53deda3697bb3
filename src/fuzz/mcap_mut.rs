//! Structure-aware mutation of MCAP archives: at the byte level (bit flips, cuts, appended
//! bytes) and at the record level (a record's length or opcode changed, records dropped,
//! repeated, swapped or moved; a chunk's compression name changed; a schema's or channel's
//! name changed; a chunk opened, its inner records mutated the same way and stored
//! uncompressed with a valid CRC, so the damage reaches the decoders behind the checks).

use crate::Rng;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_CHUNK: u8 = 0x06;

/// One record: its opcode and body.
#[derive(Clone)]
struct Rec {
    op: u8,
    body: Vec<u8>,
}

/// The records of a stream of `opcode u8, length u64, body` (whatever follows the last whole
/// one is kept as `tail`).
fn split(bytes: &[u8]) -> (Vec<Rec>, Vec<u8>) {
    let mut recs = Vec::new();
    let mut at = 0;
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap_or([0; 8]));
        let Some(end) =
            usize::try_from(len).ok().and_then(|l| (at + 9).checked_add(l)).filter(|e| *e <= bytes.len())
        else {
            break;
        };
        recs.push(Rec { op, body: bytes[at + 9..end].to_vec() });
        at = end;
    }
    (recs, bytes[at..].to_vec())
}

fn join(recs: &[Rec], tail: &[u8], out: &mut Vec<u8>) {
    for r in recs {
        out.push(r.op);
        out.extend_from_slice(&(r.body.len() as u64).to_le_bytes());
        out.extend_from_slice(&r.body);
    }
    out.extend_from_slice(tail);
}

/// A string field (`u32` length + bytes) at `at` of `body`: its end.
fn string_end(body: &[u8], at: usize) -> Option<usize> {
    let len = u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?) as usize;
    let end = at.checked_add(4)?.checked_add(len)?;
    (end <= body.len()).then_some(end)
}

/// `body` with the string at `at` replaced by `s`.
fn replace_string(body: &[u8], at: usize, s: &str) -> Option<Vec<u8>> {
    let end = string_end(body, at)?;
    let mut out = body[..at].to_vec();
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
    out.extend_from_slice(&body[end..]);
    Some(out)
}

/// The chunk's inner records, decompressed (LZ4 frames or none; zstd is left alone).
fn open_chunk(body: &[u8]) -> Option<Vec<u8>> {
    // message_start u64, message_end u64, uncompressed_size u64, crc u32, compression.
    let comp_end = string_end(body, 28)?;
    let compression = std::str::from_utf8(&body[32..comp_end]).ok()?;
    let len = u64::from_le_bytes(body.get(comp_end..comp_end + 8)?.try_into().ok()?) as usize;
    let data = body.get(comp_end + 8..(comp_end + 8).checked_add(len)?)?;
    match compression {
        "" => Some(data.to_vec()),
        "lz4" => {
            let mut out = Vec::new();
            let mut d = lz4::Decoder::new(data).ok()?;
            std::io::copy(&mut d, &mut out).ok()?;
            Some(out)
        }
        _ => None,
    }
}

/// A chunk holding `inner` uncompressed, with its size and CRC right.
fn close_chunk(body: &[u8], inner: &[u8]) -> Vec<u8> {
    let mut out = body[..16].to_vec();
    out.extend_from_slice(&(inner.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(inner).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(inner.len() as u64).to_le_bytes());
    out.extend_from_slice(inner);
    out
}

/// One record-level change to `recs`.
fn mutate_records(rng: &mut Rng, recs: &mut Vec<Rec>, depth: u32) {
    if recs.is_empty() {
        return;
    }
    let n = recs.len() as u64;
    let i = rng.below(n) as usize;
    match rng.below(10) {
        0 => {
            recs.remove(i);
        }
        1 => {
            let r = recs[i].clone();
            recs.insert(rng.below(n + 1) as usize, r);
        }
        2 => recs.swap(i, rng.below(n) as usize),
        3 => {
            let r = recs.remove(i);
            let to = rng.below(recs.len() as u64 + 1) as usize;
            recs.insert(to, r);
        }
        4 => recs[i].op = rng.below(0x12) as u8,
        5 => {
            // A bit flip inside one record's body.
            let b = &mut recs[i].body;
            if !b.is_empty() {
                let k = rng.below(b.len() as u64) as usize;
                b[k] ^= 1 << rng.below(8);
            }
        }
        6 => {
            let b = &mut recs[i].body;
            let cut = rng.below(b.len() as u64 + 1) as usize;
            b.truncate(cut);
        }
        7 => {
            // A schema or channel renamed: another project's name, another cablesim one,
            // or nothing.
            let names = [
                "cablesim.CableState",
                "cablesim.StepDiagnostics",
                "cablesim.InnerResidual",
                "cablesim.LoopEvent",
                "foxglove.Log",
                "foxglove.SceneUpdate",
                "/cable/state",
                "/cable/checkpoint",
                "/diagnostics",
                "/events",
                "/solver/residual",
                "other.Thing",
                "",
            ];
            let s = rng.pick(&names).unwrap_or(&"").to_string();
            let at = match recs[i].op {
                OP_SCHEMA | OP_CHANNEL => Some(if recs[i].op == OP_SCHEMA { 2 } else { 4 }),
                _ => None,
            };
            if let Some(b) = at.and_then(|at| replace_string(&recs[i].body, at, &s)) {
                recs[i].body = b;
            }
        }
        8 => {
            // A chunk's compression name.
            if recs[i].op == OP_CHUNK {
                let s = rng.pick(&["", "lz4", "zstd", "gzip", "LZ4"]).unwrap_or(&"").to_string();
                if let Some(b) = replace_string(&recs[i].body, 28, &s) {
                    recs[i].body = b;
                }
            }
        }
        _ => {
            // Inside a chunk: its records mutated as these are, stored uncompressed.
            let chunks: Vec<usize> = (0..recs.len()).filter(|&k| recs[k].op == OP_CHUNK).collect();
            if let (Some(&k), true) = (rng.pick(&chunks), depth == 0) {
                if let Some(inner) = open_chunk(&recs[k].body) {
                    let (mut inside, tail) = split(&inner);
                    for _ in 0..=rng.below(3) {
                        mutate_records(rng, &mut inside, depth + 1);
                    }
                    let mut bytes = Vec::new();
                    join(&inside, &tail, &mut bytes);
                    recs[k].body = close_chunk(&recs[k].body, &bytes);
                }
            }
        }
    }
}

/// A damaged copy of the archive `bytes`.
pub fn mutate(rng: &mut Rng, bytes: &[u8]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    match rng.below(8) {
        0 => {
            for _ in 0..=rng.below(8) {
                if !out.is_empty() {
                    let k = rng.below(out.len() as u64) as usize;
                    out[k] ^= 1 << rng.below(8);
                }
            }
        }
        1 => out.truncate(rng.below(out.len() as u64 + 1) as usize),
        2 => {
            for _ in 0..rng.below(64) + 1 {
                out.push(rng.below(256) as u8);
            }
        }
        _ => {
            if out.len() < 16 || &out[..8] != MAGIC {
                return out;
            }
            let (mut recs, tail) = split(&out[8..]);
            for _ in 0..=rng.below(3) {
                mutate_records(rng, &mut recs, 0);
            }
            let mut b = MAGIC.to_vec();
            join(&recs, &tail, &mut b);
            // One time in four, a length field lies about its record.
            if rng.below(4) == 0 && b.len() > 17 {
                let (all, _) = split(&b[8..]);
                if let Some(k) = (!all.is_empty()).then(|| rng.below(all.len() as u64) as usize) {
                    let at = 8 + all[..k].iter().map(|r| 9 + r.body.len()).sum::<usize>() + 1;
                    let lie: u64 = *rng.pick(&[0, 1, 8, u64::MAX, 1 << 40, u32::MAX as u64]).unwrap_or(&0);
                    let len = u64::from_le_bytes(b[at..at + 8].try_into().unwrap_or([0; 8]));
                    let v =
                        if rng.below(2) == 0 { lie } else { len.wrapping_add(rng.below(17)).wrapping_sub(8) };
                    b[at..at + 8].copy_from_slice(&v.to_le_bytes());
                }
            }
            out = b;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_split_and_join_back_to_the_same_bytes() {
        let mut b = Vec::new();
        let recs = vec![Rec { op: 1, body: vec![1, 2, 3] }, Rec { op: 6, body: vec![] }];
        join(&recs, &[9, 9], &mut b);
        let (again, tail) = split(&b);
        let mut c = Vec::new();
        join(&again, &tail, &mut c);
        assert_eq!(b, c);
        assert_eq!(again.len(), 2);
        assert_eq!(tail, [9, 9]);
    }
}
