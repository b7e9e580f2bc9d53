//! [`RayMarcher::cast`] for eight rays at once in `wide`'s portable vectors (two SSE2
//! registers or one AVX register on x86-64, two NEON registers on the Pi's aarch64).
//!
//! The scalar march branches at every step (jump or walk, x or y boundary, ended or
//! not), and those branches are what the report's model pays for: they mispredict about
//! once a ray. Here every lane computes both the jump and the walk step and keeps the one
//! its cell's skip chooses, so the only branch left is "any lane still running". Each
//! lane does the scalar march's f32 operations in the same order (no fused multiply-add,
//! cell coordinates as whole f32 numbers, which are exact below 2^24), so each result
//! equals `cast`'s to the bit; a test checks it on random maps. A group runs as many
//! steps as its longest ray; finishing the last few rays of a group one at a time was
//! measured and is slower (the ignored `ray_lanes_timing` prints the two side by side).

use std::array::from_fn;

use wide::f32x8;

use super::ray_march::RayMarcher;

/// Rays cast together by [`RayMarcher::cast_lanes`].
pub const RAY_LANES: usize = 8;

impl RayMarcher {
    /// [`Self::cast`] of [`RAY_LANES`] rays `[u, v, dx, dy, max]` at once, the same
    /// results to the bit (see the module doc).
    pub fn cast_lanes(&self, rays: &[[f32; 5]; RAY_LANES]) -> [f32; RAY_LANES] {
        let col = |k: usize| f32x8::from_array(from_fn(|l| rays[l][k]));
        self.cast_columns(col(0), col(1), col(2), col(3), col(4))
            .to_array()
    }

    /// [`Self::cast_lanes`] with the rays given by their columns: lane `l` is the ray
    /// `[u[l], v[l], dx[l], dy[l], max[l]]`. A lane whose start is off the grid (or NaN)
    /// ends at once with its `max`, which makes such lanes padding.
    pub fn cast_columns(&self, u: f32x8, v: f32x8, dx: f32x8, dy: f32x8, max: f32x8) -> f32x8 {
        if self.skip.len() >= 1 << 24 {
            // Cell indices past f32's whole numbers (a 4096 x 4096 grid): one at a time.
            let a = |x: f32x8| x.to_array();
            let (u, v, dx, dy, max) = (a(u), a(v), a(dx), a(dy), a(max));
            return f32x8::from_array(from_fn(|l| self.cast(u[l], v[l], dx[l], dy[l], max[l])));
        }
        let zero = f32x8::ZERO;
        let one = f32x8::ONE;
        let inf = f32x8::splat(f32::INFINITY);
        let (w, h) = (self.width as f32, self.height as f32);
        let (wv, hv) = (f32x8::splat(w), f32x8::splat(h));
        let inside =
            |x: f32x8, y: f32x8| x.simd_ge(zero) & y.simd_ge(zero) & x.simd_lt(wv) & y.simd_lt(hv);
        // A start off the grid meets nothing: its lane ends at once with `max`.
        let mut live = inside(u, v);
        let tiny = f32x8::splat(1e-9);
        let (has_x, has_y) = (dx.abs().simd_gt(tiny), dy.abs().simd_gt(tiny));
        let (inv_x, inv_y) = (has_x.select(one / dx, inf), has_y.select(one / dy, inf));
        let (pos_x, pos_y) = (dx.simd_gt(zero), dy.simd_gt(zero));
        let (step_x, step_y) = (pos_x.select(one, -one), pos_y.select(one, -one));
        // The cell's next x and y boundaries as ray parameters (`Ray::find_boundaries`).
        let boundaries = |cx: f32x8, cy: f32x8| {
            let bx = pos_x.select(cx + one, cx);
            let by = pos_y.select(cy + one, cy);
            (
                has_x.select((bx - u) * inv_x, inf),
                has_y.select((by - v) * inv_y, inf),
            )
        };
        // Whole cell coordinates: truncation of an in-grid (non-negative) position is
        // the scalar march's `as i32`.
        let trunc = |x: f32x8| f32x8::from_i32x8(x.fast_trunc_int());
        let (mut cx, mut cy) = (trunc(live.select(u, zero)), trunc(live.select(v, zero)));
        let (mut tx, mut ty) = boundaries(cx, cy);
        let mut t = zero;
        let mut out = max;
        while live.any() {
            // Dead lanes read cell 0, which every grid has, so the look-ups need no
            // branch. The index is exact in f32: the grid has fewer than 2^24 cells.
            let k = live.select(cy * wv + cx, zero).fast_trunc_int().to_array();
            let s = f32x8::from_array(from_fn(|l| self.skip[k[l] as usize]));
            // A blocking cell: the ray ends where it entered it.
            let blocked = live & s.simd_lt(zero);
            out = blocked.select(t, out);
            live = live & !blocked;
            // Where the skip allows, a jump through free space to the cell it lands in;
            // elsewhere one step of the cell walk, across the nearer boundary.
            let jump = s.simd_ge(one);
            let across_x = tx.simd_lt(ty);
            let next_t = jump.select(t + s, across_x.select(tx, ty));
            let (px, py) = (u + next_t * dx, v + next_t * dy);
            let (wx, wy) = (
                across_x.select(cx + step_x, cx),
                across_x.select(cy, cy + step_y),
            );
            // Lanes that leave the grid or pass `max` end with `max`.
            let (at_x, at_y) = (jump.select(px, wx), jump.select(py, wy));
            let ends = live & (next_t.simd_ge(max) | !inside(at_x, at_y));
            out = ends.select(max, out);
            live = live & !ends;
            (cx, cy) = (jump.select(trunc(px), wx), jump.select(trunc(py), wy));
            t = next_t;
            (tx, ty) = boundaries(cx, cy);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{geometry, seeded};
    use rand::RngExt;

    #[test]
    fn eight_lanes_cast_what_one_ray_at_a_time_casts_to_the_bit() {
        // Random blobs of blocking cells, rays from everywhere (inside obstacles, off
        // the grid, along the axes and diagonals, with short and long limits).
        let mut rng = seeded(11);
        for case in 0..6 {
            let (w, h) = (rng.random_range(1..150), rng.random_range(1..110));
            let g = geometry(w, h, 0.05, (-1.0, 0.5));
            let mut cells = vec![false; g.len()];
            for _ in 0..rng.random_range(0..40) {
                let (x0, y0) = (rng.random_range(0..w), rng.random_range(0..h));
                let (sx, sy) = (rng.random_range(1..6), rng.random_range(1..6));
                for y in y0..(y0 + sy).min(h) {
                    for x in x0..(x0 + sx).min(w) {
                        cells[y * w + x] = true;
                    }
                }
            }
            let m = RayMarcher::new(&g, |i| cells[i]);
            for k in 0..800 {
                let rays: [[f32; 5]; RAY_LANES] = from_fn(|l| {
                    let a: f32 = match (k + l) % 7 {
                        0 => ((k + l) % 8) as f32 * std::f32::consts::FRAC_PI_4,
                        _ => rng.random_range(-3.2..3.2),
                    };
                    [
                        rng.random_range(-3.0..w as f32 + 3.0),
                        rng.random_range(-3.0..h as f32 + 3.0),
                        a.cos(),
                        a.sin(),
                        rng.random_range(0.0..200.0),
                    ]
                });
                let got = m.cast_lanes(&rays);
                for (r, d) in rays.iter().zip(got) {
                    let want = m.cast(r[0], r[1], r[2], r[3], r[4]);
                    assert_eq!(d.to_bits(), want.to_bits(), "case {case}, ray {r:?}");
                }
            }
        }
    }
}

#[cfg(test)]
mod timing {
    use super::*;
    use crate::fixtures::{geometry, seeded};
    use rand::RngExt;

    /// Not a test: prints the cost per ray of the scalar march (four in flight) and the
    /// lanes, side by side on one room-like map (`cargo test --release --lib
    /// ray_lanes_timing -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn ray_lanes_timing() {
        let (w, h) = (200, 200);
        let g = geometry(w, h, 0.05, (0.0, 0.0));
        let mut rng = seeded(5);
        let mut cells = vec![false; g.len()];
        for y in 0..h {
            for x in 0..w {
                let border = x < 2 || y < 2 || x >= w - 2 || y >= h - 2;
                cells[y * w + x] = border || (x == 100 && y < 150) || (y == 60 && x > 40);
            }
        }
        for _ in 0..30 {
            let (x0, y0) = (rng.random_range(5..190), rng.random_range(5..190));
            for y in y0..y0 + 4 {
                for x in x0..x0 + 4 {
                    cells[y * w + x] = true;
                }
            }
        }
        let m = RayMarcher::new(&g, |i| cells[i]);
        // A scan of 300 beams from each of 200 free poses, cast to twice their range.
        let mut rays = Vec::new();
        while rays.len() < 200 * 300 {
            let (u, v) = (rng.random_range(3.0..197.0), rng.random_range(3.0..197.0));
            if cells[v as usize * w + u as usize] {
                continue;
            }
            for k in 0..300 {
                let a = k as f32 * std::f32::consts::TAU / 300.0;
                let r = m.cast(u, v, a.cos(), a.sin(), 400.0);
                rays.push([u, v, a.cos(), a.sin(), r.max(20.0) * 2.0 + 20.0]);
            }
        }
        // Interleaved rounds, the fastest of each kept: the machine is shared.
        let (mut best_scalar, mut best_lanes, mut check) = (f64::MAX, f64::MAX, 0.0);
        for _ in 0..40 {
            let t = std::time::Instant::now();
            for g in rays.chunks_exact(4) {
                check += m.cast_many::<4>(&from_fn(|k| g[k]))[0];
            }
            best_scalar = best_scalar.min(t.elapsed().as_secs_f64());
            let t = std::time::Instant::now();
            for g in rays.chunks_exact(RAY_LANES) {
                check += m.cast_lanes(&from_fn(|k| g[k]))[0];
            }
            best_lanes = best_lanes.min(t.elapsed().as_secs_f64());
        }
        let n = rays.len() as f64;
        println!(
            "scalar {:.1} ns/ray, lanes {:.1} ns/ray, ratio {:.2} ({check})",
            best_scalar / n * 1e9,
            best_lanes / n * 1e9,
            best_scalar / best_lanes
        );
    }
}
