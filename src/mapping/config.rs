//! The map's size and resolution, and how scans change it.

use bevy_ecs::prelude::Resource;
use serde::{Deserialize, Serialize};

use super::grid::{GridGeometry, OccupancyGrid};
use super::growth::MapGrowth;
use super::scan_inserter::ScanInsertConfig;
use super::update_gate::UpdateGate;

/// Size and resolution of the map the stack builds.
#[derive(Resource, Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// Side of the square map, m. Default 10.
    pub size_m: f64,
    /// World x of the map's centre, m (rounded to a whole number of cells). Default 0:
    /// the course arena's map is centred on the origin, where the robot starts.
    pub centre_x_m: f64,
    /// World y of the map's centre, m (rounded to a whole number of cells). Default 0.
    pub centre_y_m: f64,
    /// Cell size, m. Default 0.05.
    pub meters_per_cell: f64,
    /// How scans change the map (hit +3, miss -1, 5 m beams by default).
    pub insert: ScanInsertConfig,
    /// How the map grows when the world is larger than it (in mapping and SLAM; a map
    /// one localizes on stays as it is). `None`: the map keeps its size and beams past
    /// its edge are cut. Default `Some` with a 1 m margin, 4 m steps, 50 m at most.
    pub grow: Option<MapGrowth>,
    /// Which scans go into the map while the robot moves (`update_gate.rs`). `None`:
    /// every scan. Default `None`.
    pub update_gate: Option<UpdateGate>,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            size_m: 10.0,
            centre_x_m: 0.0,
            centre_y_m: 0.0,
            meters_per_cell: 0.05,
            insert: ScanInsertConfig::default(),
            grow: Some(MapGrowth::default()),
            update_gate: None,
        }
    }
}

impl MapConfig {
    /// The map a run starts from: the prior map, or an unknown grid of the configured
    /// size around the configured centre.
    pub fn initial_grid(&self, prior: Option<&OccupancyGrid>) -> OccupancyGrid {
        prior.cloned().unwrap_or_else(|| {
            let mut g = GridGeometry::centered(self.size_m, self.meters_per_cell);
            // Whole cells, so cell edges stay where an origin-centred map has them.
            let snap = |c: f64| (c / self.meters_per_cell).round() * self.meters_per_cell;
            g.origin_x += snap(self.centre_x_m);
            g.origin_y += snap(self.centre_y_m);
            OccupancyGrid::new(g)
        })
    }

    /// Checks all values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.size_m > 0.0
            && self.meters_per_cell > 0.0
            && self.size_m / self.meters_per_cell <= 20000.0)
        {
            return Err(
                "map.size_m and map.meters_per_cell must be > 0, at most 20000 cells a side".into(),
            );
        }
        if !(self.centre_x_m.is_finite() && self.centre_y_m.is_finite()) {
            return Err("map.centre_x_m and map.centre_y_m must be finite".into());
        }
        if let Some(g) = &self.update_gate {
            g.validate().map_err(|e| format!("map.update_gate.{e}"))?;
        }
        if let Some(g) = &self.grow {
            g.validate().map_err(|e| format!("map.grow.{e}"))?;
        }
        self.insert
            .validate()
            .map_err(|e| format!("map.insert.{e}"))
    }
}
