//! Adapts scan insertion to the tick (`Map` stage): the current scan goes into the map
//! at the pose estimate, except in localization mode, where the map is frozen.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::grid::{GridGeometry, OccupancyGrid};
use super::scan_inserter::OncePerScanInserter;
use crate::app::{CurrentScan, Mode, PoseEstimate, StackSetup};
use crate::config::StackConfig;
use crate::schedule::{RobotSystems, Tick};

/// The map the stack builds or localizes on, with a version that changes whenever
/// its cells do (derived data such as the likelihood field rebuild on a new version).
#[derive(Resource, Clone, Debug)]
pub struct OccupancyMap {
    /// The grid.
    pub grid: OccupancyGrid,
    /// Incremented on every change.
    pub version: u64,
}

/// Inserts the current scan at the estimate, each beam from its de-skewed origin.
fn update_map(
    current: Res<CurrentScan>,
    estimate: Res<PoseEstimate>,
    config: Res<StackConfig>,
    mut map: ResMut<OccupancyMap>,
    mut inserter: Local<Inserter>,
) {
    if config.mode == Mode::Localization || !estimate.fresh {
        return;
    }
    let Some(points) = &current.points else {
        return;
    };
    let pose = estimate.pose;
    let (s, c) = pose.theta.sin_cos();
    let to_world = |x: f64, y: f64| (pose.x + c * x - s * y, pose.y + s * x + c * y);
    let map = &mut *map;
    let rays = (0..points.len()).map(|i| {
        (
            to_world(points.origin_x[i], points.origin_y[i]),
            to_world(points.end_x[i], points.end_y[i]),
            points.hit[i],
        )
    });
    inserter.0.insert(&mut map.grid, rays, &config.map.insert);
    map.version += 1;
}

/// Scratch of the scan inserter, kept between ticks.
#[derive(Default)]
struct Inserter(OncePerScanInserter);

/// The mapping plugin.
pub struct MappingPlugin {
    grid: OccupancyGrid,
}

impl MappingPlugin {
    /// Starts from the prior map when there is one, else an unknown grid.
    pub fn new(setup: &StackSetup) -> Self {
        Self {
            grid: Self::initial_grid(setup),
        }
    }

    /// The map a run starts from: the prior map, or an unknown grid of the configured
    /// size centred on the origin.
    pub fn initial_grid(setup: &StackSetup) -> OccupancyGrid {
        setup.prior_map.clone().unwrap_or_else(|| {
            OccupancyGrid::new(GridGeometry::centered(
                setup.config.map.size_m,
                setup.config.map.meters_per_cell,
            ))
        })
    }
}

impl Plugin for MappingPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(OccupancyMap {
            grid: self.grid.clone(),
            version: 0,
        })
        .add_systems(Tick, update_map.in_set(RobotSystems::Map));
    }
}
