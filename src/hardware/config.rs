//! The robot's configuration file (`botlab robot CONFIG.ron`): ports, geometry, lidar
//! mounting, safety timings, the Looper task and the stack's parameters.
//!
//! Every field has a documented default (an empty `()` file is a valid MBot Classic
//! config); unknown fields are errors; values are checked at load and the error names
//! the file and the field. Example: `assets/robot/mbot_classic.ron`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::encoder_odometry::EncoderConfig;
use crate::config::StackConfig;
use crate::core::config_file::require_positive;
use crate::core::config_file::{ConfigError, parse_ron, read_config_text};
use crate::geometry::Pose2;
use crate::sensor::plausibility::PlausibilityConfig;
use crate::sim::diff_drive::RobotConfig;

/// Where the stack's odometry comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum OdometrySource {
    /// The board's MBOT_ODOMETRY (polarity-corrected by the firmware). The default.
    #[default]
    Board,
    /// Integrated here from the raw MBOT_ENCODERS counts.
    Encoders(EncoderConfig),
}

/// The Looper task's square.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LooperConfig {
    /// Laps. Default 4 (the course's challenge).
    pub laps: u32,
    /// Side of the square, m. Default 1.0.
    pub side_m: f64,
}

impl Default for LooperConfig {
    fn default() -> Self {
        Self {
            laps: 4,
            side_m: 1.0,
        }
    }
}

/// Everything `botlab robot` needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HardwareConfig {
    /// The control board's data port. Default `/dev/mbot_lcm` (udev name of USB
    /// interface 2 of 2e8a:000b).
    pub board_port: String,
    /// The lidar's port. Default `/dev/rplidar` (udev name of the CP2102, 10c4:ea60).
    pub lidar_port: String,
    /// Board baud. Default 115200 (nominal on USB CDC, as the stock bridge sets it).
    pub board_baud: u32,
    /// Lidar baud. Default 115200 (the A1).
    pub lidar_baud: u32,
    /// Geometry and speed limits; commands are clamped to these. Default MBot Classic
    /// (wheel radius 0.0418 m, base radius 0.0779 m, 0.5 m/s, 2.5 rad/s).
    pub robot: RobotConfig,
    /// Odometry source. Default `Board`.
    pub odometry: OdometrySource,
    /// Yaw from the robot's x axis to the lidar's 0°, CCW, rad. Default 0 (the MBot LCM
    /// driver's convention; check on the robot, see the README).
    pub lidar_mount_theta_rad: f64,
    /// Turns with fewer samples are dropped. Default 100 (the A1 gives ~200-360).
    pub lidar_min_beams: usize,
    /// The odometry plausibility gate (board and encoder odometry): see
    /// `sensor::plausibility` for the checks and the documented defaults.
    pub plausibility: PlausibilityConfig,
    /// Turns that took longer are dropped (stalled motor), s. Default 0.5.
    pub lidar_max_turn_s: f64,
    /// A lidar silent this long is asked to scan again, s. Default 1.0.
    pub lidar_restart_after_s: f64,
    /// Scans, odometry, estimates or commands older than this stop the robot, s.
    /// Default 0.5; at most 1.0.
    pub watchdog_timeout_s: f64,
    /// Period of MBOT_TIMESYNC, s. Default 0.1 (10 Hz); at most 0.2 (5 Hz): the board
    /// stops its motors after 1 s without one.
    pub timesync_period_s: f64,
    /// First wait before reopening a vanished port, s; doubles each failure. Default 0.1.
    pub reopen_backoff_min_s: f64,
    /// Longest wait between reopen attempts, s. Default 2.0.
    pub reopen_backoff_max_s: f64,
    /// The recorded log is flushed at least this often, s. Default 0.5; at most 1.0.
    pub log_flush_period_s: f64,
    /// Where the robot starts in the map frame. Default the origin.
    pub start: Pose2,
    /// The run's seed. Default 1.
    pub seed: u64,
    /// The Looper task (`--task looper`). Default 4 laps of 1 m.
    pub looper: LooperConfig,
    /// The stack's parameters (the `stack:` part of a scenario). Default: the stack's
    /// defaults.
    pub stack: StackConfig,
}

impl Default for HardwareConfig {
    fn default() -> Self {
        Self {
            board_port: "/dev/mbot_lcm".into(),
            lidar_port: "/dev/rplidar".into(),
            board_baud: 115_200,
            lidar_baud: 115_200,
            robot: RobotConfig::default(),
            odometry: OdometrySource::Board,
            lidar_mount_theta_rad: 0.0,
            lidar_min_beams: 100,
            plausibility: PlausibilityConfig::default(),
            lidar_max_turn_s: 0.5,
            lidar_restart_after_s: 1.0,
            watchdog_timeout_s: 0.5,
            timesync_period_s: 0.1,
            reopen_backoff_min_s: 0.1,
            reopen_backoff_max_s: 2.0,
            log_flush_period_s: 0.5,
            start: Pose2::default(),
            seed: 1,
            looper: LooperConfig::default(),
            stack: StackConfig::default(),
        }
    }
}

impl HardwareConfig {
    /// Reads and checks a config file; errors name the file, the line or the field.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::parse(&read_config_text(path)?, &path.display().to_string())
    }

    /// Parses and checks config text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, ConfigError> {
        let c: Self = parse_ron(text, file)?;
        c.validate()
            .map_err(|(field, message)| ConfigError::Invalid {
                file: file.to_string(),
                field,
                message,
            })?;
        Ok(c)
    }

    /// Checks every value; the error is (field, message).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let err = |f: &str, m: String| (f.to_string(), m);
        for (f, p) in [
            ("board_port", &self.board_port),
            ("lidar_port", &self.lidar_port),
        ] {
            if p.is_empty() {
                return Err(err(f, "must name a device".into()));
            }
        }
        if self.board_baud == 0 || self.lidar_baud == 0 {
            return Err(err("board_baud/lidar_baud", "must be > 0".into()));
        }
        self.robot.validate().map_err(|m| err("robot", m))?;
        if let OdometrySource::Encoders(e) = &self.odometry {
            e.validate().map_err(|m| err("odometry", m))?;
        }
        if !self.lidar_mount_theta_rad.is_finite() {
            return Err(err("lidar_mount_theta_rad", "must be finite".into()));
        }
        self.plausibility
            .validate()
            .map_err(|m| err("plausibility", m))?;
        if self.lidar_min_beams == 0 {
            return Err(err("lidar_min_beams", "must be >= 1".into()));
        }
        require_positive(&[
            ("lidar_max_turn_s", self.lidar_max_turn_s),
            ("lidar_restart_after_s", self.lidar_restart_after_s),
            ("watchdog_timeout_s", self.watchdog_timeout_s),
            ("timesync_period_s", self.timesync_period_s),
            ("reopen_backoff_min_s", self.reopen_backoff_min_s),
            ("reopen_backoff_max_s", self.reopen_backoff_max_s),
            ("log_flush_period_s", self.log_flush_period_s),
            ("looper.side_m", self.looper.side_m),
        ])
        .map_err(|m| err(m.split(' ').next().unwrap_or(""), m.clone()))?;
        let at_most = [
            ("watchdog_timeout_s", self.watchdog_timeout_s, 1.0),
            ("timesync_period_s", self.timesync_period_s, 0.2),
            ("log_flush_period_s", self.log_flush_period_s, 1.0),
            (
                "reopen_backoff_min_s",
                self.reopen_backoff_min_s,
                self.reopen_backoff_max_s,
            ),
        ];
        for (f, v, max) in at_most {
            if v > max {
                return Err(err(f, format!("must be at most {max} (got {v})")));
            }
        }
        if self.looper.laps == 0 {
            return Err(err("looper.laps", "must be >= 1".into()));
        }
        self.stack.validate().map_err(|m| err("stack", m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_config_is_the_mbot_classic() {
        let c = HardwareConfig::parse("()", "x.ron").unwrap();
        assert_eq!(c, HardwareConfig::default());
        assert_eq!(c.board_port, "/dev/mbot_lcm");
        assert_eq!(c.robot.wheel_radius_m, 0.0418);
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let e = HardwareConfig::parse("(timesync_period_s: 0.5)", "r.ron").unwrap_err();
        assert_eq!(
            e.to_string(),
            "r.ron: timesync_period_s: must be at most 0.2 (got 0.5)"
        );
        let e = HardwareConfig::parse("(watchdog_timeout_s: -1)", "r.ron").unwrap_err();
        assert!(
            e.to_string().starts_with("r.ron: watchdog_timeout_s: "),
            "{e}"
        );
        let e = HardwareConfig::parse("(bord_port: \"/dev/x\")", "r.ron").unwrap_err();
        assert!(e.to_string().starts_with("r.ron:1:"), "{e}");
        let e =
            HardwareConfig::parse("(odometry: Encoders((left_polarity: 2)))", "r.ron").unwrap_err();
        assert!(e.to_string().contains("odometry: left_polarity"), "{e}");
    }

    #[test]
    fn the_example_config_loads() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/robot/mbot_classic.ron");
        let c = HardwareConfig::load(Path::new(path)).unwrap();
        assert_eq!(c.lidar_port, "/dev/rplidar");
    }
}
