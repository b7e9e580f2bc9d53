//! LCM event-log files: reading one whole into memory, and writing a new one.
//!
//! Format: LCM's event log (see `lcm_log` and `../shared/data/README.md`, "LCM event log
//! format"). The writer numbers events consecutively and refuses any event the reader
//! would call damaged, so everything it writes reads back.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::lcm::log::{
    DamageKind, HEADER_LEN, LogReader, MAX_CHANNEL_LEN, MAX_DATA_LEN, ReadMode, ReadOutcome,
    SYNC_BYTES,
};

/// Failure to read or write a log file.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The file could not be read or written.
    #[error("{path}: {err}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        err: std::io::Error,
    },
    /// An event was refused by [`LogWriter`] (it could not be read back).
    #[error("cannot log event on channel {channel:?}: {reason}")]
    BadEvent {
        /// The channel (possibly cut to 64 characters).
        channel: String,
        /// Why.
        reason: DamageKind,
    },
    /// Writing to the sink failed.
    #[error("writing the log: {0}")]
    Write(#[from] std::io::Error),
}

/// A log file read fully into memory (logs are a few MB; events borrow from it).
#[derive(Clone, Debug)]
pub struct LogFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its bytes.
    pub bytes: Vec<u8>,
}

impl LogFile {
    /// Reads a whole file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        match std::fs::read(&path) {
            Ok(bytes) => Ok(Self { path, bytes }),
            Err(source) => Err(LogError::Io { path, err: source }),
        }
    }

    /// All events and damage, see [`LogReader::read_all`].
    pub fn read(&self, mode: ReadMode) -> ReadOutcome<'_> {
        LogReader::read_all(&self.bytes, mode)
    }

    /// One line per damaged region, prefixed with the file name (for reports).
    pub fn describe_damage(&self, outcome: &ReadOutcome<'_>) -> Vec<String> {
        outcome
            .damage
            .iter()
            .map(|d| format!("{}: {d}", self.path.display()))
            .collect()
    }
}

/// Appends events to a log, numbering them consecutively.
#[derive(Debug)]
pub struct LogWriter<W: Write> {
    sink: W,
    next_number: i64,
}

impl LogWriter<std::io::BufWriter<std::fs::File>> {
    /// Creates (or truncates) a log file, numbering events from 0.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref();
        std::fs::File::create(path)
            .map(|f| Self::new(std::io::BufWriter::new(f), 0))
            .map_err(|source| LogError::Io {
                path: path.to_path_buf(),
                err: source,
            })
    }
}

impl<W: Write> LogWriter<W> {
    /// A writer into `sink` whose first event gets number `first_number`.
    pub fn new(sink: W, first_number: i64) -> Self {
        Self {
            sink,
            next_number: first_number,
        }
    }

    /// Appends one event and returns the number it got. Refuses events the reader would
    /// call damaged (empty or over-long channel, over-large data).
    pub fn write_event(
        &mut self,
        timestamp_us: i64,
        channel: &str,
        data: &[u8],
    ) -> Result<i64, LogError> {
        let refuse = |reason| LogError::BadEvent {
            channel: channel.chars().take(64).collect(),
            reason,
        };
        // Both limits fit an i32, so the casts below are exact.
        let saturated = |n: usize| i32::try_from(n).unwrap_or(i32::MAX);
        if !(1..=MAX_CHANNEL_LEN).contains(&channel.len()) {
            return Err(refuse(DamageKind::BadChannelLength {
                len: saturated(channel.len()),
            }));
        }
        if data.len() > MAX_DATA_LEN {
            return Err(refuse(DamageKind::BadDataLength {
                len: saturated(data.len()),
            }));
        }
        let (channel_len, data_len) = (channel.len() as i32, data.len() as i32);
        let number = self.next_number;
        let mut header = Vec::with_capacity(HEADER_LEN + channel.len());
        header.extend_from_slice(&SYNC_BYTES);
        header.extend_from_slice(&number.to_be_bytes());
        header.extend_from_slice(&timestamp_us.to_be_bytes());
        header.extend_from_slice(&channel_len.to_be_bytes());
        header.extend_from_slice(&data_len.to_be_bytes());
        header.extend_from_slice(channel.as_bytes());
        self.sink.write_all(&header)?;
        self.sink.write_all(data)?;
        self.next_number = number.wrapping_add(1);
        Ok(number)
    }

    /// Flushes the sink.
    pub fn flush(&mut self) -> Result<(), LogError> {
        Ok(self.sink.flush()?)
    }

    /// The sink back (flush first when it buffers).
    pub fn into_inner(self) -> W {
        self.sink
    }
}

/// Test fixture shared with `lcm_log`'s tests: two events, #7 at t=1 µs on "A" with data
/// [0xAB] (bytes 0..30), #8 at t=2 µs on "BC" with no data (bytes 30..60).
#[cfg(test)]
pub(crate) fn two_event_log() -> Vec<u8> {
    let mut w = LogWriter::new(Vec::new(), 7);
    assert_eq!(w.write_event(1, "A", &[0xAB]).unwrap(), 7);
    assert_eq!(w.write_event(2, "BC", &[]).unwrap(), 8);
    w.into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writer_emits_exact_bytes() {
        let b = two_event_log();
        #[rustfmt::skip]
        let first: [u8; 30] = [
            0xED, 0xA1, 0xDA, 0x01, 0, 0, 0, 0, 0, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0, 1,
            0, 0, 0, 1, 0, 0, 0, 1, b'A', 0xAB,
        ];
        assert_eq!(&b[..30], &first);
        assert_eq!(b.len(), 30 + 30);
        assert_eq!(&b[30..34], &SYNC_BYTES);
        assert_eq!(&b[58..], b"BC");
    }

    #[test]
    fn writer_refuses_unreadable_events() {
        let mut w = LogWriter::new(Vec::new(), 0);
        assert!(matches!(
            w.write_event(0, "", &[]),
            Err(LogError::BadEvent { .. })
        ));
        assert!(w.write_event(0, &"x".repeat(257), &[]).is_err());
        assert_eq!(
            w.write_event(0, "ok", &[]).unwrap(),
            0,
            "refused events use no number"
        );
        w.flush().unwrap();
    }

    #[test]
    fn files_round_trip_and_errors_name_the_path() {
        let path = std::env::temp_dir().join(format!("botlab-lcm-io-{}.log", std::process::id()));
        let mut w = LogWriter::create(&path).unwrap();
        w.write_event(5, "LIDAR", &[1, 2, 3]).unwrap();
        w.flush().unwrap();
        drop(w);
        let file = LogFile::open(&path).unwrap();
        let out = file.read(ReadMode::Strict);
        assert_eq!(
            (out.events.len(), out.events[0].data),
            (1, &[1u8, 2, 3][..])
        );
        assert!(file.describe_damage(&out).is_empty());
        std::fs::remove_file(&path).unwrap();
        let err = LogFile::open(&path).unwrap_err().to_string();
        assert!(err.starts_with(&path.display().to_string()), "{err}");
    }
}
