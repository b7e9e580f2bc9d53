//! The one grid index: world <-> cell conversion, bounds, row-major storage, and the
//! log-odds occupancy grid built on it.
//!
//! Cell `(x, y)` covers `[origin_x + x*res, origin_x + (x+1)*res)` (its world position is
//! its lower-left corner) and is stored at `y * width + x`, row y = 0 first, as in the
//! course's `.map` files. A world point's cell is `floor((p - origin) / res)`: the course
//! code truncates, which is the same for every point on the grid; `floor` keeps points
//! just below the origin off the grid instead of folding them into cell 0.

use serde::{Deserialize, Serialize};

/// A cell coordinate; may lie off the grid (use [`GridGeometry::contains`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct Cell {
    /// Column.
    pub x: i32,
    /// Row.
    pub y: i32,
}

impl Cell {
    /// A cell from column and row.
    pub const fn new(x: i32, y: i32) -> Self {
        Self { x, y }
    }
}

/// Placement and size of a grid in the world.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridGeometry {
    /// World x of the lower-left corner of cell (0, 0), metres.
    pub origin_x: f64,
    /// World y of the lower-left corner of cell (0, 0), metres.
    pub origin_y: f64,
    /// Number of columns.
    pub width: usize,
    /// Number of rows.
    pub height: usize,
    /// Cell side in metres.
    pub meters_per_cell: f64,
}

impl GridGeometry {
    /// A geometry centred on the world origin, `size_m` on a side.
    pub fn centered(size_m: f64, meters_per_cell: f64) -> Self {
        let n = (size_m / meters_per_cell).round() as usize;
        Self {
            origin_x: -(n as f64) * meters_per_cell / 2.0,
            origin_y: -(n as f64) * meters_per_cell / 2.0,
            width: n,
            height: n,
            meters_per_cell,
        }
    }

    /// Number of cells.
    #[inline]
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True when the grid has no cells.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell holding world point (x, y) (possibly off the grid).
    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> Cell {
        // Truncation equals floor for non-negative values and avoids a libm call; NaN
        // (which `as` would send to 0) goes off the grid.
        let floor = |v: f64| {
            if v >= 0.0 {
                v as i32
            } else if v.is_nan() {
                i32::MIN
            } else {
                v.floor() as i32
            }
        };
        Cell::new(
            floor((x - self.origin_x) / self.meters_per_cell),
            floor((y - self.origin_y) / self.meters_per_cell),
        )
    }

    /// The world position of a cell's lower-left corner.
    #[inline]
    pub fn corner_of(&self, c: Cell) -> (f64, f64) {
        (
            self.origin_x + c.x as f64 * self.meters_per_cell,
            self.origin_y + c.y as f64 * self.meters_per_cell,
        )
    }

    /// The world position of a cell's centre.
    #[inline]
    pub fn center_of(&self, c: Cell) -> (f64, f64) {
        let (x, y) = self.corner_of(c);
        (
            x + 0.5 * self.meters_per_cell,
            y + 0.5 * self.meters_per_cell,
        )
    }

    /// True when the cell lies on the grid.
    #[inline]
    pub fn contains(&self, c: Cell) -> bool {
        c.x >= 0 && c.y >= 0 && (c.x as usize) < self.width && (c.y as usize) < self.height
    }

    /// Row-major index of a cell, `None` off the grid.
    #[inline]
    pub fn index(&self, c: Cell) -> Option<usize> {
        self.contains(c)
            .then(|| c.y as usize * self.width + c.x as usize)
    }

    /// The cell at a row-major index.
    #[inline]
    pub fn cell_at(&self, index: usize) -> Cell {
        Cell::new((index % self.width) as i32, (index / self.width) as i32)
    }
}

/// A log-odds occupancy grid: int8 cells, > 0 occupied, < 0 free, 0 unknown.
#[derive(Clone, Debug, PartialEq)]
pub struct OccupancyGrid {
    /// Where the grid lies.
    pub geometry: GridGeometry,
    /// Row-major log odds.
    pub cells: Vec<i8>,
}

impl OccupancyGrid {
    /// An all-unknown grid.
    pub fn new(geometry: GridGeometry) -> Self {
        Self {
            geometry,
            cells: vec![0; geometry.len()],
        }
    }

    /// Log odds of a cell; `None` off the grid.
    #[inline]
    pub fn get(&self, c: Cell) -> Option<i8> {
        self.geometry.index(c).map(|i| self.cells[i])
    }

    /// Log odds at a world point; `None` off the grid.
    #[inline]
    pub fn at_world(&self, x: f64, y: f64) -> Option<i8> {
        self.get(self.geometry.cell_of(x, y))
    }

    /// This grid with `left`, `bottom`, `right` and `top` unknown cells added on those
    /// sides: every cell keeps its value and its place in the world.
    pub fn grown(&self, left: usize, bottom: usize, right: usize, top: usize) -> Self {
        let g = self.geometry;
        let res = g.meters_per_cell;
        let mut out = Self::new(GridGeometry {
            origin_x: g.origin_x - left as f64 * res,
            origin_y: g.origin_y - bottom as f64 * res,
            width: g.width + left + right,
            height: g.height + bottom + top,
            meters_per_cell: res,
        });
        let w = out.geometry.width;
        for (row, cells) in self.cells.chunks_exact(g.width.max(1)).enumerate() {
            let at = (row + bottom) * w + left;
            out.cells[at..at + g.width].copy_from_slice(cells);
        }
        out
    }

    /// Sets a cell; returns false when it is off the grid.
    pub fn set(&mut self, c: Cell, value: i8) -> bool {
        match self.geometry.index(c) {
            Some(i) => {
                self.cells[i] = value;
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;

    #[test]
    fn a_grown_grid_keeps_every_cell_in_its_world_place() {
        let mut grid = OccupancyGrid::new(geometry(3, 2, 0.5, (1.0, -1.0)));
        grid.cells = vec![1, 2, 3, 4, 5, 6];
        let big = grid.grown(2, 1, 0, 3);
        assert_eq!(big.geometry, geometry(5, 6, 0.5, (0.0, -1.5)));
        for i in 0..grid.cells.len() {
            let (x, y) = grid.geometry.center_of(grid.geometry.cell_at(i));
            assert_eq!(big.at_world(x, y), Some(grid.cells[i]));
        }
        assert_eq!(big.cells.iter().filter(|&&v| v != 0).count(), 6);
    }

    fn geom() -> GridGeometry {
        geometry(200, 200, 0.05, (-5.0, -5.0))
    }

    #[test]
    fn negative_coordinates_convert_by_floor() {
        let g = geom();
        assert_eq!(g.cell_of(-5.0, -5.0), Cell::new(0, 0));
        assert_eq!(g.cell_of(-4.951, -4.999), Cell::new(0, 0));
        assert_eq!(g.cell_of(-4.949, -0.01), Cell::new(1, 99));
        assert_eq!(g.cell_of(0.0, 0.0), Cell::new(100, 100));
        // Just below the origin is off the grid, not cell 0 (C++ truncation would give 0).
        let c = g.cell_of(-5.01, -5.0);
        assert_eq!(c, Cell::new(-1, 0));
        assert!(!g.contains(c));
        assert_eq!(g.cell_of(4.999, 4.999), Cell::new(199, 199));
        assert!(!g.contains(g.cell_of(5.0, 0.0)));
        assert!(!g.contains(g.cell_of(f64::NAN, 0.0)));
    }

    #[test]
    fn index_round_trip() {
        let g = geom();
        for &(x, y) in &[(0, 0), (199, 0), (0, 199), (37, 121)] {
            let c = Cell::new(x, y);
            assert_eq!(g.cell_at(g.index(c).unwrap()), c);
        }
        assert_eq!(g.index(Cell::new(200, 0)), None);
        assert_eq!(g.index(Cell::new(0, -1)), None);
    }

    #[test]
    fn corner_and_center() {
        let g = geom();
        assert_eq!(g.corner_of(Cell::new(100, 100)), (0.0, 0.0));
        let (cx, cy) = g.center_of(Cell::new(0, 0));
        assert!((cx + 4.975).abs() < 1e-12 && (cy + 4.975).abs() < 1e-12);
    }
}
