//! Scan preparation, its own stage (`Prepare`): keeps the recent odometry and known
//! poses, and turns the newest lidar turn into beams in the robot frame at the turn's
//! reference time, de-skewed by the odometry during the turn. Localization and mapping
//! both read the result ([`crate::core::PreparedScan`]); neither needs the other.

pub mod history;
pub mod plugin;

pub use plugin::{ScanConfig, ScanPlugin};
