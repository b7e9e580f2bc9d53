//! The CARMEN reader and the Kümmerle relation metric on the Intel Research Lab data
//! (`../shared/data/carmen`, see `../shared/data/README.md`, "carmen/"): the log's line
//! counts, its scan geometry, and the README's score of the log's own corrected poses
//! (0.129 ± 0.148 m and 3.1 deg on 195 relations).

mod common;

use botlab::eval::relations::{
    INTEL_TIME_OFFSET_S, MATCH_TOLERANCE_S, read_relations, score_relations,
};
use botlab::replay::carmen::{LaserSource, read_carmen};

#[test]
fn intel_log_has_the_readme_counts_and_geometry() {
    let log = read_carmen(common::shared_data("carmen/intel.gfs.log")).unwrap();
    assert_eq!(
        (log.lasers.len(), log.odometry.len(), log.comments),
        (910, 14541, 0)
    );
    assert_eq!(
        log.unknown
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect::<Vec<_>>(),
        [("NEFF", 910)]
    );
    for l in &log.lasers {
        assert_eq!(
            (l.source, l.ranges.len(), l.max_range),
            (LaserSource::Flaser, 180, 80.0)
        );
        assert_eq!(
            (l.start_angle, l.angular_resolution),
            (-90f64.to_radians(), 1f64.to_radians())
        );
        assert_eq!(l.host.as_deref(), Some("pippo"));
    }
    let first = &log.lasers[0];
    assert_eq!((first.time_s, first.line), (32.9068, 171));
    let scan = first.to_scan();
    let last = scan.beams.last().unwrap();
    assert!((last.angle_rad - 89f32.to_radians()).abs() < 1e-6 && last.range_m == 1.23);
    // Readings >= 80 m are no return and are dropped.
    let no_return: usize = log
        .lasers
        .iter()
        .map(|l| l.ranges.iter().filter(|&&r| r >= 80.0).count())
        .sum();
    let kept: usize = log.lasers.iter().map(|l| l.to_scan().beams.len()).sum();
    assert_eq!(kept + no_return, 910 * 180);
    assert!(no_return > 0);
    // Real data: timestamps step back now and then (a consumer must not assume order).
    let steps_back = |t: &[f64]| t.windows(2).filter(|w| w[1] < w[0]).count();
    let odom: Vec<f64> = log.odometry.iter().map(|o| o.time_s).collect();
    let laser: Vec<f64> = log.lasers.iter().map(|l| l.time_s).collect();
    assert_eq!((steps_back(&odom), steps_back(&laser)), (1498, 4));
}

#[test]
fn intel_own_corrected_poses_score_as_the_readme_says() {
    let log = read_carmen(common::shared_data("carmen/intel.gfs.log")).unwrap();
    let relations = read_relations(common::shared_data("carmen/intel.relations")).unwrap();
    assert_eq!(relations.len(), 2984);
    let score = score_relations(
        &relations,
        &log.laser_poses(),
        INTEL_TIME_OFFSET_S,
        MATCH_TOLERANCE_S,
    );
    eprintln!("Intel, the log's own FLASER poses: {score}");
    assert_eq!((score.count, score.unmatched), (195, 2984 - 195));
    assert_eq!(
        format!("{:.3} {:.3}", score.trans_mean_m, score.trans_std_m),
        "0.129 0.148"
    );
    assert_eq!(format!("{:.1}", score.rot_mean_deg), "3.1");
}
