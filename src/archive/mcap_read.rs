//! A bounded, damage-tolerant linear reader of MCAP files, under every reader path
//! (`inspect`, `replay`, `recover`).
//!
//! The file is walked record by record from its start.  Every length is checked against
//! the rest of the file and against [`Limits`] before anything is allocated; chunks are
//! decompressed here into a buffer of their declared (bounded) size and their CRC checked.
//! The first record that is cut, too long, fails its CRC or does not parse ends the read:
//! everything before it has been delivered, and the [`Ending`] says where and why the file
//! stops being readable.  A file that is not an MCAP at all (empty, no magic) is an error.
//!
//! A chunk cut in the middle: an uncompressed one still yields its complete records; a
//! compressed one (LZ4 or zstd) is dropped whole (its decompressed length and CRC are checked
//! as a whole), so every complete chunk before it is kept.

use std::borrow::Cow;

use mcap::records::{op, Record};

/// `mcap::read::parse_record`, but for an attachment whose declared fields leave no room for
/// its CRC: mcap 0.25 slices that body unchecked and panics (found by `cablesim-fuzz`,
/// `tests/data/fuzz/archive-attachment-*.case`).  Every record a reader parses goes through
/// here.
fn parse_record(opcode: u8, body: &[u8]) -> mcap::McapResult<Record<'_>> {
    if opcode == op::ATTACHMENT && !attachment_fits(body) {
        return Err(mcap::McapError::UnexpectedEof);
    }
    mcap::read::parse_record(opcode, body)
}

/// An attachment body holds its header (two times, two strings, the data length), the data
/// it declares, and a CRC.
fn attachment_fits(body: &[u8]) -> bool {
    let string_end = |at: usize| -> Option<usize> {
        let len = u32::from_le_bytes(body.get(at..at.checked_add(4)?)?.try_into().ok()?) as usize;
        at.checked_add(4)?.checked_add(len)
    };
    let fits = || -> Option<bool> {
        let media = string_end(16)?;
        let data_len_at = string_end(media)?;
        let data_len =
            u64::from_le_bytes(body.get(data_len_at..data_len_at.checked_add(8)?)?.try_into().ok()?);
        let need = (data_len_at as u64).checked_add(8)?.checked_add(data_len)?.checked_add(4)?;
        Some(need <= body.len() as u64)
    };
    fits().unwrap_or(false)
}

/// The 8 bytes that open (and close) an MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Bounds on what a file may claim, checked before allocating.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Longest record (opcode and length excluded), bytes.
    pub record: u64,
    /// Largest decompressed chunk, bytes.
    pub chunk: u64,
    /// Most messages read from one file.
    pub messages: u64,
}

/// The limits of every reader path.
///
/// * record and chunk, 256 MiB: the largest message cablesim writes is a checkpoint, 11
///   `f64` per node (5 state arrays and 6 older coordinates), 88 MB at the configuration's
///   cap of 1,000,000 cells; a chunk holds at least that one message.  A length above that
///   is damage, and is refused before any buffer is sized by it.
/// * messages, 2^32: the archive's sequence numbers are `u32`, and a run is capped at 10^9
///   steps; a larger count is not an archive cablesim wrote (and would exhaust memory in
///   the readers' per-step tables).
pub const LIMITS: Limits = Limits { record: 256 << 20, chunk: 256 << 20, messages: 1 << 32 };

/// How the read of a file ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// The footer and the closing magic were read.
    Complete,
    /// The data ends cleanly (a data-end record) but the summary or the footer after it is
    /// missing or damaged: every message was read.
    SummaryDamaged {
        /// Byte offset of the first unreadable summary byte.
        offset: u64,
        /// Why.
        reason: String,
    },
    /// The data section stops being readable at `offset`: the messages before it were read.
    Cut {
        /// Byte offset of the record that is cut or damaged.
        offset: u64,
        /// Why.
        reason: String,
    },
}

impl Ending {
    /// Whether every message of the file was read.
    pub fn data_complete(&self) -> bool {
        !matches!(self, Ending::Cut { .. })
    }

    /// A one-line description, `None` for a complete file.
    pub fn describe(&self, size: u64) -> Option<String> {
        match self {
            Ending::Complete => None,
            Ending::SummaryDamaged { offset, reason } => Some(format!(
                "all data read, but the summary is unreadable at byte {offset} of {size}: {reason}"
            )),
            Ending::Cut { offset, reason } => Some(format!("cut at byte {offset} of {size}: {reason}")),
        }
    }
}

/// A file that cannot be read as an MCAP at all.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    /// Zero bytes.
    #[error("the file is empty (0 bytes), not an MCAP archive")]
    Empty,
    /// No MCAP magic at the start.
    #[error("the file does not start with the MCAP magic (not an MCAP archive; {0} bytes)")]
    NoMagic(u64),
}

/// What the record callback can do: go on, or stop the read with an error of the caller's.
pub type Step<E> = Result<(), E>;

struct Cursor<'a> {
    buf: &'a [u8],
}

/// One record's frame: opcode, body, and the offset just past it; `Err` is the reason the
/// record at this offset cannot be read.
fn frame<'a>(c: &Cursor<'a>, pos: usize, limits: &Limits) -> Result<(u8, &'a [u8], usize), String> {
    let rest = c.buf.len() - pos;
    if rest < 9 {
        return Err(format!("the record header is cut ({rest} of 9 bytes)"));
    }
    let opcode = c.buf[pos];
    let mut len_bytes = [0u8; 8];
    len_bytes.copy_from_slice(&c.buf[pos + 1..pos + 9]);
    let len = u64::from_le_bytes(len_bytes);
    if opcode == op::CHUNK && len == u64::MAX {
        // The mcap writer puts this placeholder and fills the length in when it closes the
        // chunk.
        return Err("this chunk was still open (its length is filled in when it closes): the writer \
                    stopped while writing it"
            .into());
    }
    if len > limits.record {
        return Err(format!(
            "record (opcode 0x{opcode:02x}) claims {len} bytes, above the {}-byte record limit",
            limits.record
        ));
    }
    let avail = (rest - 9) as u64;
    if len > avail {
        return Err(format!("record (opcode 0x{opcode:02x}) is cut: {avail} of its {len} bytes are present"));
    }
    let end = pos + 9 + len as usize;
    Ok((opcode, &c.buf[pos + 9..end], end))
}

/// Walks the records of a file (chunks flattened), calling `f` for each; stops at the first
/// unreadable one.  Returns how the read ended, or the caller's error.
pub fn scan<E>(
    buf: &[u8],
    limits: &Limits,
    mut f: impl FnMut(Record<'_>) -> Step<E>,
) -> Result<Result<Ending, ScanError>, E> {
    if buf.is_empty() {
        return Ok(Err(ScanError::Empty));
    }
    if buf.len() < MAGIC.len() || &buf[..MAGIC.len()] != MAGIC {
        return Ok(Err(ScanError::NoMagic(buf.len() as u64)));
    }
    let c = Cursor { buf };
    let mut messages = 0u64;
    let mut pos = MAGIC.len();
    let mut in_summary = false;
    let cut = |pos: usize, in_summary: bool, reason: String| {
        let offset = pos as u64;
        Ok(Ok(if in_summary {
            Ending::SummaryDamaged { offset, reason }
        } else {
            Ending::Cut { offset, reason }
        }))
    };
    loop {
        if pos == buf.len() {
            return cut(pos, in_summary, "the file ends here, without a footer".into());
        }
        let (opcode, body, next) = match frame(&c, pos, limits) {
            Ok(x) => x,
            Err(reason) => {
                // A cut uncompressed chunk still yields its complete records.
                if !in_summary && buf[pos] == op::CHUNK {
                    if let Some(r) = partial_chunk(&buf[pos..], limits, &mut messages, &mut f)? {
                        return cut(pos, false, format!("{reason}; {r}"));
                    }
                }
                return cut(pos, in_summary, reason);
            }
        };
        match opcode {
            op::FOOTER => {
                return if &buf[next..] == MAGIC {
                    Ok(Ok(Ending::Complete))
                } else {
                    cut(next, true, "the closing magic after the footer is missing or damaged".into())
                };
            }
            op::DATA_END => in_summary = true,
            // The summary repeats what the data section holds; it is not delivered.
            _ if in_summary => {
                if let Err(e) = parse_record(opcode, body) {
                    return cut(
                        pos,
                        true,
                        format!("summary record (opcode 0x{opcode:02x}) does not parse: {e}"),
                    );
                }
            }
            op::CHUNK => {
                let rec = match parse_record(opcode, body) {
                    Ok(Record::Chunk { header, data }) => chunk_records(&header, data, limits),
                    Ok(_) => Err("chunk does not parse".to_string()),
                    Err(e) => Err(format!("chunk does not parse: {e}")),
                };
                let inner = match rec {
                    Ok(inner) => inner,
                    Err(reason) => return cut(pos, false, reason),
                };
                let parsed = match chunk_parsed(&inner, limits) {
                    Ok(parsed) => parsed,
                    Err(reason) => return cut(pos, false, reason),
                };
                let n_msg = parsed.iter().filter(|r| matches!(r, Record::Message { .. })).count() as u64;
                if messages + n_msg > limits.messages {
                    return cut(pos, false, format!("the {}-message limit is reached", limits.messages));
                }
                messages += n_msg;
                for r in parsed {
                    f(r)?;
                }
            }
            _ => match parse_record(opcode, body) {
                Ok(r) => {
                    if matches!(r, Record::Message { .. }) {
                        if messages >= limits.messages {
                            return cut(
                                pos,
                                false,
                                format!("the {}-message limit is reached", limits.messages),
                            );
                        }
                        messages += 1;
                    }
                    f(r)?;
                }
                Err(e) => {
                    return cut(pos, false, format!("record (opcode 0x{opcode:02x}) does not parse: {e}"))
                }
            },
        }
        pos = next;
    }
}

/// The records of a decompressed chunk, all framed and parsed before any is delivered (a
/// damaged chunk is dropped whole), or why they are not.
fn chunk_parsed<'a>(inner: &'a [u8], limits: &Limits) -> Result<Vec<Record<'a>>, String> {
    let sub = Cursor { buf: inner };
    let mut p = 0;
    let mut framed = Vec::new();
    while p < inner.len() {
        let (o, b, n) = frame(&sub, p, limits).map_err(|reason| format!("inside the chunk: {reason}"))?;
        framed.push((o, b));
        p = n;
    }
    framed
        .into_iter()
        .map(|(o, b)| {
            parse_record(o, b)
                .map_err(|e| format!("a record (opcode 0x{o:02x}) in the chunk does not parse: {e}"))
        })
        .collect()
}

/// The decompressed, CRC-checked records of a chunk.
fn chunk_records<'a>(
    h: &mcap::records::ChunkHeader,
    data: Cow<'a, [u8]>,
    limits: &Limits,
) -> Result<Cow<'a, [u8]>, String> {
    if h.uncompressed_size > limits.chunk {
        return Err(format!(
            "chunk claims {} uncompressed bytes, above the {}-byte chunk limit",
            h.uncompressed_size, limits.chunk
        ));
    }
    let out: Cow<'a, [u8]> = match h.compression.as_str() {
        "" => data,
        "zstd" => Cow::Owned(
            zstd::bulk::decompress(&data, h.uncompressed_size as usize)
                .map_err(|e| format!("zstd chunk does not decompress: {e}"))?,
        ),
        "lz4" => {
            // The frame decoder stops at the end of the data: a cut frame gives fewer bytes
            // than declared (refused below).  At most one byte more than declared is read.
            use std::io::Read;
            let mut out = Vec::with_capacity(h.uncompressed_size as usize);
            lz4::Decoder::new(&data[..])
                .and_then(|d| d.take(h.uncompressed_size + 1).read_to_end(&mut out))
                .map_err(|e| format!("lz4 chunk does not decompress: {e}"))?;
            Cow::Owned(out)
        }
        other => {
            return Err(format!("chunk compression {other:?} is not supported (cablesim reads lz4 and zstd)"))
        }
    };
    if out.len() as u64 != h.uncompressed_size {
        return Err(format!(
            "chunk decompresses to {} bytes, its header says {}",
            out.len(),
            h.uncompressed_size
        ));
    }
    if h.uncompressed_crc != 0 && crc32fast::hash(&out) != h.uncompressed_crc {
        return Err("chunk fails its CRC".into());
    }
    Ok(out)
}

/// The complete records of an uncompressed chunk whose end is cut (`rest` starts at the
/// chunk's opcode).  `Ok(None)` when nothing could be taken from it (compressed, or its header
/// is cut); otherwise what was recovered.
fn partial_chunk<E>(
    rest: &[u8],
    limits: &Limits,
    messages: &mut u64,
    f: &mut impl FnMut(Record<'_>) -> Step<E>,
) -> Result<Option<String>, E> {
    // opcode, length, then start time, end time, uncompressed size (u64), crc (u32),
    // compression (u32 length + bytes), records length (u64), records.
    let b = &rest[9.min(rest.len())..];
    let u32_at = |p: usize| b.get(p..p + 4).map(|s| u32::from_le_bytes(s.try_into().expect("4 bytes")));
    let Some(clen) = u32_at(28) else { return Ok(None) };
    if clen != 0 {
        return Ok(None);
    }
    let start = 32 + 8;
    if b.len() < start {
        return Ok(None);
    }
    let records = &b[start..];
    let sub = Cursor { buf: records };
    let mut p = 0;
    let mut n = 0u64;
    while let Ok((o, body, next)) = frame(&sub, p, limits) {
        let Ok(r) = parse_record(o, body) else { break };
        if matches!(r, Record::Message { .. }) {
            if *messages >= limits.messages {
                break;
            }
            *messages += 1;
        }
        f(r)?;
        n += 1;
        p = next;
    }
    Ok(Some(format!("{n} complete records taken from the cut uncompressed chunk")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(buf: &[u8]) -> (usize, Result<Ending, ScanError>) {
        let mut n = 0;
        let r = scan::<()>(buf, &LIMITS, |_| {
            n += 1;
            Ok(())
        })
        .unwrap();
        (n, r)
    }

    #[test]
    fn a_record_length_near_2_pow_64_is_refused_before_allocating() {
        let mut b = MAGIC.to_vec();
        b.push(op::HEADER);
        b.extend_from_slice(&(u64::MAX - 3).to_le_bytes());
        assert_eq!(b.len(), 17);
        let (n, r) = count(&b);
        assert_eq!(n, 0);
        match r.unwrap() {
            Ending::Cut { offset: 8, reason } => assert!(reason.contains("record limit"), "{reason}"),
            e => panic!("{e:?}"),
        }
    }

    /// An LZ4 chunk's data is checked as a whole: decompressed to exactly its declared size
    /// (never more than one byte past it) and against its CRC; a frame cut into its data, a
    /// wrong size either way, a wrong CRC and bytes that are no LZ4 frame are refused, a CRC
    /// of 0 (none written) is not checked.
    #[test]
    fn an_lz4_chunk_is_refused_unless_its_size_and_crc_match() {
        use std::io::Write;
        let payload: Vec<u8> = (0..5000u32).flat_map(|i| (i % 251).to_le_bytes()).collect();
        let mut enc = lz4::EncoderBuilder::new().build(Vec::new()).unwrap();
        enc.write_all(&payload).unwrap();
        let (frame, done) = enc.finish();
        done.unwrap();
        let crc = crc32fast::hash(&payload);
        let header = |size: u64, crc: u32| mcap::records::ChunkHeader {
            message_start_time: 0,
            message_end_time: 0,
            uncompressed_size: size,
            uncompressed_crc: crc,
            compression: "lz4".into(),
            compressed_size: frame.len() as u64,
        };
        fn read(h: &mcap::records::ChunkHeader, d: &[u8]) -> Result<Vec<u8>, String> {
            chunk_records(h, Cow::Borrowed(d), &LIMITS).map(|c| c.into_owned())
        }
        let size = payload.len() as u64;
        assert_eq!(read(&header(size, crc), &frame).unwrap(), payload);
        assert_eq!(read(&header(size, 0), &frame).unwrap(), payload);
        let refused = |h: mcap::records::ChunkHeader, d: &[u8], why: &str| match read(&h, d) {
            Ok(out) => panic!("{why}: accepted ({} bytes)", out.len()),
            Err(e) => assert!(e.contains("lz4") || e.contains("bytes") || e.contains("CRC"), "{why}: {e}"),
        };
        refused(header(size, crc ^ 1), &frame, "wrong CRC");
        refused(header(size - 1, crc), &frame, "declared one byte short");
        refused(header(size + 1, crc), &frame, "declared one byte long");
        refused(header(size, crc), &frame[..frame.len() / 2], "cut frame");
        // The frame's trailer (end mark, content checksum: 8 bytes) cut: its data is whole,
        // and the chunk's CRC vouches for it; one byte of the data cut as well: refused.
        assert_eq!(read(&header(size, crc), &frame[..frame.len() - 1]).unwrap(), payload);
        refused(header(size, crc), &frame[..frame.len() - 9], "frame cut into its last block");
        refused(header(size, crc), &payload[..64], "not an LZ4 frame");
        refused(header(LIMITS.chunk + 1, crc), &frame, "above the chunk limit");
    }

    #[test]
    fn empty_and_foreign_bytes_are_errors() {
        assert!(matches!(count(&[]).1, Err(ScanError::Empty)));
        assert!(matches!(count(b"hello world").1, Err(ScanError::NoMagic(11))));
    }

    #[test]
    fn a_cut_uncompressed_chunk_yields_its_complete_records() {
        let mut w =
            mcap::WriteOptions::new().compression(None).create(std::io::Cursor::new(Vec::new())).unwrap();
        let s = w.add_schema("s", "protobuf", b"").unwrap();
        let ch = w.add_channel(s, "/t", "protobuf", &Default::default()).unwrap();
        for i in 0..10u32 {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i,
                log_time: i as u64,
                publish_time: 0,
            };
            w.write_to_known_channel(&h, &[7u8; 100]).unwrap();
        }
        w.finish().unwrap();
        let full = w.into_inner().into_inner();
        let all = |b: &[u8]| {
            let mut m = 0;
            let e = scan::<()>(b, &LIMITS, |r| {
                m += usize::from(matches!(r, Record::Message { .. }));
                Ok(())
            })
            .unwrap()
            .unwrap();
            (m, e)
        };
        assert_eq!(all(&full), (10, Ending::Complete));
        // Find the chunk and cut it after its 4th message (each message record: 9 + 22 + 100).
        let mut cut_at = None;
        for len in (8..full.len()).rev() {
            let (m, e) = all(&full[..len]);
            if m == 4 && matches!(e, Ending::Cut { .. }) {
                cut_at = Some((len, e));
                break;
            }
        }
        let (_, e) = cut_at.expect("a cut keeping 4 of the 10 messages of the chunk");
        match e {
            Ending::Cut { reason, .. } => assert!(reason.contains("cut uncompressed chunk"), "{reason}"),
            e => panic!("{e:?}"),
        }
    }
}
