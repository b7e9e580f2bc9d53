//! Adapts scan preparation to the tick (`Prepare` stage): takes this tick's odometry and
//! known poses into their histories, and prepares the newest scan of the inbox.
//!
//! Only the newest scan of a tick is prepared (a source delivering faster than 10 Hz
//! has the older ones counted in `PreparedScan::skipped_total`).

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::history::{append_history, pose_at};
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{PreparedScan, SensorInbox};
use crate::geometry::{Pose2, StampedPose};
use crate::sensor::scan_points::ScanPoints;

/// What scan preparation needs of the stack configuration.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ScanConfig {
    /// Beams shorter than this are dropped, m (`map.insert.min_range_m`).
    pub min_range_m: f64,
    /// Beams are cut here and count as misses past it, m (`map.insert.max_range_m`).
    pub max_range_m: f64,
    /// Correct each beam for the motion during the turn (`filter.deskew`).
    pub deskew: bool,
}

/// The recent odometry and known poses, time-sorted (the last minute).
#[derive(Resource, Clone, Debug, Default)]
pub struct PoseHistory {
    /// Odometry samples.
    pub odometry: Vec<StampedPose>,
    /// Known poses (mapping mode).
    pub known: Vec<StampedPose>,
}

/// Takes in odometry and known poses; prepares the newest scan.
fn prepare_scan(
    inbox: Res<SensorInbox>,
    config: Res<ScanConfig>,
    mut history: ResMut<PoseHistory>,
    mut prepared: ResMut<PreparedScan>,
) {
    let history = &mut *history;
    append_history(
        &mut history.odometry,
        inbox.odometry.iter().map(|o| StampedPose {
            t: o.time_s,
            pose: o.pose,
        }),
    );
    append_history(&mut history.known, inbox.known_poses.iter().copied());
    prepared.odometry_now = history.odometry.last().map(|p| p.pose);
    prepared.points = None;
    let Some(scan) = inbox.scans.last() else {
        return;
    };
    prepared.skipped_total += inbox.scans.len() as u64 - 1;
    // The turn's reference time is its last beam's: every beam is moved there.
    let last_dt = scan.beams.iter().map(|b| b.dt_s as f64).fold(0.0, f64::max);
    let t_ref = scan.time_s + last_dt;
    let odom_ref = pose_at(&history.odometry, t_ref);
    let odometry = &history.odometry;
    let points = ScanPoints::new(
        scan,
        config.min_range_m,
        config.max_range_m,
        1,
        |dt| match (odom_ref, config.deskew) {
            (Some(r), true) => r.relative(&pose_at(odometry, scan.time_s + dt).unwrap_or(r)),
            _ => Pose2::default(),
        },
    );
    prepared.points = Some(points);
    prepared.time_s = t_ref;
    prepared.odometry = odom_ref;
    prepared.known_pose = pose_at(&history.known, t_ref);
}

/// The scan preparation plugin.
pub struct ScanPlugin {
    config: ScanConfig,
}

impl ScanPlugin {
    /// Prepares scans with `config`.
    pub fn new(config: ScanConfig) -> Self {
        Self { config }
    }
}

impl Plugin for ScanPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(self.config)
            .init_resource::<PoseHistory>()
            .init_resource::<PreparedScan>()
            .add_systems(Tick, prepare_scan.in_set(RobotSystems::Prepare));
    }
}
