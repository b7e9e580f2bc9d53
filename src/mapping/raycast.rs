//! Exact ray casting through a grid: the distance along a ray to the first cell that
//! stops it.
//!
//! Amanatides & Woo, "A Fast Voxel Traversal Algorithm for Ray Tracing" (1987): from the
//! start cell, step to whichever neighbour's boundary the ray crosses first, keeping the
//! ray parameter `t` at the next x and y boundaries (`t_max_x`, `t_max_y`) and the
//! parameter span of one cell (`t_delta_x`, `t_delta_y`). The distance returned is `t`
//! where the ray enters the first blocking cell, so it is exact to the cell walls.

use super::grid::{Cell, GridGeometry};

/// Distance from (x, y) along `angle` to the first cell where `blocks(index)` holds,
/// or `max_range` when none is met within it. A ray leaving the grid meets nothing.
/// A start inside a blocking cell returns 0.
pub fn cast_ray(
    g: &GridGeometry,
    x: f64,
    y: f64,
    angle: f64,
    max_range: f64,
    blocks: impl Fn(usize) -> bool,
) -> f64 {
    let res = g.meters_per_cell;
    let (dy, dx) = angle.sin_cos();
    let mut c: Cell = g.cell_of(x, y);
    if let Some(i) = g.index(c)
        && blocks(i)
    {
        return 0.0;
    }
    let step_x = if dx > 0.0 { 1 } else { -1 };
    let step_y = if dy > 0.0 { 1 } else { -1 };
    let (cx, cy) = g.corner_of(c);
    let next_x = if dx > 0.0 { cx + res } else { cx };
    let next_y = if dy > 0.0 { cy + res } else { cy };
    let mut t_max_x = if dx.abs() > 1e-12 {
        (next_x - x) / dx
    } else {
        f64::INFINITY
    };
    let mut t_max_y = if dy.abs() > 1e-12 {
        (next_y - y) / dy
    } else {
        f64::INFINITY
    };
    let t_delta_x = if dx.abs() > 1e-12 {
        res / dx.abs()
    } else {
        f64::INFINITY
    };
    let t_delta_y = if dy.abs() > 1e-12 {
        res / dy.abs()
    } else {
        f64::INFINITY
    };
    loop {
        let t = if t_max_x < t_max_y {
            c.x += step_x;
            let t = t_max_x;
            t_max_x += t_delta_x;
            t
        } else {
            c.y += step_y;
            let t = t_max_y;
            t_max_y += t_delta_y;
            t
        };
        if t >= max_range {
            return max_range;
        }
        match g.index(c) {
            Some(i) if blocks(i) => return t.max(0.0),
            Some(_) => {}
            None => return max_range,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::geometry;

    fn geom() -> GridGeometry {
        geometry(20, 20, 0.1, (0.0, 0.0))
    }

    #[test]
    fn hits_a_wall_at_its_face() {
        let g = geom();
        let wall = |i: usize| i % 20 == 15; // column x = 15 spans [1.5, 1.6)
        let d = cast_ray(&g, 0.55, 0.55, 0.0, 10.0, wall);
        assert!((d - 0.95).abs() < 1e-9, "{d}");
        // At 60 degrees the path to the wall face is 0.95 / cos(60°).
        let d = cast_ray(&g, 0.55, 0.15, std::f64::consts::FRAC_PI_3, 10.0, wall);
        assert!((d - 1.9).abs() < 1e-9, "{d}");
        // Looking away: the ray leaves the grid.
        assert_eq!(
            cast_ray(&g, 0.55, 0.55, std::f64::consts::PI, 10.0, wall),
            10.0
        );
    }

    #[test]
    fn respects_max_range_and_blocked_start() {
        let g = geom();
        let wall = |i: usize| i % 20 == 15;
        assert_eq!(cast_ray(&g, 0.55, 0.55, 0.0, 0.5, wall), 0.5);
        assert_eq!(cast_ray(&g, 1.55, 0.55, 0.0, 5.0, wall), 0.0);
        // Straight up and down along a column work too.
        let floor = |i: usize| i / 20 == 2;
        assert!(
            (cast_ray(&g, 0.55, 1.05, -std::f64::consts::FRAC_PI_2, 5.0, floor) - 0.75).abs()
                < 1e-9
        );
    }
}
