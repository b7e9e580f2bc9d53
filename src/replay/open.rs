//! Opening a log for replay: its format told from its name and first bytes, read into a
//! [`SensorStream`], with what the log itself says of the run (a RON recording's start,
//! seed and stack configuration).

use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result};

use super::carmen::read_carmen;
use super::carmen_stream::{carmen_stream, sorted_laser_poses};
use super::recording::read_recording;
use super::stream::{ScanTiming, SensorStream};
use super::synthetic_odometry::{SyntheticOdometryConfig, synthesize_odometry};
use crate::config::StackConfig;
use crate::geometry::Pose2;
use crate::lcm::log::SYNC_BYTES;

/// The kinds of log `botlab replay` reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogFormat {
    /// A course LCM event log (starts with the LCM sync word).
    Lcm,
    /// A RON recording of `botlab run --record` (`.ron`).
    Recording,
    /// A CARMEN text log.
    Carmen,
}

/// How to read a log.
#[derive(Clone, Debug, Default)]
pub struct LogOptions {
    /// LCM logs: the channel of reference (and mapping mode's known) poses.
    pub poses_channel: String,
    /// LCM logs: scan time corrections.
    pub timing: ScanTiming,
    /// CARMEN logs: replace the odometry by the laser poses plus seeded drift.
    pub synthetic_odometry: Option<u64>,
    /// Seconds added to the reference poses' stamps before scoring.
    pub reference_offset_s: f64,
}

/// A log read for replay.
#[derive(Clone, Debug)]
pub struct OpenedLog {
    /// Its format.
    pub format: LogFormat,
    /// The sensor stream.
    pub stream: SensorStream,
    /// Where the robot started, when the log says (recordings).
    pub start: Option<Pose2>,
    /// The run's seed, when the log says (recordings).
    pub seed: Option<u64>,
    /// The stack configuration of the run, when the log says (recordings).
    pub stack: Option<StackConfig>,
}

/// Tells the format by the extension (`.ron`) or the first bytes (LCM's sync word).
pub fn log_format(path: &Path) -> Result<LogFormat> {
    if path.extension().is_some_and(|e| e == "ron") {
        return Ok(LogFormat::Recording);
    }
    let mut head = [0u8; 4];
    let mut f = std::fs::File::open(path).with_context(|| format!("{}", path.display()))?;
    let n = f
        .read(&mut head)
        .with_context(|| format!("{}", path.display()))?;
    Ok(if n == 4 && head == SYNC_BYTES {
        LogFormat::Lcm
    } else {
        LogFormat::Carmen
    })
}

/// Reads the log at `path`.
pub fn open_log(path: &Path, opts: &LogOptions) -> Result<OpenedLog> {
    let format = log_format(path)?;
    let mut log = match format {
        LogFormat::Recording => {
            let rec = read_recording(path)?;
            OpenedLog {
                format,
                stream: rec.to_sensor_stream(),
                start: Some(rec.start),
                seed: Some(rec.seed),
                stack: rec.stack,
            }
        }
        LogFormat::Lcm => OpenedLog {
            format,
            stream: SensorStream::from_lcm(path, &opts.poses_channel, &opts.timing)?,
            start: None,
            seed: None,
            stack: None,
        },
        LogFormat::Carmen => OpenedLog {
            format,
            stream: carmen_log_stream(path, opts.synthetic_odometry)?,
            start: None,
            seed: None,
            stack: None,
        },
    };
    if opts.reference_offset_s != 0.0 {
        let dt = opts.reference_offset_s;
        log.stream.truth.iter_mut().for_each(|p| p.t += dt);
    }
    Ok(log)
}

/// A CARMEN log as a stream: its laser poses are the reference; the odometry is its
/// ODOM lines, or, with `synthetic`, the laser poses plus seeded drift.
fn carmen_log_stream(path: &Path, synthetic: Option<u64>) -> Result<SensorStream> {
    let log = read_carmen(path)?;
    let odometry = synthetic.map(|seed| {
        synthesize_odometry(
            &sorted_laser_poses(&log),
            &SyntheticOdometryConfig::default(),
            seed,
        )
    });
    Ok(carmen_stream(&log, odometry.as_deref()).into_sensor_stream())
}
