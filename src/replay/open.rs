//! Opening a log for replay: its format told from its content, read into a
//! [`SensorStream`], with what the log itself says of the run (a RON recording's start,
//! seed and stack configuration) and the counts of records read, used and skipped.
//!
//! A file that is none of the formats is refused, naming what was expected; so is a
//! pose channel asked for that the log does not have.

use std::io::Read;
use std::path::Path;

use anyhow::Result;

use super::carmen::{CarmenLog, read_carmen};
use super::carmen_quantised::derive_quantised_times;
use super::carmen_stream::{carmen_stream, sorted_laser_poses};
use super::carmen_times::derive_backward_times;
use super::recording::read_recording;
use super::stream::{ScanTiming, SensorStream};
use super::synthetic_odometry::{SyntheticOdometryConfig, synthesize_odometry};
use crate::config::StackConfig;
use crate::geometry::Pose2;
use crate::lcm::log::SYNC_BYTES;
use crate::mapping::config::MapConfig;
use crate::output::report::RecordCounts;
use crate::sensor::plausibility::PlausibilityConfig;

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
    /// LCM logs: the channel of mapping mode's known poses (`None`: TRUE_POSE when
    /// the log has it). A channel asked for and absent is an error.
    pub poses_channel: Option<String>,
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
    /// Records read, used and skipped.
    pub counts: RecordCounts,
    /// What the reader noticed and worked around (printed as warnings).
    pub warnings: Vec<String>,
}

/// What `botlab replay` reads, for messages.
const EXPECTED: &str = "an LCM event log (starting with the sync word 0xEDA1DA01), a RON recording of `botlab run --record` (`(name: ..., events: [...])`), or a CARMEN text log (FLASER, RAWLASER, ROBOTLASER or ODOM lines)";

/// Tells the format by the content: LCM's sync word, a RON recording's opening
/// (`(` then `name:`), else a CARMEN log (whose reader then has to find its lines).
pub fn log_format(path: &Path) -> Result<LogFormat> {
    let mut head = [0u8; 256];
    let mut f =
        std::fs::File::open(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let n = f
        .read(&mut head)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let head = &head[..n];
    if head.starts_with(&SYNC_BYTES) {
        return Ok(LogFormat::Lcm);
    }
    let text = String::from_utf8_lossy(head);
    let code = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect::<Vec<_>>()
        .join(" ");
    if code.starts_with('(') && code[1..].trim_start().starts_with("name") {
        return Ok(LogFormat::Recording);
    }
    Ok(LogFormat::Carmen)
}

/// Reads the log at `path`.
pub fn open_log(path: &Path, opts: &LogOptions) -> Result<OpenedLog> {
    let format = log_format(path)?;
    let mut log = match format {
        LogFormat::Recording => {
            let rec = read_recording(path)?;
            let mut stream = rec.to_sensor_stream();
            // A recording is the MBot's (simulated or real): the robot's gate.
            stream.gate_odometry(PlausibilityConfig::default(), false);
            let mut counts = RecordCounts::default();
            for (k, n) in [
                ("scans", stream.scans.len()),
                ("odometry", stream.odometry.len()),
                ("reference poses", stream.truth.len()),
            ] {
                RecordCounts::add(&mut counts.read, k, n);
                RecordCounts::add(&mut counts.used, k, n);
            }
            OpenedLog {
                format,
                stream,
                start: Some(rec.start),
                seed: Some(rec.seed),
                stack: rec.stack,
                counts,
                warnings: Vec::new(),
            }
        }
        LogFormat::Lcm => open_lcm(path, opts)?,
        LogFormat::Carmen => open_carmen(path, opts.synthetic_odometry)?,
    };
    if opts.reference_offset_s != 0.0 {
        let dt = opts.reference_offset_s;
        log.stream.truth.iter_mut().for_each(|p| p.t += dt);
    }
    Ok(log)
}

/// An LCM log: its stream, with the pose channel checked and the records counted.
fn open_lcm(path: &Path, opts: &LogOptions) -> Result<OpenedLog> {
    let poses = opts.poses_channel.as_deref().unwrap_or("TRUE_POSE");
    let stream = SensorStream::from_lcm(path, poses, &opts.timing)?;
    let odometry = match stream.generation {
        Some(crate::lcm::profile::LcmProfile::Y2024) => "MBOT_ODOMETRY",
        _ => "ODOMETRY",
    };
    if let Some(asked) = &opts.poses_channel
        && stream.known.is_empty()
    {
        let mut channels: Vec<&str> = stream.skipped_channels.keys().map(String::as_str).collect();
        for (c, present) in [
            ("LIDAR", !stream.scans.is_empty() || stream.short_scans > 0),
            (odometry, !stream.odometry.is_empty()),
            ("TRUE_POSE", !stream.truth.is_empty()),
        ] {
            if present {
                channels.push(c);
            }
        }
        channels.sort_unstable();
        anyhow::bail!(
            "{}: --poses {asked}: the log has no pose messages on {asked} (its channels: {})",
            path.display(),
            channels.join(", ")
        );
    }
    let mut counts = RecordCounts::default();
    let s = &stream;
    RecordCounts::add(&mut counts.read, "LIDAR", s.scans.len() + s.short_scans);
    RecordCounts::add(&mut counts.read, odometry, s.odometry.len());
    RecordCounts::add(&mut counts.read, "TRUE_POSE", s.truth.len());
    RecordCounts::add(&mut counts.used, "scans", s.scans.len());
    RecordCounts::add(&mut counts.used, "odometry", s.odometry.len());
    RecordCounts::add(&mut counts.used, "reference poses", s.truth.len());
    RecordCounts::add(
        &mut counts.used,
        &format!("known poses ({poses})"),
        s.known.len(),
    );
    RecordCounts::add(
        &mut counts.skipped,
        "LIDAR of 100 beams or fewer",
        s.short_scans,
    );
    for (channel, n) in &s.skipped_channels {
        RecordCounts::add(&mut counts.read, channel, *n);
        RecordCounts::add(&mut counts.skipped, &format!("{channel} (not used)"), *n);
    }
    Ok(OpenedLog {
        format: LogFormat::Lcm,
        stream,
        start: None,
        seed: None,
        stack: None,
        counts,
        warnings: Vec::new(),
    })
}

/// A CARMEN log: refused when it has no laser line; quantised stamps, and stamps going
/// back, replaced by times derived from the file order (with a warning); its laser poses are the reference; the
/// odometry is its ODOM lines, or, with `synthetic`, the laser poses plus seeded drift.
fn open_carmen(path: &Path, synthetic: Option<u64>) -> Result<OpenedLog> {
    let mut log = read_carmen(path)?;
    if log.lasers.is_empty() {
        anyhow::bail!(
            "{}: not a log botlab reads: expected {EXPECTED}; {}",
            path.display(),
            describe_non_carmen(&log)
        );
    }
    let mut warnings = Vec::new();
    if let Some(q) = derive_quantised_times(&mut log) {
        warnings.push(format!("{}: {q}", path.display()));
    }
    if let Some(b) = derive_backward_times(&mut log) {
        warnings.push(format!("{}: {b}", path.display()));
    }
    let odometry = synthetic.map(|seed| {
        synthesize_odometry(
            &sorted_laser_poses(&log),
            &SyntheticOdometryConfig::default(),
            seed,
        )
    });
    let cs = carmen_stream(&log, odometry.as_deref());
    let mut counts = RecordCounts::default();
    RecordCounts::add(&mut counts.read, "laser lines", log.lasers.len());
    RecordCounts::add(&mut counts.read, "ODOM lines", log.odometry.len());
    RecordCounts::add(&mut counts.read, "comment lines", log.comments);
    for (kind, n) in &log.unknown {
        RecordCounts::add(&mut counts.read, &format!("{kind} lines"), *n);
        RecordCounts::add(&mut counts.skipped, &format!("{kind} lines (not used)"), *n);
    }
    RecordCounts::add(&mut counts.used, "scans", cs.scans.len());
    RecordCounts::add(
        &mut counts.used,
        "reference poses (laser poses)",
        cs.laser_poses.len(),
    );
    let odometry_kind = match synthetic {
        Some(_) => "odometry (synthetic, from the laser poses)",
        None => "odometry (ODOM lines at the scan times)",
    };
    RecordCounts::add(&mut counts.used, odometry_kind, cs.odometry.len());
    RecordCounts::add(
        &mut counts.skipped,
        "laser lines repeating the one before",
        cs.duplicates,
    );
    let no_odometry = cs.scans.len() - cs.odometry.len().min(cs.scans.len());
    RecordCounts::add(
        &mut counts.skipped,
        "scans without odometry at their time",
        no_odometry,
    );
    if cs.odometry.is_empty() {
        anyhow::bail!(
            "{}: no odometry at any scan's time (no ODOM lines; --synthetic-odometry SEED makes odometry from the laser poses)",
            path.display()
        );
    }
    // Another robot's log: only each sample's own values are checked.
    let mut stream = cs.into_sensor_stream();
    stream.gate_odometry(PlausibilityConfig::default(), true);
    Ok(OpenedLog {
        format: LogFormat::Carmen,
        stream,
        start: None,
        seed: None,
        stack: None,
        counts,
        warnings,
    })
}

/// What a file that is not a CARMEN log holds instead, for the error.
fn describe_non_carmen(log: &CarmenLog) -> String {
    let mut kinds: Vec<(&String, &usize)> = log.unknown.iter().collect();
    kinds.sort_by(|a, b| b.1.cmp(a.1));
    match kinds.first() {
        None => "the file has no records".into(),
        Some(_) => format!(
            "found no laser line, only {}",
            kinds
                .iter()
                .take(3)
                .map(|(k, n)| format!(
                    "{n} line(s) starting `{}`",
                    k.chars().take(20).collect::<String>()
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Map sizes are rounded up to this, m.
const MAP_SIZE_STEP_M: f64 = 5.0;

impl OpenedLog {
    /// `map` fitted to a log from outside the course's arena: when some odometry or
    /// reference pose comes within a metre of the edge of the map, the beams are kept
    /// to the log's own laser's reach ([`beam_reach_m`], never below
    /// `insert.max_range_m`) and the map is centred on the poses' bounding box (the
    /// reference's when the log has one: the estimate follows it, not the odometry's
    /// drift), its side the box's larger side plus that reach and a metre each way.
    /// Returns the fitted configuration and why, or `None` when `map` holds the log
    /// (the course's logs keep the course's 10 m map and 5 m beams).
    pub fn fit_map(&self, map: &MapConfig) -> Option<(MapConfig, String)> {
        let s = &self.stream;
        let odometry: Vec<_> = s.odometry.iter().map(|o| o.pose).collect();
        let reference: Vec<_> = s.truth.iter().map(|p| p.pose).collect();
        let half = map.size_m / 2.0;
        let inside = |p: &crate::geometry::Pose2| {
            (p.x - map.centre_x_m).abs() + 1.0 <= half && (p.y - map.centre_y_m).abs() + 1.0 <= half
        };
        let finite = |p: &&crate::geometry::Pose2| p.x.is_finite() && p.y.is_finite();
        if odometry.iter().chain(&reference).filter(finite).all(inside) {
            return None;
        }
        // The reference frames the map when the estimate starts in it (the estimate
        // starts at the first odometry pose): then the map follows the reference, not
        // the odometry's drift.
        let same_frame = match (odometry.first(), reference.first()) {
            (Some(o), Some(r)) => o.distance(r) <= SAME_FRAME_M,
            _ => false,
        };
        let track = if same_frame { &reference } else { &odometry };
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in track.iter().filter(finite) {
            lo = (lo.0.min(p.x), lo.1.min(p.y));
            hi = (hi.0.max(p.x), hi.1.max(p.y));
        }
        if !(lo.0 <= hi.0 && lo.1 <= hi.1) {
            return None;
        }
        let beams_m = beam_reach_m(&s.scans)
            .map_or(map.insert.max_range_m, |r| r.max(map.insert.max_range_m));
        let extent = (hi.0 - lo.0).max(hi.1 - lo.1);
        let needed = extent + 2.0 * (beams_m + 1.0);
        let size_m = (needed / MAP_SIZE_STEP_M).ceil() * MAP_SIZE_STEP_M;
        let centre = ((lo.0 + hi.0) / 2.0, (lo.1 + hi.1) / 2.0);
        let pct = BEAM_REACH_SHARE * 100.0;
        let why = format!(
            "map sized to the log: {size_m} m a side centred on ({:.1}, {:.1}) m, beams kept to {beams_m} m ({pct:.0} % of its returns are shorter; its {} span {:.1} m x {:.1} m; --stack FILE sets all three)",
            centre.0,
            centre.1,
            if same_frame {
                "reference poses"
            } else {
                "odometry poses"
            },
            hi.0 - lo.0,
            hi.1 - lo.1,
        );
        let mut fitted = *map;
        fitted.size_m = size_m;
        fitted.centre_x_m = centre.0;
        fitted.centre_y_m = centre.1;
        fitted.insert.max_range_m = beams_m;
        Some((fitted, why))
    }

    /// The median time between consecutive scans, s; `None` with fewer than two.
    pub fn median_scan_interval_s(&self) -> Option<f64> {
        let mut dt: Vec<f64> = (self.stream.scans.windows(2))
            .map(|w| w[1].time_s - w[0].time_s)
            .filter(|d| d.is_finite())
            .collect();
        if dt.is_empty() {
            return None;
        }
        let k = dt.len() / 2;
        let (_, median, _) = dt.select_nth_unstable_by(k, f64::total_cmp);
        Some(*median)
    }
}

/// Scans further apart than this, s, are sparse (the Intel lab's, 3 s; the MBot's A1
/// turns at 5.5-10 Hz).
pub const SPARSE_SCAN_S: f64 = 0.5;

/// How close the first odometry and reference poses are when both are in one frame, m.
const SAME_FRAME_M: f64 = 0.1;

/// Share of a log's returns shorter than the beam length [`beam_reach_m`] picks.
pub const BEAM_REACH_SHARE: f64 = 0.99;

/// The length within which [`BEAM_REACH_SHARE`] of the scans' returns lie, rounded up
/// to whole metres: how far the log's laser usefully reaches (the Intel lab's SICK: 14 m
/// of its 80 m; the longest 1 % are glimpses down corridors and outliers). `None`
/// without returns.
pub fn beam_reach_m(scans: &[crate::sensor::Scan]) -> Option<f64> {
    let mut r: Vec<f32> = (scans.iter().flat_map(|s| &s.beams))
        .map(|b| b.range_m)
        .filter(|r| r.is_finite() && *r > 0.0)
        .collect();
    if r.is_empty() {
        return None;
    }
    let k = ((r.len() - 1) as f64 * BEAM_REACH_SHARE).round() as usize;
    let (_, kth, _) = r.select_nth_unstable_by(k, f32::total_cmp);
    Some(f64::from(*kth).ceil())
}
