//! Adaptive particle count by KLD sampling (Fox, "Adapting the sample size in particle
//! filters through KLD-sampling", IJRR 2003).
//!
//! With the particles put into bins of `bin_xy_m × bin_xy_m × bin_theta_rad` and `k` the
//! number of bins holding at least one particle, the number of samples such that the
//! Kullback-Leibler distance between the sample-based and the true (binned) posterior is
//! below `ε` with probability `1 − δ` is (Wilson-Hilferty approximation of the χ²
//! quantile, `z` the upper `1 − δ` quantile of the standard normal):
//!
//! `n = (k − 1) / (2ε) · (1 − 2 / (9(k − 1)) + √(2 / (9(k − 1))) · z)³`,
//!
//! clamped to `[min_particles, max_particles]`. Fox draws samples one at a time until
//! `n` exceeds the bound of the bins filled so far; here, so that the low-variance
//! resampler can be kept, `k` counts the bins that a low-variance resample of
//! `max_particles` would fill (the posterior's support at the finest count allowed), and
//! the set is then resampled to `n`. Bins default to 0.2 m and 10°: finer than the
//! arenas' features, coarse enough that a tracking cloud (a few cm) fills a handful.

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

use super::particles::Particles;

/// KLD sampling's parameters. Off by default (the count stays `filter.particles`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KldConfig {
    /// Adapt the particle count. Default false.
    pub enabled: bool,
    /// Fewest particles. Default 300.
    pub min_particles: usize,
    /// Most particles. Default 20000.
    pub max_particles: usize,
    /// Position bin side, m. Default 0.2.
    pub bin_xy_m: f64,
    /// Heading bin, rad. Default 10° (0.1745).
    pub bin_theta_rad: f64,
    /// KL distance bound ε. Default 0.05.
    pub epsilon: f64,
    /// Upper `1 − δ` normal quantile. Default 2.326 (δ = 0.01).
    pub z_quantile: f64,
}

impl Default for KldConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            min_particles: 300,
            max_particles: 20_000,
            bin_xy_m: 0.2,
            bin_theta_rad: 10f64.to_radians(),
            epsilon: 0.05,
            z_quantile: 2.326,
        }
    }
}

impl KldConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.min_particles >= 1 && self.max_particles >= self.min_particles) {
            return Err("min_particles must be >= 1 and <= max_particles".into());
        }
        crate::core::config_file::require_positive(&[
            ("bin_xy_m", self.bin_xy_m),
            ("bin_theta_rad", self.bin_theta_rad),
            ("epsilon", self.epsilon),
            ("z_quantile", self.z_quantile),
        ])
    }

    /// Fox's bound for `k` filled bins, clamped to the configured range.
    pub fn bound(&self, k: usize) -> usize {
        let n = if k <= 1 {
            0.0
        } else {
            let k1 = (k - 1) as f64;
            let a = 2.0 / (9.0 * k1);
            k1 / (2.0 * self.epsilon) * (1.0 - a + a.sqrt() * self.z_quantile).powi(3)
        };
        (n.ceil() as usize).clamp(self.min_particles, self.max_particles)
    }

    /// The number of distinct bins holding the particles `indices` of `p`.
    pub fn filled_bins(&self, p: &Particles, indices: &[usize]) -> usize {
        // Resampling's indices repeat in runs (up to 20,000 for a few hundred
        // particles): a repeat of the previous index adds no bin, so skip it.
        let mut last = None;
        let bins: BTreeSet<(i64, i64, i64)> = indices
            .iter()
            .filter(|&&i| last.replace(i) != Some(i))
            .map(|&i| {
                (
                    (p.x[i] / self.bin_xy_m).floor() as i64,
                    (p.y[i] / self.bin_xy_m).floor() as i64,
                    (p.theta[i] / self.bin_theta_rad).floor() as i64,
                )
            })
            .collect();
        bins.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn bound_matches_fox_and_is_clamped() {
        let c = KldConfig {
            min_particles: 1,
            max_particles: 1_000_000,
            ..Default::default()
        };
        // k = 2: (1 / 0.1) (1 - 2/9 + sqrt(2/9) 2.326)^3 = 10 * 1.8747^3 = 65.9 -> 66.
        assert_eq!(c.bound(2), 66);
        // Grows about linearly in k: k = 101 -> 1000 (1 - 0.0022 + 0.0471 * 2.326)^3 = 1358.2.
        let n = c.bound(101);
        assert!((1355..1365).contains(&n), "{n}");
        assert_eq!(KldConfig::default().bound(1), 300);
        assert_eq!(KldConfig::default().bound(1_000_000), 20_000);
    }

    #[test]
    fn bins_count_distinct_cells_of_position_and_heading() {
        let c = KldConfig::default();
        let mut p = Particles::at_pose(4, Pose2::new(0.05, 0.05, 0.01));
        p.x[1] = 0.15; // same 0.2 m bin
        p.x[2] = 0.25; // next bin
        p.theta[3] = 0.2; // next heading bin
        assert_eq!(c.filled_bins(&p, &[0, 1]), 1);
        assert_eq!(c.filled_bins(&p, &[0, 1, 2, 3]), 3);
    }
}
