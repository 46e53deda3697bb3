//! The wall-time checkpoint: a restart point beside the archive, not in it.
//!
//! The archive's own checkpoints fall at step-based positions only (the start, every
//! `checkpoint_every` steps, the end), so two runs of one scene write the same messages
//! whatever the machine's speed, and a resumed run writes what the uninterrupted one did.
//! What a kill loses is bounded in wall time instead by this file: at every wall-time flush
//! (`--flush-every`) the archive's writer closes its chunk, writes it through, and then
//! replaces `NAME.mcap.checkpoint` with the flushed step's restart state (written to a
//! temporary name and renamed, so the file is always whole).  `cablesim resume` continues
//! from it when it is later than the archive's last checkpoint, belongs to the archive's run
//! and the archive holds its step; a finished run removes it.
//!
//! Layout: `CSWCKPT1`, the run's identity (CRC-32 of its name, start time and
//! configuration as archived), the length of a `cablesim.CableState` (older levels and
//! restart state, as `/cable/checkpoint` carries it), the message, and the CRC-32 of all
//! that precedes.

use std::path::{Path, PathBuf};

use prost::Message as _;

use crate::proto;

const MAGIC: &[u8; 8] = b"CSWCKPT1";

/// Where the wall-time checkpoint of the archive `archive` lives.
pub fn path_for(archive: &Path) -> PathBuf {
    let mut s = archive.as_os_str().to_owned();
    s.push(".checkpoint");
    PathBuf::from(s)
}

/// The identity of the run whose archive's metadata record is `md`.
pub fn identity_of(md: &std::collections::BTreeMap<String, String>) -> u32 {
    use crate::topics::key;
    let field = |k: &str| md.get(k).map_or("", String::as_str);
    identity(field(key::NAME), field(key::STARTED), field(key::CONFIG))
}

/// The identity of a run: its name, start time and configuration, as its archive's
/// metadata record holds them.
pub fn identity(name: &str, started_unix_ns: &str, config: &str) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for part in [name, started_unix_ns, config] {
        h.update(&(part.len() as u64).to_le_bytes());
        h.update(part.as_bytes());
    }
    h.finalize()
}

/// The file's bytes for `state` of the run `identity`.
pub fn encode(identity: u32, state: &proto::CableState) -> Vec<u8> {
    let body = state.encode_to_vec();
    let mut out = Vec::with_capacity(body.len() + 24);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&identity.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Replaces the file at `path` by `bytes`, whole or not at all (a temporary name, then a
/// rename).
pub(crate) fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let written = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The state in the file at `path`, if there is one and it is the run `identity`'s: `Ok(None)`
/// for no file, `Err` saying what is wrong with one that is damaged or another run's.
pub fn read(path: &Path, identity: u32) -> Result<Option<proto::CableState>, String> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e.to_string()),
    };
    decode(&bytes, identity).map(Some)
}

fn decode(bytes: &[u8], identity: u32) -> Result<proto::CableState, String> {
    let n = bytes.len();
    if n < 24 || &bytes[..8] != MAGIC {
        return Err("not a cablesim wall-time checkpoint".into());
    }
    let (head, tail) = bytes.split_at(n - 4);
    let crc = u32::from_le_bytes(tail.try_into().map_err(|_| "cut")?);
    if crc32fast::hash(head) != crc {
        return Err("its checksum does not match (a damaged file)".into());
    }
    let id = u32::from_le_bytes(head[8..12].try_into().map_err(|_| "cut")?);
    if id != identity {
        return Err("it belongs to another run of this name".into());
    }
    let len = u64::from_le_bytes(head[12..20].try_into().map_err(|_| "cut")?);
    let body = &head[20..];
    if len != body.len() as u64 {
        return Err(format!("it says {len} bytes of state and holds {}", body.len()));
    }
    proto::CableState::decode(body).map_err(|e| format!("its state does not decode: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_reads_back_only_whole_and_for_its_own_run() {
        let state = proto::CableState { step: 7, time: 0.5, x: vec![1.0, 2.0], ..Default::default() };
        let id = identity("run", "0", "{}");
        let bytes = encode(id, &state);
        assert_eq!(decode(&bytes, id).unwrap(), state);
        // Another run's identity differs in each part (the lengths are hashed too).
        for other in [identity("run2", "0", "{}"), identity("run", "1", "{}"), identity("ru", "n0", "{}")] {
            assert_ne!(other, id);
            assert!(decode(&bytes, other).unwrap_err().contains("another run"));
        }
        // Every cut and every flipped byte is refused, not misread.
        for cut in 0..bytes.len() {
            assert!(decode(&bytes[..cut], id).is_err(), "cut at {cut}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            assert!(decode(&b, id).is_err(), "flip at {i}");
        }
    }
}
