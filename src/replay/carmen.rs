//! CARMEN log files (the Intel Research Lab benchmark and its kind): laser scans with
//! their poses, and odometry.
//!
//! Formats (CARMEN logger; `../shared/data/README.md`, "carmen/"), one message a line,
//! whitespace separated, each ending `ipc_timestamp host logger_timestamp` (very old logs
//! end with the timestamp alone; both are accepted):
//! - `FLASER n r1..rn x y theta odom_x odom_y odom_theta` — front laser, old format:
//!   field of view 180° from -90°, so 180 (or 360) beams are π/n apart and 181 (or 361)
//!   span both ends; `x y theta` is the laser pose (corrected in `intel.gfs.log`),
//!   `odom_*` the robot pose;
//! - `RAWLASERk type start_angle fov resolution max_range accuracy remission_mode n r1..rn
//!   m e1..em` (k = 1..9, or none);
//! - `ROBOTLASERk` as RAWLASERk, then `laser_x laser_y laser_theta robot_x robot_y
//!   robot_theta tv rv forward_safety_dist side_safety_dist turn_axis`;
//! - `ODOM x y theta tv rv accel`.
//!
//! Lines starting with `#` are comments; other message types (PARAM, NEFF, RLASER,
//! TRUEPOS, ...) are counted and skipped. A reading at or beyond the maximum range
//! (80 m for FLASER, a SICK LMS) means no return. Errors name the file and line.

use std::collections::BTreeMap;
use std::path::Path;

use crate::geometry::{Pose2, StampedPose};
use crate::replay::carmen_lines::{Fields, laser_id, parse_flaser, parse_new_laser, parse_odom};
use crate::sensor::{Beam, Odometry, Scan};

/// Maximum range assumed for FLASER lines (which do not carry one): readings at or above
/// it are "no return".
pub const FLASER_MAX_RANGE_M: f64 = 80.0;

/// Which kind of line a laser came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LaserSource {
    /// `FLASER` (old front-laser format).
    Flaser,
    /// `RAWLASERk`; `id` is k, 0 when absent.
    RawLaser {
        /// The laser number.
        id: u8,
    },
    /// `ROBOTLASERk`; `id` is k, 0 when absent.
    RobotLaser {
        /// The laser number.
        id: u8,
    },
}

/// One laser scan of a CARMEN log.
#[derive(Clone, Debug, PartialEq)]
pub struct CarmenLaser {
    /// The line kind.
    pub source: LaserSource,
    /// Line number in the file (1-based).
    pub line: usize,
    /// Angle of the first beam, radians, counter-clockwise from the laser's x axis.
    pub start_angle: f64,
    /// Angle between beams, radians.
    pub angular_resolution: f64,
    /// Readings at or above this are no return, metres.
    pub max_range: f64,
    /// The readings, metres.
    pub ranges: Vec<f32>,
    /// Pose of the laser (FLASER `x y theta`, ROBOTLASER `laser_*`); none for RAWLASER.
    pub laser_pose: Option<Pose2>,
    /// Pose of the robot (FLASER `odom_*`, ROBOTLASER `robot_*`); none for RAWLASER.
    pub robot_pose: Option<Pose2>,
    /// `ipc_timestamp`, seconds.
    pub time_s: f64,
    /// The host field, if present.
    pub host: Option<String>,
    /// `logger_timestamp`, seconds, if present.
    pub logger_time_s: Option<f64>,
}

impl CarmenLaser {
    /// The scan in the stack's types: the returns only (readings below `max_range`,
    /// positive and finite), each at `start_angle + i * angular_resolution`, stamped
    /// with `time_s`.
    pub fn to_scan(&self) -> Scan {
        let beams = (self.ranges.iter().enumerate())
            .filter(|&(_, &r)| r > 0.0 && f64::from(r) < self.max_range)
            .map(|(i, &r)| Beam {
                range_m: r,
                angle_rad: (self.start_angle + i as f64 * self.angular_resolution) as f32,
                dt_s: 0.0,
            })
            .collect();
        Scan {
            time_s: self.time_s,
            beams,
        }
    }
}

/// One `ODOM` line.
#[derive(Clone, Debug, PartialEq)]
pub struct CarmenOdom {
    /// Line number in the file (1-based).
    pub line: usize,
    /// The pose.
    pub pose: Pose2,
    /// Translational velocity, m/s.
    pub tv: f64,
    /// Rotational velocity, rad/s.
    pub rv: f64,
    /// Acceleration, m/s².
    pub accel: f64,
    /// `ipc_timestamp`, seconds.
    pub time_s: f64,
    /// The host field, if present.
    pub host: Option<String>,
    /// `logger_timestamp`, seconds, if present.
    pub logger_time_s: Option<f64>,
}

impl CarmenOdom {
    /// The pose as an odometry sample.
    pub fn to_odometry(&self) -> Odometry {
        Odometry {
            time_s: self.time_s,
            pose: self.pose,
        }
    }
}

/// A parsed CARMEN log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CarmenLog {
    /// Laser lines in file order.
    pub lasers: Vec<CarmenLaser>,
    /// ODOM lines in file order.
    pub odometry: Vec<CarmenOdom>,
    /// Comment lines.
    pub comments: usize,
    /// Lines of other message types, counted by type.
    pub unknown: BTreeMap<String, usize>,
}

impl CarmenLog {
    /// The laser poses with their times (the corrected trajectory in a GFS log).
    pub fn laser_poses(&self) -> Vec<StampedPose> {
        (self.lasers.iter())
            .filter_map(|l| l.laser_pose.map(|pose| StampedPose { t: l.time_s, pose }))
            .collect()
    }
}

/// Why a line-oriented text file (a CARMEN log, a relations file) could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TextFileError {
    /// The file could not be read (or is not UTF-8).
    #[error("{file}: {err}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        err: std::io::Error,
    },
    /// A line is malformed.
    #[error("{file}:{line}: {message}")]
    Line {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// Reads a whole text file and hands it, with its name for error messages, to `parse`.
pub fn read_text_file<T>(
    path: impl AsRef<Path>,
    parse: impl FnOnce(&str, &str) -> Result<T, TextFileError>,
) -> Result<T, TextFileError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    match crate::core::text_file::read_to_string(path) {
        Ok(text) => parse(&text, &file),
        Err(source) => Err(TextFileError::Io { file, err: source }),
    }
}

/// Reads and parses a CARMEN log file.
pub fn read_carmen(path: impl AsRef<Path>) -> Result<CarmenLog, TextFileError> {
    read_text_file(path, parse_carmen)
}

/// Parses CARMEN log text; `file` names it in errors.
pub fn parse_carmen(text: &str, file: &str) -> Result<CarmenLog, TextFileError> {
    let mut log = CarmenLog::default();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let tokens: Vec<&str> = raw.split_whitespace().collect();
        let Some(&kind) = tokens.first() else {
            continue;
        };
        if kind.starts_with('#') {
            log.comments += 1;
            continue;
        }
        let mut f = Fields::new(&tokens);
        let parsed = match kind {
            "FLASER" => parse_flaser(&mut f, line).map(|l| log.lasers.push(l)),
            "ODOM" => parse_odom(&mut f, line).map(|o| log.odometry.push(o)),
            _ => match laser_id(kind, "RAWLASER").or_else(|| laser_id(kind, "ROBOTLASER")) {
                Some(_) => parse_new_laser(&mut f, kind, line).map(|l| log.lasers.push(l)),
                None => {
                    *log.unknown.entry(kind.to_string()).or_default() += 1;
                    Ok(())
                }
            },
        };
        parsed.map_err(|message| TextFileError::Line {
            file: file.to_string(),
            line,
            message: format!("{kind}: {message}"),
        })?;
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXTURE: &str = "# a comment\n\
        PARAM robot_length 0.5 nohost 0\n\
        FLASER 4 1.0 2.5 80.0 0.0 0.5 -0.25 0.1 1.5 -0.2 0.2 7.25 pippo 7.5\n\
        ODOM 1 2 0.5 0.3 -0.1 0 8.0 pippo 8.0\r\n\
        \n\
        NEFF 14.8\n\
        RAWLASER1 0 -1.5 3.0 0.5 30 0.01 0 3 1 2 40 0 9.0 h 9.0\n\
        ROBOTLASER2 0 -1.5 3.0 0.5 30 0.01 0 2 1 2 1 0.7 1 2 3 4 5 6 0.1 0.2 0.3 0.4 0.5 10.0 h 10.5\n\
        ODOM 1 2 0.5 0.3 -0.1 0 11.0\n";

    #[test]
    fn parses_every_kind_and_counts_the_rest() {
        let log = parse_carmen(FIXTURE, "fixture.log").unwrap();
        assert_eq!(
            (log.comments, log.lasers.len(), log.odometry.len()),
            (1, 3, 2)
        );
        assert_eq!(
            log.unknown,
            BTreeMap::from([("NEFF".to_string(), 1), ("PARAM".to_string(), 1)])
        );
        let f = &log.lasers[0];
        assert_eq!(
            (f.source, f.line, f.ranges.clone()),
            (LaserSource::Flaser, 3, vec![1.0, 2.5, 80.0, 0.0])
        );
        assert_eq!(f.laser_pose, Some(Pose2::new(0.5, -0.25, 0.1)));
        assert_eq!(f.robot_pose, Some(Pose2::new(1.5, -0.2, 0.2)));
        assert_eq!(
            (f.time_s, f.host.as_deref(), f.logger_time_s),
            (7.25, Some("pippo"), Some(7.5))
        );
        assert_eq!(f.angular_resolution, std::f64::consts::PI / 4.0);
        let o = &log.odometry[0];
        assert_eq!(
            (o.pose, o.tv, o.rv, o.time_s, o.line),
            (Pose2::new(1.0, 2.0, 0.5), 0.3, -0.1, 8.0, 4)
        );
        assert_eq!(
            (log.odometry[1].host.clone(), log.odometry[1].time_s),
            (None, 11.0)
        );
        let r = &log.lasers[1];
        assert_eq!(
            (r.source, r.start_angle, r.max_range, r.laser_pose),
            (LaserSource::RawLaser { id: 1 }, -1.5, 30.0, None)
        );
        let rl = &log.lasers[2];
        assert_eq!(rl.source, LaserSource::RobotLaser { id: 2 });
        assert_eq!(
            (rl.laser_pose, rl.robot_pose),
            (
                Some(Pose2::new(1.0, 2.0, 3.0)),
                Some(Pose2::new(4.0, 5.0, 6.0))
            )
        );
        assert_eq!(log.laser_poses().len(), 2);
    }

    #[test]
    fn scans_drop_no_returns() {
        let log = parse_carmen(FIXTURE, "fixture.log").unwrap();
        let s = log.lasers[0].to_scan();
        assert_eq!(s.time_s, 7.25);
        let got: Vec<(f32, f32)> = s.beams.iter().map(|b| (b.range_m, b.angle_rad)).collect();
        let q = std::f64::consts::FRAC_PI_4;
        assert_eq!(
            got,
            vec![(1.0, (-2.0 * q) as f32), (2.5, (-q) as f32)],
            "80 m and 0 m are no return"
        );
        assert_eq!(
            log.lasers[1].to_scan().beams.len(),
            2,
            "40 m >= 30 m max range"
        );
    }
}
