//! The particle set, stored as structure of arrays, and what is read off it: the
//! effective sample size and the pose estimate.
//!
//! Estimate (weighted mean with a circular mean for heading):
//! `x̂ = Σ wᵢ xᵢ`, `ŷ = Σ wᵢ yᵢ`, `θ̂ = atan2(Σ wᵢ sin θᵢ, Σ wᵢ cos θᵢ)` with `Σ wᵢ = 1`.
//! Effective sample size (Kong et al. 1994): `N_eff = 1 / Σ wᵢ²`.

use rand::Rng;
use rand_distr::{Distribution, Normal};

use crate::geometry::{Pose2, wrap_angle};

/// Particles as parallel arrays (one entry per particle), weights normalised to sum 1.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// x in metres.
    pub x: Vec<f64>,
    /// y in metres.
    pub y: Vec<f64>,
    /// Heading in radians.
    pub theta: Vec<f64>,
    /// Normalised weights.
    pub weight: Vec<f64>,
}

impl Particles {
    /// `n` particles all at `pose`, equal weights.
    pub fn at_pose(n: usize, pose: Pose2) -> Self {
        Self {
            x: vec![pose.x; n],
            y: vec![pose.y; n],
            theta: vec![pose.theta; n],
            weight: vec![1.0 / n.max(1) as f64; n],
        }
    }

    /// `n` particles drawn around `pose` with the given position and heading spread.
    pub fn around_pose(
        n: usize,
        pose: Pose2,
        xy_std_m: f64,
        theta_std_rad: f64,
        rng: &mut impl Rng,
    ) -> Self {
        let mut p = Self::at_pose(n, pose);
        if xy_std_m > 0.0 || theta_std_rad > 0.0 {
            let nxy = Normal::new(0.0, xy_std_m.max(0.0)).expect("finite std");
            let nth = Normal::new(0.0, theta_std_rad.max(0.0)).expect("finite std");
            for i in 0..n {
                p.x[i] += nxy.sample(rng);
                p.y[i] += nxy.sample(rng);
                p.theta[i] = wrap_angle(p.theta[i] + nth.sample(rng));
            }
        }
        p
    }

    /// Number of particles.
    #[inline]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True when there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The pose of particle `i`.
    #[inline]
    pub fn pose(&self, i: usize) -> Pose2 {
        Pose2::new(self.x[i], self.y[i], self.theta[i])
    }

    /// Effective sample size `1 / Σ wᵢ²`.
    pub fn effective_sample_size(&self) -> f64 {
        let s: f64 = self.weight.iter().map(|w| w * w).sum();
        if s > 0.0 { 1.0 / s } else { 0.0 }
    }

    /// Weighted mean pose, circular mean for the heading.
    pub fn mean_pose(&self) -> Pose2 {
        let (mut x, mut y, mut s, mut c, mut total) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..self.len() {
            let w = self.weight[i];
            x += w * self.x[i];
            y += w * self.y[i];
            s += w * self.theta[i].sin();
            c += w * self.theta[i].cos();
            total += w;
        }
        if total <= 0.0 {
            return Pose2::default();
        }
        Pose2::new(x / total, y / total, s.atan2(c))
    }

    /// Sets all weights equal.
    pub fn reset_weights(&mut self) {
        let w = 1.0 / self.len().max(1) as f64;
        self.weight.iter_mut().for_each(|v| *v = w);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_pose_uses_circular_heading() {
        let mut p = Particles::at_pose(2, Pose2::default());
        p.x = vec![0.0, 2.0];
        p.theta = vec![3.1, -3.1];
        let m = p.mean_pose();
        assert!((m.x - 1.0).abs() < 1e-12);
        // The arithmetic mean would be 0; the circular mean is pi.
        assert!((m.theta.abs() - std::f64::consts::PI).abs() < 1e-9);
    }

    #[test]
    fn weighted_mean_and_neff() {
        let mut p = Particles::at_pose(4, Pose2::default());
        p.x = vec![0.0, 0.0, 0.0, 4.0];
        p.weight = vec![0.25; 4];
        assert!((p.effective_sample_size() - 4.0).abs() < 1e-12);
        assert!((p.mean_pose().x - 1.0).abs() < 1e-12);
        p.weight = vec![0.0, 0.0, 0.0, 1.0];
        assert!((p.effective_sample_size() - 1.0).abs() < 1e-12);
        assert!((p.mean_pose().x - 4.0).abs() < 1e-12);
    }
}
