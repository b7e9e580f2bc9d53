//! Sensor models: how well a scan fits the map from a particle's pose.
//!
//! **Likelihood field** (default; Probabilistic Robotics, table 6.3): with `dᵢ` the
//! distance from beam `i`'s endpoint to the nearest occupied cell (to the cell's square:
//! the distance to its centre less half a cell),
//! `ln p(z | x, m) = Σᵢ ln(z_hit · exp(-dᵢ² / 2σ²) + z_rand)`. Every beam multiplies in,
//! so the likelihood sharpens with the number of beams. The distances are computed once
//! per map (exact transform); per beam and particle the distance is interpolated
//! bilinearly between the four nearest cell centres, so the likelihood varies smoothly
//! with the pose, and `ln p` is read from a table in steps of 1/64 cell. Measuring to
//! cell centres instead would pull the estimate toward the walls that most beams see
//! (they end on the walls' faces, half a cell before the centres).
//!
//! **Report** (the course report's Algorithm 2): ray-cast each beam from the particle to
//! the first occupied cell, score `s = Σᵢ 1 / max(|castᵢ - rᵢ|, ε)`, and weigh particles
//! by `s` normalised linearly (kept here as `ln s`, which normalises to the same `s / Σ s`).
//! Measured on real logs its weights separate good from bad poses by a ratio of only
//! about 1.15, which is why it is not the default.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::particles::Particles;
use crate::core::rng::CHUNK;
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::ray_march::RayMarcher;
use crate::mapping::{GridGeometry, OccupancyGrid};
use crate::sensor::scan_points::ScanPoints;

/// Parameters of the likelihood-field model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LikelihoodFieldConfig {
    /// Std of the endpoint error, m. Default 0.05 (one cell): the real RPLidar on a
    /// 5 cm map fits walls cell for cell.
    pub sigma_m: f64,
    /// Weight of the Gaussian term. Default 0.9.
    pub z_hit: f64,
    /// Floor that keeps one unexplained beam (a person, a new obstacle) from vetoing a
    /// pose. Default 0.1.
    pub z_rand: f64,
    /// Distances are cut here, m; beyond it every endpoint scores the floor. Default 0.5.
    pub max_distance_m: f64,
    /// Cells with log odds above this count as obstacles. Default 0.
    pub occupied_threshold: i8,
    /// Each beam's log likelihood is multiplied by this (a temperature): neighbouring
    /// beams of one scan err together, so 1 (independent beams) overstates what a scan
    /// knows. Default 1.
    pub beam_weight: f64,
}

impl Default for LikelihoodFieldConfig {
    fn default() -> Self {
        Self {
            sigma_m: 0.05,
            z_hit: 0.9,
            z_rand: 0.1,
            max_distance_m: 0.5,
            occupied_threshold: 0,
            beam_weight: 1.0,
        }
    }
}

/// Parameters of the report's ray-cast model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportModelConfig {
    /// Smallest error a beam's score divides by, m (the report leaves 0 undefined).
    /// Default 0.001.
    pub min_error_m: f64,
    /// Cells with log odds above this stop a ray. Default 0.
    pub occupied_threshold: i8,
}

impl Default for ReportModelConfig {
    fn default() -> Self {
        Self {
            min_error_m: 0.001,
            occupied_threshold: 0,
        }
    }
}

/// Which sensor model weighs the particles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum SensorModelConfig {
    /// Gaussian likelihood field on the distance to the nearest obstacle (default).
    LikelihoodField(LikelihoodFieldConfig),
    /// The report's Algorithm 2: sum of 1/|cast - measured| over ray casts.
    Report(ReportModelConfig),
}

impl Default for SensorModelConfig {
    fn default() -> Self {
        Self::LikelihoodField(LikelihoodFieldConfig::default())
    }
}

impl SensorModelConfig {
    /// Cells with log odds above this are the obstacles the model is built from: a
    /// [`SensorModel`] depends on the map only through the set of such cells.
    pub fn occupied_threshold(&self) -> i8 {
        match self {
            Self::LikelihoodField(c) => c.occupied_threshold,
            Self::Report(c) => c.occupied_threshold,
        }
    }

    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        match self {
            Self::LikelihoodField(c) => {
                if !(c.sigma_m > 0.0) {
                    return Err("sigma_m must be > 0".into());
                }
                if !(c.z_hit > 0.0 && c.z_rand >= 0.0) {
                    return Err("z_hit must be > 0 and z_rand >= 0".into());
                }
                if !(c.max_distance_m > 0.0) {
                    return Err("max_distance_m must be > 0".into());
                }
                if !(c.beam_weight > 0.0 && c.beam_weight <= 1.0) {
                    return Err("beam_weight must be in (0, 1]".into());
                }
            }
            Self::Report(c) => {
                if !(c.min_error_m > 0.0) {
                    return Err("min_error_m must be > 0".into());
                }
            }
        }
        Ok(())
    }
}

/// How the likelihood field's per-beam loop runs. Both give the same bits (see
/// [`log_likelihoods_with`]); the choice exists so the scalar path stays in the code, the
/// tests and the benchmark as the reference the lanes are checked against.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LikelihoodKernel {
    /// One particle at a time, beam after beam (the reference).
    Scalar,
    /// [`LANES`] particles at a time in `wide`'s portable, safe vectors (SSE2 / AVX on
    /// x86-64, NEON on aarch64, a scalar fallback inside `wide` elsewhere) (default).
    #[default]
    Simd,
}

/// Particles weighed together by [`LikelihoodKernel::Simd`]: eight f32 lanes (`wide`'s
/// `f32x8`), one AVX register or two SSE2 / NEON registers.
pub const LANES: usize = 8;

/// A sensor model made ready for one map: the tabulated field or the ray-cast mask.
#[derive(Clone, Debug)]
pub enum SensorModel {
    /// Distances per cell and `ln p` tabulated by distance.
    LikelihoodField {
        /// Grid placement.
        geometry: GridGeometry,
        /// Distance from each cell centre to the nearest obstacle cell centre, m, cut
        /// at `max_distance_m`.
        distance_m: Vec<f32>,
        /// Per cell `k`, the four distances the bilinear interpolation from it reads,
        /// `[d(k), d(k + 1), d(k + w), d(k + w + 1)]` (0 past the grid's last row and
        /// column, which no in-bounds endpoint reads): one 16-byte load per beam in the
        /// lanes kernel instead of four scattered ones.
        corners: Vec<[f32; 4]>,
        /// `ln(z_hit exp(-e²/2σ²) + z_rand)` at `d = k / inv_step`, with
        /// `e = max(d - res/2, 0)` the distance to the obstacle cell's square.
        table: Vec<f32>,
        /// Table entries per metre.
        inv_step: f32,
        /// The value for endpoints off the grid (the value at `max_distance_m`).
        floor: f32,
    },
    /// Occupancy mask and jump table for ray casting.
    Report {
        /// Grid placement.
        geometry: GridGeometry,
        /// Exact ray casts that skip free space.
        marcher: RayMarcher,
        /// The model's parameters.
        config: ReportModelConfig,
    },
}

/// A scan made ready for one model, once per scan, so that the per-particle work is a
/// rotation in f32 and the model's own per-beam work.
#[derive(Clone, Debug)]
pub enum PreparedScan {
    /// The hit beams' endpoints in cell units (`end / meters_per_cell`).
    Field(Vec<[f32; 2]>),
    /// Per beam, in cell units: origin `(ox, oy)` and unit direction `(cos, sin)` in the
    /// robot frame, the measured range, and the cast's limit (twice the range, at least
    /// 2 m, plus 1 m: far enough that a beam past its wall still scores near 0).
    Report(Vec<[f32; 6]>),
}

impl SensorModel {
    /// Prepares the model for `map` (a distance transform for the field; a mask for the
    /// report's ray casts).
    pub fn build(config: &SensorModelConfig, map: &OccupancyGrid) -> Self {
        match *config {
            SensorModelConfig::LikelihoodField(c) => {
                let res = map.geometry.meters_per_cell;
                let cut = c.max_distance_m as f32;
                let distance_m: Vec<f32> =
                    distance_transform(&map.geometry, |i| map.cells[i] > c.occupied_threshold)
                        .into_iter()
                        .map(|d| d.min(cut))
                        .collect();
                let w = map.geometry.width;
                let at = |k: usize| distance_m.get(k).copied().unwrap_or(0.0);
                let corners = (0..distance_m.len())
                    .map(|k| [at(k), at(k + 1), at(k + w), at(k + w + 1)])
                    .collect();
                let two_s2 = 2.0 * c.sigma_m * c.sigma_m;
                // An obstacle fills its whole cell: measure to the square, not the centre.
                let f = |d: f64| {
                    let e = (d - 0.5 * res).max(0.0);
                    (c.beam_weight * (c.z_hit * (-(e * e) / two_s2).exp() + c.z_rand).ln()) as f32
                };
                let inv_step = 64.0 / res;
                let n = (c.max_distance_m * inv_step).ceil() as usize;
                let table = (0..=n)
                    .map(|k| f((k as f64 / inv_step).min(c.max_distance_m)))
                    .collect();
                Self::LikelihoodField {
                    geometry: map.geometry,
                    distance_m,
                    corners,
                    table,
                    inv_step: inv_step as f32,
                    floor: f(c.max_distance_m),
                }
            }
            SensorModelConfig::Report(c) => Self::Report {
                geometry: map.geometry,
                marcher: RayMarcher::new(&map.geometry, |i| map.cells[i] > c.occupied_threshold),
                config: c,
            },
        }
    }

    /// Log likelihood of the scan from one pose.
    pub fn log_likelihood(&self, x: f64, y: f64, theta: f64, scan: &ScanPoints) -> f64 {
        self.log_likelihood_with(x, y, theta, &self.prepare(scan))
    }

    /// The scan in the form [`Self::log_likelihood_with`] reads, made once per scan.
    pub fn prepare(&self, scan: &ScanPoints) -> PreparedScan {
        match self {
            Self::LikelihoodField { geometry: g, .. } => {
                let inv = 1.0 / g.meters_per_cell;
                PreparedScan::Field(
                    (0..scan.len())
                        .filter(|&i| scan.hit[i])
                        .map(|i| [(scan.end_x[i] * inv) as f32, (scan.end_y[i] * inv) as f32])
                        .collect(),
                )
            }
            Self::Report { geometry: g, .. } => {
                let inv = 1.0 / g.meters_per_cell;
                PreparedScan::Report(
                    (0..scan.len())
                        .map(|i| {
                            let (s, c) = scan.angle[i].sin_cos();
                            let max = scan.range[i].max(1.0) * 2.0 + 1.0;
                            [
                                (scan.origin_x[i] * inv) as f32,
                                (scan.origin_y[i] * inv) as f32,
                                c as f32,
                                s as f32,
                                (scan.range[i] * inv) as f32,
                                (max * inv) as f32,
                            ]
                        })
                        .collect(),
                )
            }
        }
    }

    /// [`Self::log_likelihood`] with the scan already [`Self::prepare`]d.
    pub fn log_likelihood_with(&self, x: f64, y: f64, theta: f64, prepared: &PreparedScan) -> f64 {
        let (s, c) = theta.sin_cos();
        match (self, prepared) {
            (Self::LikelihoodField { .. }, PreparedScan::Field(beams)) => {
                let f = self.field().expect("the likelihood field");
                f.scalar(f.pose(x, y, s, c), beams) as f64
            }
            (
                Self::Report {
                    geometry: g,
                    marcher,
                    config,
                },
                PreparedScan::Report(beams),
            ) => {
                let inv = 1.0 / g.meters_per_cell;
                // The particle in cell units (cell corners at whole numbers).
                let u0 = ((x - g.origin_x) * inv) as f32;
                let v0 = ((y - g.origin_y) * inv) as f32;
                let (c, s) = (c as f32, s as f32);
                let min_error = (config.min_error_m * inv) as f32;
                // The beam's origin and direction in the world, cast `LANES` at a time.
                const LANES: usize = 4;
                let ray = |&[ox, oy, bc, bs, _, max]: &[f32; 6]| {
                    [
                        u0 + c * ox - s * oy,
                        v0 + s * ox + c * oy,
                        c * bc - s * bs,
                        s * bc + c * bs,
                        max,
                    ]
                };
                let term = |cast: f32, b: &[f32; 6]| 1.0 / (cast - b[4]).abs().max(min_error);
                let mut score = 0.0f32;
                let mut groups = beams.chunks_exact(LANES);
                for g in &mut groups {
                    let rays: [[f32; 5]; LANES] = std::array::from_fn(|k| ray(&g[k]));
                    for (cast, b) in marcher.cast_many(&rays).into_iter().zip(g) {
                        score += term(cast, b);
                    }
                }
                for b in groups.remainder() {
                    let [u, v, dx, dy, max] = ray(b);
                    score += term(marcher.cast(u, v, dx, dy, max), b);
                }
                // Errors were measured in cells: each term is `res` times its value in
                // metres (a common factor that normalisation would remove anyway).
                ((score as f64) * inv).max(f64::MIN_POSITIVE).ln()
            }
            _ => unreachable!("a scan prepared for another sensor model"),
        }
    }
}

impl SensorModel {
    /// The likelihood field's tables, borrowed (`None` for the report's model).
    fn field(&self) -> Option<Field<'_>> {
        match self {
            Self::LikelihoodField {
                geometry,
                distance_m,
                corners,
                table,
                inv_step,
                floor,
            } => Some(Field {
                geometry,
                distance_m,
                corners,
                table,
                inv_step: *inv_step,
                floor: *floor,
            }),
            Self::Report { .. } => None,
        }
    }
}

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
struct Field<'a> {
    geometry: &'a GridGeometry,
    distance_m: &'a [f32],
    corners: &'a [[f32; 4]],
    table: &'a [f32],
    inv_step: f32,
    floor: f32,
}

impl Field<'_> {
    /// A particle's `[u₀, v₀, cos θ, sin θ]` in f32 (from f64, as both kernels take it).
    #[inline]
    fn pose(&self, x: f64, y: f64, sin: f64, cos: f64) -> [f32; 4] {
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
    fn scalar(&self, [u0, v0, c, s]: [f32; 4], beams: &[[f32; 2]]) -> f32 {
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
    fn lanes(&self, pose: &[[f32; 4]; LANES], beams: &[[f32; 2]]) -> [f32; LANES] {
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

/// Computes every particle's log likelihood into `out` with the default kernel
/// ([`LikelihoodKernel::Simd`]); see [`log_likelihoods_with`].
pub fn log_likelihoods(
    model: &SensorModel,
    particles: &Particles,
    scan: &ScanPoints,
    out: &mut Vec<f64>,
) {
    log_likelihoods_with(model, particles, scan, LikelihoodKernel::default(), out);
}

/// Computes every particle's log likelihood into `out`, in parallel over fixed chunks
/// (a pure function of each particle, so the thread count cannot change it). The
/// likelihood field runs `kernel`; both kernels give the same bits. The report's model
/// always casts its rays one particle at a time (its rays are grouped inside).
pub fn log_likelihoods_with(
    model: &SensorModel,
    particles: &Particles,
    scan: &ScanPoints,
    kernel: LikelihoodKernel,
    out: &mut Vec<f64>,
) {
    out.resize(particles.len(), 0.0);
    let prepared = model.prepare(scan);
    let Particles { x, y, theta, .. } = particles;
    let one = |i: usize| model.log_likelihood_with(x[i], y[i], theta[i], &prepared);
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(chunk, o)| {
            let base = chunk * CHUNK;
            let (field, beams) = match (kernel, model.field(), &prepared) {
                (LikelihoodKernel::Simd, Some(f), PreparedScan::Field(b)) => (f, b),
                _ => {
                    for (k, v) in o.iter_mut().enumerate() {
                        *v = one(base + k);
                    }
                    return;
                }
            };
            let done = base + (o.len() / LANES) * LANES;
            let mut groups = o.chunks_exact_mut(LANES);
            for (n, group) in groups.by_ref().enumerate() {
                let i = base + n * LANES;
                let pose = std::array::from_fn(|l| {
                    let (s, c) = theta[i + l].sin_cos();
                    field.pose(x[i + l], y[i + l], s, c)
                });
                for (v, l) in group.iter_mut().zip(field.lanes(&pose, beams)) {
                    *v = l as f64;
                }
            }
            for (k, v) in groups.into_remainder().iter_mut().enumerate() {
                *v = one(done + k);
            }
        });
}

/// Multiplies the weights by the likelihoods and normalises them (in log space, so
/// hundreds of beams cannot underflow): `wᵢ ← wᵢ exp(lᵢ - max l) / Σ`.
pub fn apply_log_likelihoods(particles: &mut Particles, log_l: &[f64]) {
    let max = log_l.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        particles.reset_weights();
        return;
    }
    let mut total = 0.0;
    for (w, l) in particles.weight.iter_mut().zip(log_l) {
        *w *= (l - max).exp();
        total += *w;
    }
    if total > 0.0 && total.is_finite() {
        particles.weight.iter_mut().for_each(|w| *w /= total);
    } else {
        particles.reset_weights();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{grid_from_rows, room_rows};
    use crate::geometry::Pose2;
    use crate::mapping::raycast::cast_ray;
    use crate::sensor::{Beam, Scan};

    /// A 3 m x 3 m room at 0.05 m with walls on its border ring.
    fn room() -> OccupancyGrid {
        // Unknown inside, and an inner wall stub so the room is not symmetric.
        let rows = room_rows(60, 60, |x, y| if x == 30 && y < 20 { '#' } else { '?' });
        grid_from_rows(&rows, (0.0, 0.0))
    }

    /// An exact scan of the room from `pose` (ray cast), 180 beams.
    fn scan_from(map: &OccupancyGrid, pose: Pose2) -> ScanPoints {
        let beams = (0..180)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 180.0;
                let r = cast_ray(&map.geometry, pose.x, pose.y, pose.theta + a, 12.0, |i| {
                    map.cells[i] > 0
                });
                Beam {
                    range_m: r as f32,
                    angle_rad: a as f32,
                    dt_s: 0.0,
                }
            })
            .collect();
        ScanPoints::new(&Scan { time_s: 0.0, beams }, 0.15, 5.0, 1, |_| {
            Pose2::default()
        })
    }

    fn true_pose_wins(config: SensorModelConfig) {
        let map = room();
        let truth = Pose2::new(1.12, 1.47, 0.3);
        let scan = scan_from(&map, truth);
        let model = SensorModel::build(&config, &map);
        let best = model.log_likelihood(truth.x, truth.y, truth.theta, &scan);
        let d = 0.1;
        let five = 5f64.to_radians();
        for (dx, dy, dth) in [
            (d, 0.0, 0.0),
            (-d, 0.0, 0.0),
            (0.0, d, 0.0),
            (0.0, -d, 0.0),
            (0.0, 0.0, five),
            (0.0, 0.0, -five),
        ] {
            let other = model.log_likelihood(truth.x + dx, truth.y + dy, truth.theta + dth, &scan);
            assert!(
                best > other,
                "{config:?}: true {best} vs displaced ({dx},{dy},{dth}) {other}"
            );
        }
    }

    #[test]
    fn likelihood_field_true_pose_outscores_displaced() {
        true_pose_wins(SensorModelConfig::default());
    }

    #[test]
    fn report_model_true_pose_outscores_displaced() {
        true_pose_wins(SensorModelConfig::Report(ReportModelConfig::default()));
    }

    #[test]
    fn likelihood_field_separates_by_far_more_than_the_report() {
        // The weight ratio between the true pose and one 0.1 m off.
        let map = room();
        let truth = Pose2::new(1.12, 1.47, 0.3);
        let scan = scan_from(&map, truth);
        let ratio = |cfg: SensorModelConfig| {
            let m = SensorModel::build(&cfg, &map);
            (m.log_likelihood(truth.x, truth.y, truth.theta, &scan)
                - m.log_likelihood(truth.x + 0.1, truth.y, truth.theta, &scan))
            .exp()
        };
        let field = ratio(SensorModelConfig::default());
        let report = ratio(SensorModelConfig::Report(ReportModelConfig::default()));
        assert!(
            field > 1e6 && field > 1000.0 * report,
            "field {field}, report {report}"
        );
    }

    #[test]
    fn likelihood_field_peaks_at_a_cell_corner_truth_not_on_a_plateau() {
        // The truth on a cell corner; an estimate a quarter cell off must score lower.
        let map = room();
        let truth = Pose2::new(1.1, 1.5, 0.0);
        let scan = scan_from(&map, truth);
        let m = SensorModel::build(&SensorModelConfig::default(), &map);
        let at =
            |dx: f64, dy: f64| m.log_likelihood(truth.x + dx, truth.y + dy, truth.theta, &scan);
        let best = at(0.0, 0.0);
        for (dx, dy) in [
            (0.0125, 0.0125),
            (-0.0125, 0.0),
            (0.0, 0.0125),
            (0.02, -0.02),
        ] {
            assert!(best > at(dx, dy), "({dx}, {dy}): {best} vs {}", at(dx, dy));
        }
    }

    #[test]
    fn simd_kernel_equals_the_scalar_kernel_bit_for_bit() {
        // Random particles, some off the grid and some half off, over random scans of
        // the room (a count that leaves a remainder after the lanes and the chunks).
        use rand::RngExt;
        let map = room();
        let model = SensorModel::build(&SensorModelConfig::default(), &map);
        let mut rng = crate::core::rng::stream(3, 0, 0, 0);
        for trial in 0..4 {
            let truth = Pose2::new(
                rng.random_range(0.3..2.7),
                rng.random_range(0.3..2.7),
                rng.random_range(-3.2..3.2),
            );
            let scan = scan_from(&map, truth);
            let n = CHUNK + 3 * LANES + 5 + trial;
            let mut p = Particles::at_pose(n, truth);
            for i in 0..n {
                p.x[i] = rng.random_range(-1.0..4.0);
                p.y[i] = rng.random_range(-1.0..4.0);
                p.theta[i] = rng.random_range(-7.0..7.0);
            }
            let (mut scalar, mut simd) = (Vec::new(), Vec::new());
            log_likelihoods_with(&model, &p, &scan, LikelihoodKernel::Scalar, &mut scalar);
            log_likelihoods_with(&model, &p, &scan, LikelihoodKernel::Simd, &mut simd);
            assert_eq!(scalar.len(), n);
            for i in 0..n {
                assert_eq!(
                    scalar[i].to_bits(),
                    simd[i].to_bits(),
                    "particle {i} at {:?}: scalar {} vs simd {}",
                    p.pose(i),
                    scalar[i],
                    simd[i]
                );
                // And the one-pose entry point is the scalar kernel.
                let one = model.log_likelihood(p.x[i], p.y[i], p.theta[i], &scan);
                assert_eq!(one.to_bits(), scalar[i].to_bits());
            }
        }
    }

    #[test]
    fn weights_normalise_in_log_space() {
        let mut p = Particles::at_pose(3, Pose2::default());
        apply_log_likelihoods(&mut p, &[-1000.0, -1001.0, -2000.0]);
        let s: f64 = p.weight.iter().sum();
        assert!((s - 1.0).abs() < 1e-12);
        assert!((p.weight[0] / p.weight[1] - std::f64::consts::E).abs() < 1e-9);
        assert!(p.weight[2] < 1e-300);
    }
}
