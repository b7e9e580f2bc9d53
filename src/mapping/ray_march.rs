//! Exact ray casting that skips free space by the obstacle distance.
//!
//! [`cast_ray`](super::raycast::cast_ray) walks every cell a ray crosses (Amanatides &
//! Woo): 30-100 cells for a typical beam. Here each cell also stores how far a ray may
//! jump from anywhere inside it without meeting a blocking cell (sphere tracing, Hart
//! 1996, on a grid): the distance between its square and the nearest blocking square,
//!
//! `s = min over blocking cells b of √(max(|dx_b| - 1, 0)² + max(|dy_b| - 1, 0)²)`,
//!
//! with `(dx_b, dy_b)` the offset in cells (see [`RayMarcher::new`] for how one exact
//! transform gives it). Where `s >= 1` the ray jumps by `s`; elsewhere (near walls) it
//! takes one cell-walk step. Jumps only pass over free cells and the walk tests every
//! cell it enters, so the first blocking cell is the one `cast_ray` finds, and its entry
//! distance comes from the same boundary formula: the two agree to f32 rounding (tests
//! compare them on random maps). On the drive-square workload a ray takes about 5 steps.
//!
//! Everything is in cell units, `u = (x - origin_x) / res`, and in f32: the grid is at
//! most a few thousand cells wide, where f32 keeps 1e-4 of a cell.

use super::distance_grid::squared_cell_distances;
use super::grid::GridGeometry;

/// The jump table of one grid, blocking cells marked in it.
#[derive(Clone, Debug)]
pub struct RayMarcher {
    pub(super) width: usize,
    pub(super) height: usize,
    /// Per cell: the safe jump from anywhere inside it, in cells, or [`BLOCKED`].
    pub(super) skip: Vec<f32>,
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
    /// holds for every point in it.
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
        match self.start([u, v, dx, dy, max]) {
            Err(d) => d,
            Ok(mut ray) => loop {
                if let Some(d) = self.advance(&mut ray) {
                    return d;
                }
            },
        }
    }

    /// [`Self::cast`] of `L` rays `[u, v, dx, dy, max]` at once, a step of each in
    /// turn: one ray's steps wait on its memory reads, so independent rays in flight
    /// keep the core busy. The results are those of `cast`, ray for ray.
    pub fn cast_many<const L: usize>(&self, rays: &[[f32; 5]; L]) -> [f32; L] {
        let mut out = [0.0f32; L];
        let mut live: [Option<Ray>; L] = [None; L];
        let mut running = 0;
        for k in 0..L {
            match self.start(rays[k]) {
                Err(d) => out[k] = d,
                Ok(r) => {
                    live[k] = Some(r);
                    running += 1;
                }
            }
        }
        while running > 0 {
            for k in 0..L {
                if let Some(ray) = &mut live[k]
                    && let Some(d) = self.advance(ray)
                {
                    out[k] = d;
                    live[k] = None;
                    running -= 1;
                }
            }
        }
        out
    }

    /// A ray ready to step, or its distance when it starts off the grid.
    fn start(&self, [u, v, dx, dy, max]: [f32; 5]) -> Result<Ray, f32> {
        let (w, h) = (self.width as f32, self.height as f32);
        if !(u >= 0.0 && v >= 0.0 && u < w && v < h) {
            return Err(max);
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
        let mut ray = Ray {
            u,
            v,
            dx,
            dy,
            max,
            inv_x,
            inv_y,
            step_x: if dx > 0.0 { 1 } else { -1 },
            step_y: if dy > 0.0 { 1 } else { -1 },
            cx: u as i32,
            cy: v as i32,
            t: 0.0,
            t_max_x: 0.0,
            t_max_y: 0.0,
        };
        ray.find_boundaries();
        Ok(ray)
    }

    /// One step of `ray`: a jump where the cell's skip allows one, else one step of
    /// the cell walk. The distance when the ray ends.
    #[inline(always)]
    fn advance(&self, r: &mut Ray) -> Option<f32> {
        let s = self.skip[r.cy as usize * self.width + r.cx as usize];
        if s < 0.0 {
            return Some(r.t);
        }
        if s >= 1.0 {
            // Jump through free space, then find the cell the ray is in.
            r.t += s;
            if r.t >= r.max {
                return Some(r.max);
            }
            let (px, py) = (r.u + r.t * r.dx, r.v + r.t * r.dy);
            if !(px >= 0.0 && py >= 0.0 && px < self.width as f32 && py < self.height as f32) {
                return Some(r.max);
            }
            (r.cx, r.cy) = (px as i32, py as i32);
            r.find_boundaries();
        } else {
            // One step of the cell walk. The new cell's boundaries are computed afresh
            // (not accumulated), as after a jump: every step then does the same
            // arithmetic, which the eight-lane march relies on.
            if r.t_max_x < r.t_max_y {
                r.cx += r.step_x;
                r.t = r.t_max_x;
            } else {
                r.cy += r.step_y;
                r.t = r.t_max_y;
            }
            if r.t >= r.max {
                return Some(r.max);
            }
            if r.cx < 0 || r.cy < 0 || r.cx >= self.width as i32 || r.cy >= self.height as i32 {
                return Some(r.max);
            }
            r.find_boundaries();
        }
        None
    }
}

/// A ray in flight, in cell units.
#[derive(Clone, Copy, Debug)]
struct Ray {
    u: f32,
    v: f32,
    dx: f32,
    dy: f32,
    max: f32,
    /// `1 / dx` and `1 / dy` (infinite along an axis the ray does not move on).
    inv_x: f32,
    inv_y: f32,
    step_x: i32,
    step_y: i32,
    /// The current cell.
    cx: i32,
    cy: i32,
    /// Where the ray entered it.
    t: f32,
    /// The ray parameters of the cell's next x and y boundaries.
    t_max_x: f32,
    t_max_y: f32,
}

impl Ray {
    /// The next x and y boundaries of the current cell, as ray parameters from the
    /// origin (the formula of `cast_ray`, so entry distances match it).
    #[inline(always)]
    fn find_boundaries(&mut self) {
        let bx = if self.dx > 0.0 { self.cx + 1 } else { self.cx } as f32;
        let by = if self.dy > 0.0 { self.cy + 1 } else { self.cy } as f32;
        self.t_max_x = if self.inv_x.is_finite() {
            (bx - self.u) * self.inv_x
        } else {
            f32::INFINITY
        };
        self.t_max_y = if self.inv_y.is_finite() {
            (by - self.v) * self.inv_y
        } else {
            f32::INFINITY
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{geometry, seeded};
    use crate::mapping::raycast::cast_ray;
    use rand::RngExt;

    fn geom(w: usize, h: usize) -> GridGeometry {
        geometry(w, h, 0.05, (-1.0, 0.5))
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
        let mut rng = seeded(7);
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
            // Several at once give each ray's own result.
            let rays: [[f32; 5]; 4] = std::array::from_fn(|k| {
                let a = k as f32 * 1.7 - 2.5;
                [10.0 + 20.0 * k as f32, 45.5, a.cos(), a.sin(), 150.0]
            });
            let many = m.cast_many(&rays);
            for (r, d) in rays.iter().zip(many) {
                assert_eq!(d, m.cast(r[0], r[1], r[2], r[3], r[4]));
            }
        }
    }
}
