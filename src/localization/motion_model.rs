//! The odometry action model: rotate, translate, rotate (Probabilistic Robotics,
//! table 5.6, `sample_motion_model_odometry`), with noise standard deviations
//! proportional to the motion.
//!
//! Between odometry poses `a` and `b`:
//! `δtrans = |b - a|`, `δrot1 = atan2(b.y - a.y, b.x - a.x) - a.θ`, `δrot2 = b.θ - a.θ - δrot1`
//! (driving backwards flips `δtrans` and turns `δrot1` by π; a pure turn has `δrot1 = 0`).
//! Each particle moves by noisy copies
//! `δ̂rot1 = δrot1 + N(0, σr1)`, `δ̂trans = δtrans + N(0, σt)`, `δ̂rot2 = δrot2 + N(0, σr2)` with
//! `σr1 = max(k_rr |δrot1| + k_rt |δtrans|, σr_min)`,
//! `σt  = max(k_tt |δtrans| + k_tr (|δrot1| + |δrot2|), σt_min)`,
//! `σr2 = max(k_rr |δrot2| + k_rt |δtrans|, σr_min)`.
//! No motion moves no particle and adds no spread.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::particles::Particles;
use crate::core::rng::{CHUNK, stream};
use crate::geometry::{Pose2, wrap_angle};

/// Noise of the action model. The defaults cover real MBot odometry, whose heading
/// drifts 5-10° per 90° turn; [`ActionModelConfig::report`] gives the report's values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionModelConfig {
    /// Rotation std per radian of rotation (`k_rr`). Default 0.3 (the report: 0.01): the
    /// course log's odometry errs 2-15° per 90° turn, and jumps within a fast turn.
    pub rot_std_per_rad: f64,
    /// Rotation std per metre of translation (`k_rt`), rad/m. Default 0.1 (report: 0).
    pub rot_std_per_m: f64,
    /// Translation std per metre of translation (`k_tt`). Default 0.2 (report: 0.05).
    pub trans_std_per_m: f64,
    /// Translation std per radian of rotation (`k_tr`), m/rad. Default 0.01 (report: 0).
    pub trans_std_per_rad: f64,
    /// Smallest rotation std once the robot moved, rad. Default 0.002 (report: 0).
    pub min_rot_std_rad: f64,
    /// Smallest translation std once the robot moved, m. Default 0.001 (report: 0).
    pub min_trans_std_m: f64,
    /// Motion below this (in metres, and in radians of turn) counts as none. Default 1e-4.
    pub still_threshold: f64,
}

impl Default for ActionModelConfig {
    fn default() -> Self {
        Self {
            rot_std_per_rad: 0.3,
            rot_std_per_m: 0.1,
            trans_std_per_m: 0.2,
            trans_std_per_rad: 0.01,
            min_rot_std_rad: 0.002,
            min_trans_std_m: 0.001,
            still_threshold: 1e-4,
        }
    }
}

impl ActionModelConfig {
    /// The report's Table II: std factors 0.01 (rotation) and 0.05 (translation).
    pub fn report() -> Self {
        Self {
            rot_std_per_rad: 0.01,
            rot_std_per_m: 0.0,
            trans_std_per_m: 0.05,
            trans_std_per_rad: 0.0,
            min_rot_std_rad: 0.0,
            min_trans_std_m: 0.0,
            still_threshold: 1e-4,
        }
    }

    /// Checks every value is finite and not negative; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        crate::core::config_file::require_non_negative(&[
            ("rot_std_per_rad", self.rot_std_per_rad),
            ("rot_std_per_m", self.rot_std_per_m),
            ("trans_std_per_m", self.trans_std_per_m),
            ("trans_std_per_rad", self.trans_std_per_rad),
            ("min_rot_std_rad", self.min_rot_std_rad),
            ("min_trans_std_m", self.min_trans_std_m),
            ("still_threshold", self.still_threshold),
        ])
    }
}

/// An odometry increment split into rotate, translate, rotate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RtrMotion {
    /// First rotation, rad.
    pub rot1: f64,
    /// Signed translation, m (negative when driving backwards).
    pub trans: f64,
    /// Second rotation, rad.
    pub rot2: f64,
}

impl RtrMotion {
    /// The increment from odometry pose `a` to `b`.
    pub fn between(a: &Pose2, b: &Pose2, still_threshold: f64) -> Self {
        let (dx, dy) = (b.x - a.x, b.y - a.y);
        let dtheta = wrap_angle(b.theta - a.theta);
        let trans = dx.hypot(dy);
        if trans < still_threshold {
            return Self {
                rot1: 0.0,
                trans: 0.0,
                rot2: dtheta,
            };
        }
        let mut rot1 = wrap_angle(dy.atan2(dx) - a.theta);
        let mut trans = trans;
        if rot1.abs() > std::f64::consts::FRAC_PI_2 {
            // Driving backwards: face the other way and translate negatively.
            rot1 = wrap_angle(rot1 - std::f64::consts::PI);
            trans = -trans;
        }
        Self {
            rot1,
            trans,
            rot2: wrap_angle(dtheta - rot1),
        }
    }

    /// True when the increment is below the threshold in translation and rotation.
    pub fn is_still(&self, still_threshold: f64) -> bool {
        self.trans.abs() < still_threshold && (self.rot1 + self.rot2).abs() < still_threshold
    }
}

/// The three standard deviations for a motion.
fn stds(m: &RtrMotion, c: &ActionModelConfig) -> (f64, f64, f64) {
    let t = m.trans.abs();
    let r1 = (c.rot_std_per_rad * m.rot1.abs() + c.rot_std_per_m * t).max(c.min_rot_std_rad);
    let tr = (c.trans_std_per_m * t + c.trans_std_per_rad * (m.rot1.abs() + m.rot2.abs()))
        .max(c.min_trans_std_m);
    let r2 = (c.rot_std_per_rad * m.rot2.abs() + c.rot_std_per_m * t).max(c.min_rot_std_rad);
    (r1, tr, r2)
}

/// Moves one pose by a noisy copy of the motion.
#[inline]
fn apply(
    x: &mut f64,
    y: &mut f64,
    th: &mut f64,
    m: &RtrMotion,
    s: (f64, f64, f64),
    rng: &mut impl Rng,
) {
    let n = |rng: &mut _| -> f64 { StandardNormal.sample(rng) };
    let rot1 = m.rot1 + s.0 * n(rng);
    let trans = m.trans + s.1 * n(rng);
    let rot2 = m.rot2 + s.2 * n(rng);
    let heading = *th + rot1;
    *x += trans * heading.cos();
    *y += trans * heading.sin();
    *th = wrap_angle(heading + rot2);
}

/// Moves every particle by the odometry increment `from → to`, in parallel over fixed
/// chunks whose random streams are keyed by (`seed`, `tick`, chunk): the result does not
/// depend on the number of threads. Returns false (and changes nothing) for no motion.
pub fn predict(
    particles: &mut Particles,
    from: &Pose2,
    to: &Pose2,
    cfg: &ActionModelConfig,
    seed: u64,
    tick: u64,
) -> bool {
    let m = RtrMotion::between(from, to, cfg.still_threshold);
    if m.is_still(cfg.still_threshold) {
        return false;
    }
    let s = stds(&m, cfg);
    let Particles { x, y, theta, .. } = particles;
    x.par_chunks_mut(CHUNK)
        .zip(y.par_chunks_mut(CHUNK))
        .zip(theta.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(chunk, ((xs, ys), ths))| {
            let mut rng = stream(seed, tick, 1, chunk as u64);
            for i in 0..xs.len() {
                apply(&mut xs[i], &mut ys[i], &mut ths[i], &m, s, &mut rng);
            }
        });
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::mean_std as stats;

    #[test]
    fn rtr_decomposition() {
        let a = Pose2::new(1.0, 1.0, 0.0);
        let b = Pose2::new(1.0, 2.0, std::f64::consts::PI);
        let m = RtrMotion::between(&a, &b, 1e-4);
        assert!((m.rot1 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((m.trans - 1.0).abs() < 1e-12);
        assert!((m.rot2 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // Backwards: no half-turn, negative translation.
        let back = RtrMotion::between(&a, &Pose2::new(0.5, 1.0, 0.0), 1e-4);
        assert!(
            back.rot1.abs() < 1e-12 && (back.trans + 0.5).abs() < 1e-12 && back.rot2.abs() < 1e-12
        );
        // Pure turn.
        let turn = RtrMotion::between(&a, &Pose2::new(1.0, 1.0, 0.5), 1e-4);
        assert_eq!((turn.rot1, turn.trans), (0.0, 0.0));
        assert!((turn.rot2 - 0.5).abs() < 1e-12);
    }

    #[test]
    fn no_motion_gives_no_spread() {
        let mut p = Particles::at_pose(1000, Pose2::new(0.3, -0.2, 1.0));
        let before = p.clone();
        let moved = predict(
            &mut p,
            &Pose2::new(2.0, 2.0, 0.1),
            &Pose2::new(2.0, 2.0, 0.1),
            &ActionModelConfig::default(),
            7,
            0,
        );
        assert!(!moved);
        assert_eq!(p, before);
    }

    #[test]
    fn sample_spread_matches_the_parameters() {
        // Arrange: a straight 1 m drive; with k_tt = 0.1 and k_rt = 0.1 the translation
        // std is 0.1 m and each rotation std 0.1 rad.
        let cfg = ActionModelConfig {
            rot_std_per_m: 0.1,
            trans_std_per_m: 0.1,
            min_rot_std_rad: 0.0,
            min_trans_std_m: 0.0,
            ..Default::default()
        };
        let n = 20_000;
        let mut p = Particles::at_pose(n, Pose2::default());
        // Act.
        predict(
            &mut p,
            &Pose2::default(),
            &Pose2::new(1.0, 0.0, 0.0),
            &cfg,
            3,
            0,
        );
        // Assert: heading = rot1 + rot2 has std sqrt(2) * 0.1; x ≈ trans has std ≈ 0.1;
        // y ≈ trans * rot1 has std ≈ 0.1.
        let (mt, st) = stats(&p.theta);
        let (mx, sx) = stats(&p.x);
        let (my, sy) = stats(&p.y);
        assert!(
            mt.abs() < 0.005 && (st - 0.1 * 2f64.sqrt()).abs() < 0.005,
            "theta {mt} {st}"
        );
        assert!(
            (mx - 0.995).abs() < 0.01 && (sx - 0.1).abs() < 0.005,
            "x {mx} {sx}"
        );
        assert!(my.abs() < 0.005 && (sy - 0.1).abs() < 0.005, "y {my} {sy}");
    }

    #[test]
    fn report_turn_spread_is_tiny() {
        // The report's model spreads a 90° turn by 0.01 * pi/2 rad ≈ 0.9°: far less than
        // the 5-10° real odometry drifts (why it is not the default).
        let n = 20_000;
        let mut p = Particles::at_pose(n, Pose2::default());
        let to = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        predict(
            &mut p,
            &Pose2::default(),
            &to,
            &ActionModelConfig::report(),
            1,
            0,
        );
        let (_, st) = stats(&p.theta);
        assert!(
            (st - 0.01 * std::f64::consts::FRAC_PI_2).abs() < 0.001,
            "{st}"
        );
    }

    #[test]
    fn same_seed_same_particles_different_tick_different() {
        let cfg = ActionModelConfig::default();
        let run = |tick| {
            let mut p = Particles::at_pose(3000, Pose2::default());
            predict(
                &mut p,
                &Pose2::default(),
                &Pose2::new(0.1, 0.0, 0.1),
                &cfg,
                5,
                tick,
            );
            p
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
    }
}
