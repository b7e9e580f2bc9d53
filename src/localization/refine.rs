//! Adapts the scan-to-map refinement to the tick (`Estimate` stage, after the weighed
//! mean): the fresh estimate is matched to the map on the likelihood field's distances,
//! and when the match is kept the estimate moves to it and the particles follow
//! (`scan_match.rs`). The `Map` stage then inserts the scan at the refined pose.

use bevy_ecs::prelude::*;

use super::config::FilterConfig;
use super::plugin::{FilterState, ParticleSet};
use super::scan_match::{Refinement, refine_pose, shift_particles};
use crate::core::{PoseEstimate, PreparedScan};
use crate::mapping::plugin::OccupancyMap;

/// Refines the fresh estimate by matching the scan to the map (when configured).
pub(super) fn refine_estimate(
    scan: Res<PreparedScan>,
    config: Res<FilterConfig>,
    map: Res<OccupancyMap>,
    state: Res<FilterState>,
    mut particles: ResMut<ParticleSet>,
    mut estimate: ResMut<PoseEstimate>,
) {
    let Refinement::ScanToMap(cfg) = config.refine else {
        return;
    };
    let (Some(points), true) = (&scan.points, estimate.fresh && estimate.valid) else {
        return;
    };
    let Some(field) = state.field_distances(map.version) else {
        return;
    };
    let ends: Vec<(f64, f64)> = (0..points.len())
        .filter(|&i| points.hit[i])
        .map(|i| (points.end_x[i], points.end_y[i]))
        .collect();
    let from = estimate.pose;
    if let Some(to) = refine_pose(&field, &ends, from, &cfg) {
        shift_particles(&mut particles.0, &from, &to);
        estimate.pose = to;
        estimate.carry_forward(scan.odometry, scan.odometry_now);
    }
}
