//! The course report's ray-cast sensor model (its Algorithm 2), for one particle:
//! cast each beam from the particle to the first occupied cell and score
//!
//! `s = Σᵢ 1 / max(|castᵢ - rᵢ|, ε)`,
//!
//! kept as `ln s` (the weights `s / Σ s` the report normalises to are the same). The casts
//! skip free space ([`RayMarcher`]); [`LikelihoodKernel::Simd`] casts eight beams at once
//! ([`RayMarcher::cast_lanes`]), [`LikelihoodKernel::Scalar`] four in flight one step at
//! a time ([`RayMarcher::cast_many`]). Both give every cast to the bit and sum the terms
//! in beam order, so the score is the same.

use serde::{Deserialize, Serialize};

use wide::f32x8;

use super::field_kernel::LikelihoodKernel;
use crate::mapping::GridGeometry;
use crate::mapping::ray_lanes::RAY_LANES;
use crate::mapping::ray_march::RayMarcher;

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

/// `ln s` of the beams (prepared as [`PreparedScan::Report`](super::sensor_model::PreparedScan))
/// from the pose `[x, y, sin θ, cos θ]`.
pub(super) fn report_log_likelihood(
    g: &GridGeometry,
    marcher: &RayMarcher,
    config: &ReportModelConfig,
    [x, y, s, c]: [f64; 4],
    beams: &[[f32; 6]],
    columns: &[[[f32; RAY_LANES]; 6]],
    kernel: LikelihoodKernel,
) -> f64 {
    let inv = 1.0 / g.meters_per_cell;
    // The particle in cell units (cell corners at whole numbers).
    let u0 = ((x - g.origin_x) * inv) as f32;
    let v0 = ((y - g.origin_y) * inv) as f32;
    let (c, s) = (c as f32, s as f32);
    let min_error = (config.min_error_m * inv) as f32;
    // The beam's origin and direction in the world.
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
    // Whole groups by the kernel, the rest one ray at a time; terms in beam order.
    let whole = match kernel {
        LikelihoodKernel::Simd => {
            // The same f32 operations as `ray` and `term`, eight beams a column.
            let v = f32x8::splat;
            let (u0, v0, c, s, min_error) = (v(u0), v(v0), v(c), v(s), v(min_error));
            for (k, [ox, oy, bc, bs, range, max]) in columns.iter().enumerate() {
                let f = |a: &[f32; RAY_LANES]| f32x8::from_array(*a);
                let (ox, oy, bc, bs) = (f(ox), f(oy), f(bc), f(bs));
                let cast = marcher.cast_columns(
                    u0 + c * ox - s * oy,
                    v0 + s * ox + c * oy,
                    c * bc - s * bs,
                    s * bc + c * bs,
                    f(max),
                );
                let terms = (f32x8::ONE / (cast - f(range)).abs().max(min_error)).to_array();
                let n = (beams.len() - k * RAY_LANES).min(RAY_LANES);
                for t in &terms[..n] {
                    score += t;
                }
            }
            beams.len()
        }
        LikelihoodKernel::Scalar => {
            let mut groups = beams.chunks_exact(IN_FLIGHT);
            for g in &mut groups {
                let casts = marcher.cast_many::<IN_FLIGHT>(&std::array::from_fn(|k| ray(&g[k])));
                for (cast, b) in casts.into_iter().zip(g) {
                    score += term(cast, b);
                }
            }
            beams.len() - groups.remainder().len()
        }
    };
    for b in &beams[whole..] {
        let [u, v, dx, dy, max] = ray(b);
        score += term(marcher.cast(u, v, dx, dy, max), b);
    }
    // Errors were measured in cells: each term is `res` times its value in
    // metres (a common factor that normalisation would remove anyway).
    ((score as f64) * inv).max(f64::MIN_POSITIVE).ln()
}

/// The beams `[ox, oy, cos, sin, range, max]` in columns of [`RAY_LANES`] for the lanes
/// kernel, once per scan; the last column is padded with beams that start off the grid
/// (NaN), which end at once and whose terms are not added.
pub(super) fn beam_columns(beams: &[[f32; 6]]) -> Vec<[[f32; RAY_LANES]; 6]> {
    beams
        .chunks(RAY_LANES)
        .map(|g| {
            std::array::from_fn(|j| std::array::from_fn(|l| g.get(l).map_or(f32::NAN, |b| b[j])))
        })
        .collect()
}

/// Rays the scalar kernel keeps in flight, one step of each in turn.
const IN_FLIGHT: usize = 4;
