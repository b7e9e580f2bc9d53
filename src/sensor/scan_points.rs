//! A scan made ready for the sensor model: beams filtered, subsampled, de-skewed into
//! the robot frame at one reference time, with endpoints precomputed so the per-particle
//! work is a rotation and a table look-up.
//!
//! De-skewing: beam `i` was taken at `t₀ + dtᵢ` from sensor pose `Sᵢ = R⁻¹ ⊕ Oᵢ` relative
//! to the robot at the reference time, where `R` and `Oᵢ` are the odometry poses at the
//! reference time and at the beam's time. Its origin is `Sᵢ`'s position and its endpoint
//! `Sᵢ ⊕ (rᵢ cos αᵢ, rᵢ sin αᵢ)`.

use crate::geometry::Pose2;
use crate::sensor::Scan;

/// Beams of one scan in the robot frame at the reference time (structure of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanPoints {
    /// Beam origins, x (robot frame, m).
    pub origin_x: Vec<f64>,
    /// Beam origins, y.
    pub origin_y: Vec<f64>,
    /// Beam directions in the robot frame at the reference time, rad.
    pub angle: Vec<f64>,
    /// Measured ranges, cut at the maximum range, m.
    pub range: Vec<f64>,
    /// Endpoints, x (robot frame, m).
    pub end_x: Vec<f64>,
    /// Endpoints, y.
    pub end_y: Vec<f64>,
    /// True when the beam ended on something (was not cut at the maximum range).
    pub hit: Vec<bool>,
}

impl ScanPoints {
    /// Prepares `scan`: keeps every `stride`-th beam whose range exceeds `min_range_m`,
    /// cuts ranges at `max_range_m`, and places each beam with `sensor_at(dt_s)`, the
    /// sensor pose at the beam's time relative to the robot at the reference time
    /// (identity for a still robot).
    pub fn new(
        scan: &Scan,
        min_range_m: f64,
        max_range_m: f64,
        stride: usize,
        mut sensor_at: impl FnMut(f64) -> Pose2,
    ) -> Self {
        let mut s = Self::default();
        for beam in scan.beams.iter().step_by(stride.max(1)) {
            let r = beam.range_m as f64;
            if !(r > min_range_m) || !r.is_finite() {
                continue;
            }
            let o = sensor_at(beam.dt_s as f64);
            let a = o.theta + beam.angle_rad as f64;
            let cut = r.min(max_range_m);
            s.origin_x.push(o.x);
            s.origin_y.push(o.y);
            s.angle.push(a);
            s.range.push(cut);
            s.end_x.push(o.x + cut * a.cos());
            s.end_y.push(o.y + cut * a.sin());
            s.hit.push(r < max_range_m);
        }
        s
    }

    /// Number of beams kept.
    pub fn len(&self) -> usize {
        self.range.len()
    }

    /// True when no beam was kept.
    pub fn is_empty(&self) -> bool {
        self.range.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::Beam;

    #[test]
    fn filters_cuts_and_deskews() {
        let scan = Scan {
            time_s: 0.0,
            beams: vec![
                Beam {
                    range_m: 1.0,
                    angle_rad: 0.0,
                    dt_s: 0.0,
                },
                Beam {
                    range_m: 0.1,
                    angle_rad: 0.0,
                    dt_s: 0.0,
                },
                Beam {
                    range_m: 9.0,
                    angle_rad: std::f32::consts::FRAC_PI_2,
                    dt_s: 0.1,
                },
            ],
        };
        // The robot moved 0.1 m forward by the third beam's time.
        let p = ScanPoints::new(&scan, 0.15, 5.0, 1, |dt| Pose2::new(dt, 0.0, 0.0));
        assert_eq!(p.len(), 2);
        assert!((p.end_x[0] - 1.0).abs() < 1e-12 && p.hit[0]);
        assert!((p.end_x[1] - 0.1).abs() < 1e-6 && (p.end_y[1] - 5.0).abs() < 1e-6);
        assert!(!p.hit[1]);
    }
}
