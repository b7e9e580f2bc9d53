//! Records every message the robot receives, as it arrives, to an LCM event log in the
//! course's format, on a thread of its own (disk latency never delays a serial reader).
//!
//! Channels and types (what `botlab replay` reads back): LIDAR `lidar_t` (the turn in
//! the stack's convention converted back with `LidarMsg::from_scan`: `utime` the
//! turn's start, `times` the beams', intensities 0), ODOMETRY `odometry_t` (what the stack was fed), MBOT_ODOMETRY `odometry_t`
//! (the board's, when the stack uses encoder odometry), MBOT_ENCODERS `mbot_encoder_t`
//! (slots 0 and 1), MBOT_IMU `mbot_imu_t` (the course type: gyro, accel, mag, roll/pitch/
//! yaw, temp; the quaternion has no field there), MBOT_MOTOR_COMMAND
//! `mbot_motor_command_t` (each velocity command sent). The board messages with no
//! course type (MBOT_VEL, MBOT_MOTOR_VEL, MBOT_MOTOR_PWM, MBOT_ANALOG_IN) are recorded
//! as the board's packed struct image (not LCM-encoded; replay counts and skips them).
//! Event timestamps are the Pi clock at arrival; message `utime`s are the board's.
//!
//! The log is flushed at least every `flush_period` and when the last sender is gone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};

use crate::lcm::log_io::{LogError, LogWriter};

/// One message to record.
#[derive(Clone, Debug)]
pub struct LogItem {
    /// Arrival time, µs (Pi clock).
    pub timestamp_us: i64,
    /// The channel.
    pub channel: &'static str,
    /// The encoded message.
    pub data: Vec<u8>,
}

/// What the recorder wrote.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// The log.
    pub path: PathBuf,
    /// Events written per channel.
    pub counts: BTreeMap<String, u64>,
    /// Flushes done.
    pub flushes: u64,
    /// The first write error, if any (recording then stops; the robot goes on).
    pub error: Option<String>,
}

/// The recorder thread and its input.
pub struct Recorder {
    /// Where the threads send what they received.
    pub tx: Sender<LogItem>,
    handle: JoinHandle<RecordSummary>,
}

impl Recorder {
    /// Creates the log and starts the thread.
    pub fn start(path: &Path, flush_period: Duration) -> Result<Self, LogError> {
        let writer = LogWriter::create(path)?;
        let (tx, rx) = crossbeam_channel::unbounded();
        let path = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("lcm-recorder".into())
            .spawn(move || record(writer, rx, path, flush_period))
            .map_err(LogError::Write)?;
        Ok(Self { tx, handle })
    }

    /// Drops this sender, waits for the other senders to be gone and the log flushed.
    pub fn finish(self) -> RecordSummary {
        drop(self.tx);
        self.handle.join().unwrap_or_else(|_| RecordSummary {
            error: Some("the recorder thread panicked".into()),
            ..Default::default()
        })
    }
}

fn record<W: std::io::Write>(
    mut writer: LogWriter<W>,
    rx: Receiver<LogItem>,
    path: PathBuf,
    flush_period: Duration,
) -> RecordSummary {
    let mut summary = RecordSummary {
        path,
        ..Default::default()
    };
    let mut last_flush = Instant::now();
    let mut dirty = false;
    loop {
        let wait = flush_period.saturating_sub(last_flush.elapsed());
        match rx.recv_timeout(wait) {
            Ok(item) => {
                if summary.error.is_none() {
                    match writer.write_event(item.timestamp_us, item.channel, &item.data) {
                        Ok(_) => {
                            *summary.counts.entry(item.channel.to_string()).or_default() += 1;
                            dirty = true;
                        }
                        Err(e) => summary.error = Some(e.to_string()),
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= flush_period {
            if dirty && summary.error.is_none() {
                if let Err(e) = writer.flush() {
                    summary.error = Some(e.to_string());
                }
                summary.flushes += 1;
            }
            dirty = false;
            last_flush = Instant::now();
        }
    }
    if summary.error.is_none() {
        if let Err(e) = writer.flush() {
            summary.error = Some(e.to_string());
        }
        summary.flushes += 1;
    }
    summary
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::log::ReadMode;
    use crate::lcm::log_io::LogFile;

    #[test]
    fn records_flushes_while_running_and_on_finish() {
        let path = std::env::temp_dir().join(format!("botlab-rec-{}.log", std::process::id()));
        let rec = Recorder::start(&path, Duration::from_millis(50)).unwrap();
        let tx = rec.tx.clone();
        tx.send(LogItem {
            timestamp_us: 1,
            channel: "A",
            data: vec![1],
        })
        .unwrap();
        // Flushed within the period, while the recorder still runs.
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(
            LogFile::open(&path)
                .unwrap()
                .read(ReadMode::Strict)
                .events
                .len(),
            1
        );
        tx.send(LogItem {
            timestamp_us: 2,
            channel: "B",
            data: vec![],
        })
        .unwrap();
        drop(tx);
        let s = rec.finish();
        assert_eq!(s.error, None);
        assert_eq!(s.counts.values().sum::<u64>(), 2);
        let file = LogFile::open(&path).unwrap();
        let out = file.read(ReadMode::Strict);
        assert_eq!(
            out.events
                .iter()
                .map(|e| e.channel.as_str())
                .collect::<Vec<_>>(),
            ["A", "B"]
        );
        std::fs::remove_file(&path).unwrap();
    }
}
