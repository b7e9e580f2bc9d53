//! A CARMEN log as a replayable stream: its laser lines as scans in time order, with
//! odometry sampled at the scan times.
//!
//! Order: the laser lines are sorted stably by `time_s`, a no-op once
//! [`super::carmen_times::derive_backward_times`] has re-timed stamps going back in file
//! order (as `open_log` does, so the count is 0 there), and a line equal to the one
//! kept before it (same time, readings and poses) is dropped. Both are counted.
//!
//! Odometry at scan time `t`: [`interpolate_track`] of the given track (exact when the
//! track has a pose stamped `t`, as the synthetic odometry of [`sorted_laser_poses`]
//! has), or, with none given, of the log's own `ODOM` lines sorted by time. Scan times
//! outside the track get no sample.

use crate::geometry::{StampedPose, interpolate_track};
use crate::replay::carmen::{CarmenLaser, CarmenLog};
use crate::replay::stream::SensorStream;
use crate::sensor::{Odometry, Scan};

/// The scans and odometry of a CARMEN log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CarmenStream {
    /// The scans, time non-decreasing.
    pub scans: Vec<Scan>,
    /// Odometry at the scan times.
    pub odometry: Vec<Odometry>,
    /// The laser poses at the scan times (the corrected trajectory of a GFS log).
    pub laser_poses: Vec<StampedPose>,
    /// Laser lines stamped earlier than the line before them in the file.
    pub out_of_order: usize,
    /// Laser lines dropped as exact duplicates.
    pub duplicates: usize,
}

impl CarmenStream {
    /// As a replay stream, the laser poses as the reference (`truth`).
    pub fn into_sensor_stream(self) -> SensorStream {
        SensorStream {
            scans: self.scans,
            odometry: self.odometry,
            truth: self.laser_poses,
            ..SensorStream::default()
        }
    }
}

/// The laser lines sorted by time without duplicates, with the counts of lines out of
/// order and dropped.
fn sorted_lasers(log: &CarmenLog) -> (Vec<&CarmenLaser>, usize, usize) {
    let l = &log.lasers;
    let out_of_order = l.windows(2).filter(|w| w[1].time_s < w[0].time_s).count();
    let mut sorted: Vec<&CarmenLaser> = l.iter().collect();
    sorted.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    let before = sorted.len();
    sorted.dedup_by(|b, a| {
        a.time_s == b.time_s
            && a.ranges == b.ranges
            && a.laser_pose == b.laser_pose
            && a.robot_pose == b.robot_pose
    });
    let duplicates = before - sorted.len();
    (sorted, out_of_order, duplicates)
}

/// The laser poses in the order of [`carmen_stream`]'s scans (lines without a pose are
/// skipped): the track to give [`super::synthetic_odometry::synthesize_odometry`].
pub fn sorted_laser_poses(log: &CarmenLog) -> Vec<StampedPose> {
    laser_poses_of(&sorted_lasers(log).0)
}

fn laser_poses_of(lasers: &[&CarmenLaser]) -> Vec<StampedPose> {
    (lasers.iter())
        .filter_map(|l| l.laser_pose.map(|pose| StampedPose { t: l.time_s, pose }))
        .collect()
}

/// The log's scans in time order, with `odometry` (a time-sorted track; the log's `ODOM`
/// lines when `None`) sampled at the scan times.
pub fn carmen_stream(log: &CarmenLog, odometry: Option<&[StampedPose]>) -> CarmenStream {
    let (lasers, out_of_order, duplicates) = sorted_lasers(log);
    let own: Vec<StampedPose>;
    let track = match odometry {
        Some(t) => t,
        None => {
            let mut t: Vec<StampedPose> = (log.odometry.iter())
                .map(|o| StampedPose {
                    t: o.time_s,
                    pose: o.pose,
                })
                .collect();
            t.sort_by(|a, b| a.t.total_cmp(&b.t));
            own = t;
            &own
        }
    };
    let odometry = (lasers.iter())
        .filter_map(|l| {
            interpolate_track(track, l.time_s).map(|pose| Odometry {
                time_s: l.time_s,
                pose,
            })
        })
        .collect();
    CarmenStream {
        scans: lasers.iter().map(|l| l.to_scan()).collect(),
        odometry,
        laser_poses: laser_poses_of(&lasers),
        out_of_order,
        duplicates,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;
    use crate::replay::carmen::{parse_carmen, read_carmen};
    use crate::replay::synthetic_odometry::{SyntheticOdometryConfig, synthesize_odometry};

    const FIXTURE: &str = "FLASER 2 1.0 2.0 0.0 0.0 0.0 0.0 0.0 0.0 1.0 h 1.0\n\
        ODOM 0.0 0.0 0.0 0 0 0 0.5 h 0.5\n\
        FLASER 2 1.0 2.0 1.0 0.0 0.0 1.0 0.0 0.0 3.0 h 3.0\n\
        FLASER 2 1.5 2.5 0.5 0.0 0.0 0.5 0.0 0.0 2.0 h 2.0\n\
        FLASER 2 1.5 2.5 0.5 0.0 0.0 0.5 0.0 0.0 2.0 h 2.0\n\
        ODOM 4.0 0.0 0.0 0 0 0 2.5 h 2.5\n\
        FLASER 2 1.5 2.5 0.5 0.0 0.0 0.5 0.0 0.0 9.0 h 9.0\n";

    #[test]
    fn sorts_drops_duplicates_and_samples_odometry() {
        let log = parse_carmen(FIXTURE, "f.log").unwrap();
        let s = carmen_stream(&log, None);
        let times: Vec<f64> = s.scans.iter().map(|x| x.time_s).collect();
        assert_eq!(times, [1.0, 2.0, 3.0, 9.0]);
        assert_eq!((s.out_of_order, s.duplicates), (1, 1));
        assert_eq!(s.scans[1].beams[0].range_m, 1.5);
        // ODOM runs x 0 → 4 over 0.5 → 2.5 s; scans at 3 and 9 s are outside it.
        let odo: Vec<(f64, f64)> = s.odometry.iter().map(|o| (o.time_s, o.pose.x)).collect();
        assert_eq!(odo, [(1.0, 1.0), (2.0, 3.0)]);
        let poses: Vec<f64> = s.laser_poses.iter().map(|p| p.pose.x).collect();
        assert_eq!(poses, [0.0, 0.5, 1.0, 0.5]);
        assert_eq!(sorted_laser_poses(&log), s.laser_poses);
        let given = [
            StampedPose {
                t: 0.0,
                pose: Pose2::new(7.0, 0.0, 0.0),
            },
            StampedPose {
                t: 10.0,
                pose: Pose2::new(7.0, 0.0, 0.0),
            },
        ];
        let s = carmen_stream(&log, Some(&given));
        assert_eq!(s.odometry.len(), 4);
        assert!(s.odometry.iter().all(|o| o.pose.x == 7.0));
    }

    #[test]
    fn intel_log_stream_and_exact_synthetic_odometry() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../shared/data/carmen/intel.gfs.log"
        );
        assert!(
            std::path::Path::new(path).exists(),
            "missing data file {path}"
        );
        let log = read_carmen(path).unwrap();
        let poses = sorted_laser_poses(&log);
        let odo = synthesize_odometry(&poses, &SyntheticOdometryConfig::exact(), 1);
        let s = carmen_stream(&log, Some(&odo));
        assert_eq!(s.scans.len(), 910);
        assert_eq!((s.out_of_order, s.duplicates), (4, 0));
        assert!(s.scans.windows(2).all(|w| w[0].time_s <= w[1].time_s));
        assert_eq!(s.odometry.len(), 910);
        for ((o, p), scan) in s.odometry.iter().zip(&s.laser_poses).zip(&s.scans) {
            assert_eq!((o.time_s, p.t), (scan.time_s, scan.time_s));
            assert!(o.pose.distance(&p.pose) < 1e-9, "{o:?} {p:?}");
            assert!(crate::geometry::wrap_angle(o.pose.theta - p.pose.theta).abs() < 1e-9);
        }
        // With the default noise the odometry drifts, but stays on the same clock.
        let noisy = synthesize_odometry(&poses, &SyntheticOdometryConfig::default(), 1);
        let end = noisy
            .last()
            .unwrap()
            .pose
            .distance(&poses.last().unwrap().pose);
        println!("intel: default synthetic odometry ends {end:.2} m from the GFS pose");
        assert!(end > 0.01);
    }
}
