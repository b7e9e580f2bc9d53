//! A* planning on the map (`Plan` stage): world start and goal to a path of cells whose
//! obstacle distance clears the robot radius, optionally kept away from walls.
//!
//! Hart, Nilsson & Raphael (1968) over the [`ObstacleDistanceGrid`]: a cell may be entered
//! when its distance `d > robot_radius_m` (the course's judge counts an obstacle at exactly
//! the radius as a collision), and entering it costs, besides the step, the wall cost of
//! `passability.rs`. The search itself is [`GridSearch`] (exact octile A*, see
//! `grid_search.rs`); this file adds the configuration, world coordinates, and a cache of
//! the passability grid per distance-grid stamp and configuration, so repeated plans on an
//! unchanged map do not rebuild the mask or its connected components.

use serde::{Deserialize, Serialize};

use super::grid_search::GridSearch;
pub use super::grid_search::{CellPath, NoPath, NoPathReason};
use super::obstacle_distance::ObstacleDistanceGrid;
use super::passability::PassabilityGrid;
pub use super::passability::WallCostConfig;
use crate::mapping::Cell;

/// How A* plans.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AstarConfig {
    /// A cell may be entered only when its obstacle distance exceeds this (strictly: the
    /// course counts an obstacle at exactly the radius as a collision). Default 0.1 m
    /// (the course's `robotRadius`).
    pub robot_radius_m: f64,
    /// Cost of passing close to walls; `None` gives exact shortest paths. Default on
    /// ([`WallCostConfig::default`]).
    pub wall_cost: Option<WallCostConfig>,
    /// The stack's planner (`Plan` stage) plans again with this smaller clearance when
    /// none exists at `robot_radius_m`: a robot that the newly mapped jambs of a doorway
    /// shut in (a wall can map a cell thicker than it is: a stray hit, an estimate a
    /// little off) can still get out the way it came. `None` never relaxes. At most `robot_radius_m`; plain
    /// [`AstarPlanner::plan`] ignores it. Default `None` (the stack sets 0.12 m: the
    /// MBot's 0.1 m plus 0.02 m).
    pub escape_radius_m: Option<f64>,
}

impl Default for AstarConfig {
    fn default() -> Self {
        Self {
            robot_radius_m: 0.1,
            wall_cost: Some(WallCostConfig::default()),
            escape_radius_m: None,
        }
    }
}

impl AstarConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.robot_radius_m >= 0.0 && self.robot_radius_m.is_finite()) {
            return Err("robot_radius_m must be finite and >= 0".into());
        }
        if let Some(r) = self.escape_radius_m
            && !(r > 0.0 && r <= self.robot_radius_m)
        {
            return Err(format!(
                "escape_radius_m must be > 0 and at most robot_radius_m ({}), got {r}",
                self.robot_radius_m
            ));
        }
        if let Some(w) = &self.wall_cost {
            if !(w.weight >= 0.0 && w.weight.is_finite()) {
                return Err("wall_cost.weight must be finite and >= 0".into());
            }
            if !(w.max_distance_m.is_finite() && w.max_distance_m >= self.robot_radius_m) {
                return Err("wall_cost.max_distance_m must be finite and >= robot_radius_m".into());
            }
        }
        Ok(())
    }

    /// The farthest obstacle distance planning with this looks at, m: the clearance or
    /// the wall cost's reach, whichever is larger, and 0.5 m more for the path
    /// simplifier's look around each cell. Distance grids may store farther ones as this.
    pub fn distance_reach_m(&self) -> f64 {
        let wall = self.wall_cost.map_or(0.0, |w| w.max_distance_m);
        self.robot_radius_m.max(wall) + 0.5
    }

    /// The configuration to plan again with when no path exists under `self`: the
    /// escape clearance, when one is set below the robot radius.
    pub fn escape(&self) -> Option<Self> {
        let r = self.escape_radius_m?;
        (r < self.robot_radius_m).then_some(Self {
            robot_radius_m: r,
            escape_radius_m: None,
            ..*self
        })
    }
}

/// A path in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// The cells from the start's cell to the goal's cell.
    pub cells: Vec<Cell>,
    /// World points: the start exactly, the centres of the cells between, the goal exactly
    /// (two points even when start and goal share a cell).
    pub waypoints: Vec<(f64, f64)>,
    /// Length between cell centres, `(#straight + #diagonal * sqrt2) * meters_per_cell`.
    pub length_m: f64,
    /// Cells taken off the open list.
    pub expanded: usize,
}

/// Cache key of a passability grid: (distance grid stamp, radius bits, wall cost bits).
type PassabilityKey = (u64, u64, Option<(u64, u64)>);

/// Reusable A* state: scratch buffers and the passability of the last distance grid.
#[derive(Debug, Default)]
pub struct AstarPlanner {
    search: GridSearch,
    cache: Option<(PassabilityKey, PassabilityGrid)>,
}

impl AstarPlanner {
    /// A planner with empty buffers (they grow on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// The passability of `grid` under `cfg`, rebuilt only when the grid was recomputed
    /// or the configuration changed (a negative radius counts as 0); also sizes the
    /// search buffers for the grid. Planning calls it itself; calling it when the map
    /// changes (like the course's `setMap`) keeps that work out of the next plan.
    pub fn prepare(&mut self, grid: &ObstacleDistanceGrid, cfg: &AstarConfig) -> &PassabilityGrid {
        self.search.reserve(grid.geometry().len());
        cached_passability(&mut self.cache, grid, cfg)
    }

    /// Plans from world point `start` to `goal` on the obstacle distance grid.
    ///
    /// # Errors
    /// [`NoPath`] when either end is off the grid or not traversable, or they are not
    /// connected.
    pub fn plan(
        &mut self,
        grid: &ObstacleDistanceGrid,
        start: (f64, f64),
        goal: (f64, f64),
        cfg: &AstarConfig,
    ) -> Result<Path, NoPath> {
        let g = *grid.geometry();
        let (s, t) = (world_cell(grid, start), world_cell(grid, goal));
        let space = cached_passability(&mut self.cache, grid, cfg);
        let found = self.search.search(space, s, t)?;
        let inner = found
            .cells
            .iter()
            .take(found.cells.len().saturating_sub(1))
            .skip(1);
        let mut waypoints = vec![start];
        waypoints.extend(inner.map(|&c| g.center_of(c)));
        waypoints.push(goal);
        Ok(Path {
            length_m: found.length_cells() * g.meters_per_cell,
            cells: found.cells,
            waypoints,
            expanded: found.expanded,
        })
    }

    /// Dijkstra from the world point `start` over the cells reachable from it under
    /// `cfg`; afterwards [`Self::reached_cost`] gives each cell's path cost. Returns false
    /// (and reaches nothing) when `start` is off the grid or not traversable.
    pub fn explore_from(
        &mut self,
        grid: &ObstacleDistanceGrid,
        start: (f64, f64),
        cfg: &AstarConfig,
    ) -> bool {
        let space = cached_passability(&mut self.cache, grid, cfg);
        self.search.explore_from(space, world_cell(grid, start))
    }

    /// The fixed-point path cost (`passability::STRAIGHT` per straight step) of a cell
    /// reached by the last query, `None` when not reached.
    pub fn reached_cost(&self, index: usize) -> Option<u64> {
        self.search.reached_cost(index)
    }
}

/// The cell of a world point; non-finite points (which `as i32` would send to cell 0)
/// get a cell off every grid.
fn world_cell(grid: &ObstacleDistanceGrid, (x, y): (f64, f64)) -> Cell {
    if x.is_finite() && y.is_finite() {
        grid.geometry().cell_of(x, y)
    } else {
        Cell::new(-1, -1)
    }
}

/// The passability of `grid` under `cfg` from `cache`, rebuilt when the key differs.
fn cached_passability<'a>(
    cache: &'a mut Option<(PassabilityKey, PassabilityGrid)>,
    grid: &ObstacleDistanceGrid,
    cfg: &AstarConfig,
) -> &'a PassabilityGrid {
    let radius = cfg.robot_radius_m.max(0.0);
    let wall = cfg.wall_cost;
    let key = (
        grid.stamp(),
        radius.to_bits(),
        wall.map(|w| (w.max_distance_m.to_bits(), w.weight.to_bits())),
    );
    if cache.as_ref().is_some_and(|(k, _)| *k != key) {
        *cache = None;
    }
    &cache
        .get_or_insert_with(|| (key, PassabilityGrid::from_distances(grid, radius, wall)))
        .1
}

/// Plans with a fresh [`AstarPlanner`] (allocates its buffers; keep a planner to reuse them).
///
/// # Errors
/// See [`AstarPlanner::plan`].
pub fn plan(
    grid: &ObstacleDistanceGrid,
    start: (f64, f64),
    goal: (f64, f64),
    cfg: &AstarConfig,
) -> Result<Path, NoPath> {
    AstarPlanner::new().plan(grid, start, goal, cfg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{grid_from_rows, room_rows};

    fn world(rows: &[String]) -> ObstacleDistanceGrid {
        ObstacleDistanceGrid::new(&grid_from_rows(rows, (-1.0, 0.0)))
    }

    /// A 30x12 room: walls on the border, free inside.
    fn room() -> ObstacleDistanceGrid {
        world(&room_rows(30, 12, |_, _| '.'))
    }

    fn centre(grid: &ObstacleDistanceGrid, x: i32, y: i32) -> (f64, f64) {
        grid.geometry().center_of(Cell::new(x, y))
    }

    fn exact(radius: f64) -> AstarConfig {
        AstarConfig {
            robot_radius_m: radius,
            wall_cost: None,
            escape_radius_m: None,
        }
    }

    #[test]
    fn world_path_ends_exactly_at_start_and_goal() {
        let grid = room();
        let (start, goal) = ((-0.88, 0.13), (0.31, 0.38));
        let p = plan(&grid, start, goal, &exact(0.05)).unwrap();
        assert_eq!(p.waypoints.first(), Some(&start));
        assert_eq!(p.waypoints.last(), Some(&goal));
        assert_eq!(p.waypoints.len(), p.cells.len());
        assert_eq!(p.cells[0], grid.geometry().cell_of(start.0, start.1));
        // Cells (2, 2) -> (26, 7): 5 diagonal and 19 straight steps of 0.05 m.
        assert_eq!(*p.cells.last().unwrap(), Cell::new(26, 7));
        assert!((p.length_m - (19.0 + 5.0 * std::f64::consts::SQRT_2) * 0.05).abs() < 1e-12);
        assert!(p.cells.iter().all(|&c| grid.is_traversable(c, 0.05)));
        assert_eq!(p.waypoints[1], centre(&grid, p.cells[1].x, p.cells[1].y));
        // Same cell: still two waypoints.
        let same = plan(&grid, start, (-0.86, 0.11), &exact(0.05)).unwrap();
        assert_eq!((same.waypoints.len(), same.length_m), (2, 0.0));
    }

    #[test]
    fn bad_ends_give_reasons_not_panics() {
        let grid = room();
        let cfg = exact(0.05);
        let reason = |s, g| plan(&grid, s, g, &cfg).unwrap_err().reason;
        let free = centre(&grid, 5, 5);
        assert_eq!(reason((-1.01, 0.2), free), NoPathReason::StartOffGrid);
        assert_eq!(reason(free, (0.5, 0.6)), NoPathReason::GoalOffGrid);
        assert_eq!(
            reason(centre(&grid, 0, 5), free),
            NoPathReason::StartBlocked
        );
        // One cell from the wall: distance 0.05 m is not more than the radius.
        assert_eq!(reason(free, centre(&grid, 1, 5)), NoPathReason::GoalBlocked);
        assert_eq!(reason((f64::NAN, 0.2), free), NoPathReason::StartOffGrid);
        assert_eq!(
            reason(free, (0.0, f64::INFINITY)),
            NoPathReason::GoalOffGrid
        );
    }

    #[test]
    fn gap_is_closed_at_exactly_the_radius() {
        // A wall at x = 7..11 with a 3-cell (0.15 m) gap: its middle row is 0.1 m from the
        // wall on either side.
        let mut rows = vec!["?".repeat(19)];
        for r in 0..9 {
            // Rows y = 4, 5, 6 pass through the wall.
            let wall = if (3..=5).contains(&r) {
                "....."
            } else {
                "#####"
            };
            rows.push(format!("?......{wall}......?"));
        }
        rows.push("?".repeat(19));
        let grid = world(&rows);
        let (a, b) = (centre(&grid, 3, 5), centre(&grid, 15, 5));
        assert_eq!(
            plan(&grid, a, b, &exact(0.1)).unwrap_err().reason,
            NoPathReason::Unreachable
        );
        let p = plan(&grid, a, b, &exact(0.09)).unwrap();
        assert!(p.cells.contains(&Cell::new(9, 5)));
    }

    #[test]
    fn wall_cost_keeps_to_the_middle() {
        let grid = room();
        let (a, b) = (centre(&grid, 2, 2), centre(&grid, 27, 2));
        let straight = plan(&grid, a, b, &exact(0.05)).unwrap();
        assert!(straight.cells.iter().all(|c| c.y == 2));
        let cfg = AstarConfig {
            robot_radius_m: 0.05,
            wall_cost: Some(WallCostConfig::default()),
            escape_radius_m: None,
        };
        let middle = plan(&grid, a, b, &cfg).unwrap();
        let top = middle.cells.iter().map(|c| c.y).max().unwrap();
        assert!(top >= 4, "the path stayed at y <= {top}");
        assert!(middle.length_m > straight.length_m);
    }

    #[test]
    fn passability_is_cached_per_stamp_and_config() {
        let grid = room();
        let mut planner = AstarPlanner::new();
        let first = planner.prepare(&grid, &exact(0.05)) as *const PassabilityGrid;
        let again = planner.prepare(&grid, &exact(0.05)) as *const PassabilityGrid;
        assert_eq!(first, again);
        assert!(planner.prepare(&grid, &exact(0.1)).is_passable(3 * 30 + 3));
        assert!(!planner.prepare(&grid, &exact(0.1)).is_passable(2 * 30 + 3));
        let other = room(); // same cells, a new stamp
        assert!(
            planner
                .prepare(&other, &exact(0.05))
                .is_passable(2 * 30 + 3)
        );
    }

    #[test]
    fn config_rejects_unknown_keys_and_bad_values() {
        let cfg: AstarConfig = ron::from_str("(robot_radius_m: 0.2)").unwrap();
        assert_eq!(
            cfg,
            AstarConfig {
                robot_radius_m: 0.2,
                ..AstarConfig::default()
            }
        );
        let off: AstarConfig = ron::from_str("(wall_cost: None)").unwrap();
        assert_eq!(off, exact(0.1));
        assert!(ron::from_str::<AstarConfig>("(robot_radius: 0.2)").is_err());
        assert!(AstarConfig::default().validate().is_ok());
        assert!(exact(-0.1).validate().is_err());
        let w = WallCostConfig {
            max_distance_m: 0.05,
            weight: 1.0,
        };
        assert!(
            AstarConfig {
                robot_radius_m: 0.1,
                wall_cost: Some(w),
                escape_radius_m: None,
            }
            .validate()
            .is_err()
        );
        let escape = |r| AstarConfig {
            robot_radius_m: 0.15,
            escape_radius_m: Some(r),
            ..AstarConfig::default()
        };
        assert!(escape(0.12).validate().is_ok());
        assert!(escape(0.2).validate().is_err());
        assert!(escape(0.0).validate().is_err());
    }

    #[test]
    fn escape_relaxes_only_below_the_radius() {
        // Arrange: 0.15 m with an escape clearance of 0.12 m, and one equal to the radius.
        let cfg = AstarConfig {
            robot_radius_m: 0.15,
            escape_radius_m: Some(0.12),
            ..AstarConfig::default()
        };
        let same = AstarConfig {
            escape_radius_m: Some(0.15),
            ..cfg
        };
        // Act / Assert: the escape plans at 0.12 m and does not escape again; an escape
        // no smaller than the radius, or none, gives nothing to retry with.
        let e = cfg.escape().unwrap();
        assert_eq!((e.robot_radius_m, e.escape_radius_m), (0.12, None));
        assert_eq!(e.wall_cost, cfg.wall_cost);
        assert_eq!(same.escape(), None);
        assert_eq!(exact(0.1).escape(), None);
    }
}
