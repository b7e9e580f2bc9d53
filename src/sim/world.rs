//! The simulator's true world: an occupancy grid whose occupied cells (log odds > 0) are
//! walls, with the two questions the simulator asks of it: does the robot's disc touch a
//! wall, and how far does a lidar ray travel before it hits one.
//!
//! A world comes from any [`OccupancyGrid`] (for example a course `.map` file) or from a
//! small ASCII picture ([`AsciiWorld`]): `#` is a wall, `.` is free, and the first row is
//! the top of the world so the text reads like a map.
//!
//! Collision of a disc of radius `r` centred at `p` with the square `[x0, x1] × [y0, y1]`:
//! the square's closest point to `p` is `q = (clamp(p.x, x0, x1), clamp(p.y, y0, y1))`,
//! and they intersect when `|p - q| < r` (touching is not a collision). Cells off the
//! grid are free, as for [`cast_ray`], whose ray leaving the grid meets nothing.

use serde::{Deserialize, Serialize};

use crate::mapping::grid::{Cell, GridGeometry, OccupancyGrid};
use crate::mapping::log_odds::{LOG_ODDS_MAX, LOG_ODDS_MIN, is_occupied};
use crate::mapping::raycast::cast_ray;

/// The true world: occupied cells (log odds > 0) are walls, everything else is free.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    /// The walls; the simulator only tests `> 0`, so unknown cells (0) are free.
    pub grid: OccupancyGrid,
}

/// A small world drawn as text, for tests and scenario files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AsciiWorld {
    /// Side of one character's square cell in metres. Default 0.05 (the course maps).
    pub meters_per_cell: f64,
    /// World x of the left edge of the picture, metres. Default 0.
    pub origin_x: f64,
    /// World y of the bottom edge of the picture, metres. Default 0.
    pub origin_y: f64,
    /// The picture, top row first; all rows the same length; `#` wall, `.` free.
    /// Default empty (which does not validate: a world needs at least one cell).
    pub rows: Vec<String>,
}

impl Default for AsciiWorld {
    fn default() -> Self {
        Self {
            meters_per_cell: 0.05,
            origin_x: 0.0,
            origin_y: 0.0,
            rows: Vec::new(),
        }
    }
}

impl AsciiWorld {
    /// An empty rectangular room: `width_cells` × `height_cells` free cells inside walls
    /// one cell thick, its lower-left wall cell at the origin (so the free interior spans
    /// `[res, res·(width_cells + 1)] × [res, res·(height_cells + 1)]`).
    pub fn empty_room(width_cells: usize, height_cells: usize, meters_per_cell: f64) -> Self {
        let wall = "#".repeat(width_cells + 2);
        let inside = format!("#{}#", ".".repeat(width_cells));
        let mut rows = vec![wall.clone()];
        rows.extend(std::iter::repeat_n(inside, height_cells));
        rows.push(wall);
        Self {
            meters_per_cell,
            origin_x: 0.0,
            origin_y: 0.0,
            rows,
        }
    }

    /// Checks the values and the picture; the error names the field, or the row and
    /// column (both counted from 0, row 0 being the top line) of a bad character.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.meters_per_cell > 0.0 && self.meters_per_cell.is_finite()) {
            return Err("meters_per_cell must be a finite number > 0".into());
        }
        if !(self.origin_x.is_finite() && self.origin_y.is_finite()) {
            return Err("origin_x and origin_y must be finite".into());
        }
        let width = self.rows.first().map_or(0, |r| r.chars().count());
        if width == 0 {
            return Err("rows must hold at least one non-empty row".into());
        }
        for (r, row) in self.rows.iter().enumerate() {
            let n = row.chars().count();
            if n != width {
                return Err(format!("rows: row {r} has {n} columns, row 0 has {width}"));
            }
            if let Some((c, ch)) = row
                .chars()
                .enumerate()
                .find(|&(_, ch)| ch != '#' && ch != '.')
            {
                return Err(format!(
                    "rows: row {r} column {c}: {ch:?} is neither '#' nor '.'"
                ));
            }
        }
        Ok(())
    }

    /// The world this picture draws.
    ///
    /// # Errors
    /// The message of [`AsciiWorld::validate`].
    pub fn to_world(&self) -> Result<World, String> {
        self.validate()?;
        let height = self.rows.len();
        let width = self.rows[0].chars().count();
        let geometry = GridGeometry {
            origin_x: self.origin_x,
            origin_y: self.origin_y,
            width,
            height,
            meters_per_cell: self.meters_per_cell,
        };
        let mut grid = OccupancyGrid::new(geometry);
        for (r, row) in self.rows.iter().enumerate() {
            // Text row 0 is the top, grid row 0 the bottom.
            let y = (height - 1 - r) as i32;
            for (x, ch) in row.chars().enumerate() {
                grid.set(
                    Cell::new(x as i32, y),
                    if ch == '#' {
                        LOG_ODDS_MAX
                    } else {
                        LOG_ODDS_MIN
                    },
                );
            }
        }
        Ok(World::from_grid(grid))
    }
}

impl World {
    /// A world whose walls are the occupied cells of `grid`.
    pub fn from_grid(grid: OccupancyGrid) -> Self {
        Self { grid }
    }

    /// The grid's placement.
    #[inline]
    pub fn geometry(&self) -> &GridGeometry {
        &self.grid.geometry
    }

    /// True when the cell is on the grid and occupied.
    #[inline]
    pub fn is_wall(&self, c: Cell) -> bool {
        self.grid.get(c).is_some_and(is_occupied)
    }

    /// True when a disc of `radius_m` centred at (x, y) overlaps any wall cell's square.
    pub fn collides(&self, x: f64, y: f64, radius_m: f64) -> bool {
        let g = &self.grid.geometry;
        let res = g.meters_per_cell;
        let lo = g.cell_of(x - radius_m, y - radius_m);
        let hi = g.cell_of(x + radius_m, y + radius_m);
        let r2 = radius_m * radius_m;
        // Only the cells of the disc's bounding box can touch it.
        for cy in lo.y.max(0)..=hi.y.min(g.height as i32 - 1) {
            for cx in lo.x.max(0)..=hi.x.min(g.width as i32 - 1) {
                let c = Cell::new(cx, cy);
                if !self.is_wall(c) {
                    continue;
                }
                let (x0, y0) = g.corner_of(c);
                let dx = x - x.clamp(x0, x0 + res);
                let dy = y - y.clamp(y0, y0 + res);
                if dx * dx + dy * dy < r2 {
                    return true;
                }
            }
        }
        false
    }

    /// Distance from (x, y) along world `angle_rad` to the first wall, or `max_range_m`
    /// when none lies within it (exact to the cell faces, see [`cast_ray`]).
    #[inline]
    pub fn ray(&self, x: f64, y: f64, angle_rad: f64, max_range_m: f64) -> f64 {
        let cells = &self.grid.cells;
        cast_ray(&self.grid.geometry, x, y, angle_rad, max_range_m, |i| {
            is_occupied(cells[i])
        })
    }

    /// The cells whose centre is a collision-free position for a robot of `radius_m`,
    /// in row-major order: where a simulated robot may be placed.
    pub fn free_cells(&self, radius_m: f64) -> Vec<Cell> {
        let g = &self.grid.geometry;
        (0..g.len())
            .map(|i| g.cell_at(i))
            .filter(|&c| {
                let (x, y) = g.center_of(c);
                !self.collides(x, y, radius_m)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1 m × 0.6 m room of 0.1 m cells, walls one cell thick, one pillar at (3, 3).
    fn room() -> World {
        AsciiWorld {
            meters_per_cell: 0.1,
            origin_x: 0.0,
            origin_y: 0.0,
            rows: [
                "##########",
                "#..#.....#",
                "#........#",
                "#........#",
                "#........#",
                "##########",
            ]
            .map(String::from)
            .to_vec(),
        }
        .to_world()
        .unwrap()
    }

    #[test]
    fn first_row_is_the_top() {
        let w = room();
        assert_eq!(w.geometry().width, 10);
        assert_eq!(w.geometry().height, 6);
        // The pillar is in text row 1, column 3: grid row 6 - 1 - 1 = 4.
        assert!(w.is_wall(Cell::new(3, 4)));
        assert!(!w.is_wall(Cell::new(3, 1)));
        assert_eq!(w.grid.get(Cell::new(3, 4)), Some(127));
        assert_eq!(w.grid.get(Cell::new(4, 4)), Some(-127));
        assert!(!w.is_wall(Cell::new(-1, 0)));
    }

    #[test]
    fn empty_room_is_walled() {
        let w = AsciiWorld::empty_room(3, 2, 0.5).to_world().unwrap();
        assert_eq!((w.geometry().width, w.geometry().height), (5, 4));
        let walls: Vec<bool> = (0..20)
            .map(|i| w.is_wall(w.geometry().cell_at(i)))
            .collect();
        let interior = [6, 7, 8, 11, 12, 13];
        for (i, &is) in walls.iter().enumerate() {
            assert_eq!(is, !interior.contains(&i), "cell {i}");
        }
    }

    #[test]
    fn bad_pictures_name_row_and_column() {
        let mut a = AsciiWorld {
            rows: vec!["###".into(), "#x#".into()],
            ..Default::default()
        };
        assert_eq!(
            a.validate().unwrap_err(),
            "rows: row 1 column 1: 'x' is neither '#' nor '.'"
        );
        a.rows = vec!["###".into(), "##".into()];
        assert_eq!(
            a.validate().unwrap_err(),
            "rows: row 1 has 2 columns, row 0 has 3"
        );
        a.rows = vec![];
        assert!(a.validate().unwrap_err().starts_with("rows"));
        a.rows = vec!["#".into()];
        a.meters_per_cell = 0.0;
        assert!(a.validate().unwrap_err().starts_with("meters_per_cell"));
    }

    #[test]
    fn disc_collision_against_cell_squares() {
        let w = room();
        // The left wall's inner face is x = 0.1; a 0.1 m disc at x = 0.25 clears it.
        assert!(!w.collides(0.25, 0.3, 0.1));
        assert!(w.collides(0.19, 0.3, 0.1));
        // Touching (distance exactly r) is not a collision.
        assert!(!w.collides(0.2, 0.3, 0.1));
        // Diagonal to the pillar's corner (0.3, 0.4): 0.08 m away at 45°.
        let d = 0.08 / 2f64.sqrt();
        assert!(w.collides(0.3 + 0.1 + d, 0.4 - d, 0.09));
        assert!(!w.collides(0.3 + 0.1 + d, 0.4 - d, 0.07));
    }

    #[test]
    fn rays_stop_at_wall_faces() {
        let w = room();
        assert!((w.ray(0.55, 0.25, 0.0, 5.0) - 0.35).abs() < 1e-12);
        assert!((w.ray(0.55, 0.25, std::f64::consts::FRAC_PI_2, 5.0) - 0.25).abs() < 1e-12);
        assert_eq!(w.ray(0.55, 0.25, 0.0, 0.2), 0.2);
    }

    #[test]
    fn free_cells_keep_clear_of_walls() {
        let w = room();
        // Radius 0.04 clears every neighbour: the 8 × 4 interior minus the pillar.
        assert_eq!(w.free_cells(0.04).len(), 31);
        // Radius 0.1 reaches into every neighbour (diagonals too): only centres two cells
        // from every wall remain.
        let free = w.free_cells(0.1);
        let expected: Vec<Cell> = [
            (2, 2),
            (3, 2),
            (4, 2),
            (5, 2),
            (6, 2),
            (7, 2),
            (5, 3),
            (6, 3),
            (7, 3),
        ]
        .map(|(x, y)| Cell::new(x, y))
        .to_vec();
        assert_eq!(free, expected);
    }
}
