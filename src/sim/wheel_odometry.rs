//! Simulated wheel odometry: dead reckoning from wheel travel that is slightly wrong, so
//! the odometry pose drifts away from the truth the way a real MBot's does.
//!
//! For each step the true rim travel `d` of a wheel is turned into what the encoders and
//! the firmware believe:
//! `d' = d · (1 + e_wheel) + σ_w · sqrt(|d|) · n`, `n ~ N(0, 1)` per wheel,
//! where `e_wheel` is a fixed wheel-radius mismatch and the random term makes each wheel's
//! error a random walk in distance: its variance `σ_w² · D` after `D` metres does not
//! depend on how finely the motion is stepped. The odometry then integrates the same
//! arc as the truth ([`super::diff_drive::wheel_travel_delta`]) with a wrong base radius
//! `B' = B (1 + e_B)` and a turn slip:
//! `dθ' = (d'_R − d'_L) / (2B') + σ_θ · sqrt(|dθ|) · m`, `m ~ N(0, 1)`, `dθ` the true turn.
//!
//! Defaults are set from the course's `drive_square_10mx10m_5cm.log` (1 m square, motion
//! capture truth): odometry under-reports CCW rotation by ≈ 4.4 % over the lap (2-15° per
//! 90° turn, with transients at leg starts), straight legs hold heading to a few tenths of
//! a degree, and the position error averages 6.4 cm over the 24.8 s run, ≈ 8 s of it
//! standing still. With the defaults a 1 m CCW square loses 4.92° per 90° turn (`e_B` and
//! the wheels' mean scale) and 0.74° per 1 m leg (the wheels' difference), 1σ spread
//! ≈ 3.7° after the lap, and the position error averages ≈ 12 cm over the lap.

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use super::diff_drive::{WheelTravel, arc_delta};
use crate::geometry::Pose2;

/// How wrong the simulated wheel odometry is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryNoiseConfig {
    /// Standard deviation of one wheel's random travel error after 1 m of travel, metres
    /// (it grows with the square root of the distance). Default 0.002: 1.4 mm along the
    /// track and 1.0° of heading (1σ) per metre driven straight.
    pub wheel_noise_std_m_per_sqrt_m: f64,
    /// Fractional error of the left wheel radius the odometry assumes (0.003: it thinks
    /// the left wheel rolls 0.3 % farther than it does). Default 0.003.
    pub left_wheel_scale_error: f64,
    /// Same for the right wheel. Default 0.001. With the left's 0.003 the odometry
    /// over-reads distance by 0.2 % and drifts clockwise by 0.74° per metre.
    pub right_wheel_scale_error: f64,
    /// Fractional error of the base radius the odometry assumes. Default 0.06: odometry
    /// reports 84.9° for a true 90° turn on its own (5.1° per turn; the course log shows
    /// ≈ 4°, with transients to 15°).
    pub base_radius_scale_error: f64,
    /// Standard deviation of the random heading slip after 1 rad of true turning,
    /// radians (grows with the square root of the turn). Default 0.02: 1.4° (1σ) per
    /// 90° turn.
    pub turn_noise_std_rad_per_sqrt_rad: f64,
}

impl Default for OdometryNoiseConfig {
    fn default() -> Self {
        Self {
            wheel_noise_std_m_per_sqrt_m: 0.002,
            left_wheel_scale_error: 0.003,
            right_wheel_scale_error: 0.001,
            base_radius_scale_error: 0.06,
            turn_noise_std_rad_per_sqrt_rad: 0.02,
        }
    }
}

impl OdometryNoiseConfig {
    /// Perfect odometry: it equals the true pose exactly (while nothing collides).
    pub const fn none() -> Self {
        Self {
            wheel_noise_std_m_per_sqrt_m: 0.0,
            left_wheel_scale_error: 0.0,
            right_wheel_scale_error: 0.0,
            base_radius_scale_error: 0.0,
            turn_noise_std_rad_per_sqrt_rad: 0.0,
        }
    }

    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            (
                "wheel_noise_std_m_per_sqrt_m",
                self.wheel_noise_std_m_per_sqrt_m,
            ),
            (
                "turn_noise_std_rad_per_sqrt_rad",
                self.turn_noise_std_rad_per_sqrt_rad,
            ),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        // A scale error of -100 % or worse would make a wheel or the base vanish.
        for (name, v) in [
            ("left_wheel_scale_error", self.left_wheel_scale_error),
            ("right_wheel_scale_error", self.right_wheel_scale_error),
            ("base_radius_scale_error", self.base_radius_scale_error),
        ] {
            if v.is_nan() || v.abs() >= 0.5 {
                return Err(format!("{name} must lie in (-0.5, 0.5), got {v}"));
            }
        }
        Ok(())
    }
}

/// Dead reckoning from noisy wheel travel.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelOdometry {
    cfg: OdometryNoiseConfig,
    /// The true base radius; the odometry uses it scaled by `1 + base_radius_scale_error`.
    base_radius_m: f64,
    pose: Pose2,
}

impl WheelOdometry {
    /// Odometry starting at `start` for a base of true radius `base_radius_m`.
    pub fn new(cfg: OdometryNoiseConfig, base_radius_m: f64, start: Pose2) -> Self {
        Self {
            cfg,
            base_radius_m,
            pose: start,
        }
    }

    /// The current dead-reckoned pose.
    #[inline]
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// A spike: the odometry registers `delta` (in its own frame) that the robot did not
    /// make (a wheel slipping).
    pub fn slip(&mut self, delta: &Pose2) {
        self.pose = self.pose.compose(delta);
    }

    /// Advances by one step in which the wheels truly rolled `travel`; returns the new
    /// pose. Always draws three normals, so the RNG stream advances the same way
    /// whatever the motion.
    pub fn update(&mut self, travel: &WheelTravel, rng: &mut impl Rng) -> Pose2 {
        let c = &self.cfg;
        let (n_left, n_right, n_turn): (f64, f64, f64) = (
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        );
        let left = travel.left_m * (1.0 + c.left_wheel_scale_error)
            + c.wheel_noise_std_m_per_sqrt_m * travel.left_m.abs().sqrt() * n_left;
        let right = travel.right_m * (1.0 + c.right_wheel_scale_error)
            + c.wheel_noise_std_m_per_sqrt_m * travel.right_m.abs().sqrt() * n_right;
        let true_turn = (travel.right_m - travel.left_m) / (2.0 * self.base_radius_m);
        let base = self.base_radius_m * (1.0 + c.base_radius_scale_error);
        let turn = (right - left) / (2.0 * base)
            + c.turn_noise_std_rad_per_sqrt_rad * true_turn.abs().sqrt() * n_turn;
        self.pose = self.pose.compose(&arc_delta(0.5 * (left + right), turn));
        self.pose
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;
    use crate::fixtures::{mean_std, seeded};
    use crate::geometry::wrap_angle;
    use crate::sim::diff_drive::wheel_travel_delta;

    const B: f64 = 0.0779;

    /// Drives `steps` equal steps of `travel` and returns the final odometry pose.
    fn drive(cfg: OdometryNoiseConfig, travel: WheelTravel, steps: usize, seed: u64) -> Pose2 {
        let mut rng = seeded(seed);
        let mut odo = WheelOdometry::new(cfg, B, Pose2::default());
        for _ in 0..steps {
            odo.update(&travel, &mut rng);
        }
        odo.pose()
    }

    #[test]
    fn zero_noise_equals_truth_exactly() {
        let mut rng = seeded(1);
        let start = Pose2::new(0.3, -0.2, 1.0);
        let mut odo = WheelOdometry::new(OdometryNoiseConfig::none(), B, start);
        let mut truth = start;
        for k in 0..200 {
            let travel = WheelTravel {
                left_m: 0.001 * (k % 7) as f64,
                right_m: 0.0004 * (k % 5) as f64,
            };
            truth = truth.compose(&wheel_travel_delta(&travel, B));
            assert_eq!(odo.update(&travel, &mut rng), truth);
        }
    }

    #[test]
    fn systematic_errors_give_the_documented_bias() {
        let cfg = OdometryNoiseConfig {
            wheel_noise_std_m_per_sqrt_m: 0.0,
            turn_noise_std_rad_per_sqrt_rad: 0.0,
            ..Default::default()
        };
        // A true 90° turn in place reads 90° / 1.06 = 84.906°; position stays put only to
        // first order, as the wheels' scale errors differ.
        let quarter = B * FRAC_PI_2 / 100.0;
        let p = drive(
            cfg,
            WheelTravel {
                left_m: -quarter,
                right_m: quarter,
            },
            100,
            0,
        );
        let expected = FRAC_PI_2 * (1.0 + (0.003 + 0.001) / 2.0) / 1.06;
        assert!(
            (p.theta - expected).abs() < 1e-12,
            "{}",
            p.theta.to_degrees()
        );
        // 1 m straight: heading drifts by (0.001 − 0.003) / (2 · 1.06 B) = −0.0121 rad.
        let p = drive(
            cfg,
            WheelTravel {
                left_m: 0.01,
                right_m: 0.01,
            },
            100,
            0,
        );
        assert!((p.theta - (-0.002 / (2.0 * 1.06 * B))).abs() < 1e-12);
        assert!((p.x - 1.002).abs() < 1e-4);
    }

    #[test]
    fn random_wheel_noise_spreads_as_documented() {
        // 400 seeded 1 m straight runs with only the random wheel term at its default
        // σ_w = 0.002: x has std σ_w / sqrt(2) = 1.414 mm and heading std
        // sqrt(2) σ_w / (2B) = 0.018153 rad. The heading's random walk (variance k per
        // metre, k = 0.018153²) shortens the mean x to ∫ exp(−k s / 2) ds ≈ 1 − k / 4.
        let cfg = OdometryNoiseConfig {
            wheel_noise_std_m_per_sqrt_m: 0.002,
            ..OdometryNoiseConfig::none()
        };
        let runs: Vec<Pose2> = (0..400)
            .map(|s| {
                drive(
                    cfg,
                    WheelTravel {
                        left_m: 0.01,
                        right_m: 0.01,
                    },
                    100,
                    s,
                )
            })
            .collect();
        let (mx, sx) = mean_std(&runs.iter().map(|p| p.x).collect::<Vec<_>>());
        let (mt, st) = mean_std(&runs.iter().map(|p| wrap_angle(p.theta)).collect::<Vec<_>>());
        let (std_x, std_theta) = (0.002 / 2f64.sqrt(), 2f64.sqrt() * 0.002 / (2.0 * B));
        assert!(
            (mx - (1.0 - std_theta * std_theta / 4.0)).abs() < 3.0 * std_x / 20.0,
            "mean x {mx}"
        );
        assert!((sx / std_x - 1.0).abs() < 0.1, "std x {sx}");
        assert!(mt.abs() < 3.0 * std_theta / 20.0, "mean theta {mt}");
        assert!((st / std_theta - 1.0).abs() < 0.1, "std theta {st}");
    }

    #[test]
    fn turn_slip_spreads_as_documented() {
        // Only turn slip (σ_θ = 0.02): a true 90° turn in place has heading std
        // 0.02 · sqrt(π/2) = 0.02507 rad whatever the number of steps.
        let cfg = OdometryNoiseConfig {
            turn_noise_std_rad_per_sqrt_rad: 0.02,
            ..OdometryNoiseConfig::none()
        };
        let d = B * FRAC_PI_2 / 50.0;
        let thetas: Vec<f64> = (0..400)
            .map(|s| {
                drive(
                    cfg,
                    WheelTravel {
                        left_m: -d,
                        right_m: d,
                    },
                    50,
                    s,
                )
                .theta
            })
            .collect();
        let (m, s) = mean_std(&thetas);
        assert!((m - FRAC_PI_2).abs() < 3.0 * 0.02507 / 20.0, "{m}");
        assert!((s / 0.02507 - 1.0).abs() < 0.1, "{s}");
    }

    #[test]
    fn standing_still_never_drifts_and_validate_names_fields() {
        let p = drive(
            OdometryNoiseConfig::default(),
            WheelTravel::default(),
            1000,
            3,
        );
        assert_eq!(p, Pose2::default());
        let bad = OdometryNoiseConfig {
            base_radius_scale_error: 0.7,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .starts_with("base_radius_scale_error")
        );
        let bad = OdometryNoiseConfig {
            wheel_noise_std_m_per_sqrt_m: -1.0,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .starts_with("wheel_noise_std_m_per_sqrt_m")
        );
        assert!(OdometryNoiseConfig::default().validate().is_ok());
    }

    /// Drives a perfect 1 m CCW square in truth in 10 ms steps (0.25 m/s legs, π/2 rad/s
    /// turns) and returns the odometry heading error after the lap (degrees) and the
    /// mean position error over it (metres).
    fn square_lap(seed: u64) -> (f64, f64) {
        let mut rng = seeded(seed);
        let mut odo = WheelOdometry::new(OdometryNoiseConfig::default(), B, Pose2::default());
        let (mut truth, mut sum, mut count) = (Pose2::default(), 0.0, 0.0);
        let leg = WheelTravel {
            left_m: 0.0025,
            right_m: 0.0025,
        };
        let d = B * FRAC_PI_2 / 100.0;
        let turn = WheelTravel {
            left_m: -d,
            right_m: d,
        };
        for k in 0..2000 {
            let travel = if k % 500 < 400 { leg } else { turn };
            truth = truth.compose(&wheel_travel_delta(&travel, B));
            sum += odo.update(&travel, &mut rng).distance(&truth);
            count += 1.0;
        }
        assert!(truth.x.hypot(truth.y) < 1e-9 && truth.theta.abs() < 1e-9);
        (wrap_angle(odo.pose().theta).to_degrees(), sum / count)
    }

    #[test]
    fn default_noise_drifts_like_the_course_log() {
        // The course's drive-square log: odometry loses ≈ 4° per 90° CCW turn (transients
        // to 15°) and its position error averages 6.4 cm over 24.8 s of which ≈ 8 s stand
        // still (≈ 10 cm while moving). Defaults: 4.92° per turn from the base radius
        // and wheel scales, 0.74° per leg from the wheels' difference.
        let (headings, errs): (Vec<f64>, Vec<f64>) = (0..40).map(square_lap).unzip();
        let (mean_heading, std_heading) = mean_std(&headings);
        assert!(
            (mean_heading / 4.0 + 4.92 + 0.74).abs() < 0.3,
            "{mean_heading}"
        );
        // The spread after four turns and 4 m: sqrt(4 · 1.54² + 4 · 1.04²) ≈ 3.7°.
        assert!((2.5..4.8).contains(&std_heading), "{std_heading}");
        let (mean_err, _) = mean_std(&errs);
        assert!((0.08..0.16).contains(&mean_err), "{mean_err}");
    }
}
