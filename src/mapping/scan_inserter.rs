//! Scan insertion: each beam marks the cells it passed through as freer and its end
//! cell as more occupied (the inverse sensor model of Probabilistic Robotics, table 9.2,
//! with constant log-odds increments as in the course code).
//!
//! For a beam from the sensor at `p` along world angle `a` with range `r`:
//! `end = p + min(r, max_range) * (cos a, sin a)`; every cell of Bresenham's line from
//! `cell(p)` up to, not including, `cell(end)` gets `l -= miss`, and `cell(end)` gets
//! `l += hit` when `r < max_range` (a beam cut at the maximum range saw nothing there).

use serde::{Deserialize, Serialize};

use super::bresenham::walk_line;
use super::grid::OccupancyGrid;
use super::log_odds::add_saturating;
use crate::geometry::Pose2;
use crate::sensor::{Beam, Scan};

/// How scans change the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanInsertConfig {
    /// Log odds added to a beam's end cell. Default 3 (the course's `kHitOdds`).
    pub hit_log_odds: i8,
    /// Log odds subtracted from each cell a beam passes through. Default 1 (`kMissOdds`).
    pub miss_log_odds: i8,
    /// Beams are cut at this length; a cut beam adds no hit. Default 5.0 m.
    pub max_range_m: f64,
    /// Beams at or under this range are ignored. Default 0.15 m (the course's cut).
    pub min_range_m: f64,
}

impl Default for ScanInsertConfig {
    fn default() -> Self {
        Self {
            hit_log_odds: 3,
            miss_log_odds: 1,
            max_range_m: 5.0,
            min_range_m: 0.15,
        }
    }
}

impl ScanInsertConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.hit_log_odds <= 0 {
            return Err("hit_log_odds must be > 0".into());
        }
        if self.miss_log_odds < 0 {
            return Err("miss_log_odds must be >= 0".into());
        }
        if !(self.max_range_m > self.min_range_m && self.min_range_m >= 0.0) {
            return Err("max_range_m must exceed min_range_m >= 0".into());
        }
        Ok(())
    }
}

/// Inserts one ray from world point `from` to world point `to`: misses on the cells
/// before `to`'s cell, and a hit on it when `hit` (the beam ended on something).
pub fn insert_ray(
    grid: &mut OccupancyGrid,
    from: (f64, f64),
    to: (f64, f64),
    hit: bool,
    cfg: &ScanInsertConfig,
) {
    let g = grid.geometry;
    let a = g.cell_of(from.0, from.1);
    let b = g.cell_of(to.0, to.1);
    let miss = -cfg.miss_log_odds;
    walk_line(a, b, |c| {
        if c == b {
            return true;
        }
        if let Some(i) = g.index(c) {
            grid.cells[i] = add_saturating(grid.cells[i], miss);
        }
        true
    });
    if hit && let Some(i) = g.index(b) {
        grid.cells[i] = add_saturating(grid.cells[i], cfg.hit_log_odds);
    }
}

/// Inserts one beam seen from `sensor` (a pose whose heading the beam angle adds to).
pub fn insert_beam(grid: &mut OccupancyGrid, sensor: &Pose2, beam: &Beam, cfg: &ScanInsertConfig) {
    let r = beam.range_m as f64;
    if !(r > cfg.min_range_m) || !r.is_finite() {
        return;
    }
    let len = r.min(cfg.max_range_m);
    let a = sensor.theta + beam.angle_rad as f64;
    let end = (sensor.x + len * a.cos(), sensor.y + len * a.sin());
    insert_ray(grid, (sensor.x, sensor.y), end, r < cfg.max_range_m, cfg);
}

/// Inserts a whole scan; `pose_of` gives the sensor pose at each beam (the scan pose
/// for a still robot, an interpolated pose to de-skew a moving one).
pub fn insert_scan(
    grid: &mut OccupancyGrid,
    scan: &Scan,
    cfg: &ScanInsertConfig,
    mut pose_of: impl FnMut(&Beam) -> Pose2,
) {
    for beam in &scan.beams {
        let p = pose_of(beam);
        insert_beam(grid, &p, beam, cfg);
    }
}

/// Inserts a scan's rays so that each cell changes at most once per scan, hits before
/// misses (Cartographer's `ProbabilityGridRangeDataInserter2D`): a cell one beam ends
/// in is not also cleared by its neighbour passing at a grazing angle, and cells near
/// the robot are cleared once per scan rather than once per beam.
#[derive(Clone, Debug, Default)]
pub struct OncePerScanInserter {
    stamp: Vec<u32>,
    generation: u32,
}

impl OncePerScanInserter {
    /// Inserts rays `(from, to, hit)` in world coordinates as one scan.
    pub fn insert(
        &mut self,
        grid: &mut OccupancyGrid,
        rays: impl Iterator<Item = ((f64, f64), (f64, f64), bool)> + Clone,
        cfg: &ScanInsertConfig,
    ) {
        let g = grid.geometry;
        if self.stamp.len() != g.len() || self.generation == u32::MAX {
            self.stamp = vec![0; g.len()];
            self.generation = 0;
        }
        self.generation += 1;
        let generation = self.generation;
        let stamp = &mut self.stamp;
        for (_, to, hit) in rays.clone() {
            if let Some(i) = g.index(g.cell_of(to.0, to.1))
                && hit
                && stamp[i] != generation
            {
                grid.cells[i] = add_saturating(grid.cells[i], cfg.hit_log_odds);
                stamp[i] = generation;
            }
        }
        let miss = -cfg.miss_log_odds;
        for (from, to, _) in rays {
            let b = g.cell_of(to.0, to.1);
            walk_line(g.cell_of(from.0, from.1), b, |c| {
                if c != b
                    && let Some(i) = g.index(c)
                    && stamp[i] != generation
                {
                    grid.cells[i] = add_saturating(grid.cells[i], miss);
                    stamp[i] = generation;
                }
                true
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::grid::{Cell, GridGeometry};

    fn grid() -> OccupancyGrid {
        OccupancyGrid::new(GridGeometry {
            origin_x: 0.0,
            origin_y: 0.0,
            width: 10,
            height: 5,
            meters_per_cell: 0.1,
        })
    }

    fn beam(r: f32, a: f32) -> Beam {
        Beam {
            range_m: r,
            angle_rad: a,
            dt_s: 0.0,
        }
    }

    #[test]
    fn one_beam_marks_misses_then_a_hit() {
        // Arrange: sensor at the centre of cell (0, 2) looking along +x.
        let mut g = grid();
        let p = Pose2::new(0.05, 0.25, 0.0);
        // Act: a 0.5 m beam ends in cell (5, 2).
        insert_beam(&mut g, &p, &beam(0.5, 0.0), &ScanInsertConfig::default());
        // Assert: cells 0..5 of row 2 are -1, cell 5 is +3, the rest untouched.
        for x in 0..5 {
            assert_eq!(g.get(Cell::new(x, 2)), Some(-1), "cell {x}");
        }
        assert_eq!(g.get(Cell::new(5, 2)), Some(3));
        assert_eq!(g.cells.iter().filter(|&&v| v != 0).count(), 6);
    }

    #[test]
    fn beam_ending_on_a_cell_boundary_hits_the_next_cell() {
        // From the lower-left corner of (0, 0), a beam of exactly 0.3 m ends on the
        // boundary x = 0.3, which belongs to cell 3 (cells are half-open).
        let mut g = grid();
        let cfg = ScanInsertConfig {
            min_range_m: 0.0,
            ..Default::default()
        };
        insert_beam(&mut g, &Pose2::new(0.0, 0.0, 0.0), &beam(0.3, 0.0), &cfg);
        assert_eq!(g.get(Cell::new(3, 0)), Some(3));
        assert_eq!(g.get(Cell::new(2, 0)), Some(-1));
    }

    #[test]
    fn max_range_beam_adds_no_hit_and_short_beams_are_dropped() {
        let mut g = grid();
        let cfg = ScanInsertConfig {
            max_range_m: 0.5,
            ..Default::default()
        };
        let p = Pose2::new(0.05, 0.25, 0.0);
        insert_beam(&mut g, &p, &beam(3.0, 0.0), &cfg);
        assert!(
            g.cells.iter().all(|&v| v <= 0),
            "a cut beam must not mark a hit"
        );
        assert_eq!(g.get(Cell::new(4, 2)), Some(-1));
        assert_eq!(
            g.get(Cell::new(5, 2)),
            Some(0),
            "the cut end cell is not passed through"
        );
        let before = g.clone();
        insert_beam(&mut g, &p, &beam(0.1, 0.0), &cfg);
        insert_beam(&mut g, &p, &beam(f32::NAN, 0.0), &cfg);
        assert_eq!(g, before);
    }

    #[test]
    fn beam_angle_adds_to_heading_and_leaves_the_grid_safely() {
        let mut g = grid();
        // Heading +90 degrees, beam at -90 degrees in the robot frame: along world +x.
        let p = Pose2::new(0.05, 0.25, std::f64::consts::FRAC_PI_2);
        insert_beam(
            &mut g,
            &p,
            &beam(0.3, -std::f32::consts::FRAC_PI_2),
            &ScanInsertConfig::default(),
        );
        assert_eq!(g.get(Cell::new(3, 2)), Some(3));
        // A beam running off the grid changes only on-grid cells and does not panic.
        insert_beam(&mut g, &p, &beam(4.0, 0.0), &ScanInsertConfig::default());
        assert_eq!(g.get(Cell::new(0, 4)), Some(-1));
    }
}
