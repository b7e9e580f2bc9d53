//! The vocabulary of the stack, at the bottom of the crate: the resources every plugin
//! shares (stepped time, the seed, the sensor inbox, the prepared scan, the pose
//! estimate, the velocity command, the mode), the stage order, the seeded random
//! streams, and the configuration-file helpers. It imports only geometry and sensor
//! types; plugins import it, and it imports no plugin.
//!
//! A source plugin (simulator, replay or hardware) writes [`SensorInbox`] in `Sense`
//! and reads [`CommandOut`] in `Actuate`; the driver advances [`TickClock`].

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::geometry::{Pose2, StampedPose};
use crate::sensor::scan_points::ScanPoints;
use crate::sensor::{Odometry, Scan, VelocityCommand};

pub mod config_file;
pub mod rng;
pub mod schedule;
pub mod stage_times;
pub mod text_file;

/// Stepped time: the tick count and the time it stands for. Advanced by the driver
/// before each tick; no system reads the wall clock.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct TickClock {
    /// Ticks run so far.
    pub tick: u64,
    /// Time of the current tick, seconds.
    pub time_s: f64,
}

/// The run's seed; every random stream is derived from it.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunSeed(pub u64);

/// What the source delivered this tick. Cleared and written by the source in `Sense`.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct SensorInbox {
    /// Completed lidar turns, oldest first.
    pub scans: Vec<Scan>,
    /// Odometry samples, oldest first.
    pub odometry: Vec<Odometry>,
    /// Reference poses (simulator truth, motion capture), for scoring only.
    pub truth: Vec<StampedPose>,
    /// Known poses for `mapping` mode (the truth in simulation, a log channel in replay).
    pub known_poses: Vec<StampedPose>,
    /// True once the source has nothing more to deliver (end of a log).
    pub finished: bool,
    /// When the source delivered odometry and reference poses ahead of its scans (a
    /// replay whose lidar is faster than the tick): the recording time this tick's scan
    /// stands for, up to which a viewer shows the records now, the rest on later ticks.
    /// `None`: everything delivered belongs to this tick.
    pub shown_until_s: Option<f64>,
}

/// The scan being processed this tick, de-skewed to its reference time, with the
/// odometry and known pose at that time; `points` is `None` on ticks without a new
/// scan. Written in `Prepare` (see `scan::plugin`).
#[derive(Resource, Clone, Debug, Default)]
pub struct PreparedScan {
    /// The beams in the robot frame at `time_s`.
    pub points: Option<ScanPoints>,
    /// Reference time of the latest scan (its last beam), seconds.
    pub time_s: f64,
    /// Odometry at the latest scan's reference time (`None` before any odometry).
    pub odometry: Option<Pose2>,
    /// The known pose at the latest scan's reference time (mapping mode's poses: the
    /// simulator's truth, a log channel), clamped to the known track's ends.
    pub known_pose: Option<Pose2>,
    /// The newest odometry sample so far (what the estimate is carried forward by).
    pub odometry_now: Option<Pose2>,
    /// Scans that arrived but were skipped because a newer one came in the same tick.
    pub skipped_total: u64,
}

/// The pose estimate. Written in `Estimate`.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct PoseEstimate {
    /// Estimated pose at the latest scan.
    pub pose: Pose2,
    /// Time of `pose`, seconds.
    pub time_s: f64,
    /// The estimate carried forward to the current tick with odometry (what the
    /// controller steers by).
    pub pose_now: Pose2,
    /// True when `pose` was updated this tick.
    pub fresh: bool,
    /// True while the estimate can be steered by: once any estimate exists, and in
    /// localization mode only while the filter is [`LocalizationState::Tracking`].
    pub valid: bool,
    /// The filter's state (always `Tracking` outside localization mode).
    pub state: LocalizationState,
}

/// Where the particle filter stands (see `localization::recovery`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LocalizationState {
    /// Following a pose it is confident of.
    #[default]
    Tracking,
    /// Global localization: started without a pose and not converged yet.
    Searching,
    /// Was tracking, and the scans stopped fitting the map.
    Lost,
}

/// The velocity command for the sinks. Written in `Control`.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct CommandOut(pub VelocityCommand);

/// Operating mode of the stack (also a resource: the plugins read it).
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Build a map from known poses (no particle filter).
    Mapping,
    /// Localize on a given map, which is never changed.
    Localization,
    /// Localize on the map being built, then update it.
    #[default]
    Slam,
}

impl PoseEstimate {
    /// Carries the estimate at the scan forward to now by the odometry since the scan
    /// (`pose ⊕ (odom_scan⁻¹ ⊕ odom_now)`); without a valid estimate or odometry, the
    /// estimate itself.
    pub fn carry_forward(&mut self, at_scan: Option<Pose2>, now: Option<Pose2>) {
        self.pose_now = match (at_scan, now) {
            (Some(at_scan), Some(now)) if self.valid => self.pose.compose(&at_scan.relative(&now)),
            _ => self.pose,
        };
    }
}
