//! Frontiers of the known map and the choice of which to drive to (`Explore` stage).
//!
//! Yamauchi, "A Frontier-Based Approach for Autonomous Exploration" (CIRA 1997): a
//! frontier cell is an unknown cell (log odds 0) 4-adjacent to a known free cell (< 0);
//! 8-connected frontier cells form a frontier, kept when `cells * meters_per_cell >=
//! min_length_m`. Frontiers are numbered by a row-major scan and their cells listed
//! row-major, so the output never depends on hash or visiting order.
//!
//! Target choice: one Dijkstra from the robot over the planner's traversable cells (the
//! A* search core with `h = 0`, same moves and costs) gives the path cost to every cell.
//! A frontier's candidate goals are the reached cells within `reach_radius_m` of any of
//! its cells and farther than `blacklist_radius_m` from every blacklisted point; its goal
//! is the candidate nearest its centroid (ties: lower cost, then lower index), and the
//! frontier whose goal is cheapest wins (ties: lower frontier index). A goal chosen this
//! way is one the planner can reach. The caller keeps the blacklist.

use serde::{Deserialize, Serialize};

use crate::mapping::{Cell, GridGeometry, OccupancyGrid};
use crate::planning::astar::{AstarConfig, AstarPlanner};
use crate::planning::obstacle_distance::ObstacleDistanceGrid;
use crate::planning::passability::STRAIGHT;

/// How frontiers are found and chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrontierConfig {
    /// Frontiers shorter than this (cells x cell size) are ignored. Default 0.35 m (a
    /// gap the robot could look through).
    pub min_length_m: f64,
    /// A goal must lie within this distance of one of the frontier's cells. It must
    /// exceed the robot radius, since traversable cells keep that far from unknown ones.
    /// Default 0.3 m.
    pub reach_radius_m: f64,
    /// Goals within this distance of a blacklisted point (an approach point that
    /// failed) are skipped, so the next attempt at a frontier comes from elsewhere.
    /// Default 0.1 m: narrower than any corridor, so one failure never rules out a
    /// whole corridor's approach points (0.3 m did, in a 0.55 m corridor).
    pub blacklist_radius_m: f64,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        Self {
            min_length_m: 0.35,
            reach_radius_m: 0.3,
            blacklist_radius_m: 0.1,
        }
    }
}

/// A connected group of frontier cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Frontier {
    /// Its cells, row-major.
    pub cells: Vec<Cell>,
    /// Mean of the cell centres, world metres.
    pub centroid: (f64, f64),
}

/// The frontiers of `grid` at least `min_length_m` long, in row-major order of their
/// first cell.
pub fn find_frontiers(grid: &OccupancyGrid, min_length_m: f64) -> Vec<Frontier> {
    let g = &grid.geometry;
    let free = |x: i32, y: i32| grid.get(Cell::new(x, y)).is_some_and(|v| v < 0);
    let is_frontier: Vec<bool> = (0..g.len())
        .map(|i| {
            let c = g.cell_at(i);
            grid.cells[i] == 0
                && (free(c.x - 1, c.y)
                    || free(c.x + 1, c.y)
                    || free(c.x, c.y - 1)
                    || free(c.x, c.y + 1))
        })
        .collect();
    let mut taken = vec![false; g.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for seed in 0..g.len() {
        if !is_frontier[seed] || taken[seed] {
            continue;
        }
        taken[seed] = true;
        stack.push(seed);
        let mut cells = Vec::new();
        while let Some(i) = stack.pop() {
            let c = g.cell_at(i);
            cells.push(c);
            for (dx, dy) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                if let Some(n) = g.index(Cell::new(c.x + dx, c.y + dy))
                    && is_frontier[n]
                    && !taken[n]
                {
                    taken[n] = true;
                    stack.push(n);
                }
            }
        }
        if cells.len() as f64 * g.meters_per_cell < min_length_m {
            continue;
        }
        cells.sort_by_key(|c| (c.y, c.x));
        let n = cells.len() as f64;
        let (sx, sy) = cells
            .iter()
            .map(|&c| g.center_of(c))
            .fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        out.push(Frontier {
            cells,
            centroid: (sx / n, sy / n),
        });
    }
    out
}

/// Where to drive next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrontierTarget {
    /// Index of the chosen frontier in the given slice.
    pub frontier: usize,
    /// The goal cell, traversable and reachable.
    pub goal_cell: Cell,
    /// Its centre, world metres.
    pub goal: (f64, f64),
    /// Path cost from the robot in metres (including the wall cost when configured).
    pub path_cost_m: f64,
}

/// Why no target was chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NoTarget {
    /// The robot is off the map.
    #[error("the robot is off the map")]
    RobotOffGrid,
    /// The robot's cell is not traversable, so nothing is reachable from it.
    #[error("the robot's cell is not traversable")]
    RobotNotTraversable,
    /// There are no frontiers: exploration is complete.
    #[error("no frontiers")]
    NoFrontiers,
    /// No frontier has a reachable, non-blacklisted goal.
    #[error("no frontier is reachable")]
    NoneReachable,
}

/// Each frontier's goal (see the file header): `(path cost in search units, cell
/// index)`, or `None` when no reached cell within `reach_radius_m` of it is farther
/// than `blacklist_radius_m` from every point of `blacklist`. One search from `robot`
/// serves every frontier.
///
/// # Errors
/// [`NoTarget::RobotOffGrid`], [`NoTarget::RobotNotTraversable`].
pub fn frontier_goals(
    distances: &ObstacleDistanceGrid,
    frontiers: &[Frontier],
    robot: (f64, f64),
    astar: &AstarConfig,
    cfg: &FrontierConfig,
    blacklist: &[(f64, f64)],
) -> Result<Vec<Option<(u64, usize)>>, NoTarget> {
    let g = *distances.geometry();
    let robot_cell = g.cell_of(robot.0, robot.1);
    if !(robot.0.is_finite() && robot.1.is_finite() && g.contains(robot_cell)) {
        return Err(NoTarget::RobotOffGrid);
    }
    let mut planner = AstarPlanner::new();
    if !planner.explore_from(distances, robot, astar) {
        return Err(NoTarget::RobotNotTraversable);
    }
    let res = g.meters_per_cell;
    let k = (cfg.reach_radius_m / res).floor() as i32;
    let blacklisted = |p: (f64, f64)| {
        blacklist
            .iter()
            .any(|b| (b.0 - p.0).hypot(b.1 - p.1) <= cfg.blacklist_radius_m)
    };
    let goal_of = |f: &Frontier| {
        // This frontier's goal: (squared distance to the centroid, cost, cell index).
        let mut goal: Option<(f64, u64, usize)> = None;
        for &fc in &f.cells {
            for dy in -k..=k {
                for dx in -k..=k {
                    if f64::from(dx * dx + dy * dy).sqrt() * res > cfg.reach_radius_m {
                        continue;
                    }
                    let Some(i) = g.index(Cell::new(fc.x + dx, fc.y + dy)) else {
                        continue;
                    };
                    let Some(cost) = planner.reached_cost(i) else {
                        continue;
                    };
                    let p = g.center_of(g.cell_at(i));
                    if blacklisted(p) {
                        continue;
                    }
                    let d2 = (p.0 - f.centroid.0).powi(2) + (p.1 - f.centroid.1).powi(2);
                    let key = (d2, cost, i);
                    if goal.is_none_or(|b| {
                        key.0
                            .total_cmp(&b.0)
                            .then((key.1, key.2).cmp(&(b.1, b.2)))
                            .is_lt()
                    }) {
                        goal = Some(key);
                    }
                }
            }
        }
        goal.map(|(_, cost, i)| (cost, i))
    };
    Ok(frontiers.iter().map(goal_of).collect())
}

/// The cheapest of `goals` (from [`frontier_goals`] on `g`'s grid) whose frontier is
/// not `skipped` (ties: lower frontier index).
pub fn cheapest(
    g: &GridGeometry,
    goals: &[Option<(u64, usize)>],
    skipped: impl Fn(usize) -> bool,
) -> Option<FrontierTarget> {
    let (cost, frontier, i) = (goals.iter().enumerate())
        .filter(|&(fi, _)| !skipped(fi))
        .filter_map(|(fi, goal)| goal.map(|(cost, i)| (cost, fi, i)))
        .min_by_key(|&(cost, fi, _)| (cost, fi))?;
    let goal_cell = g.cell_at(i);
    Some(FrontierTarget {
        frontier,
        goal_cell,
        goal: g.center_of(goal_cell),
        path_cost_m: cost as f64 / STRAIGHT as f64 * g.meters_per_cell,
    })
}

/// Chooses the frontier and goal to drive to (see the file header): the
/// [`cheapest`] of [`frontier_goals`]. Pure: the planner is created here; the
/// blacklist is the caller's.
///
/// # Errors
/// [`NoTarget`] with the reason.
pub fn choose_target(
    distances: &ObstacleDistanceGrid,
    frontiers: &[Frontier],
    robot: (f64, f64),
    astar: &AstarConfig,
    cfg: &FrontierConfig,
    blacklist: &[(f64, f64)],
) -> Result<FrontierTarget, NoTarget> {
    let goals = frontier_goals(distances, frontiers, robot, astar, cfg, blacklist)?;
    if frontiers.is_empty() {
        return Err(NoTarget::NoFrontiers);
    }
    cheapest(distances.geometry(), &goals, |_| false).ok_or(NoTarget::NoneReachable)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::grid_from_rows;

    fn grid(rows: &[&str]) -> OccupancyGrid {
        grid_from_rows(rows, (0.0, 0.0))
    }

    /// A corridor open (unknown) at both ends: frontiers at x = 0 and x = 19, y = 2..4.
    #[rustfmt::skip]
    const CORRIDOR: [&str; 7] = [
        "####################",
        "#..................#",
        "?..................?",
        "?..................?",
        "?..................?",
        "#..................#",
        "####################",
    ];

    fn c(x: i32, y: i32) -> Cell {
        Cell::new(x, y)
    }

    #[test]
    fn frontiers_are_grouped_and_filtered_by_length() {
        let grid = grid(&CORRIDOR);
        let f = find_frontiers(&grid, 0.1);
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].cells, vec![c(0, 2), c(0, 3), c(0, 4)]);
        assert_eq!(f[1].cells, vec![c(19, 2), c(19, 3), c(19, 4)]);
        let (cx, cy) = grid.geometry.center_of(c(0, 3));
        assert!((f[0].centroid.0 - cx).abs() < 1e-12 && (f[0].centroid.1 - cy).abs() < 1e-12);
        // Three cells are 0.15 m: shorter than 0.2 m.
        assert!(find_frontiers(&grid, 0.2).is_empty());
    }

    #[test]
    fn diagonal_frontier_cells_form_one_group() {
        // Free (2, 2) and (3, 3) in unknown space: their 4-neighbours touch diagonally.
        let mut grid = grid(&["??????"; 6]);
        grid.set(c(2, 2), -1);
        grid.set(c(3, 3), -1);
        let f = find_frontiers(&grid, 0.0);
        assert_eq!(f.len(), 1);
        assert_eq!(
            f[0].cells,
            vec![c(2, 1), c(1, 2), c(3, 2), c(2, 3), c(4, 3), c(3, 4)]
        );
    }

    fn setup() -> (
        ObstacleDistanceGrid,
        Vec<Frontier>,
        AstarConfig,
        FrontierConfig,
    ) {
        let grid = grid(&CORRIDOR);
        let cfg = FrontierConfig {
            min_length_m: 0.1,
            reach_radius_m: 0.15,
            blacklist_radius_m: 0.12,
        };
        let astar = AstarConfig {
            robot_radius_m: 0.05,
            wall_cost: None,
            escape_radius_m: None,
        };
        (
            ObstacleDistanceGrid::new(&grid),
            find_frontiers(&grid, cfg.min_length_m),
            astar,
            cfg,
        )
    }

    #[test]
    fn nearest_frontier_wins_and_blacklist_skips_it() {
        let (d, f, astar, cfg) = setup();
        let robot = d.geometry().center_of(c(5, 3));
        let t = choose_target(&d, &f, robot, &astar, &cfg, &[]).unwrap();
        // Left frontier: the reachable cell nearest (0, 3) is (2, 3), 3 steps away.
        assert_eq!((t.frontier, t.goal_cell), (0, c(2, 3)));
        assert!((t.path_cost_m - 0.15).abs() < 1e-12);
        // Blacklisting its goal removes every candidate of the left frontier.
        let t = choose_target(&d, &f, robot, &astar, &cfg, &[t.goal]).unwrap();
        assert_eq!((t.frontier, t.goal_cell), (1, c(17, 3)));
        assert!((t.path_cost_m - 0.6).abs() < 1e-12);
    }

    #[test]
    fn reasons() {
        let (d, f, astar, cfg) = setup();
        let g = *d.geometry();
        let robot = g.center_of(c(5, 3));
        assert_eq!(
            choose_target(&d, &[], robot, &astar, &cfg, &[]),
            Err(NoTarget::NoFrontiers)
        );
        assert_eq!(
            choose_target(&d, &f, (-1.0, 0.1), &astar, &cfg, &[]),
            Err(NoTarget::RobotOffGrid)
        );
        let wall = g.center_of(c(5, 0));
        assert_eq!(
            choose_target(&d, &f, wall, &astar, &cfg, &[]),
            Err(NoTarget::RobotNotTraversable)
        );
        // Reach shorter than the clearance: nothing is close enough to any frontier.
        let short = FrontierConfig {
            reach_radius_m: 0.09,
            ..cfg
        };
        assert_eq!(
            choose_target(&d, &f, robot, &astar, &short, &[]),
            Err(NoTarget::NoneReachable)
        );
    }
}
