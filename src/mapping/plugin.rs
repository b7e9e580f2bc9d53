//! Adapts scan insertion to the tick (`Map` stage): the prepared scan goes into the map
//! at the pose estimate, except in localization mode, where the map is frozen.
//!
//! In mapping mode, where no particle filter runs, the plugin also writes the pose
//! estimate (`Estimate` stage): the known pose at each scan (the simulator's truth, a
//! log's pose channel), carried forward by odometry like the filter's.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::config::MapConfig;
use super::grid::OccupancyGrid;
use super::scan_inserter::OncePerScanInserter;
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{Mode, PoseEstimate, PreparedScan};
use crate::geometry::Pose2;

/// The map the stack builds or localizes on, with a version that changes whenever
/// its cells do (derived data such as the likelihood field rebuild on a new version).
#[derive(Resource, Clone, Debug)]
pub struct OccupancyMap {
    /// The grid.
    pub grid: OccupancyGrid,
    /// Incremented on every change.
    pub version: u64,
}

/// How the map grew during the run.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct MapGrowthLog {
    /// Each growth: the time and the map's new extent.
    pub events: Vec<MapGrowthEvent>,
    /// Scans whose beams came within the margin of the edge of a map at its largest
    /// size (beams past the edge are cut there).
    pub scans_cut: u64,
}

/// One growth of the map.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapGrowthEvent {
    /// When, s.
    pub time_s: f64,
    /// The new width, m.
    pub width_m: f64,
    /// The new height, m.
    pub height_m: f64,
}

/// Inserts the prepared scan at the estimate, each beam from its de-skewed origin,
/// growing the map first where the beams reach near its edge.
fn update_map(
    scan: Res<PreparedScan>,
    estimate: Res<PoseEstimate>,
    mode: Res<Mode>,
    config: Res<MapConfig>,
    mut map: ResMut<OccupancyMap>,
    mut growth: ResMut<MapGrowthLog>,
    mut inserter: Local<Inserter>,
    mut gated: Local<GateState>,
) {
    if *mode == Mode::Localization || !estimate.fresh {
        return;
    }
    let Some(points) = &scan.points else {
        return;
    };
    let pose = estimate.pose;
    let previous_odometry = std::mem::replace(&mut gated.odometry, scan.odometry);
    if let Some(gate) = &config.update_gate {
        if !gate.admits(pose, gated.inserted, scan.odometry, previous_odometry) {
            return;
        }
        gated.inserted = Some(pose);
    }
    let (s, c) = pose.theta.sin_cos();
    let to_world = |x: f64, y: f64| (pose.x + c * x - s * y, pose.y + s * x + c * y);
    let map = &mut *map;
    if let Some(grow) = &config.grow {
        // A hit's cell lies `hit_depth_m` past it; two more cells hold the wall's far side.
        let hit_margin_m = config.insert.hit_depth_m + 2.0 * map.grid.geometry.meters_per_cell;
        let ends =
            (0..points.len()).map(|i| (to_world(points.end_x[i], points.end_y[i]), points.hit[i]));
        let bbox = grow.required_box((pose.x, pose.y), ends, hit_margin_m);
        let (add, cut) = grow.cells_to_add(&map.grid.geometry, bbox);
        if let Some([left, bottom, right, top]) = add {
            map.grid = map.grid.grown(left, bottom, right, top);
            let g = map.grid.geometry;
            growth.events.push(MapGrowthEvent {
                time_s: scan.time_s,
                width_m: g.width as f64 * g.meters_per_cell,
                height_m: g.height as f64 * g.meters_per_cell,
            });
        }
        growth.scans_cut += u64::from(cut);
    }
    let rays = (0..points.len()).map(|i| {
        (
            to_world(points.origin_x[i], points.origin_y[i]),
            to_world(points.end_x[i], points.end_y[i]),
            points.hit[i],
        )
    });
    inserter.0.insert(&mut map.grid, rays, &config.insert);
    map.version += 1;
}

/// Mapping mode's estimate: the known pose at each scan, carried forward by odometry.
fn estimate_known_pose(scan: Res<PreparedScan>, mut estimate: ResMut<PoseEstimate>) {
    estimate.fresh = false;
    if scan.points.is_some()
        && let Some(pose) = scan.known_pose
    {
        estimate.pose = pose;
        estimate.time_s = scan.time_s;
        estimate.fresh = true;
        estimate.valid = true;
    }
    estimate.carry_forward(scan.odometry, scan.odometry_now);
}

/// The update gate's memory: the pose of the last inserted scan, the odometry at the
/// previous scan.
#[derive(Default)]
struct GateState {
    inserted: Option<Pose2>,
    odometry: Option<Pose2>,
}

/// Scratch of the scan inserter, kept between ticks.
#[derive(Default)]
struct Inserter(OncePerScanInserter);

/// The mapping plugin.
pub struct MappingPlugin {
    grid: OccupancyGrid,
    config: MapConfig,
    known_poses_from: Option<Pose2>,
}

impl MappingPlugin {
    /// Builds on `grid` (see [`MapConfig::initial_grid`]) with `config`.
    pub fn new(grid: OccupancyGrid, config: MapConfig) -> Self {
        Self {
            grid,
            config,
            known_poses_from: None,
        }
    }

    /// Mapping mode: the plugin also writes the pose estimate from the known poses,
    /// starting at `start`.
    pub fn with_known_poses(mut self, start: Pose2) -> Self {
        self.known_poses_from = Some(start);
        self
    }
}

impl Plugin for MappingPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(OccupancyMap {
            grid: self.grid.clone(),
            version: 0,
        })
        .insert_resource(self.config)
        .init_resource::<MapGrowthLog>()
        .add_systems(Tick, update_map.in_set(RobotSystems::Map));
        if let Some(start) = self.known_poses_from {
            app.insert_resource(PoseEstimate {
                pose: start,
                pose_now: start,
                valid: true,
                ..Default::default()
            })
            .add_systems(Tick, estimate_known_pose.in_set(RobotSystems::Estimate));
        }
    }
}
