//! A log's records, chunks opened, each checked before the `mcap` crate parses it. The
//! file's framing and its chunks are read here, not by the crate, because fuzzing found
//! its reader fail on damaged logs: it reserves memory for a string as long as the
//! string's length field says (a 60-byte file claiming a 2 GB attachment name ran out of
//! memory; so did a chunk index whose map it read past its end), and it loops for ever on
//! a chunk whose compressed data ends before the size it claims. Here every length field
//! is checked against the bytes really there,
//! a chunk is decompressed only as far as its data goes (growing with what comes out, at
//! most [`MAX_CHUNK`]) and must come to the size it claims with its CRC; the first record
//! that fails ends the reading, with the reason, as a log cut short by a crash does.

use std::collections::HashMap;
use std::io::Read;

use mcap::records::Record;

/// The most a chunk may hold once decompressed: our writer ends a chunk each second or at
/// 8 MB.
pub const MAX_CHUNK: u64 = 256 << 20;

/// Opcodes (MCAP's specification).
mod op {
    pub const HEADER: u8 = 0x01;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const CHUNK: u8 = 0x06;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0a;
    pub const METADATA: u8 = 0x0c;
    pub const METADATA_INDEX: u8 = 0x0d;
}

/// Where a log is read from, once for each pass over it: a file, read as it goes (so that
/// a log of any length takes the memory of its biggest record), or bytes in memory.
pub trait LogSource {
    /// Its records from the start.
    fn records(&self) -> Records<Box<dyn Read + '_>>;
}

impl LogSource for [u8] {
    fn records(&self) -> Records<Box<dyn Read + '_>> {
        Records::new(Box::new(self), self.len() as u64)
    }
}

impl LogSource for Vec<u8> {
    fn records(&self) -> Records<Box<dyn Read + '_>> {
        self.as_slice().records()
    }
}

/// A log file, opened anew for each pass; its size taken once, when it is named.
#[derive(Clone, Debug)]
pub struct LogFile {
    file: std::path::PathBuf,
    len: u64,
}

impl LogFile {
    /// `file`, a regular file of at most `limit` bytes (see `input_file`).
    pub fn open(file: &std::path::Path, limit: u64) -> anyhow::Result<LogFile> {
        let len = crate::files::input_file::regular_len(file, limit, "log")?;
        Ok(LogFile {
            file: file.to_owned(),
            len,
        })
    }
}

/// How much of a log file is read at a time.
const READ_BUFFER: usize = 1 << 20;

impl LogSource for LogFile {
    fn records(&self) -> Records<Box<dyn Read + '_>> {
        match std::fs::File::open(&self.file) {
            // Read no further than the size it had when it was named (a log being
            // written grows).
            Ok(f) => Records::new(
                Box::new(std::io::BufReader::with_capacity(
                    READ_BUFFER,
                    f.take(self.len),
                )),
                self.len,
            ),
            Err(e) => Records::failed(Box::new(std::io::empty()), format!("opening it: {e}")),
        }
    }
}

/// Every record of a log in order, those inside chunks in place of their chunk. A log
/// must end with its closing magic: one without (cut short by a crash) ends the reading
/// with an error saying where, after every whole record before the cut.
pub struct Records<R> {
    /// The file's bytes not yet read.
    src: R,
    /// How far the file has been read.
    offset: u64,
    /// The file's size.
    len: u64,
    /// The chunk being read: its records, how far they have been read, and where the
    /// chunk is in the file.
    chunk: Option<(Vec<u8>, usize, u64)>,
    /// Why the reading ended, once it has.
    ended: Option<End>,
}

/// How a reading ends early.
enum End {
    /// Not begun: why (not MCAP, not opened), not said yet.
    Refused(String),
    /// A bad record was read, or the end: nothing after it is.
    Done,
}

/// A record may be at most this big: half the memory a command's inputs may take, so that
/// a record and what it decompresses to ([`MAX_CHUNK`]) stay within it.
const MAX_RECORD: u64 = crate::files::input_file::MEMORY_BUDGET / 2;

impl<R: Read> Records<R> {
    /// Reads `src`, an MCAP file of `len` bytes.
    pub fn new(mut src: R, len: u64) -> Records<R> {
        let mut magic = [0u8; 8];
        let began = len >= 8 && src.read_exact(&mut magic).is_ok() && magic == *mcap::MAGIC;
        Records {
            src,
            offset: 8,
            len,
            chunk: None,
            ended: (!began).then(|| {
                End::Refused("not an MCAP file (it does not begin with MCAP's magic)".into())
            }),
        }
    }

    /// A reading that failed before it began, for `why`.
    fn failed(src: R, why: String) -> Records<R> {
        Records {
            src,
            offset: 0,
            len: 0,
            chunk: None,
            ended: Some(End::Refused(why)),
        }
    }

    fn next_record(&mut self) -> Option<Result<Record<'static>, String>> {
        loop {
            if let Some((records, at, chunk_at)) = &mut self.chunk {
                if *at < records.len() {
                    let inner = *at;
                    let framed = frame(&records[*at..]);
                    let chunk_at = *chunk_at;
                    return Some(
                        framed
                            .and_then(|(opcode, body, len)| {
                                *at += len;
                                parse(opcode, body)
                            })
                            .map_err(|e| {
                                format!("in the chunk at byte {chunk_at}, {inner} bytes in: {e}")
                            }),
                    );
                }
                self.chunk = None;
            }
            let at = self.offset;
            let left = self.len - self.offset;
            if left == 8 {
                let mut magic = [0u8; 8];
                let read = self.src.read_exact(&mut magic);
                self.offset = self.len;
                return match read.is_ok() && magic == *mcap::MAGIC {
                    true => None,
                    false => Some(Err(format!(
                        "at byte {at}: 8 bytes that are not MCAP's closing magic"
                    ))),
                };
            }
            if left == 0 {
                return Some(Err(format!(
                    "cut short at byte {at}: the log ends without its footer and closing \
                     magic (its writing did not finish)"
                )));
            }
            let mut head = [0u8; 9];
            if left < 9 || self.src.read_exact(&mut head).is_err() {
                return Some(Err(format!(
                    "cut short at byte {at}: a record's opcode and length cut ({left} bytes left)"
                )));
            }
            let opcode = head[0];
            let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
            if len > left - 9 {
                return Some(Err(format!(
                    "at byte {at}: a record of kind {opcode:#04x} claiming {len} bytes, past \
                     the end of the file ({} bytes left)",
                    left - 9
                )));
            }
            if len > MAX_RECORD {
                return Some(Err(format!(
                    "at byte {at}: a record of kind {opcode:#04x} claiming {len} bytes, more \
                     than any this build writes"
                )));
            }
            let mut body = vec![0u8; len as usize];
            if let Err(e) = self.src.read_exact(&mut body) {
                return Some(Err(format!("at byte {at}: reading a record: {e}")));
            }
            self.offset += 9 + len;
            let located = |e: String| format!("at byte {at}: {e}");
            if opcode != op::CHUNK {
                return Some(parse(opcode, &body).map_err(located));
            }
            match open_chunk(&body) {
                Ok(records) => self.chunk = Some((records, 0, at)),
                Err(e) => return Some(Err(located(e))),
            }
        }
    }
}

impl<R: Read> Iterator for Records<R> {
    type Item = Result<Record<'static>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        match self.ended.take() {
            Some(End::Done) => {
                self.ended = Some(End::Done);
                None
            }
            Some(End::Refused(why)) => {
                self.ended = Some(End::Done);
                Some(Err(why))
            }
            None => {
                let record = self.next_record();
                if !matches!(record, Some(Ok(_))) {
                    self.ended = Some(End::Done);
                }
                record.map(|r| r.map_err(|e| format!("damaged: {e}")))
            }
        }
    }
}

/// The opcode, body and framed length of the record `bytes` begins with.
fn frame(bytes: &[u8]) -> Result<(u8, &[u8], usize), String> {
    let mut at = Fields { body: bytes, at: 0 };
    let framed = at.take(1).zip(at.u64()).and_then(|(opcode, len)| {
        let body = at.take(usize::try_from(len).ok()?)?;
        Some((opcode[0], body, at.at))
    });
    framed.ok_or_else(|| format!("a record cut short ({} bytes left)", bytes.len()))
}

/// A record, its length fields (and an attachment's CRC) checked first.
fn parse(opcode: u8, body: &[u8]) -> Result<Record<'static>, String> {
    check(opcode, body)?;
    if opcode == op::ATTACHMENT {
        // Checked whole by `check`: the CRC is its last 4 bytes, of all before them.
        let (fields, crc) = body.split_at(body.len() - 4);
        let crc = u32::from_le_bytes(crc.try_into().unwrap_or_default());
        if crc != 0 && crc32fast::hash(fields) != crc {
            return Err("an attachment whose CRC does not match".into());
        }
    }
    mcap::parse_record(opcode, body)
        .map(Record::into_owned)
        .map_err(|e| e.to_string())
}

/// A chunk's records, decompressed and checked against its size and CRC.
fn open_chunk(body: &[u8]) -> Result<Vec<u8>, String> {
    let mut at = Fields { body, at: 0 };
    let header = at.skip(16).and_then(|()| {
        let size = at.u64()?;
        let crc = at.u32()?;
        let compression = at.string()?;
        let len = at.u64()?;
        let data = at.take(usize::try_from(len).ok()?)?;
        Some((size, crc, compression, data))
    });
    let (size, crc, compression, data) =
        header.ok_or_else(|| format!("a chunk ({} bytes) cut short", body.len()))?;
    if size > MAX_CHUNK {
        return Err(format!(
            "a chunk claiming {size} bytes, more than {MAX_CHUNK}"
        ));
    }
    let mut records = Vec::new();
    let read = match compression {
        b"zstd" => zstd::stream::read::Decoder::with_buffer(data)
            .and_then(|d| d.take(size + 1).read_to_end(&mut records)),
        b"" => data.take(size + 1).read_to_end(&mut records),
        other => {
            return Err(format!(
                "a chunk compressed with '{}', which this build does not read",
                String::from_utf8_lossy(other)
            ));
        }
    };
    read.map_err(|e| format!("a chunk's data: {e}"))?;
    if records.len() as u64 != size {
        return Err(format!(
            "a chunk claiming {size} bytes whose data comes to {}",
            records.len()
        ));
    }
    if crc != 0 && crc32fast::hash(&records) != crc {
        return Err("a chunk whose CRC does not match".into());
    }
    Ok(records)
}

/// One message: its channel's topic and its data.
pub struct Message {
    /// The channel's topic.
    pub topic: String,
    /// The message's bytes.
    pub data: Vec<u8>,
}

/// Every message of `log` with its channel's topic, in order; a message on a channel
/// not yet described is an error.
pub fn messages<L: LogSource + ?Sized>(
    log: &L,
) -> impl Iterator<Item = Result<Message, String>> + '_ {
    let mut topics: HashMap<u16, String> = HashMap::new();
    log.records().filter_map(move |record| match record {
        Ok(Record::Channel(c)) => {
            topics.insert(c.id, c.topic);
            None
        }
        Ok(Record::Message { header, data }) => Some(match topics.get(&header.channel_id) {
            Some(topic) => Ok(Message {
                topic: topic.clone(),
                data: data.into_owned(),
            }),
            None => Err(format!(
                "a message on channel {} before the channel",
                header.channel_id
            )),
        }),
        Ok(_) => None,
        Err(e) => Some(Err(e)),
    })
}

/// Whether every length field in the body of a record of kind `opcode` fits in it.
fn check(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut at = Fields { body, at: 0 };
    let fits = match opcode {
        op::HEADER => at.string().and(at.string()).map(drop),
        op::SCHEMA => at
            .skip(2)
            .and(at.string())
            .and(at.string())
            .and(at.bytes32())
            .map(drop),
        op::CHANNEL => at
            .skip(4)
            .and(at.string())
            .and(at.string())
            .and(at.string_map()),
        op::CHUNK => at.skip(28).and(at.string()).map(drop),
        // The crate reads the map's entries (u16 → u64) until it has read at least the
        // map's length: a length that is not a whole number of them would shift the
        // string after it.
        op::CHUNK_INDEX => at
            .skip(32)
            .and(at.bytes32().filter(|map| map.len() % 10 == 0))
            .and(at.skip(8))
            .and(at.string())
            .map(drop),
        op::ATTACHMENT => at
            .skip(16)
            .and(at.string())
            .and(at.string())
            .and(at.bytes64())
            .and(at.skip(4)),
        op::ATTACHMENT_INDEX => at.skip(40).and(at.string()).and(at.string()).map(drop),
        op::METADATA => at.string().and(at.string_map()),
        op::METADATA_INDEX => at.skip(16).and(at.string()).map(drop),
        _ => Some(()),
    };
    fits.ok_or_else(|| {
        format!(
            "a record of kind {opcode:#04x} ({} bytes) whose fields claim more bytes than it has",
            body.len()
        )
    })
}

/// A cursor over a record's body that moves only over bytes that are there.
struct Fields<'a> {
    body: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.at.checked_add(n)?;
        let taken = self.body.get(self.at..end)?;
        self.at = end;
        Some(taken)
    }

    fn skip(&mut self, n: usize) -> Option<()> {
        self.take(n).map(|_| ())
    }

    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }

    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }

    /// A `u32` length and as many bytes (a string, a schema's data, a map).
    fn bytes32(&mut self) -> Option<&'a [u8]> {
        let n = self.u32()?;
        self.take(usize::try_from(n).ok()?)
    }

    /// A `u64` length and as many bytes (an attachment's data).
    fn bytes64(&mut self) -> Option<&'a [u8]> {
        let n = self.u64()?;
        self.take(usize::try_from(n).ok()?)
    }

    fn string(&mut self) -> Option<&'a [u8]> {
        self.bytes32()
    }

    /// A map of strings to strings: its length in bytes, then pairs that fill it exactly.
    fn string_map(&mut self) -> Option<()> {
        let mut map = Fields {
            body: self.bytes32()?,
            at: 0,
        };
        while map.at < map.body.len() {
            map.string()?;
            map.string()?;
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An attachment record's body: the times, its name, its media type, its data, a CRC.
    fn attachment(name_len: u32, data_len: u64, crc: bool) -> Vec<u8> {
        let mut body = vec![0u8; 16];
        body.extend_from_slice(&name_len.to_le_bytes());
        body.extend_from_slice(b"flat");
        body.extend_from_slice(&0u32.to_le_bytes());
        body.extend_from_slice(&data_len.to_le_bytes());
        body.extend_from_slice(&[7, 7]);
        if crc {
            body.extend_from_slice(&[0; 4]);
        }
        body
    }

    #[test]
    fn length_fields_beyond_the_record_are_refused() {
        assert_eq!(check(op::ATTACHMENT, &attachment(4, 2, true)), Ok(()));
        // A name of 2 GB in a record of 40 bytes: the crate would reserve the 2 GB.
        assert!(check(op::ATTACHMENT, &attachment(2_000_000_000, 2, true)).is_err());
        // Data ending where the CRC should be: the crate would slice past the end.
        assert!(check(op::ATTACHMENT, &attachment(4, 2, false)).is_err());
        assert!(check(op::ATTACHMENT, &attachment(4, u64::MAX, true)).is_err());
        // A map whose last value runs past the map's own length.
        let mut metadata = Vec::new();
        metadata.extend_from_slice(&1u32.to_le_bytes());
        metadata.push(b'g');
        metadata.extend_from_slice(&9u32.to_le_bytes()); // the map: 9 bytes
        metadata.extend_from_slice(&1u32.to_le_bytes());
        metadata.push(b'k');
        metadata.extend_from_slice(&100u32.to_le_bytes());
        assert!(check(op::METADATA, &metadata).is_err());
        assert!(check(op::HEADER, &[]).is_err());
        // A chunk index whose map of 9 bytes the crate would read as 10, taking the
        // compression string's length from the wrong place (out of memory, by fuzzing).
        let index = |map_len: u32| {
            let mut body = vec![0u8; 32];
            body.extend_from_slice(&map_len.to_le_bytes());
            body.extend_from_slice(&vec![0u8; map_len as usize]);
            body.extend_from_slice(&[0u8; 8]);
            body.extend_from_slice(&4u32.to_le_bytes());
            body.extend_from_slice(b"zstd");
            body.extend_from_slice(&[0u8; 16]);
            check(op::CHUNK_INDEX, &body)
        };
        assert_eq!(index(20), Ok(()));
        assert!(index(9).is_err());
        // A chunk whose zstd data ends before the size it claims (the crate's reader
        // looped for ever on it), one claiming too much, one of another compression.
        let chunk = |size: u64, compression: &[u8], data: &[u8]| {
            let mut body = vec![0u8; 16];
            body.extend_from_slice(&size.to_le_bytes());
            body.extend_from_slice(&0u32.to_le_bytes());
            body.extend_from_slice(&(compression.len() as u32).to_le_bytes());
            body.extend_from_slice(compression);
            body.extend_from_slice(&(data.len() as u64).to_le_bytes());
            body.extend_from_slice(data);
            open_chunk(&body)
        };
        let records = b"\x05\x02\0\0\0\0\0\0\0ab";
        let zstd = zstd::bulk::compress(records, 3).unwrap_or_default();
        assert_eq!(chunk(11, b"zstd", &zstd).as_deref(), Ok(&records[..]));
        let short = chunk(500, b"zstd", &zstd).unwrap_err();
        assert_eq!(short, "a chunk claiming 500 bytes whose data comes to 11");
        assert!(chunk(11, b"zstd", &zstd[..zstd.len() - 3]).is_err());
        assert!(
            chunk(MAX_CHUNK + 1, b"zstd", &zstd)
                .unwrap_err()
                .contains("more than")
        );
        assert!(chunk(11, b"lz4", &zstd).unwrap_err().contains("'lz4'"));
        assert_eq!(chunk(11, b"", records).as_deref(), Ok(&records[..]));
        assert_eq!(
            check(0x05, &[]),
            Ok(()),
            "messages are the crate's to check"
        );
    }
}
