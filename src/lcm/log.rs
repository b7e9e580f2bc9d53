//! The LCM event-log container: reading whole events out of a byte buffer and surviving
//! damaged regions (files and writing: `lcm_log_io`).
//!
//! Format (LCM's `lcm_eventlog`, see `../shared/data/README.md`, "LCM event log
//! format"): a file is a sequence of events, each
//! `u32 sync 0xEDA1DA01, i64 event number, i64 timestamp (µs), i32 channel length,
//! i32 data length, channel bytes, data bytes`, all big-endian, with nothing between
//! events. The container knows nothing of message types (see `lcm_codec`).
//!
//! Damage is data, not a crash: a cut file, garbage between events or a corrupted
//! header ends the event in hand with a [`LogDamage`] naming the byte offset, and every
//! whole event before it is kept. In [`ReadMode::Resync`] (the default, meant for
//! `botlab replay`) the reader then scans forward for the next sync word and goes on,
//! reporting each damaged region and how many bytes it skipped.

/// The word that opens every event.
pub const SYNC_WORD: u32 = 0xEDA1_DA01;
/// Bytes in an event header (sync, number, timestamp, two lengths).
pub const HEADER_LEN: usize = 28;
/// The longest channel name accepted; LCM itself caps names well below this, so a longer
/// one means a corrupt header.
pub const MAX_CHANNEL_LEN: usize = 256;
/// The largest message accepted (64 MiB): guards against allocating from a corrupt length.
pub const MAX_DATA_LEN: usize = 64 << 20;

/// The sync word as it appears in the file.
pub const SYNC_BYTES: [u8; 4] = SYNC_WORD.to_be_bytes();

/// One event of a log. `data` borrows the log's buffer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Event<'a> {
    /// Byte offset of the event's sync word in the log.
    pub offset: usize,
    /// The event number the logger gave it.
    pub number: i64,
    /// When the logger received it, µs since the Unix epoch (the logger's clock; message
    /// `utime` fields keep the recording clock).
    pub timestamp_us: i64,
    /// The channel name.
    pub channel: String,
    /// The encoded message (fingerprint first, see `lcm_types`).
    pub data: &'a [u8],
}

/// What was wrong at a damaged place.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DamageKind {
    /// The four bytes where an event should start are not the sync word.
    #[error("expected sync word 0xeda1da01, found {found:#010x}")]
    BadSync {
        /// The word found instead.
        found: u32,
    },
    /// The file ends inside an event.
    #[error("truncated event: needs {needed} bytes, only {available} left in the file")]
    Truncated {
        /// Bytes the event needs from its start.
        needed: usize,
        /// Bytes left in the file from the event's start.
        available: usize,
    },
    /// The channel length is negative, zero or longer than [`MAX_CHANNEL_LEN`].
    #[error("absurd channel length {len} (allowed 1..={MAX_CHANNEL_LEN})")]
    BadChannelLength {
        /// The length read.
        len: i32,
    },
    /// The data length is negative or larger than [`MAX_DATA_LEN`].
    #[error("absurd data length {len} (allowed 0..={MAX_DATA_LEN})")]
    BadDataLength {
        /// The length read.
        len: i32,
    },
    /// The channel name is not UTF-8.
    #[error("channel name is not UTF-8")]
    BadChannelName,
}

/// A damaged region of a log.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("byte offset {offset}: {kind}; skipped {skipped} bytes{}", resume_text(*.resumed_at))]
pub struct LogDamage {
    /// Byte offset where the damage was found (where an event should have started).
    pub offset: usize,
    /// What was wrong.
    pub kind: DamageKind,
    /// Bytes skipped before reading resumed (to the end of the file if it did not).
    pub skipped: usize,
    /// Where reading resumed at the next sync word; `None` when it stopped.
    pub resumed_at: Option<usize>,
}

fn resume_text(resumed_at: Option<usize>) -> String {
    match resumed_at {
        Some(o) => format!(", resumed at byte {o}"),
        None => ", reading stopped".to_string(),
    }
}

/// What to do after damage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReadMode {
    /// Stop at the first damage.
    Strict,
    /// Scan forward for the next sync word and go on: garbage between events happens
    /// in real logs (interrupted writes, concatenated files).
    #[default]
    Resync,
}

/// Reads events from a log held in memory (see `lcm_log_io::LogFile` for files). As an iterator it yields each whole event
/// as `Ok` and each damaged region as `Err`; in [`ReadMode::Strict`] nothing follows
/// the first `Err`.
#[derive(Clone, Debug)]
pub struct LogReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    mode: ReadMode,
    done: bool,
}

/// Every event of a log and every damaged region, in file order.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadOutcome<'a> {
    /// The whole events.
    pub events: Vec<Event<'a>>,
    /// The damaged regions (at most one in [`ReadMode::Strict`]); empty for a clean log.
    pub damage: Vec<LogDamage>,
}

impl ReadOutcome<'_> {
    /// Total bytes skipped over damage.
    pub fn skipped_bytes(&self) -> usize {
        self.damage.iter().map(|d| d.skipped).sum()
    }
}

impl<'a> LogReader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8], mode: ReadMode) -> Self {
        Self {
            bytes,
            pos: 0,
            mode,
            done: false,
        }
    }

    /// Reads the whole log.
    pub fn read_all(bytes: &'a [u8], mode: ReadMode) -> ReadOutcome<'a> {
        let mut out = ReadOutcome::default();
        for item in Self::new(bytes, mode) {
            match item {
                Ok(e) => out.events.push(e),
                Err(d) => out.damage.push(d),
            }
        }
        out
    }

    /// Parses the event at `at`, or says what is wrong there.
    fn parse_at(&self, at: usize) -> Result<(Event<'a>, usize), DamageKind> {
        let rest = self.bytes.get(at..).unwrap_or(&[]);
        let truncated = |needed: usize| DamageKind::Truncated {
            needed,
            available: rest.len(),
        };
        let Some(header) = rest.get(..HEADER_LEN) else {
            // A cut header still shows a bad sync word when its first four bytes are there.
            if let Some(found) = word_u32(rest, 0).filter(|&w| w != SYNC_WORD) {
                return Err(DamageKind::BadSync { found });
            }
            return Err(truncated(HEADER_LEN));
        };
        let found = word_u32(header, 0).unwrap_or(0);
        if found != SYNC_WORD {
            return Err(DamageKind::BadSync { found });
        }
        let number = word_i64(header, 4).unwrap_or(0);
        let timestamp_us = word_i64(header, 12).unwrap_or(0);
        let channel_len = word_u32(header, 20).unwrap_or(0) as i32;
        let data_len = word_u32(header, 24).unwrap_or(0) as i32;
        let channel_n = usize::try_from(channel_len)
            .ok()
            .filter(|n| (1..=MAX_CHANNEL_LEN).contains(n))
            .ok_or(DamageKind::BadChannelLength { len: channel_len })?;
        let data_n = usize::try_from(data_len)
            .ok()
            .filter(|&n| n <= MAX_DATA_LEN)
            .ok_or(DamageKind::BadDataLength { len: data_len })?;
        let total = HEADER_LEN + channel_n + data_n;
        let body = rest
            .get(HEADER_LEN..total)
            .ok_or_else(|| truncated(total))?;
        let (channel, data) = body.split_at(channel_n);
        let channel = std::str::from_utf8(channel).map_err(|_| DamageKind::BadChannelName)?;
        Ok((
            Event {
                offset: at,
                number,
                timestamp_us,
                channel: channel.to_string(),
                data,
            },
            total,
        ))
    }

    /// The offset of the next sync word strictly after `from`, if any.
    fn next_sync_after(&self, from: usize) -> Option<usize> {
        let tail = self.bytes.get(from + 1..)?;
        tail.windows(4)
            .position(|w| w == SYNC_BYTES)
            .map(|p| from + 1 + p)
    }
}

impl<'a> Iterator for LogReader<'a> {
    type Item = Result<Event<'a>, LogDamage>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done || self.pos >= self.bytes.len() {
            return None;
        }
        let at = self.pos;
        match self.parse_at(at) {
            Ok((event, len)) => {
                self.pos = at + len;
                Some(Ok(event))
            }
            Err(kind) => {
                let resumed_at = match self.mode {
                    ReadMode::Strict => None,
                    ReadMode::Resync => self.next_sync_after(at),
                };
                let end = resumed_at.unwrap_or(self.bytes.len());
                match resumed_at {
                    Some(p) => self.pos = p,
                    None => self.done = true,
                }
                Some(Err(LogDamage {
                    offset: at,
                    kind,
                    skipped: end - at,
                    resumed_at,
                }))
            }
        }
    }
}

fn word_u32(b: &[u8], at: usize) -> Option<u32> {
    let w: [u8; 4] = b.get(at..at + 4)?.try_into().ok()?;
    Some(u32::from_be_bytes(w))
}

fn word_i64(b: &[u8], at: usize) -> Option<i64> {
    let w: [u8; 8] = b.get(at..at + 8)?.try_into().ok()?;
    Some(i64::from_be_bytes(w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::log_io::two_event_log as fixture;

    #[test]
    fn reads_back_what_was_written() {
        let b = fixture();
        let out = LogReader::read_all(&b, ReadMode::Strict);
        assert!(out.damage.is_empty());
        assert_eq!(out.events.len(), 2);
        let e = &out.events[1];
        assert_eq!(
            (
                e.offset,
                e.number,
                e.timestamp_us,
                e.channel.as_str(),
                e.data
            ),
            (30, 8, 2, "BC", &[][..])
        );
        assert_eq!(out.events[0].data, &[0xAB]);
    }

    #[test]
    fn cut_mid_event_keeps_the_whole_ones() {
        let b = fixture();
        for cut in 31..b.len() {
            let out = LogReader::read_all(&b[..cut], ReadMode::Resync);
            assert_eq!(out.events.len(), 1, "cut at {cut}");
            let d = &out.damage[0];
            assert_eq!((d.offset, d.skipped, d.resumed_at), (30, cut - 30, None));
            assert!(
                matches!(d.kind, DamageKind::Truncated { available, .. } if available == cut - 30)
            );
        }
    }

    #[test]
    fn garbage_between_events_is_skipped_in_resync_mode() {
        let mut b = fixture();
        b.splice(30..30, [1u8, 2, 3, 0xED, 0xA1]);
        let strict = LogReader::read_all(&b, ReadMode::Strict);
        assert_eq!(strict.events.len(), 1);
        assert_eq!(
            strict.damage[0].kind,
            DamageKind::BadSync { found: 0x0102_03ED }
        );
        assert_eq!(
            strict.damage[0].to_string(),
            "byte offset 30: expected sync word 0xeda1da01, found 0x010203ed; skipped 35 bytes, reading stopped"
        );
        let resync = LogReader::read_all(&b, ReadMode::Resync);
        assert_eq!(resync.events.len(), 2);
        assert_eq!(resync.events[1].offset, 35);
        assert_eq!((resync.damage.len(), resync.skipped_bytes()), (1, 5));
        assert_eq!(resync.damage[0].resumed_at, Some(35));
    }

    #[test]
    fn absurd_lengths_are_damage_not_allocations() {
        let mut b = fixture();
        b[20..24].copy_from_slice(&(-1i32).to_be_bytes());
        let out = LogReader::read_all(&b, ReadMode::Resync);
        assert_eq!(out.damage[0].kind, DamageKind::BadChannelLength { len: -1 });
        assert_eq!(out.events.len(), 1, "the second event survives resync");
        let mut b = fixture();
        b[24..28].copy_from_slice(&i32::MAX.to_be_bytes());
        let out = LogReader::read_all(&b, ReadMode::Strict);
        assert_eq!(
            out.damage[0].kind,
            DamageKind::BadDataLength { len: i32::MAX }
        );
        let mut b = fixture();
        b[24..28].copy_from_slice(&1000i32.to_be_bytes());
        let out = LogReader::read_all(&b, ReadMode::Strict);
        assert_eq!(
            out.damage[0].kind,
            DamageKind::Truncated {
                needed: 1029,
                available: 60
            }
        );
    }

    #[test]
    fn tiny_inputs_do_not_panic() {
        for n in 0..8 {
            let b = vec![0xEDu8; n];
            let out = LogReader::read_all(&b, ReadMode::Resync);
            assert!(out.events.is_empty());
            assert_eq!(out.damage.len(), usize::from(n > 0));
        }
    }
}
