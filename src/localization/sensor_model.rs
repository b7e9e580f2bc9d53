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

use super::field_kernel::Field;
pub use super::field_kernel::{LANES, LikelihoodKernel};
use super::particles::Particles;
pub use super::report_model::ReportModelConfig;
use super::report_model::{beam_columns, report_log_likelihood};
use crate::core::rng::CHUNK;
use crate::mapping::distance_grid::distance_transform;
use crate::mapping::ray_lanes::RAY_LANES;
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
    /// Cells with log odds above this count as obstacles. Default 3, one hit's worth
    /// (`hit_log_odds`): in SLAM a cell that a single scan's endpoints marked, at a pose
    /// that may be a little off, is not yet a wall the next scans are matched to; a
    /// second hit confirms it. Matched to its own fresh marks the estimate lags a turn
    /// and the map rotates with it (measured on the generated arenas: 0.8° off after the
    /// first turn in place). On a saved map the cells at 1-3 are mostly stray single
    /// hits; leaving them out, localization on the drive-square log's staff map measured
    /// 0.0371 m mean error against 0.0402 m. With scans seconds apart (the Intel lab) a
    /// wall ahead is seen once before it must be matched: set it to 0 there.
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
            occupied_threshold: 3,
            beam_weight: 1.0,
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
    /// 2 m, plus 1 m: far enough that a beam past its wall still scores near 0); and the
    /// same in columns of eight for the lanes kernel.
    Report(Vec<[f32; 6]>, Vec<[[f32; RAY_LANES]; 6]>),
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
                let beams: Vec<[f32; 6]> = (0..scan.len())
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
                    .collect();
                let columns = beam_columns(&beams);
                PreparedScan::Report(beams, columns)
            }
        }
    }

    /// [`Self::log_likelihood`] with the scan already [`Self::prepare`]d, by the
    /// reference kernel ([`LikelihoodKernel::Scalar`]).
    pub fn log_likelihood_with(&self, x: f64, y: f64, theta: f64, prepared: &PreparedScan) -> f64 {
        self.log_likelihood_by(x, y, theta, prepared, LikelihoodKernel::Scalar)
    }

    /// One pose's log likelihood by `kernel`: the field's scalar kernel (its lanes take
    /// eight particles, see [`log_likelihoods_with`]), or the report's ray casts one at a
    /// time or eight at a time. Every kernel gives the same bits.
    fn log_likelihood_by(
        &self,
        x: f64,
        y: f64,
        theta: f64,
        prepared: &PreparedScan,
        kernel: LikelihoodKernel,
    ) -> f64 {
        let (s, c) = theta.sin_cos();
        match (self, prepared) {
            (Self::LikelihoodField { .. }, PreparedScan::Field(beams)) => {
                let f = self.field().expect("the likelihood field");
                f.scalar(f.pose(x, y, s, c), beams) as f64
            }
            (
                Self::Report {
                    geometry,
                    marcher,
                    config,
                },
                PreparedScan::Report(beams, columns),
            ) => report_log_likelihood(
                geometry,
                marcher,
                config,
                [x, y, s, c],
                beams,
                columns,
                kernel,
            ),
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
/// model runs `kernel`; both kernels give the same bits. The report's model weighs one
/// particle at a time either way, its rays cast together inside (eight lanes by
/// [`LikelihoodKernel::Simd`]).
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
    let one = |i: usize| model.log_likelihood_by(x[i], y[i], theta[i], &prepared, kernel);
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
        let configs = [
            SensorModelConfig::default(),
            SensorModelConfig::Report(ReportModelConfig::default()),
        ];
        let mut rng = crate::core::rng::stream(3, 0, 0, 0);
        for trial in 0..8 {
            // The field's particle lanes, then the report's ray lanes.
            let model = SensorModel::build(&configs[trial % 2], &map);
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
