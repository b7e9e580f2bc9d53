//! How the sensor models' per-beam loops run ([`LikelihoodKernel`]), and the likelihood
//! field's two kernels: the scalar reference, one particle beam after
//! beam, and the lanes kernel, [`LANES`] particles at once in `wide`'s portable vectors.
//! Both read the tables [`SensorModel::LikelihoodField`](super::sensor_model::SensorModel)
//! holds and give the same bits (tested in `sensor_model`).

use serde::{Deserialize, Serialize};

use crate::mapping::GridGeometry;

/// How a sensor model's per-beam loop runs. Both give the same bits (see
/// [`log_likelihoods_with`]); the choice exists so the scalar path stays in the code, the
/// tests and the benchmark as the reference the lanes are checked against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LikelihoodKernel {
    /// One particle at a time, beam after beam (the reference); the report's rays by the
    /// scalar march, four in flight.
    Scalar,
    /// [`LANES`] particles at a time in `wide`'s portable, safe vectors (SSE2 / AVX on
    /// x86-64, NEON on aarch64, a scalar fallback inside `wide` elsewhere) (default); the
    /// report's rays eight at a time ([`crate::mapping::ray_lanes::RAY_LANES`]).
    #[default]
    Simd,
}

/// Particles weighed together by [`LikelihoodKernel::Simd`]: eight f32 lanes (`wide`'s
/// `f32x8`), one AVX register or two SSE2 / NEON registers.
pub const LANES: usize = 8;

/// The likelihood field's tables, as both kernels read them.
///
/// For a particle at `(x, y, θ)` and a beam ending at `(eₓ, e_y)` in the robot frame
/// (cell units), the endpoint in grid coordinates whose whole numbers are cell centres is
/// `u = u₀ + cos θ eₓ - sin θ e_y`, `v = v₀ + sin θ eₓ + cos θ e_y` with
/// `u₀ = (x - origin_x) / res - ½`; with `i = ⌊u⌋`, `j = ⌊v⌋`, `tₓ = u - i`, `t_y = v - j`
/// and `dᵢⱼ` the cell distances,
/// `d = (d₀₀ + (d₁₀ - d₀₀) tₓ) + ((d₀₁ + (d₁₁ - d₀₁) tₓ) - (d₀₀ + (d₁₀ - d₀₀) tₓ)) t_y`,
/// the beam scores `table[min(⌊d · inv_step⌋, last)]` (its `ln p`), or `floor` when the
/// endpoint is off the grid, and the particle scores the f32 sum over its beams in beam
/// order.
pub(super) struct Field<'a> {
    pub(super) geometry: &'a GridGeometry,
    pub(super) distance_m: &'a [f32],
    pub(super) corners: &'a [[f32; 4]],
    pub(super) table: &'a [f32],
    pub(super) inv_step: f32,
    pub(super) floor: f32,
}

impl Field<'_> {
    /// A particle's `[u₀, v₀, cos θ, sin θ]` in f32 (from f64, as both kernels take it).
    #[inline]
    pub(super) fn pose(&self, x: f64, y: f64, sin: f64, cos: f64) -> [f32; 4] {
        let g = self.geometry;
        let inv = 1.0 / g.meters_per_cell;
        // Cell centres sit at whole numbers of u = (x - origin) / res - 0.5.
        [
            ((x - g.origin_x) * inv - 0.5) as f32,
            ((y - g.origin_y) * inv - 0.5) as f32,
            cos as f32,
            sin as f32,
        ]
    }

    /// One particle, beam after beam: the reference kernel.
    pub(super) fn scalar(&self, [u0, v0, c, s]: [f32; 4], beams: &[[f32; 2]]) -> f32 {
        let g = self.geometry;
        let (umax, vmax) = (g.width as f32 - 1.0, g.height as f32 - 1.0);
        let w = g.width;
        let (distance_m, table) = (self.distance_m, self.table);
        let last = table.len() - 1;
        let mut sum = 0.0f32;
        for &[ex, ey] in beams {
            let u = u0 + c * ex - s * ey;
            let v = v0 + s * ex + c * ey;
            // The distance, bilinear between the four nearest cell centres: a
            // nearest-cell look-up is flat across a cell, and the filter's mean
            // then settles anywhere on that plateau. Both are >= 0 here, where
            // truncation equals floor (no libm call).
            let value = if u >= 0.0 && v >= 0.0 && u < umax && v < vmax {
                let (i0, j0) = (u as usize, v as usize);
                let (tx, ty) = (u - i0 as f32, v - j0 as f32);
                let k = j0 * w + i0;
                match (distance_m.get(k..k + 2), distance_m.get(k + w..k + w + 2)) {
                    (Some(a), Some(b)) => {
                        let bottom = a[0] + (a[1] - a[0]) * tx;
                        let top = b[0] + (b[1] - b[0]) * tx;
                        let d = bottom + (top - bottom) * ty;
                        table[((d * self.inv_step) as usize).min(last)]
                    }
                    _ => self.floor,
                }
            } else {
                self.floor
            };
            sum += value;
        }
        sum
    }

    /// [`Self::scalar`] for [`LANES`] particles at once, lane `l` the particle at
    /// `pose[l]`, in `wide`'s portable vectors (AVX or two SSE2 registers on x86-64,
    /// two NEON registers on aarch64, plain arrays elsewhere). Only the two look-ups (the
    /// corners and the table) are per lane, there being no gather on SSE2 or NEON.
    ///
    /// Every lane does the scalar kernel's f32 operations in the same order (no fused
    /// multiply-add, no reassociation) and sums its beams in beam order, so each lane's
    /// result equals the scalar kernel's to the bit; a test checks it. Off-grid lanes
    /// are steered to cell 0 so that every look-up is in bounds without a branch, and
    /// take the floor instead of what they read.
    pub(super) fn lanes(&self, pose: &[[f32; 4]; LANES], beams: &[[f32; 2]]) -> [f32; LANES] {
        use std::array::from_fn;
        use wide::{f32x8, i32x8};
        let g = self.geometry;
        let (corners, table) = (self.corners, self.table);
        let lane = |k: usize| f32x8::from_array(from_fn(|l| pose[l][k]));
        let (u0, v0, c, s) = (lane(0), lane(1), lane(2), lane(3));
        let zero = f32x8::splat(0.0);
        let umax = f32x8::splat(g.width as f32 - 1.0);
        let vmax = f32x8::splat(g.height as f32 - 1.0);
        let w = i32x8::splat(g.width as i32);
        let last = i32x8::splat(table.len() as i32 - 1);
        let (inv_step, floor) = (f32x8::splat(self.inv_step), f32x8::splat(self.floor));
        let mut sum = zero;
        for &[ex, ey] in beams {
            let (ex, ey) = (f32x8::splat(ex), f32x8::splat(ey));
            let u = u0 + c * ex - s * ey;
            let v = v0 + s * ex + c * ey;
            let inside = u.simd_ge(zero) & v.simd_ge(zero) & u.simd_lt(umax) & v.simd_lt(vmax);
            let (u, v) = (inside.select(u, zero), inside.select(v, zero));
            // 0 <= u < width here: truncation is the scalar kernel's `as usize`.
            let (i0, j0) = (u.fast_trunc_int(), v.fast_trunc_int());
            let (tx, ty) = (u - f32x8::from_i32x8(i0), v - f32x8::from_i32x8(j0));
            let k = (j0 * w + i0).to_array();
            let q: [[f32; 4]; LANES] = from_fn(|l| corners[k[l] as usize]);
            let corner = |n: usize| f32x8::from_array(from_fn(|l| q[l][n]));
            let (a0, a1, b0, b1) = (corner(0), corner(1), corner(2), corner(3));
            let bottom = a0 + (a1 - a0) * tx;
            let top = b0 + (b1 - b0) * tx;
            let d = bottom + (top - bottom) * ty;
            // 0 <= d <= max_distance_m: truncation in i32 is the scalar `as usize`.
            let t = (d * inv_step).fast_trunc_int().min(last).to_array();
            let value = f32x8::from_array(from_fn(|l| table[t[l] as usize]));
            sum += inside.select(value, floor);
        }
        sum.to_array()
    }
}
