//! Pose error figures: each estimate against the reference trajectory interpolated at
//! the estimate's time; mean, max and (population) standard deviation of the position
//! error in metres.

use serde::Serialize;

use crate::geometry::{StampedPose, interpolate_track};

/// Statistics of the position error of a trajectory against a reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean position error, m.
    pub mean_m: f64,
    /// Largest position error, m.
    pub max_m: f64,
    /// Standard deviation of the position error, m.
    pub std_m: f64,
    /// Mean absolute heading error, degrees.
    pub heading_mean_deg: f64,
    /// Poses compared (those within the reference's time span).
    pub count: usize,
}

/// Position errors of `track` against `reference` (interpolated at each pose's time).
pub fn position_errors(track: &[StampedPose], reference: &[StampedPose]) -> Vec<(f64, f64)> {
    track
        .iter()
        .filter_map(|p| {
            interpolate_track(reference, p.t).map(|r| {
                (
                    p.pose.distance(&r),
                    crate::geometry::wrap_angle(p.pose.theta - r.theta).abs(),
                )
            })
        })
        .collect()
}

/// Mean, max and std of the errors of `track` against `reference`.
pub fn error_stats(track: &[StampedPose], reference: &[StampedPose]) -> ErrorStats {
    let e = position_errors(track, reference);
    if e.is_empty() {
        return ErrorStats::default();
    }
    let n = e.len() as f64;
    let mean = e.iter().map(|v| v.0).sum::<f64>() / n;
    let max = e.iter().map(|v| v.0).fold(0.0, f64::max);
    let var = e.iter().map(|v| (v.0 - mean).powi(2)).sum::<f64>() / n;
    let heading = e.iter().map(|v| v.1).sum::<f64>() / n;
    ErrorStats {
        mean_m: mean,
        max_m: max,
        std_m: var.sqrt(),
        heading_mean_deg: heading.to_degrees(),
        count: e.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn stats_against_interpolated_reference() {
        let reference = [
            StampedPose {
                t: 0.0,
                pose: Pose2::new(0.0, 0.0, 0.0),
            },
            StampedPose {
                t: 2.0,
                pose: Pose2::new(2.0, 0.0, 0.0),
            },
        ];
        let track = [
            StampedPose {
                t: 0.5,
                pose: Pose2::new(0.5, 0.1, 0.0),
            },
            StampedPose {
                t: 1.0,
                pose: Pose2::new(1.0, 0.3, 0.0),
            },
            StampedPose {
                t: 5.0,
                pose: Pose2::new(9.0, 9.0, 0.0),
            },
        ];
        let s = error_stats(&track, &reference);
        assert_eq!(s.count, 2);
        assert!((s.mean_m - 0.2).abs() < 1e-12);
        assert!((s.max_m - 0.3).abs() < 1e-12);
        assert!((s.std_m - 0.1).abs() < 1e-12);
    }
}
