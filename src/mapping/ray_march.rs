//! Exact ray casting that skips free space by the obstacle distance.
//!
//! [`cast_ray`](super::raycast::cast_ray) walks every cell a ray crosses (Amanatides &
//! Woo): 30-100 cells for a typical beam. Here each cell also stores how far a ray may
//! jump from anywhere inside it without meeting a blocking cell (sphere tracing, Hart
//! 1996, on a grid). With `D` the distance, in cells, from the cell's centre to the
//! nearest blocking cell's centre, every point of the cell lies within `√2/2` of its
//! centre and every point of a blocking cell within `√2/2` of that cell's centre, so no
//! blocking cell comes closer than
//!
//! `s = D - √2`
//!
//! to any point of the cell (the table holds a tighter exact bound, the distance
//! between the cells' squares; see [`RayMarcher::new`]). Where `s >= 1` the ray jumps
//! by `s`; elsewhere (near walls)
//! it takes one cell-walk step. Jumps only pass over free cells and the walk tests every
//! cell it enters, so the first blocking cell is the one `cast_ray` finds, and its entry
//! distance comes from the same boundary formula: the two agree to f32 rounding (tests
//! compare them on random maps). Typical beams take 5-10 steps instead of 30-100.
//!
//! Everything is in cell units, `u = (x - origin_x) / res`, and in f32: the grid is at
//! most a few thousand cells wide, where f32 keeps 1e-4 of a cell.

use super::distance_grid::squared_cell_distances;
use super::grid::GridGeometry;

/// The jump table of one grid, blocking cells marked in it.
#[derive(Clone, Debug)]
pub struct RayMarcher {
    width: usize,
    height: usize,
    /// Per cell: the safe jump from anywhere inside it, in cells, or [`BLOCKED`].
    skip: Vec<f32>,
}

/// The `skip` of a cell that stops rays.
const BLOCKED: f32 = -1.0;

/// Jumps stay this much shorter than the proven bound, in cells, for rounding.
const MARGIN: f32 = 1e-3;

impl RayMarcher {
    /// Builds the table for `geometry` with `blocks(index)` marking cells that stop rays.
    ///
    /// The distance between two cells' squares, offset by `(dx, dy)` cells, is
    /// `√(max(|dx| - 1, 0)² + max(|dy| - 1, 0)²)`: exactly the centre distance to the
    /// nearest cell of the blocking set grown by one cell all round (3 x 3). So one
    /// exact transform of the grown set gives each cell the largest safe jump that
    /// holds for every point in it (better than `D - √2` from the centre distance).
    pub fn new(geometry: &GridGeometry, blocks: impl Fn(usize) -> bool) -> Self {
        let (w, h) = (geometry.width, geometry.height);
        let blocked: Vec<bool> = (0..geometry.len()).map(blocks).collect();
        let grown = |i: usize| {
            let (x, y) = (i % w, i / w);
            (y.saturating_sub(1)..(y + 2).min(h))
                .any(|yy| (x.saturating_sub(1)..(x + 2).min(w)).any(|xx| blocked[yy * w + xx]))
        };
        let skip = squared_cell_distances(geometry, grown)
            .into_iter()
            .zip(&blocked)
            .map(|(sq, &b)| {
                if b {
                    BLOCKED
                } else if sq == u32::MAX {
                    f32::INFINITY
                } else {
                    ((sq as f32).sqrt() - MARGIN).max(0.0)
                }
            })
            .collect();
        Self {
            width: w,
            height: h,
            skip,
        }
    }

    /// Distance, in cells, from `(u, v)` (cell units) along the unit direction
    /// `(dx, dy)` to the first blocking cell, or `max` when none is met within it. As
    /// for `cast_ray`: a ray leaving the grid meets nothing, and a start in a blocking
    /// cell returns 0.
    pub fn cast(&self, u: f32, v: f32, dx: f32, dy: f32, max: f32) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        if !(u >= 0.0 && v >= 0.0 && u < w && v < h) {
            return max;
        }
        // Ray parameter span of one cell, and the direction of the steps.
        let tiny = 1e-9f32;
        let inv_x = if dx.abs() > tiny {
            1.0 / dx
        } else {
            f32::INFINITY
        };
        let inv_y = if dy.abs() > tiny {
            1.0 / dy
        } else {
            f32::INFINITY
        };
        let (step_x, step_y) = (if dx > 0.0 { 1 } else { -1 }, if dy > 0.0 { 1 } else { -1 });
        let (delta_x, delta_y) = (inv_x.abs(), inv_y.abs());
        // The next x and y cell boundaries of cell (cx, cy), as ray parameters from the
        // origin (the formula of `cast_ray`, so entry distances match it).
        let boundary = |cx: i32, cy: i32| {
            let bx = if dx > 0.0 { cx + 1 } else { cx } as f32;
            let by = if dy > 0.0 { cy + 1 } else { cy } as f32;
            let tx = if inv_x.is_finite() {
                (bx - u) * inv_x
            } else {
                f32::INFINITY
            };
            let ty = if inv_y.is_finite() {
                (by - v) * inv_y
            } else {
                f32::INFINITY
            };
            (tx, ty)
        };
        let (mut cx, mut cy) = (u as i32, v as i32);
        let (mut t_max_x, mut t_max_y) = boundary(cx, cy);
        let mut t = 0.0f32;
        let width = self.width;
        loop {
            let s = self.skip[cy as usize * width + cx as usize];
            if s < 0.0 {
                return t;
            }
            if s >= 1.0 {
                // Jump through free space, then find the cell the ray is in.
                t += s;
                if t >= max {
                    return max;
                }
                let (px, py) = (u + t * dx, v + t * dy);
                if !(px >= 0.0 && py >= 0.0 && px < w && py < h) {
                    return max;
                }
                (cx, cy) = (px as i32, py as i32);
                (t_max_x, t_max_y) = boundary(cx, cy);
            } else {
                // One step of the cell walk.
                if t_max_x < t_max_y {
                    cx += step_x;
                    t = t_max_x;
                    t_max_x += delta_x;
                } else {
                    cy += step_y;
                    t = t_max_y;
                    t_max_y += delta_y;
                }
                if t >= max {
                    return max;
                }
                if cx < 0 || cy < 0 || cx >= self.width as i32 || cy >= self.height as i32 {
                    return max;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::raycast::cast_ray;
    use rand::{RngExt, SeedableRng};

    fn geom(w: usize, h: usize) -> GridGeometry {
        GridGeometry {
            origin_x: -1.0,
            origin_y: 0.5,
            width: w,
            height: h,
            meters_per_cell: 0.05,
        }
    }

    #[test]
    fn hits_a_wall_at_its_face_and_leaves_an_empty_grid() {
        let g = geom(40, 10);
        let m = RayMarcher::new(&g, |i| i % 40 == 30);
        // From the middle of cell 5 toward +x, the wall's face is at u = 30.
        let d = m.cast(5.5, 4.5, 1.0, 0.0, 100.0);
        assert!((d - 24.5).abs() < 1e-4, "{d}");
        // Away from the wall the ray leaves the grid.
        assert_eq!(m.cast(5.5, 4.5, -1.0, 0.0, 100.0), 100.0);
        // Within the wall: 0; beyond max: max.
        assert_eq!(m.cast(30.5, 4.5, 1.0, 0.0, 100.0), 0.0);
        assert_eq!(m.cast(5.5, 4.5, 1.0, 0.0, 10.0), 10.0);
        let empty = RayMarcher::new(&g, |_| false);
        assert_eq!(empty.cast(5.5, 4.5, 0.6, 0.8, 1000.0), 1000.0);
        // A start off the grid meets nothing, as in cast_ray.
        assert_eq!(m.cast(-0.5, 4.5, 1.0, 0.0, 100.0), 100.0);
    }

    #[test]
    fn agrees_with_the_cell_walk_on_random_maps() {
        // Random blobs of blocking cells; random rays from everywhere, also from inside
        // obstacles and along axes (the two casts in metres and cells).
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let g = geom(120, 90);
        let res = g.meters_per_cell;
        for _ in 0..5 {
            let mut cells = vec![false; g.len()];
            for _ in 0..25 {
                let (x0, y0) = (rng.random_range(0..120), rng.random_range(0..90));
                let (sx, sy) = (rng.random_range(1..6), rng.random_range(1..6));
                for y in y0..(y0 + sy).min(90) {
                    for x in x0..(x0 + sx).min(120) {
                        cells[y * 120 + x] = true;
                    }
                }
            }
            let m = RayMarcher::new(&g, |i| cells[i]);
            let mut off = 0;
            for k in 0..4000 {
                let (u, v): (f64, f64) =
                    (rng.random_range(0.0..120.0), rng.random_range(0.0..90.0));
                let a: f64 = if k % 10 == 0 {
                    (k % 4) as f64 * std::f64::consts::FRAC_PI_2
                } else {
                    rng.random_range(-3.2..3.2)
                };
                let max_m = rng.random_range(0.5..8.0);
                let (x, y) = (g.origin_x + u * res, g.origin_y + v * res);
                let want = cast_ray(&g, x, y, a, max_m, |i| cells[i]) / res;
                let got = m.cast(
                    u as f32,
                    v as f32,
                    a.cos() as f32,
                    a.sin() as f32,
                    (max_m / res) as f32,
                ) as f64;
                let err = (got - want).abs();
                // f32 rounding can tip a ray through a cell corner to the other side:
                // rare, and then by at most a cell.
                assert!(err < 1.0, "ray {k} from ({u}, {v}) at {a}: {got} vs {want}");
                if err > 1e-3 {
                    off += 1;
                }
            }
            assert!(off <= 4, "{off} of 4000 rays off by more than 1e-3 cell");
        }
    }
}
