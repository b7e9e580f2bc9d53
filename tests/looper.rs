//! Issue 2: the Looper scenario end to end in simulation, scored from the output files.

mod common;

use botlab::geometry::StampedPose;
use botlab::output::metrics::error_stats;
use botlab::output::tum::read_tum;
use botlab::run::{RunOptions, run_scenario};
use botlab::scenario::Scenario;

fn load(rel: &str) -> Scenario {
    Scenario::load(&common::root().join(rel)).expect("scenario loads")
}

#[test]
fn looper_slam_error_is_small_and_three_times_below_dead_reckoning() {
    // Arrange: the committed 4-lap Looper scenario.
    let scenario = load("scenarios/looper.ron");
    let out = common::scratch("looper");
    // Act.
    let m = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(out.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    // Assert, from the written files: slam.tum and odometry.tum against truth.tum.
    let read = |f: &str| -> Vec<StampedPose> { read_tum(&out.join(f)).unwrap() };
    let (slam, odom, truth) = (read("slam.tum"), read("odometry.tum"), read("truth.tum"));
    assert_eq!(slam.len(), truth.len());
    let s = error_stats(&slam, &truth);
    let o = error_stats(&odom, &truth);
    eprintln!(
        "looper: SLAM mean {:.4} max {:.4}; odometry mean {:.4} max {:.4}; {m:?}",
        s.mean_m, s.max_m, o.mean_m, o.max_m
    );
    assert_eq!(
        format!("{:?}", m.mission_status),
        "Completed",
        "all 4 laps driven"
    );
    assert_eq!(m.waypoints_reached, 16);
    assert_eq!(m.collisions, 0);
    assert!(
        s.mean_m <= 0.03,
        "SLAM mean error {:.4} m > 0.03 m",
        s.mean_m
    );
    assert!(
        3.0 * s.mean_m <= o.mean_m,
        "SLAM {:.4} m is not 3x below odometry {:.4} m",
        s.mean_m,
        o.mean_m
    );
    for f in ["map.map", "map.pgm", "map.yaml", "map.png", "metrics.json"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
}

#[test]
fn report_models_are_selectable_and_run_the_whole_lap() {
    // The report's models are selectable and run; on the smoke lap they must still
    // produce a full trajectory (their accuracy is what it is, and is printed).
    let scenario = load("scenarios/smoke.ron");
    let out = common::scratch("smoke_report");
    let m = run_scenario(
        &scenario,
        &RunOptions {
            out_dir: Some(out),
            report_models: true,
            ..Default::default()
        },
    )
    .unwrap();
    eprintln!(
        "report models on smoke: SLAM {:.4} m, odometry {:.4} m",
        m.pose_error_mean_m, m.odometry_error_mean_m
    );
    assert!(m.scans > 100);
    assert!(m.pose_error_mean_m.is_finite());
}
