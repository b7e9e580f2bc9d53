//! The run record (`Record` stage): every pose estimate, odometry sample and reference
//! pose of the run, kept for the output files and metrics.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{PoseEstimate, SensorInbox};
use crate::geometry::StampedPose;
use crate::localization::plugin::{FilterHealth, FilterQuality};

/// Everything recorded during a run, time-sorted.
#[derive(Resource, Clone, Debug, Default)]
pub struct RunRecord {
    /// The estimate at each processed scan.
    pub estimates: Vec<StampedPose>,
    /// Every odometry sample.
    pub odometry: Vec<StampedPose>,
    /// Every reference (truth) pose.
    pub truth: Vec<StampedPose>,
    /// Every scan, when `keep_scans` (to write the run's sensor stream as a recording).
    pub scans: Vec<crate::sensor::Scan>,
    /// Keep the scans (off by default: they are most of a run's data).
    pub keep_scans: bool,
    /// The filter's figures at each weighed scan (`localization.csv`).
    pub quality: Vec<FilterQuality>,
}

fn push_sorted(track: &mut Vec<StampedPose>, p: StampedPose) {
    if track.last().is_none_or(|l| p.t > l.t) {
        track.push(p);
    }
}

/// Appends this tick's estimate, odometry and truth.
fn record_run(
    inbox: Res<SensorInbox>,
    estimate: Res<PoseEstimate>,
    health: Option<Res<FilterHealth>>,
    mut record: ResMut<RunRecord>,
) {
    // No filter in mapping mode: nothing to record of its health.
    if let Some(health) = health
        && health.fresh
    {
        record.quality.push(health.latest);
    }
    if estimate.fresh {
        push_sorted(
            &mut record.estimates,
            StampedPose {
                t: estimate.time_s,
                pose: estimate.pose,
            },
        );
    }
    for o in &inbox.odometry {
        push_sorted(
            &mut record.odometry,
            StampedPose {
                t: o.time_s,
                pose: o.pose,
            },
        );
    }
    for t in &inbox.truth {
        push_sorted(&mut record.truth, *t);
    }
    if record.keep_scans {
        record.scans.extend(inbox.scans.iter().cloned());
    }
}

/// The recording plugin.
pub struct RecordPlugin;

impl Plugin for RecordPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<RunRecord>()
            .add_systems(Tick, record_run.in_set(RobotSystems::Record));
    }
}
