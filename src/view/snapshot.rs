//! What one frame of the view holds, taken from the app after a tick, and its JSON.
//!
//! The observer keeps a [`Baseline`] of what the server has already received and
//! sends only what changed since (map cells, new trace points); a frame that could
//! not be sent is not committed, so the next one carries its changes too. The server
//! folds frames into a [`ViewState`], from which a viewer that joins (or fell behind)
//! gets the whole picture at once.

use bevy_app::App;

use super::status::Status;
use crate::control::Waypoint;
use crate::control::plugin::Mission;
use crate::core::{PoseEstimate, PreparedScan};
use crate::exploration::plugin::Exploration;
use crate::localization::plugin::ParticleSet;
use crate::mapping::GridGeometry;
use crate::mapping::plugin::OccupancyMap;
use crate::output::record::RunRecord;
use crate::planning::plugin::{ObstacleDistances, PathPlan};

/// Particles past this many are subsampled (every k-th) in a frame.
pub const MAX_PARTICLES: usize = 2000;
/// A distance layer is sent at most every this many ticks (it is a whole grid).
const DISTANCE_EVERY_TICKS: u64 = 20;
/// One step of the distance layer's bytes, m (255 steps: 5.1 m and beyond).
pub const DISTANCE_STEP_M: f32 = 0.02;

/// The three pose traces: the simulator's truth, odometry, the SLAM estimate.
pub const TRACES: [&str; 3] = ["truth", "odometry", "slam"];

/// A change of the map.
#[derive(Clone, Debug, PartialEq)]
pub enum MapUpdate {
    /// The whole grid (the first frame, or a new geometry).
    Full(GridGeometry, Vec<i8>),
    /// These cells (row-major index, log odds) changed.
    Cells(Vec<(u32, i8)>),
}

/// One frame: the status and whatever changed since the last frame sent.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// The status panel.
    pub status: Option<Status>,
    /// The map's change.
    pub map: Option<MapUpdate>,
    /// The latest scan in the world: origin (x, y) and end points (x, y, hit).
    pub rays: Option<((f64, f64), Vec<(f64, f64, bool)>)>,
    /// The particles (x, y, theta), subsampled.
    pub particles: Option<Vec<(f64, f64, f64)>>,
    /// New points (t, x, y) of each trace of [`TRACES`].
    pub traces: [Vec<(f64, f64, f64)>; 3],
    /// The path being driven ([`shown_path`]), when it changed.
    pub path: Option<Vec<(f64, f64)>>,
    /// Frontier cells (row-major indices), when they changed.
    pub frontiers: Option<Vec<u32>>,
    /// Obstacle distances in steps of [`DISTANCE_STEP_M`], when they changed.
    pub distances: Option<Vec<u8>>,
    /// The map version the frame's cells stand for.
    pub map_version: u64,
}

/// What the server has received so far (the observer's side).
#[derive(Clone, Debug, Default)]
pub struct Baseline {
    geometry: Option<GridGeometry>,
    cells: Vec<i8>,
    map_version: Option<u64>,
    trace_len: [usize; 3],
    path: Vec<(f64, f64)>,
    frontiers: Vec<u32>,
    distances_tick: Option<u64>,
}

fn round(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

impl Baseline {
    /// The frame of what changed in `app` since the last committed frame.
    pub fn frame(&self, app: &App, status: Status) -> Frame {
        let w = app.world();
        let map = w.resource::<OccupancyMap>();
        let mut f = Frame {
            status: Some(status),
            map_version: map.version,
            ..Default::default()
        };
        let g = map.grid.geometry;
        if self.geometry != Some(g) {
            f.map = Some(MapUpdate::Full(g, map.grid.cells.clone()));
        } else if self.map_version != Some(map.version) {
            let changed: Vec<(u32, i8)> = map
                .grid
                .cells
                .iter()
                .zip(&self.cells)
                .enumerate()
                .filter(|(_, (a, b))| a != b)
                .map(|(i, (a, _))| (i as u32, *a))
                .collect();
            f.map = Some(if changed.len() > g.len() / 4 {
                MapUpdate::Full(g, map.grid.cells.clone())
            } else {
                MapUpdate::Cells(changed)
            });
        }
        let estimate = w.resource::<PoseEstimate>();
        if let (true, Some(points)) = (estimate.fresh, &w.resource::<PreparedScan>().points) {
            let p = estimate.pose;
            let (s, c) = p.theta.sin_cos();
            let ends = (0..points.len())
                .map(|i| {
                    let (x, y) = (points.end_x[i], points.end_y[i]);
                    (
                        round(p.x + c * x - s * y),
                        round(p.y + s * x + c * y),
                        points.hit[i],
                    )
                })
                .collect();
            f.rays = Some(((round(p.x), round(p.y)), ends));
        }
        if let Some(ps) = w.get_resource::<ParticleSet>() {
            let ps = &ps.0;
            let stride = ps.len().div_ceil(MAX_PARTICLES).max(1);
            f.particles = Some(
                (0..ps.len())
                    .step_by(stride)
                    .map(|i| (round(ps.x[i]), round(ps.y[i]), round(ps.theta[i])))
                    .collect(),
            );
        }
        let record = w.resource::<RunRecord>();
        for (k, track) in [&record.truth, &record.odometry, &record.estimates]
            .into_iter()
            .enumerate()
        {
            f.traces[k] = track[self.trace_len[k].min(track.len())..]
                .iter()
                .map(|p| (round(p.t), round(p.pose.x), round(p.pose.y)))
                .collect();
        }
        let plan = w.resource::<PathPlan>();
        let path = shown_path(&plan.path, &w.resource::<Mission>().waypoints);
        if path != self.path {
            f.path = Some(path);
        }
        let frontiers: Vec<u32> = w
            .resource::<Exploration>()
            .0
            .as_ref()
            .map(|e| {
                e.frontiers
                    .iter()
                    .flat_map(|fr| fr.cells.iter().filter_map(|c| g.index(*c)))
                    .map(|i| i as u32)
                    .collect()
            })
            .unwrap_or_default();
        if frontiers != self.frontiers {
            f.frontiers = Some(frontiers);
        }
        let tick = f.status.as_ref().map_or(0, |s| s.tick);
        let d = w.resource::<ObstacleDistances>();
        let due = self
            .distances_tick
            .is_none_or(|t| tick >= t + DISTANCE_EVERY_TICKS && d.map_version != 0);
        if due && (plan.goal.is_some() || plan.distances_wanted) {
            f.distances = Some(
                d.grid
                    .distances_m()
                    .iter()
                    .map(|m| (m / DISTANCE_STEP_M).clamp(0.0, 255.0) as u8)
                    .collect(),
            );
        }
        f
    }

    /// Takes note that `f` reached the server.
    pub fn commit(&mut self, f: &Frame) {
        match &f.map {
            Some(MapUpdate::Full(g, cells)) => {
                self.geometry = Some(*g);
                self.cells.clone_from(cells);
            }
            Some(MapUpdate::Cells(c)) => {
                for &(i, v) in c {
                    self.cells[i as usize] = v;
                }
            }
            None => {}
        }
        self.map_version = Some(f.map_version);
        for k in 0..3 {
            self.trace_len[k] += f.traces[k].len();
        }
        if let Some(p) = &f.path {
            self.path.clone_from(p);
        }
        if let Some(fr) = &f.frontiers {
            self.frontiers.clone_from(fr);
        }
        if f.distances.is_some() {
            self.distances_tick = f.status.as_ref().map(|s| s.tick);
        }
    }
}

/// The path the page draws: the planner's, or, for a task driven without the planner
/// (the Looper's square, waypoints), the mission's waypoints.
fn shown_path(planned: &[(f64, f64)], waypoints: &[Waypoint]) -> Vec<(f64, f64)> {
    if planned.is_empty() {
        waypoints.iter().map(|w| (w.x, w.y)).collect()
    } else {
        planned.to_vec()
    }
}

#[cfg(test)]
mod path_tests {
    use super::*;

    #[test]
    fn the_page_draws_the_plan_or_else_the_missions_waypoints() {
        let square = [(1.0, 0.0), (1.0, 1.0)].map(|(x, y)| Waypoint { x, y, theta: None });
        assert_eq!(shown_path(&[], &square), [(1.0, 0.0), (1.0, 1.0)]);
        assert_eq!(shown_path(&[(0.5, 0.5)], &square), [(0.5, 0.5)]);
        assert!(shown_path(&[], &[]).is_empty());
    }
}
