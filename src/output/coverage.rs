//! How much of the world an exploration mapped: the share of the true world's
//! reachable free area that the built map knows to be free.
//!
//! Reachable area `R`: the cells of the true world whose centre keeps the robot disc off
//! every wall (distance to the nearest wall cell greater than the robot radius, as the
//! planner judges it with [`clears`]), 4-connected
//! to the start's cell. Explored fraction `= |{c ∈ R : map(centre(c)) < 0}| / |R|`, the map
//! looked up by world position (it may have another origin or size than the world).

use std::collections::VecDeque;

use crate::geometry::Pose2;
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::{Cell, OccupancyGrid};
use crate::planning::obstacle_distance::clears;

/// The reachable free cells of `world` (walls: log odds > 0) from `start` for a robot of
/// `radius_m`, as a mask over the world's cells.
pub fn reachable_area(world: &OccupancyGrid, start: &Pose2, radius_m: f64) -> Vec<bool> {
    let g = world.geometry;
    let d = distance_transform(&g, |i| world.cells[i] > 0);
    let mut reach = vec![false; g.len()];
    let ok = |i: usize| clears(d[i], radius_m);
    let Some(s) = g.index(g.cell_of(start.x, start.y)).filter(|&i| ok(i)) else {
        return reach;
    };
    let mut queue = VecDeque::from([s]);
    reach[s] = true;
    while let Some(i) = queue.pop_front() {
        let c = g.cell_at(i);
        for n in [
            Cell::new(c.x + 1, c.y),
            Cell::new(c.x - 1, c.y),
            Cell::new(c.x, c.y + 1),
            Cell::new(c.x, c.y - 1),
        ] {
            if let Some(j) = g.index(n)
                && !reach[j]
                && ok(j)
            {
                reach[j] = true;
                queue.push_back(j);
            }
        }
    }
    reach
}

/// The share of `reach` (over `world`'s cells) that `map` knows to be free; 0 when
/// nothing is reachable.
pub fn explored_fraction(world: &OccupancyGrid, reach: &[bool], map: &OccupancyGrid) -> f64 {
    let g = world.geometry;
    let (mut total, mut known) = (0usize, 0usize);
    for (i, _) in reach.iter().enumerate().filter(|(_, r)| **r) {
        total += 1;
        let (x, y) = g.center_of(g.cell_at(i));
        if map.at_world(x, y).is_some_and(|v| v < 0) {
            known += 1;
        }
    }
    if total == 0 {
        0.0
    } else {
        known as f64 / total as f64
    }
}

/// The share of `a`'s occupied cells (log odds > 0) that lie within one cell (of `b`'s
/// grid, 8-neighbourhood) of an occupied cell of `b`, matched by world position: how
/// much of one map's walls the other has too. 0 when `a` has no occupied cell.
pub fn occupied_agreement(a: &OccupancyGrid, b: &OccupancyGrid) -> f64 {
    let (ga, gb) = (a.geometry, b.geometry);
    let (mut total, mut matched) = (0usize, 0usize);
    for (i, _) in a.cells.iter().enumerate().filter(|(_, v)| **v > 0) {
        total += 1;
        let (x, y) = ga.center_of(ga.cell_at(i));
        let c = gb.cell_of(x, y);
        let near = (-1..=1).any(|dy| {
            (-1..=1).any(|dx| b.get(Cell::new(c.x + dx, c.y + dy)).is_some_and(|v| v > 0))
        });
        if near {
            matched += 1;
        }
    }
    if total == 0 {
        0.0
    } else {
        matched as f64 / total as f64
    }
}

/// The share of `map`'s known cells over `world` (free: log odds < 0, occupied: > 0)
/// that are wrong by more than one cell: an occupied cell with no true wall within one
/// cell (8-neighbourhood, looked up by world position), or a free cell with no true free
/// cell within one cell. One cell of slack, since a wall's face lands on either of the
/// two cells it passes between. 0 when the map knows no cell over the world.
pub fn wrong_cell_fraction(world: &OccupancyGrid, map: &OccupancyGrid) -> f64 {
    let (gw, gm) = (world.geometry, map.geometry);
    let (mut known, mut wrong) = (0usize, 0usize);
    for (i, &v) in map.cells.iter().enumerate().filter(|(_, v)| **v != 0) {
        let (x, y) = gm.center_of(gm.cell_at(i));
        let c = gw.cell_of(x, y);
        if !gw.contains(c) {
            continue;
        }
        known += 1;
        let wall = v > 0;
        // Cells off the world are free, as the simulator sees them.
        let agrees = (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                world
                    .get(Cell::new(c.x + dx, c.y + dy))
                    .map_or(!wall, |t| (t > 0) == wall)
            })
        });
        if !agrees {
            wrong += 1;
        }
    }
    if known == 0 {
        0.0
    } else {
        wrong as f64 / known as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::GridGeometry;

    #[test]
    fn occupied_agreement_counts_walls_within_one_cell() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width: 6,
            height: 6,
            meters_per_cell: 0.1,
        };
        let (mut a, mut b) = (OccupancyGrid::new(g), OccupancyGrid::new(g));
        a.set(Cell::new(1, 1), 10);
        a.set(Cell::new(4, 4), 10);
        b.set(Cell::new(2, 2), 10); // diagonal neighbour of (1, 1)
        assert!((occupied_agreement(&a, &b) - 0.5).abs() < 1e-12);
        assert!((occupied_agreement(&b, &a) - 1.0).abs() < 1e-12);
        assert_eq!(occupied_agreement(&OccupancyGrid::new(g), &b), 0.0);
    }

    #[test]
    fn wrong_cells_allow_one_cell_of_slack() {
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width: 8,
            height: 3,
            meters_per_cell: 0.1,
        };
        // True wall: column 4.
        let mut world = OccupancyGrid::new(g);
        for y in 0..3 {
            world.set(Cell::new(4, y), 100);
        }
        let mut map = OccupancyGrid::new(g);
        assert_eq!(wrong_cell_fraction(&world, &map), 0.0);
        map.set(Cell::new(5, 1), 50); // one cell off the wall: right
        map.set(Cell::new(4, 1), -50); // free on a one-cell wall: free lies beside it
        map.set(Cell::new(1, 1), -50); // free: right
        map.set(Cell::new(1, 0), 50); // a wall three cells from the true one: wrong
        assert!((wrong_cell_fraction(&world, &map) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn reachable_area_stops_at_walls_and_narrow_gaps() {
        // 12 x 5 cells at 0.1 m; a wall at x = 6 with a one-cell gap: too narrow for a
        // 0.1 m robot (the gap cell is 0.1 m from the wall on either side).
        let g = GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width: 12,
            height: 5,
            meters_per_cell: 0.1,
        };
        let mut w = OccupancyGrid::new(g);
        for y in 0..5 {
            for x in 0..12 {
                if x == 0 || y == 0 || x == 11 || y == 4 || (x == 6 && y != 2) {
                    w.set(Cell::new(x, y), 100);
                }
            }
        }
        let at = |c: (i32, i32)| g.index(Cell::new(c.0, c.1)).unwrap();
        // A 0.05 m robot fits through the gap (its cell is 0.1 m from the gap's walls).
        let r = reachable_area(&w, &Pose2::new(0.25, 0.25, 0.0), 0.05);
        assert!(r[at((3, 2))] && r[at((6, 2))] && r[at((8, 2))]);
        assert!(!r[at((6, 1))], "walls are never reachable");
        // A 0.1 m robot does not (0.1 m is not clear), and keeps to the middle row.
        let narrow = reachable_area(&w, &Pose2::new(0.25, 0.25, 0.0), 0.1);
        assert!(
            narrow[at((3, 2))] && !narrow[at((6, 2))] && !narrow[at((8, 2))] && !narrow[at((3, 1))]
        );
        // Explored: mark the left half known free.
        let mut m = OccupancyGrid::new(g);
        for y in 0..5 {
            for x in 0..6 {
                m.set(Cell::new(x, y), -10);
            }
        }
        let f = explored_fraction(&w, &r, &m);
        let left = (0..g.len()).filter(|&i| r[i] && g.cell_at(i).x < 6).count() as f64;
        let all = r.iter().filter(|&&v| v).count() as f64;
        assert!((f - left / all).abs() < 1e-12 && f > 0.0 && f < 1.0);
    }
}
