//! Real data (issue 4, in progress): the course's drive-square log replayed through
//! the same schedule in SLAM mode, scored against its motion-capture truth.

mod common;

use botlab::config::StackConfig;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run_replay::{ReplayOptions, replay};

#[test]
fn drive_square_slam_beats_dead_reckoning() {
    // Arrange: the log, with the scans' stamps moved 0.1 s later (they agree best with
    // the motion capture then).
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let stream = SensorStream::from_lcm(
        &log,
        "TRUE_POSE",
        &ScanTiming {
            time_offset_s: 0.1,
            spread_period_s: 0.0,
        },
    )
    .expect("the log reads");
    assert!(stream.damage.is_empty(), "{:?}", stream.damage);
    let out = common::scratch("replay_drive_square");
    let opts = ReplayOptions {
        stack: StackConfig::default(),
        map: None,
        seed: 1,
        out_dir: out.clone(),
        progress: false,
        start: None,
    };
    // Act.
    let m = replay(&log, stream, &opts).expect("replay");
    eprintln!("drive_square: {m:?}");
    // Assert: every scan used, dead reckoning as the course measured it, SLAM well below.
    assert_eq!(m.scans, 305);
    let odom = m.odometry_error_mean_m.unwrap();
    assert!((odom - 0.064).abs() < 0.002, "odometry error {odom}");
    let slam = m.pose_error_mean_m.unwrap();
    assert!(
        slam < 0.035 && slam < 0.6 * odom,
        "SLAM mean error {slam} m"
    );
    assert!(out.join("slam.log").exists());
}
