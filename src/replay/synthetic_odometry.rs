//! Synthetic wheel odometry for logs that carry only corrected poses (the Intel CARMEN
//! log): the true motion between consecutive poses, corrupted by noise and bias
//! proportional to the motion, then dead-reckoned from the first pose.
//!
//! Model, for each consecutive pair `a → b` of the input track:
//! 1. the motion in rotate-translate-rotate form ([`RtrMotion::between`]):
//!    `trans = |b.xy − a.xy|`, `rot1 = atan2(Δy, Δx) − a.θ`, `rot2 = Δθ − rot1`
//!    (a move below `still_threshold_m` is a pure rotation, `rot1 = 0`; a move
//!    backwards has negative `trans` and `rot1` turned by π);
//! 2. with `n1..n4 ~ N(0, 1)` drawn per step, `T = |trans|`:
//!    `trans' = trans · (1 + trans_scale_bias) + trans_noise_per_m · T · n3`,
//!    `s = rot_drift_rad_per_m · T + rot_noise_per_m_rad · T · n4` (heading slip of the
//!    step, half before and half after the translation),
//!    `rot1' = rot1 + rot_noise_per_rad · |rot1| · n1 + s/2`,
//!    `rot2' = rot2 + rot_noise_per_rad · |rot2| · n2 + s/2`;
//! 3. the odometry pose moves by them: `θ ← θ + rot1'`, `x ← x + trans' cos θ`,
//!    `y ← y + trans' sin θ`, `θ ← wrap(θ + rot2')`, starting at the first input pose.
//!
//! So a step of `T` metres has a translation error of std `trans_noise_per_m · T` (5 %
//! by default) and a heading error of std `rot_noise_per_m_rad · T` (2° per metre) plus
//! `rot_noise_per_rad` (5 %) of its turning, as the issue asks: errors proportional to
//! the motion. The random parts are independent between steps, so over `N` equal steps
//! of a distance `D` they add up to `std · D / √N`; the bias terms add up to
//! `trans_scale_bias · D` and `rot_drift_rad_per_m · D` whatever the step. Times are
//! copied from the input. Randomness: one seeded xoshiro stream
//! ([`crate::core::rng::stream`]), four normals per step.

use crate::localization::motion_model::ActionModelConfig;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::core::rng::stream;
use crate::geometry::{Pose2, StampedPose, wrap_angle};
use crate::localization::motion_model::RtrMotion;

/// The stream purpose of synthetic odometry noise (keys the random stream).
const PURPOSE: u64 = 0x0D0_5E7;

/// How wrong the synthetic odometry is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SyntheticOdometryConfig {
    /// Translation error std per metre of a step's translation. Default 0.05 (5 %).
    pub trans_noise_per_m: f64,
    /// Rotation error std per radian of each of a step's rotations. Default 0.05.
    pub rot_noise_per_rad: f64,
    /// Heading error std per metre of a step's translation, rad/m. Default 0.0349
    /// (2° per metre).
    pub rot_noise_per_m_rad: f64,
    /// Systematic fractional translation error (0.01: odometry reads 1 % long).
    /// Default 0.
    pub trans_scale_bias: f64,
    /// Systematic counter-clockwise heading drift per metre travelled, rad/m. Default 0.
    pub rot_drift_rad_per_m: f64,
    /// Moves shorter than this are pure rotations, m. Default 1e-9.
    pub still_threshold_m: f64,
}

impl Default for SyntheticOdometryConfig {
    fn default() -> Self {
        Self {
            trans_noise_per_m: 0.05,
            rot_noise_per_rad: 0.05,
            rot_noise_per_m_rad: 0.0349,
            trans_scale_bias: 0.0,
            rot_drift_rad_per_m: 0.0,
            still_threshold_m: 1e-9,
        }
    }
}

impl SyntheticOdometryConfig {
    /// No noise and no bias: the odometry reproduces the input track.
    pub fn exact() -> Self {
        Self {
            trans_noise_per_m: 0.0,
            rot_noise_per_rad: 0.0,
            rot_noise_per_m_rad: 0.0,
            ..Self::default()
        }
    }

    /// `base` with its noise set to [`ACTION_NOISE_MARGIN`] times this odometry's own
    /// (`k_rr = 2 rot_noise_per_rad`, `k_tt = 2 trans_noise_per_m`, `k_rt = 2
    /// rot_noise_per_m_rad`; `k_tr` and the floors kept): the replay knows how wrong the
    /// odometry it made is, so the filter need not guess from the MBot's defaults.
    pub fn matching_action_model(&self, base: ActionModelConfig) -> ActionModelConfig {
        ActionModelConfig {
            rot_std_per_rad: ACTION_NOISE_MARGIN * self.rot_noise_per_rad,
            rot_std_per_m: ACTION_NOISE_MARGIN * self.rot_noise_per_m_rad,
            trans_std_per_m: ACTION_NOISE_MARGIN * self.trans_noise_per_m,
            ..base
        }
    }
}

/// The action model's noise against the synthetic odometry's: twice its std, so a
/// particle's sampled step covers the true one within one std of the noise added, and
/// the sensor model, not the spread, does the narrowing.
pub const ACTION_NOISE_MARGIN: f64 = 2.0;

/// Dead-reckoned odometry along a pose track (see the module header), one pose per
/// input pose with its time, starting at the first. Same `seed`, same output.
pub fn synthesize_odometry(
    poses: &[StampedPose],
    cfg: &SyntheticOdometryConfig,
    seed: u64,
) -> Vec<StampedPose> {
    let mut rng = stream(seed, 0, PURPOSE, 0);
    let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
    let Some(first) = poses.first() else {
        return Vec::new();
    };
    let mut odo = first.pose;
    let mut out = Vec::with_capacity(poses.len());
    out.push(*first);
    for w in poses.windows(2) {
        let m = RtrMotion::between(&w[0].pose, &w[1].pose, cfg.still_threshold_m);
        let t = m.trans.abs();
        let (n1, n2, n3, n4) = (n(), n(), n(), n());
        let slip = cfg.rot_drift_rad_per_m * t + cfg.rot_noise_per_m_rad * t * n4;
        let rot1 = m.rot1 + cfg.rot_noise_per_rad * m.rot1.abs() * n1 + slip / 2.0;
        let rot2 = m.rot2 + cfg.rot_noise_per_rad * m.rot2.abs() * n2 + slip / 2.0;
        let trans = m.trans * (1.0 + cfg.trans_scale_bias) + cfg.trans_noise_per_m * t * n3;
        let heading = odo.theta + rot1;
        odo = Pose2::new(
            odo.x + trans * heading.cos(),
            odo.y + trans * heading.sin(),
            wrap_angle(heading + rot2),
        );
        out.push(StampedPose {
            t: w[1].t,
            pose: odo,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::mean_std;

    fn sp(t: f64, x: f64, y: f64, theta: f64) -> StampedPose {
        StampedPose {
            t,
            pose: Pose2::new(x, y, theta),
        }
    }

    /// A wiggly track: forwards, turning in place, backwards, across ±π.
    fn track() -> Vec<StampedPose> {
        vec![
            sp(0.0, 1.0, 2.0, 3.0),
            sp(0.1, 0.5, 2.1, -3.1),
            sp(0.2, 0.5, 2.1, 1.0),
            sp(0.3, 0.4, 1.9, 1.2),
            sp(0.4, 0.4, 1.9, 1.2),
            sp(0.5, -1.0, 0.0, -0.5),
        ]
    }

    #[test]
    fn zero_noise_reproduces_the_track() {
        let input = track();
        let out = synthesize_odometry(&input, &SyntheticOdometryConfig::exact(), 9);
        assert_eq!(out.len(), input.len());
        for (a, b) in input.iter().zip(&out) {
            assert_eq!(a.t, b.t);
            assert!(a.pose.distance(&b.pose) < 1e-9, "{a:?} {b:?}");
            assert!(wrap_angle(a.pose.theta - b.pose.theta).abs() < 1e-9);
        }
        assert!(synthesize_odometry(&[], &SyntheticOdometryConfig::default(), 1).is_empty());
    }

    #[test]
    fn same_seed_same_output_other_seed_other_output() {
        let cfg = SyntheticOdometryConfig::default();
        let a = synthesize_odometry(&track(), &cfg, 5);
        assert_eq!(a, synthesize_odometry(&track(), &cfg, 5));
        assert_ne!(a, synthesize_odometry(&track(), &cfg, 6));
        assert_eq!(a[0], track()[0]);
    }

    #[test]
    fn bias_accumulates_exactly() {
        let cfg = SyntheticOdometryConfig {
            trans_scale_bias: 0.1,
            rot_drift_rad_per_m: 0.2,
            ..SyntheticOdometryConfig::exact()
        };
        let out = synthesize_odometry(&[sp(0.0, 0.0, 0.0, 0.0), sp(1.0, 1.0, 0.0, 0.0)], &cfg, 1);
        let p = out[1].pose;
        assert!((p.x - 1.1 * 0.1f64.cos()).abs() < 1e-12);
        assert!((p.y - 1.1 * 0.1f64.sin()).abs() < 1e-12);
        assert!((p.theta - 0.2).abs() < 1e-12);
    }

    /// Sample std of `f` over many seeds.
    fn spread(poses: &[StampedPose], f: impl Fn(&Pose2) -> f64) -> f64 {
        let cfg = SyntheticOdometryConfig::default();
        let v: Vec<f64> = (0..4000)
            .map(|s| f(&synthesize_odometry(poses, &cfg, s).last().unwrap().pose))
            .collect();
        mean_std(&v).1
    }

    #[test]
    fn drift_statistics_match_the_documented_stds() {
        let close = |got: f64, want: f64| {
            assert!(
                (got / want - 1.0).abs() < 0.05,
                "std {got}, documented {want}"
            );
        };
        // One 1 m step straight ahead: 5 % along, 2°/m of heading, half of it before.
        let step = [sp(0.0, 0.0, 0.0, 0.0), sp(1.0, 1.0, 0.0, 0.0)];
        close(spread(&step, |p| p.x), 0.05);
        close(spread(&step, |p| p.theta), 0.0349);
        close(spread(&step, |p| p.y), 0.0349 / 2.0);
        // A 1 rad turn in place: 5 % of it.
        let turn = [sp(0.0, 0.0, 0.0, 0.0), sp(1.0, 0.0, 0.0, 1.0)];
        close(spread(&turn, |p| p.theta), 0.05);
        // 1 m straight in ten steps: the random parts add up to std · 1 m / √10.
        let ten: Vec<StampedPose> = (0..=10)
            .map(|i| sp(i as f64, i as f64 * 0.1, 0.0, 0.0))
            .collect();
        close(spread(&ten, |p| p.x), 0.05 / 10f64.sqrt());
        close(spread(&ten, |p| p.theta), 0.0349 / 10f64.sqrt());
    }
}
