//! A log's records, chunks opened, each checked before the `mcap` crate parses it: the
//! crate reserves memory for a string as long as the string's length field says (a 60-byte
//! file claiming a 2 GB attachment name aborts the process) and slices an attachment's
//! CRC without checking it is there (a panic). Here every length field of a record is
//! checked against the bytes the record really holds first; a record that fails is the
//! end of the reading, with the reason, as a damaged chunk is.

use std::collections::HashMap;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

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

/// Every record of `bytes` in order, those inside chunks in place of their chunk; the
/// magic at the end is not required (a log cut short by a crash has none).
pub struct Records<'a> {
    rest: &'a [u8],
    reader: LinearReader,
    failed: bool,
}

impl<'a> Records<'a> {
    /// Reads `bytes`, an MCAP file (its magic is checked by the first record's read).
    pub fn new(bytes: &'a [u8]) -> Records<'a> {
        let options = LinearReaderOptions::default()
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(bytes.len());
        Records {
            rest: bytes,
            reader: LinearReader::new_with_options(options),
            failed: false,
        }
    }
}

impl Iterator for Records<'_> {
    type Item = Result<Record<'static>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        while let Some(event) = self.reader.next_event() {
            let record = match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.rest.len());
                    self.reader.insert(n).copy_from_slice(&self.rest[..n]);
                    self.reader.notify_read(n);
                    self.rest = &self.rest[n..];
                    continue;
                }
                Ok(LinearReadEvent::Record { data, opcode }) => check(opcode, data)
                    .and_then(|()| mcap::parse_record(opcode, data).map_err(|e| e.to_string()))
                    .map(Record::into_owned),
                Err(e) => Err(e.to_string()),
            };
            self.failed = record.is_err();
            return Some(record);
        }
        None
    }
}

/// One message: its channel's topic and its data.
pub struct Message {
    /// The channel's topic.
    pub topic: String,
    /// The message's bytes.
    pub data: Vec<u8>,
}

/// Every message of `bytes` with its channel's topic, in order; a message on a channel
/// not yet described is an error.
pub fn messages(bytes: &[u8]) -> impl Iterator<Item = Result<Message, String>> + '_ {
    let mut topics: HashMap<u16, String> = HashMap::new();
    Records::new(bytes).filter_map(move |record| match record {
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
        op::HEADER => at.string().and_then(|()| at.string()),
        op::SCHEMA => at
            .skip(2)
            .and_then(|()| at.string())
            .and_then(|()| at.string())
            .and_then(|()| at.bytes32()),
        op::CHANNEL => at
            .skip(4)
            .and_then(|()| at.string())
            .and_then(|()| at.string())
            .and_then(|()| at.string_map()),
        op::CHUNK => at.skip(28).and_then(|()| at.string()),
        op::CHUNK_INDEX => at
            .skip(32)
            .and_then(|()| at.bytes32())
            .and_then(|()| at.skip(8))
            .and_then(|()| at.string()),
        op::ATTACHMENT => at
            .skip(16)
            .and_then(|()| at.string())
            .and_then(|()| at.string())
            .and_then(|()| at.bytes64())
            .and_then(|()| at.skip(4)),
        op::ATTACHMENT_INDEX => at
            .skip(40)
            .and_then(|()| at.string())
            .and_then(|()| at.string()),
        op::METADATA => at.string().and_then(|()| at.string_map()),
        op::METADATA_INDEX => at.skip(16).and_then(|()| at.string()),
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

impl Fields<'_> {
    fn skip(&mut self, n: usize) -> Option<()> {
        let end = self.at.checked_add(n)?;
        (end <= self.body.len()).then(|| self.at = end)
    }

    fn length(&mut self, width: usize) -> Option<usize> {
        let bytes = self.body.get(self.at..self.at.checked_add(width)?)?;
        self.at += width;
        let mut le = [0u8; 8];
        le[..width].copy_from_slice(bytes);
        usize::try_from(u64::from_le_bytes(le)).ok()
    }

    /// A `u32` length and as many bytes (a string, a schema's data, a map).
    fn bytes32(&mut self) -> Option<()> {
        let n = self.length(4)?;
        self.skip(n)
    }

    /// A `u64` length and as many bytes (an attachment's data).
    fn bytes64(&mut self) -> Option<()> {
        let n = self.length(8)?;
        self.skip(n)
    }

    fn string(&mut self) -> Option<()> {
        self.bytes32()
    }

    /// A map of strings to strings: its length in bytes, then pairs that fill it exactly.
    fn string_map(&mut self) -> Option<()> {
        let n = self.length(4)?;
        let end = self.at.checked_add(n)?;
        if end > self.body.len() {
            return None;
        }
        let mut inner = Fields {
            body: &self.body[..end],
            at: self.at,
        };
        while inner.at < end {
            inner.string()?;
            inner.string()?;
        }
        self.at = end;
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
        assert_eq!(
            check(0x05, &[]),
            Ok(()),
            "messages are the crate's to check"
        );
    }
}
