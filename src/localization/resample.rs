//! Low-variance (systematic) resampling (Probabilistic Robotics, table 4.4).
//!
//! One uniform draw `r ∈ [0, 1/N)`; particle `m` of the new set copies the particle `i`
//! whose cumulative weight first reaches `r + m/N`. Each particle is copied
//! `⌊N wᵢ⌋` or `⌈N wᵢ⌉` times, with less variance than N independent draws, and the
//! pass is one sequential sweep in a fixed order.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use super::particles::Particles;

/// When to resample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ResamplePolicy {
    /// Every scan (the course code and the report).
    Always,
    /// When the effective sample size falls below this fraction of the particle count
    /// (Doucet et al.); weights carry over between scans otherwise.
    BelowEffectiveFraction(f64),
}

impl Default for ResamplePolicy {
    /// Default `BelowEffectiveFraction(0.5)`: resampling less often keeps diversity.
    fn default() -> Self {
        Self::BelowEffectiveFraction(0.5)
    }
}

impl ResamplePolicy {
    /// True when `particles` should be resampled now.
    pub fn should_resample(&self, particles: &Particles) -> bool {
        match *self {
            Self::Always => true,
            Self::BelowEffectiveFraction(f) => {
                particles.effective_sample_size() < f * particles.len() as f64
            }
        }
    }
}

/// Indices of the particles the low-variance sampler copies, `n` of them, given
/// normalised `weights`; written into `out`.
pub fn low_variance_indices(weights: &[f64], n: usize, rng: &mut impl Rng, out: &mut Vec<usize>) {
    out.clear();
    if weights.is_empty() || n == 0 {
        return;
    }
    let step = 1.0 / n as f64;
    let r: f64 = rng.random::<f64>() * step;
    let mut c = weights[0];
    let mut i = 0;
    for m in 0..n {
        let u = r + m as f64 * step;
        while u > c && i + 1 < weights.len() {
            i += 1;
            c += weights[i];
        }
        out.push(i);
    }
}

/// Resamples `particles` in place (equal weights afterwards), using `scratch` buffers.
pub fn resample(
    particles: &mut Particles,
    rng: &mut impl Rng,
    indices: &mut Vec<usize>,
    scratch: &mut Particles,
) {
    let n = particles.len();
    resample_to(particles, n, rng, indices, scratch);
}

/// Resamples `particles` in place to `n` particles (equal weights afterwards).
pub fn resample_to(
    particles: &mut Particles,
    n: usize,
    rng: &mut impl Rng,
    indices: &mut Vec<usize>,
    scratch: &mut Particles,
) {
    low_variance_indices(&particles.weight, n, rng, indices);
    scratch.x.clear();
    scratch.y.clear();
    scratch.theta.clear();
    for &i in indices.iter() {
        scratch.x.push(particles.x[i]);
        scratch.y.push(particles.y[i]);
        scratch.theta.push(particles.theta[i]);
    }
    scratch.weight.resize(n, 0.0);
    std::mem::swap(&mut particles.x, &mut scratch.x);
    std::mem::swap(&mut particles.y, &mut scratch.y);
    std::mem::swap(&mut particles.theta, &mut scratch.theta);
    std::mem::swap(&mut particles.weight, &mut scratch.weight);
    particles.reset_weights();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::seeded;

    #[test]
    fn counts_are_proportional_to_weights() {
        let w = [0.5, 0.25, 0.125, 0.125, 0.0];
        let mut rng = seeded(9);
        let mut idx = Vec::new();
        for _ in 0..50 {
            low_variance_indices(&w, 1000, &mut rng, &mut idx);
            let mut counts = [0usize; 5];
            idx.iter().for_each(|&i| counts[i] += 1);
            // Low variance: each count is floor or ceil of N w.
            for (c, wi) in counts.iter().zip(w) {
                let e = 1000.0 * wi;
                assert!((*c as f64 - e).abs() <= 1.0, "{counts:?}");
            }
            assert_eq!(counts[4], 0, "a zero-weight particle is never copied");
        }
    }

    #[test]
    fn resample_copies_poses_and_equalises_weights() {
        let mut p = Particles::at_pose(4, Default::default());
        p.x = vec![0.0, 1.0, 2.0, 3.0];
        p.weight = vec![0.0, 0.0, 1.0, 0.0];
        let mut rng = seeded(1);
        resample(&mut p, &mut rng, &mut Vec::new(), &mut Particles::default());
        assert_eq!(p.x, vec![2.0; 4]);
        assert_eq!(p.weight, vec![0.25; 4]);
    }

    #[test]
    fn policy() {
        let mut p = Particles::at_pose(10, Default::default());
        assert!(ResamplePolicy::Always.should_resample(&p));
        assert!(!ResamplePolicy::BelowEffectiveFraction(0.5).should_resample(&p));
        p.weight = vec![0.0; 10];
        p.weight[0] = 1.0;
        assert!(ResamplePolicy::BelowEffectiveFraction(0.5).should_resample(&p));
    }
}
