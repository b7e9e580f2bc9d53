//! A writer of MCAP files (<https://mcap.dev/spec>, version 0), the container Foxglove,
//! Lichtblick and the `mcap` tools open: the magic, a Header, each Schema and Channel
//! before the channel's first Message, the Messages in the order written, Data End
//! with the data section's CRC-32, then a summary (every Schema and Channel, and the
//! Statistics), the Summary Offsets of its three groups, the Footer and the magic.
//!
//! Unchunked: readers read it from start to end (the `mcap` Python package does so
//! when a file has no chunk index), and a run cut short leaves every message written
//! before the cut readable.

use std::collections::BTreeMap;
use std::io::{self, Write};

/// The 8 bytes at both ends of an MCAP file.
pub const MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

const OP_HEADER: u8 = 0x01;
const OP_FOOTER: u8 = 0x02;
const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_MESSAGE: u8 = 0x05;
const OP_STATISTICS: u8 = 0x0B;
const OP_SUMMARY_OFFSET: u8 = 0x0E;
const OP_DATA_END: u8 = 0x0F;

/// A schema: its name, encoding (`jsonschema`) and text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Schema {
    /// The type's name (`foxglove.PoseInFrame`).
    pub name: String,
    /// The schema's encoding (`jsonschema`).
    pub encoding: String,
    /// The schema itself.
    pub data: Vec<u8>,
}

/// A channel: its topic, message encoding and schema (an index of [`McapWriter::schema`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Channel {
    /// The topic (`/pose/estimate`).
    pub topic: String,
    /// How messages are encoded (`json`).
    pub message_encoding: String,
    /// The schema's id.
    pub schema_id: u16,
}

/// Bytes of one record's content.
#[derive(Default)]
struct Record(Vec<u8>);

impl Record {
    fn u8(mut self, v: u8) -> Self {
        self.0.push(v);
        self
    }
    fn u16(mut self, v: u16) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn bytes(mut self, b: &[u8]) -> Self {
        self.0.extend_from_slice(&(b.len() as u32).to_le_bytes());
        self.0.extend_from_slice(b);
        self
    }
    fn str(self, s: &str) -> Self {
        self.bytes(s.as_bytes())
    }
    fn raw(mut self, b: &[u8]) -> Self {
        self.0.extend_from_slice(b);
        self
    }
}

/// An MCAP file being written to `W`.
pub struct McapWriter<W: Write> {
    out: W,
    /// Bytes written so far (the position of the next record).
    written: u64,
    crc: crc32fast::Hasher,
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    /// Channels whose Channel record (and schema) is in the file.
    announced: Vec<bool>,
    schemas_announced: Vec<bool>,
    sequence: Vec<u32>,
    counts: BTreeMap<u16, u64>,
    times: Option<(u64, u64)>,
}

impl<W: Write> McapWriter<W> {
    /// Starts a file on `out`: the magic and a Header naming `library`.
    pub fn new(out: W, library: &str) -> io::Result<Self> {
        let mut w = Self {
            out,
            written: 0,
            crc: crc32fast::Hasher::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            announced: Vec::new(),
            schemas_announced: Vec::new(),
            sequence: Vec::new(),
            counts: BTreeMap::new(),
            times: None,
        };
        w.put(&MAGIC)?;
        w.record(OP_HEADER, Record::default().str("").str(library))?;
        Ok(w)
    }

    /// Registers a schema; returns its id (written before its first channel's message).
    pub fn schema(&mut self, schema: Schema) -> u16 {
        self.schemas.push(schema);
        self.schemas_announced.push(false);
        self.schemas.len() as u16
    }

    /// Registers a channel; returns its id (written before its first message).
    pub fn channel(&mut self, channel: Channel) -> u16 {
        self.channels.push(channel);
        self.announced.push(false);
        self.sequence.push(0);
        (self.channels.len() - 1) as u16
    }

    /// Writes one message on `channel` logged at `log_time_ns` (also its publish time).
    pub fn message(&mut self, channel: u16, log_time_ns: u64, data: &[u8]) -> io::Result<()> {
        let c = channel as usize;
        if !self.announced[c] {
            let s = self.channels[c].schema_id as usize - 1;
            if !self.schemas_announced[s] {
                self.schemas_announced[s] = true;
                let r = schema_record(s as u16 + 1, &self.schemas[s]);
                self.record(OP_SCHEMA, r)?;
            }
            self.announced[c] = true;
            let r = channel_record(channel, &self.channels[c]);
            self.record(OP_CHANNEL, r)?;
        }
        let seq = self.sequence[c];
        self.sequence[c] = seq.wrapping_add(1);
        *self.counts.entry(channel).or_default() += 1;
        self.times = Some(match self.times {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        let r = Record::default()
            .u16(channel)
            .u32(seq)
            .u64(log_time_ns)
            .u64(log_time_ns)
            .raw(data);
        self.record(OP_MESSAGE, r)
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.counts.values().sum()
    }

    /// Ends the file: Data End, the summary, its offsets, the Footer and the magic;
    /// returns the output.
    pub fn finish(mut self) -> io::Result<W> {
        let crc = std::mem::take(&mut self.crc).finalize();
        self.record(OP_DATA_END, Record::default().u32(crc))?;
        let summary_start = self.written;
        let mut offsets = Vec::new();
        let start = self.written;
        for (i, s) in self.schemas.clone().iter().enumerate() {
            self.record(OP_SCHEMA, schema_record(i as u16 + 1, s))?;
        }
        offsets.push((OP_SCHEMA, start, self.written - start));
        let start = self.written;
        for (i, c) in self.channels.clone().iter().enumerate() {
            self.record(OP_CHANNEL, channel_record(i as u16, c))?;
        }
        offsets.push((OP_CHANNEL, start, self.written - start));
        let start = self.written;
        let (first, last) = self.times.unwrap_or((0, 0));
        let mut counts = Record::default();
        for (c, n) in &self.counts {
            counts = counts.u16(*c).u64(*n);
        }
        let stats = Record::default()
            .u64(self.message_count())
            .u16(self.schemas.len() as u16)
            .u32(self.channels.len() as u32)
            .u32(0)
            .u32(0)
            .u32(0)
            .u64(first)
            .u64(last)
            .bytes(&counts.0);
        self.record(OP_STATISTICS, stats)?;
        offsets.push((OP_STATISTICS, start, self.written - start));
        let offsets_start = self.written;
        for (op, start, len) in offsets {
            let r = Record::default().u8(op).u64(start).u64(len);
            self.record(OP_SUMMARY_OFFSET, r)?;
        }
        let footer = Record::default()
            .u64(summary_start)
            .u64(offsets_start)
            .u32(0);
        self.record(OP_FOOTER, footer)?;
        self.put(&MAGIC)?;
        self.out.flush()?;
        Ok(self.out)
    }

    fn record(&mut self, op: u8, r: Record) -> io::Result<()> {
        let mut head = [0u8; 9];
        head[0] = op;
        head[1..].copy_from_slice(&(r.0.len() as u64).to_le_bytes());
        self.put(&head)?;
        self.put(&r.0)
    }

    fn put(&mut self, b: &[u8]) -> io::Result<()> {
        self.out.write_all(b)?;
        self.crc.update(b);
        self.written += b.len() as u64;
        Ok(())
    }
}

fn schema_record(id: u16, s: &Schema) -> Record {
    Record::default()
        .u16(id)
        .str(&s.name)
        .str(&s.encoding)
        .bytes(&s.data)
}

fn channel_record(id: u16, c: &Channel) -> Record {
    Record::default()
        .u16(id)
        .u16(c.schema_id)
        .str(&c.topic)
        .str(&c.message_encoding)
        .u32(0) // no metadata
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The records of a file: (opcode, content), between the two magics.
    fn records(b: &[u8]) -> Vec<(u8, Vec<u8>)> {
        assert_eq!(&b[..8], &MAGIC);
        assert_eq!(&b[b.len() - 8..], &MAGIC);
        let mut out = Vec::new();
        let mut i = 8;
        while i < b.len() - 8 {
            let len = u64::from_le_bytes(b[i + 1..i + 9].try_into().unwrap()) as usize;
            out.push((b[i], b[i + 9..i + 9 + len].to_vec()));
            i += 9 + len;
        }
        assert_eq!(i, b.len() - 8, "records end where the magic starts");
        out
    }

    #[test]
    fn a_file_holds_its_messages_in_order_and_a_summary_that_finds_them() {
        let mut w = McapWriter::new(Vec::new(), "botlab").unwrap();
        let s = w.schema(Schema {
            name: "foxglove.PoseInFrame".into(),
            encoding: "jsonschema".into(),
            data: b"{}".to_vec(),
        });
        let json = |topic: &str| Channel {
            topic: topic.into(),
            message_encoding: "json".into(),
            schema_id: s,
        };
        let a = w.channel(json("/a"));
        let b = w.channel(json("/b"));
        w.message(a, 5, b"{\"x\":1}").unwrap();
        w.message(b, 7, b"{}").unwrap();
        w.message(a, 9, b"{\"x\":2}").unwrap();
        let bytes = w.finish().unwrap();
        let ops: Vec<u8> = records(&bytes).iter().map(|r| r.0).collect();
        assert_eq!(
            ops,
            [
                1, 3, 4, 5, 4, 5, 5, 0x0F, 3, 4, 4, 0x0B, 0x0E, 0x0E, 0x0E, 2
            ]
        );
        let recs = records(&bytes);
        // The third message: channel 0, sequence 1, log time 9, its data.
        let m = &recs[6].1;
        assert_eq!(u16::from_le_bytes([m[0], m[1]]), 0);
        assert_eq!(u32::from_le_bytes(m[2..6].try_into().unwrap()), 1);
        assert_eq!(u64::from_le_bytes(m[6..14].try_into().unwrap()), 9);
        assert_eq!(&m[22..], b"{\"x\":2}");
        // The data section's CRC covers everything before Data End.
        let data_end = bytes.len() - 8 - recs[7..].iter().map(|r| 9 + r.1.len()).sum::<usize>();
        let crc = crc32fast::hash(&bytes[..data_end]);
        assert_eq!(recs[7].1, crc.to_le_bytes());
        // Statistics: 3 messages from 5 to 9 ns.
        let st = &recs[11].1;
        assert_eq!(u64::from_le_bytes(st[..8].try_into().unwrap()), 3);
        assert_eq!(u64::from_le_bytes(st[26..34].try_into().unwrap()), 5);
        assert_eq!(u64::from_le_bytes(st[34..42].try_into().unwrap()), 9);
        // The footer points at the summary, whose first record is a Schema.
        let f = &recs[15].1;
        let summary = u64::from_le_bytes(f[..8].try_into().unwrap()) as usize;
        assert_eq!(bytes[summary], OP_SCHEMA);
        let offsets = u64::from_le_bytes(f[8..16].try_into().unwrap()) as usize;
        assert_eq!(bytes[offsets], OP_SUMMARY_OFFSET);
    }
}
