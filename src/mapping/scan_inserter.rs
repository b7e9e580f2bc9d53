//! Scan insertion: each beam marks the cells it passed through as freer and its end
//! cell as more occupied (the inverse sensor model of Probabilistic Robotics, table 9.2,
//! with constant log-odds increments as in the course code).
//!
//! For a beam from the sensor at `p` along world angle `a` with range `r`:
//! `end = p + min(r, max_range) * (cos a, sin a)`; every cell of Bresenham's line from
//! `cell(p)` up to, not including, the end cell gets `l -= miss`, and the end cell gets
//! `l += hit` when `r < max_range` (a beam cut at the maximum range saw nothing there).
//! The end cell of a hit is `cell(p + (r + depth) * (cos a, sin a))`, `depth` a little
//! past the surface (`hit_depth_m`), so that range noise does not mark free cells in
//! front of walls whose faces lie on cell boundaries.

use serde::{Deserialize, Serialize};

use super::bresenham::walk_line;
use super::grid::{Cell, GridGeometry, OccupancyGrid};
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
    /// A hit is marked this far beyond the measured range, m: the obstacle's material
    /// lies behind the surface the beam ended on, and a range that noise made a little
    /// short of a surface lying on a cell face would otherwise mark the free cell in front
    /// of it, mapping the wall a cell thick toward the robot on every face it sees.
    /// Default 0.02 m (twice the A1's 1 cm range noise at short range); 0 marks the
    /// measured endpoint's own cell.
    pub hit_depth_m: f64,
}

impl Default for ScanInsertConfig {
    fn default() -> Self {
        Self {
            hit_log_odds: 3,
            miss_log_odds: 1,
            max_range_m: 5.0,
            min_range_m: 0.15,
            hit_depth_m: 0.02,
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
        if !(self.hit_depth_m >= 0.0 && self.hit_depth_m < 0.5) {
            return Err("hit_depth_m must be >= 0 and under 0.5".into());
        }
        Ok(())
    }
}

/// The cell a ray from `from` to `to` ends in: `to`'s own for a beam that saw nothing,
/// and for a hit the cell `hit_depth_m` beyond `to` along the ray (inside the obstacle).
fn end_cell(
    g: &GridGeometry,
    from: (f64, f64),
    to: (f64, f64),
    hit: bool,
    cfg: &ScanInsertConfig,
) -> Cell {
    let (dx, dy) = (to.0 - from.0, to.1 - from.1);
    let len = dx.hypot(dy);
    if !hit || cfg.hit_depth_m == 0.0 || len == 0.0 {
        return g.cell_of(to.0, to.1);
    }
    let k = cfg.hit_depth_m / len;
    g.cell_of(to.0 + k * dx, to.1 + k * dy)
}

/// Inserts one ray from world point `from` to world point `to`: misses on the cells
/// before its end cell, and a hit on it when `hit` (the beam ended on something; the
/// end cell is then `hit_depth_m` beyond `to`).
pub fn insert_ray(
    grid: &mut OccupancyGrid,
    from: (f64, f64),
    to: (f64, f64),
    hit: bool,
    cfg: &ScanInsertConfig,
) {
    let g = grid.geometry;
    let a = g.cell_of(from.0, from.1);
    let b = end_cell(&g, from, to, hit, cfg);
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
        for (from, to, hit) in rays.clone() {
            if let Some(i) = g.index(end_cell(&g, from, to, hit, cfg))
                && hit
                && stamp[i] != generation
            {
                grid.cells[i] = add_saturating(grid.cells[i], cfg.hit_log_odds);
                stamp[i] = generation;
            }
        }
        let miss = -cfg.miss_log_odds;
        for (from, to, hit) in rays {
            let b = end_cell(&g, from, to, hit, cfg);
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
    use std::collections::HashSet;

    use crate::fixtures::geometry;
    use crate::mapping::bresenham::line_cells;
    use crate::mapping::grid::{Cell, GridGeometry};
    use crate::mapping::log_odds::{LOG_ODDS_MAX, LOG_ODDS_MIN};
    use crate::sensor::scan_points::ScanPoints;

    /// 10 x 5 cells of 0.1 m, all unknown.
    fn grid() -> OccupancyGrid {
        OccupancyGrid::new(geometry(10, 5, 0.1, (0.0, 0.0)))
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
    fn a_beam_cut_short_of_a_wall_face_by_noise_still_marks_the_wall_cell() {
        // A wall fills cells x >= 5 (its face on the boundary x = 0.5); from the centre of
        // (0, 2) noise measures the face 1 cm short, ending in the free cell (4, 2).
        let p = Pose2::new(0.05, 0.25, 0.0);
        let short = beam(0.44, 0.0);
        let mut g = grid();
        insert_beam(&mut g, &p, &short, &ScanInsertConfig::default());
        assert_eq!(g.get(Cell::new(4, 2)), Some(-1), "the free cell in front");
        assert_eq!(g.get(Cell::new(5, 2)), Some(3), "the wall cell");
        // Without the depth the hit lands in front of the wall.
        let flat = ScanInsertConfig {
            hit_depth_m: 0.0,
            ..Default::default()
        };
        let mut g = grid();
        insert_beam(&mut g, &p, &short, &flat);
        assert_eq!(
            (g.get(Cell::new(4, 2)), g.get(Cell::new(5, 2))),
            (Some(3), Some(0))
        );
        // The once-per-scan inserter places it the same way, on a diagonal too.
        let cfg = ScanInsertConfig::default();
        // From the centre of (0, 0) to (0.39, 0.39), 1.4 cm short of the corner of (4, 4).
        let diagonal = beam(0.34 * std::f32::consts::SQRT_2, std::f32::consts::FRAC_PI_4);
        let from = Pose2::new(0.05, 0.05, 0.0);
        let mut g = grid();
        let rays = rays_from(from, &[diagonal], &cfg);
        OncePerScanInserter::default().insert(&mut g, rays.into_iter(), &cfg);
        let mut want = grid();
        insert_beam(&mut want, &from, &diagonal, &cfg);
        assert_eq!(g, want);
        assert_eq!(
            (g.get(Cell::new(3, 3)), g.get(Cell::new(4, 4))),
            (Some(-1), Some(3))
        );
    }

    #[test]
    fn hit_depth_is_checked_at_load() {
        for bad in [-0.01, 0.5, f64::NAN] {
            let cfg = ScanInsertConfig {
                hit_depth_m: bad,
                ..Default::default()
            };
            assert!(cfg.validate().unwrap_err().contains("hit_depth_m"), "{bad}");
        }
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

    /// A ray as the inserter takes it: from, to (world, m), and whether it hit.
    type Ray = ((f64, f64), (f64, f64), bool);

    /// The rays the mapping plugin inserts for `beams` with the robot at the world
    /// origin: the scan preparation's (beams at or under the minimum range dropped,
    /// the rest cut at the maximum range, a cut beam no hit), each beam seen from
    /// `sensor(dt_s)`.
    fn rays_of(
        beams: &[Beam],
        cfg: &ScanInsertConfig,
        sensor: impl FnMut(f64) -> Pose2,
    ) -> Vec<Ray> {
        let scan = Scan {
            time_s: 0.0,
            beams: beams.to_vec(),
        };
        let p = ScanPoints::new(&scan, cfg.min_range_m, cfg.max_range_m, 1, sensor);
        (0..p.len())
            .map(|i| {
                (
                    (p.origin_x[i], p.origin_y[i]),
                    (p.end_x[i], p.end_y[i]),
                    p.hit[i],
                )
            })
            .collect()
    }

    /// Rays of `beams`, all seen from `sensor`.
    fn rays_from(sensor: Pose2, beams: &[Beam], cfg: &ScanInsertConfig) -> Vec<Ray> {
        rays_of(beams, cfg, |_| sensor)
    }

    /// The cells of a ray's Bresenham line, its end cell last.
    fn ray_cells(g: &GridGeometry, ray: &Ray) -> Vec<Cell> {
        let ((fx, fy), (tx, ty), _) = *ray;
        line_cells(g.cell_of(fx, fy), g.cell_of(tx, ty))
    }

    fn c(x: i32, y: i32) -> Cell {
        Cell::new(x, y)
    }

    #[test]
    fn once_per_scan_hit_ray_adds_hit_at_its_end_and_misses_on_the_line_before() {
        // Arrange: one beam from the centre of (1, 1) to the centre of (8, 4): a line
        // with straight and diagonal steps. Hit and miss unlike the defaults.
        let mut g = grid();
        let cfg = ScanInsertConfig {
            hit_log_odds: 5,
            miss_log_odds: 2,
            ..Default::default()
        };
        let (dx, dy) = (0.7f64, 0.3f64);
        let b = beam(dx.hypot(dy) as f32, dy.atan2(dx) as f32);
        let rays = rays_from(Pose2::new(0.15, 0.15, 0.0), &[b], &cfg);
        let line = ray_cells(&g.geometry, &rays[0]);
        assert_eq!(
            (line[0], *line.last().unwrap(), line.len()),
            (c(1, 1), c(8, 4), 8)
        );
        // Act.
        OncePerScanInserter::default().insert(&mut g, rays.iter().copied(), &cfg);
        // Assert: -2 on each cell before the end, +5 on the end, nothing else.
        let mut want = grid();
        for &cell in &line[..line.len() - 1] {
            want.set(cell, -2);
        }
        want.set(c(8, 4), 5);
        assert_eq!(g, want);
    }

    #[test]
    fn once_per_scan_beam_past_max_range_is_cut_and_only_misses() {
        let mut g = grid();
        let cfg = ScanInsertConfig {
            max_range_m: 0.5,
            ..Default::default()
        };
        // Along +x from the centres of (0, 0), (0, 2) and (0, 4): 3 m (cut at 0.5 m),
        // exactly the maximum range (also cut) and just under it (a hit).
        let rays: Vec<Ray> = [(0.05, 3.0), (0.25, 0.5), (0.45, 0.49)]
            .into_iter()
            .flat_map(|(y, r)| rays_from(Pose2::new(0.05, y, 0.0), &[beam(r, 0.0)], &cfg))
            .collect();
        assert_eq!(
            rays.iter().map(|r| r.2).collect::<Vec<_>>(),
            [false, false, true]
        );
        OncePerScanInserter::default().insert(&mut g, rays.into_iter(), &cfg);
        for y in [0, 2, 4] {
            for x in 0..5 {
                assert_eq!(g.get(c(x, y)), Some(-1), "({x}, {y})");
            }
        }
        // The cut beams' end cells (5, 0) and (5, 2) are untouched, and nothing past them.
        assert_eq!(g.get(c(5, 0)), Some(0));
        assert_eq!(g.get(c(5, 2)), Some(0));
        assert_eq!(g.get(c(5, 4)), Some(3));
        assert_eq!(
            g.cells.iter().filter(|&&v| v > 0).count(),
            1,
            "a cut beam marked a hit"
        );
        assert_eq!(g.cells.iter().filter(|&&v| v != 0).count(), 16);
    }

    #[test]
    fn once_per_scan_changes_each_cell_at_most_once_and_hits_win() {
        // Three beams along +x from the centre of (0, 2): two end in (5, 2) (0.5 m and
        // 0.52 m), one passes through it and ends in (7, 2) (0.72 m).
        let cfg = ScanInsertConfig::default();
        let rays = rays_from(
            Pose2::new(0.05, 0.25, 0.0),
            &[beam(0.5, 0.0), beam(0.72, 0.0), beam(0.52, 0.0)],
            &cfg,
        );
        let row = |g: &OccupancyGrid| (0..10).map(|x| g.get(c(x, 2)).unwrap()).collect::<Vec<_>>();
        let mut g = grid();
        let mut inserter = OncePerScanInserter::default();
        inserter.insert(&mut g, rays.iter().copied(), &cfg);
        // Cells 0..5 are passed three times but lose 1 once; (5, 2), hit twice and passed
        // once, gains 3 once; (6, 2) loses 1; (7, 2) gains 3.
        assert_eq!(row(&g), [-1, -1, -1, -1, -1, 3, -1, 3, 0, 0]);
        assert_eq!(g.cells.iter().filter(|&&v| v != 0).count(), 8);
        // Beam by beam, the same rays would count every pass.
        let mut per_beam = grid();
        for &(from, to, hit) in &rays {
            insert_ray(&mut per_beam, from, to, hit, &cfg);
        }
        assert_eq!(row(&per_beam), [-3, -3, -3, -3, -3, 5, -1, 3, 0, 0]);
        // The next scan changes every cell again, once.
        inserter.insert(&mut g, rays.iter().copied(), &cfg);
        assert_eq!(row(&g), [-2, -2, -2, -2, -2, 6, -2, 6, 0, 0]);
    }

    #[test]
    fn once_per_scan_scratch_follows_the_grid_size_and_the_generation_wrap() {
        let cfg = ScanInsertConfig::default();
        // 0.3 m along +x from the centres of (0, 0) and (0, 2).
        let low = rays_from(Pose2::new(0.05, 0.05, 0.0), &[beam(0.3, 0.0)], &cfg);
        let high = rays_from(Pose2::new(0.05, 0.25, 0.0), &[beam(0.3, 0.0)], &cfg);
        let row =
            |g: &OccupancyGrid, y| (0..4).map(|x| g.get(c(x, y)).unwrap()).collect::<Vec<_>>();
        let mut inserter = OncePerScanInserter::default();
        // The 10 x 5 grid after a 4 x 4 one: the scratch grows with the grid.
        inserter.insert(
            &mut OccupancyGrid::new(geometry(4, 4, 0.1, (0.0, 0.0))),
            low.iter().copied(),
            &cfg,
        );
        let mut g = grid();
        inserter.insert(&mut g, high.iter().copied(), &cfg);
        assert_eq!(row(&g, 2), [-1, -1, -1, 3]);
        // The scans after the last generation start the stamps over: a cell no scan has
        // touched yet still changes.
        inserter.generation = u32::MAX - 1;
        inserter.insert(&mut g, high.iter().copied(), &cfg);
        assert_eq!(inserter.generation, u32::MAX);
        inserter.insert(&mut g, low.iter().copied(), &cfg);
        assert_eq!(
            (row(&g, 2), row(&g, 0)),
            (vec![-2, -2, -2, 6], vec![-1, -1, -1, 3])
        );
    }

    #[test]
    fn once_per_scan_saturates_at_the_log_odds_limits() {
        // Arrange: increments of 100 on cells near the limits (and one at -128, below
        // the lower limit, as a map file may hold).
        let cfg = ScanInsertConfig {
            hit_log_odds: 100,
            miss_log_odds: 100,
            ..Default::default()
        };
        let mut g = grid();
        for (x, v) in [(0, -120), (1, 50), (2, -128), (3, 0), (4, -27), (5, 120)] {
            g.set(c(x, 2), v);
        }
        g.set(c(3, 0), LOG_ODDS_MAX);
        let rays: Vec<Ray> = [(0.25, 0.5), (0.05, 0.3)]
            .into_iter()
            .flat_map(|(y, r)| rays_from(Pose2::new(0.05, y, 0.0), &[beam(r, 0.0)], &cfg))
            .collect();
        // Act.
        OncePerScanInserter::default().insert(&mut g, rays.into_iter(), &cfg);
        // Assert.
        let row = (0..6).map(|x| g.get(c(x, 2)).unwrap()).collect::<Vec<_>>();
        let (min, max) = (LOG_ODDS_MIN, LOG_ODDS_MAX);
        assert_eq!(row, [min, -50, min, -100, min, max]);
        assert_eq!(g.get(c(3, 0)), Some(max));
        assert_eq!(g.get(c(0, 0)), Some(-100));
    }

    #[test]
    fn once_per_scan_equals_insert_beam_when_no_two_beams_share_a_cell() {
        // Arrange: beams from six sensor poses (as when de-skewing), on a prior map with
        // all sorts of values: diagonal hits, one cut at the maximum range, one dropped
        // under the minimum range, one whose end lies off the grid.
        let cfg = ScanInsertConfig {
            max_range_m: 0.8,
            ..Default::default()
        };
        let (pi, theta) = (std::f64::consts::PI, 1.0);
        let poses = [
            Pose2::new(-0.9, -0.4, 0.0),
            Pose2::new(-0.9, 0.9, 0.0),
            Pose2::new(0.5, 0.0, theta),
            Pose2::new(0.7, -0.45, 0.0),
            Pose2::new(0.0, 0.5, 0.0),
            Pose2::new(-0.3, 0.2, pi),
        ];
        let beams: Vec<Beam> = [
            (0.6, 0.3),
            (1.5, -0.2),
            (0.5, 0.9),
            (0.6, -0.5),
            (0.1, 0.0),
            (0.45, 0.4),
        ]
        .iter()
        .enumerate()
        .map(|(i, &(r, a))| Beam {
            range_m: r,
            angle_rad: a,
            dt_s: i as f32 * 0.01,
        })
        .collect();
        let pose_at = |dt: f64| poses[(dt * 100.0).round() as usize];
        let mut prior = OccupancyGrid::new(geometry(40, 30, 0.05, (-1.0, -0.5)));
        for (i, v) in prior.cells.iter_mut().enumerate() {
            // -100..=100: clear of the limits, so every increment shows.
            *v = (((i * 37) % 201) as i32 - 100) as i8;
        }
        let rays = rays_of(&beams, &cfg, pose_at);
        let g = prior.geometry;
        // The premise: five rays (the short beam dropped), one cut, none sharing a cell.
        assert_eq!(rays.len(), 5);
        assert_eq!(rays.iter().filter(|r| !r.2).count(), 1);
        let mut seen = HashSet::new();
        let mut touched = 0;
        for r in &rays {
            let mut cells = ray_cells(&g, r);
            for &cell in &cells {
                assert!(seen.insert(cell), "{cell:?} is on two rays");
            }
            if !r.2 {
                cells.pop(); // a cut ray leaves its end cell alone
            }
            touched += cells.iter().filter(|&&c| g.index(c).is_some()).count();
        }
        assert!(g.index(*ray_cells(&g, &rays[3]).last().unwrap()).is_none());
        // Act: the scan at once, and beam by beam.
        let mut once = prior.clone();
        OncePerScanInserter::default().insert(&mut once, rays.iter().copied(), &cfg);
        let mut by_beam = prior.clone();
        for (b, p) in beams.iter().zip(&poses) {
            insert_beam(&mut by_beam, p, b, &cfg);
        }
        // Assert: the same map, in which every cell the rays touch on the grid changed.
        assert_eq!(once, by_beam);
        let changed = (0..g.len())
            .filter(|&i| once.cells[i] != prior.cells[i])
            .count();
        assert_eq!(changed, touched);
    }
}
