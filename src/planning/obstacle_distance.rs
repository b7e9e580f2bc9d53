//! The planner's obstacle distance grid (`Distances` stage): for every cell, the distance
//! in metres from its centre to the centre of the nearest cell the robot must not enter.
//!
//! For planning, unknown cells (log odds 0) are as bad as occupied ones (> 0): only cells
//! known free (< 0) get a positive distance. With `O` the set of such obstacle cells,
//! `d(c) = res * min_{o in O} |c - o|` (0 on obstacles), computed by the exact Euclidean
//! transform of Felzenszwalb & Huttenlocher (2012) in [`distance_transform`].
//!
//! Maps change a few cells at a time and most changes only move log odds within one sign,
//! so [`ObstacleDistanceGrid::update`] keeps the last obstacle classification and redoes
//! the transform only when some cell changed class: an unchanged map costs one comparison
//! pass. Every recomputation takes a fresh, process-wide unique [`stamp`](ObstacleDistanceGrid::stamp)
//! so that caches built on the grid (the planner's passability masks) know when to rebuild.
//!
//! A grid with a reach `R` ([`ObstacleDistanceGrid::with_reach`]) stores `min(d, R)`.
//! A change of class within a box `B` then moves no stored distance outside `B` grown by
//! `R`, and those inside depend only on obstacles within `B` grown by `2R`: the update
//! redoes the transform on that window alone, with the same values a whole-map transform
//! gives, so its cost follows the scan's reach rather than the map's area.
//!
//! The course judges a pose safe when no occupied cell lies within the robot radius,
//! distance included, so a cell clears a radius `r` only when `d > r` strictly
//! ([`clears`]).

use std::sync::atomic::{AtomicU64, Ordering};

use crate::mapping::distance_grid::distance_transform;
use crate::mapping::{Cell, GridGeometry, OccupancyGrid};

/// Source of unique stamps; 0 is never handed out.
static NEXT_STAMP: AtomicU64 = AtomicU64::new(1);

/// Slack for comparing an f32 distance to a radius: a distance that equals the radius in
/// exact arithmetic may round either side of it (e.g. `0.1f32 as f64 > 0.1`).
const CLEARANCE_EPS_M: f64 = 1e-5;

/// True when a cell at obstacle distance `distance_m` keeps a robot of radius `radius_m`
/// clear of every obstacle: `d > r`, with distances within 1e-5 m of `r` counted as equal
/// (so as not clear), since an obstacle exactly at the radius makes a pose unsafe.
#[inline]
pub fn clears(distance_m: f32, radius_m: f64) -> bool {
    f64::from(distance_m) > radius_m + CLEARANCE_EPS_M
}

/// Whether a log-odds value is an obstacle for planning: occupied or unknown.
#[inline]
fn is_obstacle(log_odds: i8) -> bool {
    log_odds >= 0
}

/// Distances to the nearest occupied-or-unknown cell, kept in step with a map.
#[derive(Clone, Debug)]
pub struct ObstacleDistanceGrid {
    geometry: GridGeometry,
    distances_m: Vec<f32>,
    /// The obstacle class of every cell at the last recomputation.
    obstacle: Vec<bool>,
    stamp: u64,
    /// Distances are stored as `min(d, reach_m)`; infinite: as they are.
    reach_m: f32,
}

/// How far from the robot a clear start cell is looked for by
/// [`ObstacleDistanceGrid::nearest_traversable`] when planning from the robot, m.
pub const START_SEARCH_M: f64 = 0.3;

impl ObstacleDistanceGrid {
    /// The distance grid of `grid`, every distance as it is.
    pub fn new(grid: &OccupancyGrid) -> Self {
        Self::with_reach(grid, f64::INFINITY)
    }

    /// The distance grid of `grid` with distances beyond `reach_m` stored as `reach_m`:
    /// updates then redo only the part of the map a change can reach.
    pub fn with_reach(grid: &OccupancyGrid, reach_m: f64) -> Self {
        let mut out = Self {
            geometry: grid.geometry,
            distances_m: Vec::new(),
            obstacle: Vec::new(),
            stamp: 0,
            reach_m: reach_m as f32,
        };
        out.recompute(grid);
        out
    }

    /// Brings the distances up to date with `grid`; returns true when they were recomputed,
    /// which happens only when the geometry or some cell's obstacle class changed.
    pub fn update(&mut self, grid: &OccupancyGrid) -> bool {
        if grid.geometry != self.geometry || grid.cells.len() != self.obstacle.len() {
            self.recompute(grid);
            return true;
        }
        // The box of cells whose class changed, updating the classes on the way.
        let w = self.geometry.width.max(1);
        let mut changed: Option<[usize; 4]> = None;
        for (i, (&l, o)) in grid.cells.iter().zip(self.obstacle.iter_mut()).enumerate() {
            if is_obstacle(l) != *o {
                *o = !*o;
                let (x, y) = (i % w, i / w);
                let b = changed.get_or_insert([x, y, x, y]);
                *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
        }
        let Some(b) = changed else { return false };
        if self.reach_m.is_finite() {
            self.recompute_window(b);
        } else {
            self.transform_all();
        }
        true
    }

    fn recompute(&mut self, grid: &OccupancyGrid) {
        self.geometry = grid.geometry;
        self.obstacle.clear();
        self.obstacle
            .extend(grid.cells.iter().map(|&l| is_obstacle(l)));
        self.transform_all();
    }

    fn transform_all(&mut self) {
        let obstacle = &self.obstacle;
        self.distances_m = distance_transform(&self.geometry, |i| obstacle[i]);
        let reach = self.reach_m;
        self.distances_m.iter_mut().for_each(|d| *d = d.min(reach));
        self.stamp = NEXT_STAMP.fetch_add(1, Ordering::Relaxed);
    }

    /// Redoes the distances of the cells within the reach of the changed box `[x0, y0,
    /// x1, y1]`, from the obstacles within twice the reach.
    fn recompute_window(&mut self, [x0, y0, x1, y1]: [usize; 4]) {
        let g = self.geometry;
        let k = (f64::from(self.reach_m) / g.meters_per_cell).ceil() as usize + 1;
        let clip = |lo: usize, hi: usize, by: usize, len: usize| {
            (lo.saturating_sub(by), (hi + by).min(len - 1))
        };
        let (ix0, ix1) = clip(x0, x1, k, g.width);
        let (iy0, iy1) = clip(y0, y1, k, g.height);
        let (wx0, wx1) = clip(x0, x1, 2 * k, g.width);
        let (wy0, wy1) = clip(y0, y1, 2 * k, g.height);
        let win = GridGeometry {
            width: wx1 - wx0 + 1,
            height: wy1 - wy0 + 1,
            ..g
        };
        let obstacle = &self.obstacle;
        let to_grid = |i: usize| (wy0 + i / win.width) * g.width + wx0 + i % win.width;
        let d = distance_transform(&win, |i| obstacle[to_grid(i)]);
        let reach = self.reach_m;
        for y in iy0..=iy1 {
            let row = (y - wy0) * win.width;
            for x in ix0..=ix1 {
                self.distances_m[y * g.width + x] = d[row + x - wx0].min(reach);
            }
        }
        self.stamp = NEXT_STAMP.fetch_add(1, Ordering::Relaxed);
    }

    /// Where the grid lies.
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Row-major distances in metres (0 on obstacles, infinity when the map has none).
    #[inline]
    pub fn distances_m(&self) -> &[f32] {
        &self.distances_m
    }

    /// Distance of a cell in metres; `None` off the grid.
    #[inline]
    pub fn distance(&self, c: Cell) -> Option<f32> {
        self.geometry.index(c).map(|i| self.distances_m[i])
    }

    /// True when the cell is on the grid and an obstacle for planning (occupied or
    /// unknown); off the grid, false.
    #[inline]
    pub fn is_obstacle_cell(&self, c: Cell) -> bool {
        self.geometry.index(c).is_some_and(|i| self.obstacle[i])
    }

    /// True when the cell is on the grid and keeps a robot of `radius_m` clear ([`clears`]).
    #[inline]
    pub fn is_traversable(&self, c: Cell, radius_m: f64) -> bool {
        self.distance(c).is_some_and(|d| clears(d, radius_m))
    }

    /// The traversable cell nearest to world point `p` within `max_search_m` (the cell
    /// of `p` itself when it is traversable), ties broken in row-major order. A robot
    /// whose own cell became too close to a newly mapped wall plans from here.
    pub fn nearest_traversable(
        &self,
        p: (f64, f64),
        radius_m: f64,
        max_search_m: f64,
    ) -> Option<Cell> {
        let g = &self.geometry;
        let c = g.cell_of(p.0, p.1);
        if self.is_traversable(c, radius_m) {
            return Some(c);
        }
        let r = (max_search_m / g.meters_per_cell).ceil() as i32;
        let mut best: Option<(f64, Cell)> = None;
        for y in (c.y - r)..=(c.y + r) {
            for x in (c.x - r)..=(c.x + r) {
                let n = Cell::new(x, y);
                if !self.is_traversable(n, radius_m) {
                    continue;
                }
                let (cx, cy) = g.center_of(n);
                let d = (cx - p.0).hypot(cy - p.1);
                if d <= max_search_m && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, n));
                }
            }
        }
        best.map(|(_, n)| n)
    }

    /// A stamp unique to this recomputation across the process: equal stamps mean equal
    /// distances, so caches keyed on it never serve a stale grid.
    #[inline]
    pub fn stamp(&self) -> u64 {
        self.stamp
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{draw, drawn_grid};

    #[test]
    fn nearest_traversable_cell() {
        // 7 x 3 cells at 0.1 m, all free but an occupied column at x = 0: cells clear
        // 0.15 m from x = 2 on.
        let m = drawn_grid(&["#......"; 3], 0.1, (0.0, 0.0));
        let d = ObstacleDistanceGrid::new(&m);
        // The grid's edge is no obstacle, so (2, 1) is the nearest clear cell to (0.15, 0.15).
        assert_eq!(
            d.nearest_traversable((0.15, 0.15), 0.15, 0.3),
            Some(Cell::new(2, 1))
        );
        assert_eq!(
            d.nearest_traversable((0.45, 0.15), 0.15, 0.3),
            Some(Cell::new(4, 1))
        );
        assert_eq!(d.nearest_traversable((0.15, 0.15), 0.15, 0.05), None);
    }

    /// The course's distance check: a 25x25 grid at 0.1 m, unknown border ring (index 0 and
    /// 24), occupied ring at 1 and 23, free inside.
    fn ringed() -> OccupancyGrid {
        let rows = draw(25, 25, |x, y| match x.min(y).min(24 - x).min(24 - y) {
            0 => '?',
            1 => '#',
            _ => '.',
        });
        drawn_grid(&rows, 0.1, (0.0, 0.0))
    }

    #[test]
    fn course_ring_distances() {
        let grid = ringed();
        let d = ObstacleDistanceGrid::new(&grid);
        for y in 0..25 {
            for x in 0..25 {
                let c = Cell::new(x, y);
                let got = d.distance(c).unwrap();
                if grid.get(c).unwrap() >= 0 {
                    assert_eq!(got, 0.0, "{c:?}");
                } else {
                    let want = (x - 1).min(23 - x).min(y - 1).min(23 - y) as f32 * 0.1;
                    assert!((got - want).abs() < 1e-4, "{c:?}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn update_recomputes_only_on_class_change() {
        let mut grid = ringed();
        let mut d = ObstacleDistanceGrid::new(&grid);
        let stamp = d.stamp();
        // Same classes, other values: no recomputation.
        grid.set(Cell::new(12, 12), -3);
        grid.set(Cell::new(1, 5), 7);
        assert!(!d.update(&grid));
        assert_eq!(d.stamp(), stamp);
        // A free cell turns unknown: recomputed, with a new stamp.
        grid.set(Cell::new(12, 12), 0);
        assert!(d.update(&grid));
        assert_ne!(d.stamp(), stamp);
        assert_eq!(d.distance(Cell::new(12, 12)), Some(0.0));
        assert!((d.distance(Cell::new(12, 14)).unwrap() - 0.2).abs() < 1e-6);
        assert!(!d.update(&grid));
    }

    #[test]
    fn a_local_update_gives_the_whole_maps_capped_distances() {
        use rand::{RngExt, SeedableRng};
        // Random edits on a 60 x 40 grid at 0.05 m, reach 0.4 m (8 cells).
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let mut grid = OccupancyGrid::new(crate::fixtures::geometry(60, 40, 0.05, (0.0, 0.0)));
        grid.cells.iter_mut().for_each(|c| *c = -50);
        let mut local = ObstacleDistanceGrid::with_reach(&grid, 0.4);
        for round in 0..40 {
            let (x, y) = (rng.random_range(0..60), rng.random_range(0..40));
            for dx in 0..rng.random_range(1..4) {
                let v = if rng.random_bool(0.6) { 50 } else { -50 };
                grid.set(Cell::new(x + dx, y), v);
            }
            local.update(&grid);
            let whole = ObstacleDistanceGrid::with_reach(&grid, 0.4);
            assert_eq!(local.distances_m(), whole.distances_m(), "round {round}");
        }
        let plain = ObstacleDistanceGrid::new(&grid);
        let capped = (plain.distances_m().iter()).map(|d| d.min(0.4));
        assert!(capped.eq(local.distances_m().iter().copied()));
    }

    #[test]
    fn clearance_is_strict_at_the_radius() {
        // 2 cells of 0.05 m is exactly the 0.1 m radius: not clear (the course counts it).
        assert!(!clears((2.0f64 * 0.05) as f32, 0.1));
        assert!(clears(((5.0f64).sqrt() * 0.05) as f32, 0.1));
        assert!(!clears(0.0, 0.0));
        assert!(clears(f32::INFINITY, 0.1));
        let d = ObstacleDistanceGrid::new(&ringed());
        assert!(d.is_traversable(Cell::new(3, 12), 0.1));
        assert!(!d.is_traversable(Cell::new(2, 12), 0.1));
        assert!(!d.is_traversable(Cell::new(-1, 12), 0.0));
    }
}
