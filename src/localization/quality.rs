//! The filter's quality figures at each weighed scan, plain functions of the particles,
//! the scan and the map.
//!
//! - effective sample size `N_eff = 1 / Σ wᵢ²` after weighing (see `particles.rs`);
//! - the *fit*: the share of the scan's hit beams whose endpoint, placed at the pose
//!   estimate, lies within `fit_distance_m` of an occupied cell of the map (distance to
//!   the cell's square);
//! - the *spread*: weighted position standard deviation `√(σx² + σy²)` and the circular
//!   heading deviation `√(-2 ln R)`, `R = |Σ wᵢ e^{iθᵢ}|`;
//! - the per-beam predictive likelihood `w_avg = (Σᵢ wᵢ p(z | xᵢ))^{1/K}` (prior weights
//!   `wᵢ`, `K` the hit beams): the K-th root keeps it in `(0, 1]` whatever the beam
//!   count, so a scan of 300 beams does not swing it by e^±20 from one scan to the next.
//!

use serde::Serialize;

use super::particles::Particles;
use crate::core::LocalizationState;
use crate::geometry::Pose2;
use crate::mapping::GridGeometry;
use crate::sensor::scan_points::ScanPoints;

/// The filter's figures at one weighed scan (a row of `localization.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FilterQuality {
    /// Time of the scan, s.
    pub time_s: f64,
    /// State after this scan.
    pub state: LocalizationState,
    /// Particles after resampling.
    pub particles: usize,
    /// Effective sample size after weighing.
    pub neff: f64,
    /// Share of hit beams within `fit_distance_m` of an obstacle at the estimate.
    pub fit: f64,
    /// Weighted position spread, m.
    pub spread_m: f64,
    /// Circular heading spread, rad.
    pub spread_rad: f64,
    /// `ln w_avg`, the per-beam log predictive likelihood.
    pub log_likelihood_per_beam: f64,
    /// Augmented MCL's long-term average.
    pub w_slow: f64,
    /// Augmented MCL's short-term average.
    pub w_fast: f64,
    /// Injection probability used at this scan's resampling.
    pub injection_probability: f64,
    /// Particles injected at this scan's resampling (and added by a re-seed).
    pub injected: usize,
    /// True when the set was resampled.
    pub resampled: bool,
}

/// `ln w_avg` of a scan: `(1/K) ln Σᵢ wᵢ exp(lᵢ)` with `lᵢ` the particles' log
/// likelihoods, `wᵢ` their weights before this scan (log-sum-exp, so nothing
/// underflows). `None` without beams or particles.
pub fn log_per_beam_likelihood(weights: &[f64], log_l: &[f64], beams: usize) -> Option<f64> {
    let max = log_l.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if beams == 0 || !max.is_finite() {
        return None;
    }
    let total: f64 = weights
        .iter()
        .zip(log_l)
        .map(|(w, l)| w * (l - max).exp())
        .sum();
    let wsum: f64 = weights.iter().sum();
    (total > 0.0 && wsum > 0.0).then(|| (max + (total / wsum).ln()) / beams as f64)
}

/// Weighted position spread `√(σx² + σy²)` (m) and circular heading spread (rad).
pub fn spread(p: &Particles) -> (f64, f64) {
    let m = p.mean_pose();
    let (mut vxy, mut s, mut c, mut total) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let w = p.weight[i];
        vxy += w * ((p.x[i] - m.x).powi(2) + (p.y[i] - m.y).powi(2));
        s += w * p.theta[i].sin();
        c += w * p.theta[i].cos();
        total += w;
    }
    if !(total > 0.0) {
        return (f64::INFINITY, f64::INFINITY);
    }
    let r = (s.hypot(c) / total).clamp(1e-300, 1.0);
    ((vxy / total).sqrt(), (-2.0 * r.ln()).sqrt())
}

/// Share of the hit beams of `scan` whose endpoint at `pose` is within `fit_m` of an
/// obstacle, given `distance_m` (per cell, to the nearest occupied cell centre) on
/// `geometry`. Endpoints off the map do not fit. `None` without hit beams.
pub fn scan_fit(
    geometry: &GridGeometry,
    distance_m: &[f32],
    pose: &Pose2,
    scan: &ScanPoints,
    fit_m: f64,
) -> Option<f64> {
    let (s, c) = pose.theta.sin_cos();
    // Distance to the cell's square, not its centre: half a cell less.
    let limit = fit_m + 0.5 * geometry.meters_per_cell;
    let (mut hits, mut fits) = (0usize, 0usize);
    for i in (0..scan.len()).filter(|&i| scan.hit[i]) {
        hits += 1;
        let x = pose.x + c * scan.end_x[i] - s * scan.end_y[i];
        let y = pose.y + s * scan.end_x[i] + c * scan.end_y[i];
        if let Some(k) = geometry.index(geometry.cell_of(x, y))
            && (distance_m[k] as f64) <= limit
        {
            fits += 1;
        }
    }
    (hits > 0).then(|| fits as f64 / hits as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{draw, grid_from_rows};
    use crate::mapping::distance_grid::distance_transform;

    #[test]
    fn per_beam_likelihood_is_the_kth_root_of_the_weighted_mean() {
        // Two particles, equal weights, likelihoods e^-10 and e^-20 over 10 beams.
        let l = log_per_beam_likelihood(&[0.5, 0.5], &[-10.0, -20.0], 10).unwrap();
        let want = (0.5 * ((-10f64).exp() + (-20f64).exp())).ln() / 10.0;
        assert!((l - want).abs() < 1e-12);
        // Far below f64's range still works.
        let deep = log_per_beam_likelihood(&[1.0], &[-5000.0], 500).unwrap();
        assert!((deep + 10.0).abs() < 1e-9);
        assert!(log_per_beam_likelihood(&[1.0], &[-1.0], 0).is_none());
    }

    #[test]
    fn spread_of_a_point_cloud_and_a_ring() {
        let mut p = Particles::at_pose(4, Pose2::new(1.0, 1.0, 0.5));
        assert_eq!(spread(&p).0, 0.0);
        assert!(spread(&p).1 < 1e-6);
        p.x = vec![0.0, 2.0, 1.0, 1.0];
        p.y = vec![1.0, 1.0, 0.0, 2.0];
        use std::f64::consts::{FRAC_PI_2, PI};
        p.theta = vec![0.0, FRAC_PI_2, PI, -FRAC_PI_2];
        let (m, h) = spread(&p);
        assert!((m - 1.0).abs() < 1e-12, "{m}");
        assert!(h > 5.0, "uniform headings spread {h}");
    }

    #[test]
    fn fit_counts_endpoints_near_walls() {
        // A wall along x = 1 (cells x = 20 of 0.05 m); beams from the origin.
        let m = grid_from_rows(
            &draw(40, 40, |x, _| if x == 20 { '#' } else { '?' }),
            (0.0, -1.0),
        );
        let g = m.geometry;
        let d = distance_transform(&g, |i| m.cells[i] > 0);
        let scan = ScanPoints {
            origin_x: vec![0.0; 4],
            origin_y: vec![0.0; 4],
            angle: vec![0.0; 4],
            range: vec![1.0, 0.5, 1.02, 3.0],
            end_x: vec![1.0, 0.5, 1.02, 3.0],
            end_y: vec![0.1, 0.0, -0.2, 0.0],
            hit: vec![true, true, true, false],
        };
        let at = Pose2::new(0.0, 0.0, 0.0);
        let f = scan_fit(&g, &d, &at, &scan, 0.1).unwrap();
        assert!((f - 2.0 / 3.0).abs() < 1e-12, "{f}");
        // Turned 90°, nothing fits.
        let turned = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        assert_eq!(scan_fit(&g, &d, &turned, &scan, 0.1), Some(0.0));
    }
}
