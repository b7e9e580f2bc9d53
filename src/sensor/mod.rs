//! Sensor data types: the scan and odometry messages every source (simulator, log
//! replay, hardware) produces and every algorithm consumes; and the odometry
//! plausibility gate the robot and replay sources share ([`plausibility`]).
//!
//! Angle convention: a [`Beam`]'s `angle_rad` is in the robot frame, counter-clockwise
//! from the robot's x axis. The course logs store lidar `thetas` clockwise (world angle
//! `theta - thetas[i]`); sources convert with `angle_rad = -thetas[i]`, so no algorithm
//! ever sees the lidar's own convention.

pub mod plausibility;
pub mod scan_points;

use serde::{Deserialize, Serialize};

use crate::geometry::Pose2;

/// One lidar return.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Beam {
    /// Measured range in metres.
    pub range_m: f32,
    /// Beam direction in the robot frame, radians, counter-clockwise.
    pub angle_rad: f32,
    /// Time the beam was taken, in seconds after the scan's `time_s` (0 when the source
    /// stamps the whole scan at once). Used to de-skew beams taken while moving.
    pub dt_s: f32,
}

/// One lidar turn.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    /// Time of the scan (of its first beam) in seconds.
    pub time_s: f64,
    /// The returns, in the order they were measured.
    pub beams: Vec<Beam>,
}

/// A cumulative wheel-odometry pose: where dead reckoning thinks the robot is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Time in seconds.
    pub time_s: f64,
    /// Dead-reckoned pose in the odometry frame.
    pub pose: Pose2,
}

/// A velocity command for a differential-drive base.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityCommand {
    /// Forward speed in m/s.
    pub linear_mps: f64,
    /// Turn rate in rad/s, counter-clockwise.
    pub angular_radps: f64,
}
