//! Test fixtures shared by the planning and exploration unit tests: occupancy grids
//! drawn as text, so each test shows its map.

use crate::mapping::{Cell, GridGeometry, OccupancyGrid};

/// A grid at 0.05 m with cell (0, 0)'s corner at `origin`, from rows written top (highest
/// y) first: `#` occupied (100), `?` unknown (0), anything else free (-100).
pub(crate) fn grid_from_rows(rows: &[&str], origin: (f64, f64)) -> OccupancyGrid {
    let (w, h) = (rows[0].len(), rows.len());
    let g = GridGeometry {
        origin_x: origin.0,
        origin_y: origin.1,
        width: w,
        height: h,
        meters_per_cell: 0.05,
    };
    let mut grid = OccupancyGrid::new(g);
    for (r, row) in rows.iter().enumerate() {
        for (x, ch) in row.chars().enumerate() {
            let v = match ch {
                '#' => 100,
                '?' => 0,
                _ => -100,
            };
            grid.set(Cell::new(x as i32, (h - 1 - r) as i32), v);
        }
    }
    grid
}
