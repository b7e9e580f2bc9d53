//! Ground-truth relations and the relative-pose error metric of Kümmerle et al. 2009,
//! "On measuring the accuracy of SLAM algorithms" (Autonomous Robots 27(4)).
//!
//! File format (`../shared/data/README.md`, "carmen/", `intel.relations`): one relation
//! a line, `t1 t2 dx dy dz droll dpitch dyaw`: the pose at `t2` in the frame of the pose
//! at `t1`, times absolute (s). Only x, y and yaw are used in 2D; the other three fields
//! must still be numbers.
//!
//! Metric: for each relation, the estimated relative pose `δ_est = x(t1)⁻¹ ⊕ x(t2)` and
//! the error `ε = δ_rel⁻¹ ⊕ δ_est` (δ_est ⊖ δ_rel); its translational norm (m) equals
//! `|δ_est.xy − δ_rel.xy|` and its rotation is `|wrap(δ_est.θ − δ_rel.θ)|` (reported in
//! degrees). The score is the mean and standard deviation of each over the relations
//! that could be evaluated.
//!
//! Matching, a decision: the estimate at `t` is the trajectory's pose *nearest* in time
//! to `t`, used only if within the tolerance (0.1 s, README); a relation is evaluated
//! only when both ends match. Nearest rather than interpolated, because a sparse
//! trajectory (the Intel GFS log keeps a scan every ~3 s) would otherwise be scored on
//! poses nobody estimated.

use std::path::Path;

use crate::geometry::{Pose2, StampedPose, wrap_angle};
use crate::replay::carmen::{TextFileError, read_text_file};

/// The README's matching tolerance between a relation time and a trajectory pose, s.
pub const MATCH_TOLERANCE_S: f64 = 0.1;

/// The offset from `intel.gfs.log` times to `intel.relations` times, s (README).
pub const INTEL_TIME_OFFSET_S: f64 = 976_052_857.337;

/// One ground-truth relation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relation {
    /// Time of the first pose, s (absolute).
    pub t1: f64,
    /// Time of the second pose, s (absolute).
    pub t2: f64,
    /// The pose at `t2` in the frame of the pose at `t1` (dx, dy, dyaw).
    pub delta: Pose2,
}

/// Reads a relations file.
pub fn read_relations(path: impl AsRef<Path>) -> Result<Vec<Relation>, TextFileError> {
    read_text_file(path, parse_relations)
}

/// Parses relations text (blank lines and `#` comments skipped); `file` names it in
/// errors.
pub fn parse_relations(text: &str, file: &str) -> Result<Vec<Relation>, TextFileError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let tokens: Vec<&str> = raw.split_whitespace().collect();
        if tokens.first().is_none_or(|t| t.starts_with('#')) {
            continue;
        }
        let fail = |message: String| TextFileError::Line {
            file: file.to_string(),
            line: i + 1,
            message,
        };
        if tokens.len() != 8 {
            return Err(fail(format!(
                "{} fields, expected 8: t1 t2 dx dy dz droll dpitch dyaw",
                tokens.len()
            )));
        }
        let mut v = [0.0; 8];
        for (k, (slot, t)) in v.iter_mut().zip(&tokens).enumerate() {
            *slot = t
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| fail(format!("field {} {t:?} is not a finite number", k + 1)))?;
        }
        out.push(Relation {
            t1: v[0],
            t2: v[1],
            delta: Pose2::new(v[2], v[3], v[7]),
        });
    }
    Ok(out)
}

/// The metric over a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RelationScore {
    /// Relations evaluated (both ends matched).
    pub count: usize,
    /// Relations skipped for want of a pose within the tolerance.
    pub unmatched: usize,
    /// Mean translational error, m.
    pub trans_mean_m: f64,
    /// Standard deviation of the translational error, m (population, divide by n).
    pub trans_std_m: f64,
    /// Mean absolute rotational error, degrees.
    pub rot_mean_deg: f64,
    /// Standard deviation of the absolute rotational error, degrees (population).
    pub rot_std_deg: f64,
}

impl std::fmt::Display for RelationScore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:.3} ± {:.3} m, {:.1} ± {:.1} deg on {} relations ({} unmatched)",
            self.trans_mean_m,
            self.trans_std_m,
            self.rot_mean_deg,
            self.rot_std_deg,
            self.count,
            self.unmatched
        )
    }
}

/// The error of one relation: (translational norm m, absolute rotation rad).
pub fn relation_error(estimate_t1: &Pose2, estimate_t2: &Pose2, relation: &Relation) -> (f64, f64) {
    let est = estimate_t1.relative(estimate_t2);
    let e = relation.delta.relative(&est);
    (e.x.hypot(e.y), wrap_angle(e.theta).abs())
}

/// Scores `trajectory` (times in its own clock; `time_offset_s` is added to reach the
/// relations' clock) against `relations`, matching each end to the nearest pose within
/// `tolerance_s`. Non-finite trajectory times are ignored; the trajectory need not be
/// sorted.
pub fn score_relations(
    relations: &[Relation],
    trajectory: &[StampedPose],
    time_offset_s: f64,
    tolerance_s: f64,
) -> RelationScore {
    let mut track: Vec<StampedPose> = (trajectory.iter())
        .filter(|p| p.t.is_finite())
        .map(|p| StampedPose {
            t: p.t + time_offset_s,
            pose: p.pose,
        })
        .collect();
    track.sort_by(|a, b| a.t.total_cmp(&b.t));
    let nearest = |t: f64| -> Option<Pose2> {
        let i = track.partition_point(|p| p.t < t);
        let before = i.checked_sub(1).and_then(|j| track.get(j));
        let best = match (before, track.get(i)) {
            (Some(a), Some(b)) => Some(if t - a.t <= b.t - t { a } else { b }),
            (a, b) => a.or(b),
        };
        best.filter(|p| (p.t - t).abs() <= tolerance_s)
            .map(|p| p.pose)
    };
    let mut trans = Vec::new();
    let mut rot = Vec::new();
    for r in relations {
        if let (Some(a), Some(b)) = (nearest(r.t1), nearest(r.t2)) {
            let (et, er) = relation_error(&a, &b, r);
            trans.push(et);
            rot.push(er.to_degrees());
        }
    }
    let (trans_mean_m, trans_std_m) = mean_std(&trans);
    let (rot_mean_deg, rot_std_deg) = mean_std(&rot);
    RelationScore {
        count: trans.len(),
        unmatched: relations.len() - trans.len(),
        trans_mean_m,
        trans_std_m,
        rot_mean_deg,
        rot_std_deg,
    }
}

/// Mean and population standard deviation; NaN for no values.
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(t: f64, x: f64, y: f64, theta: f64) -> StampedPose {
        StampedPose {
            t,
            pose: Pose2::new(x, y, theta),
        }
    }

    #[test]
    fn parses_and_names_bad_lines() {
        let r = parse_relations("# c\n10.5 12 1 0.5 0 0 0 -1.5\n\n", "r.txt").unwrap();
        assert_eq!(
            r,
            vec![Relation {
                t1: 10.5,
                t2: 12.0,
                delta: Pose2::new(1.0, 0.5, -1.5)
            }]
        );
        let err = |t: &str| parse_relations(t, "r.txt").unwrap_err().to_string();
        assert_eq!(
            err("1 2 3\n"),
            "r.txt:1: 3 fields, expected 8: t1 t2 dx dy dz droll dpitch dyaw"
        );
        assert_eq!(
            err("\n1 2 3 4 5 6 x 8\n"),
            "r.txt:2: field 7 \"x\" is not a finite number"
        );
        assert_eq!(
            err("1 2 3 4 5 6 7 NaN\n"),
            "r.txt:1: field 8 \"NaN\" is not a finite number"
        );
    }

    #[test]
    fn perfect_trajectory_scores_zero_and_errors_are_exact() {
        // Robot at (0,0,0) at t=100, then at (1,0,π/2) at t=103.
        let rel = [Relation {
            t1: 100.0,
            t2: 103.0,
            delta: Pose2::new(1.0, 0.0, std::f64::consts::FRAC_PI_2),
        }];
        let truth = [
            sp(0.0, 0.0, 0.0, 0.0),
            sp(3.05, 1.0, 0.0, std::f64::consts::FRAC_PI_2),
        ];
        let s = score_relations(&rel, &truth, 100.0, MATCH_TOLERANCE_S);
        assert_eq!(
            (s.count, s.unmatched, s.trans_mean_m, s.rot_mean_deg),
            (1, 0, 0.0, 0.0)
        );
        // Rotating the whole trajectory changes nothing; a 0.3 m, 10° error at the end shows.
        let moved = [
            sp(0.0, 5.0, 5.0, 1.0),
            sp(
                3.0,
                5.0 + 1.3 * 1f64.cos(),
                5.0 + 1.3 * 1f64.sin(),
                1.0 + 100f64.to_radians(),
            ),
        ];
        let s = score_relations(&rel, &moved, 100.0, MATCH_TOLERANCE_S);
        assert!(
            (s.trans_mean_m - 0.3).abs() < 1e-12 && (s.rot_mean_deg - 10.0).abs() < 1e-9,
            "{s}"
        );
        assert_eq!(s.trans_std_m, 0.0);
    }

    #[test]
    fn matching_uses_the_nearest_pose_within_tolerance() {
        let rel = [
            Relation {
                t1: 0.0,
                t2: 1.0,
                delta: Pose2::new(1.0, 0.0, 0.0),
            },
            Relation {
                t1: 0.0,
                t2: 2.0,
                delta: Pose2::new(2.0, 0.0, 0.0),
            },
        ];
        // Unsorted on purpose; t=2 has no pose within 0.1 s (1.85 is 0.15 away).
        let track = [
            sp(1.05, 1.0, 0.0, 0.0),
            sp(0.0, 0.0, 0.0, 0.0),
            sp(0.9, 0.5, 0.0, 0.0),
            sp(1.85, 2.0, 0.0, 0.0),
        ];
        let s = score_relations(&rel, &track, 0.0, MATCH_TOLERANCE_S);
        assert_eq!(
            (s.count, s.unmatched, s.trans_mean_m),
            (1, 1, 0.0),
            "1.05 is nearer to 1.0 than 0.9"
        );
        let none = score_relations(&rel, &[], 0.0, MATCH_TOLERANCE_S);
        assert_eq!((none.count, none.unmatched), (0, 2));
        assert!(none.trans_mean_m.is_nan());
    }
}
