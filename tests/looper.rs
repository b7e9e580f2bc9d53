//! Issue 2: the Looper scenario end to end in simulation, scored from the output files.

mod common;

use bevy_ecs::schedule::LogLevel;
use botlab::config::StackOverrides;
use botlab::control::plugin::MissionStatus;
use botlab::geometry::StampedPose;
use botlab::localization::config::FilterConfig;
use botlab::output::metrics::error_stats;
use botlab::output::tum::read_tum;
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, build_scenario_app, run_scenario};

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
    assert_eq!(m.collisions, Some(0));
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
    // The report's models are what the filter runs with when asked for (not the
    // defaults), they drive the whole smoke lap, and they give another trajectory.
    let scenario = load("scenarios/smoke.ron");
    let report = RunOptions {
        stack: StackOverrides {
            report_models: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let app = build_scenario_app(&scenario, &report, LogLevel::Error).unwrap();
    let used = *app.world().resource::<FilterConfig>();
    assert_eq!(
        used,
        FilterConfig {
            particles: scenario.stack.filter.particles,
            ..FilterConfig::report()
        }
    );
    assert_ne!(
        used, scenario.stack.filter,
        "the smoke scenario must not already use them"
    );
    let run = |opts: &RunOptions, tag: &str| {
        let out = common::scratch(tag);
        let m = run_scenario(
            &scenario,
            &RunOptions {
                out_dir: Some(out.clone()),
                ..opts.clone()
            },
        )
        .unwrap();
        (m, std::fs::read_to_string(out.join("slam.tum")).unwrap())
    };
    let (m, tum) = run(&report, "smoke_report");
    let (_, default_tum) = run(&RunOptions::default(), "smoke_default_models");
    eprintln!(
        "report models on smoke: SLAM {:.4} m, odometry {:.4} m, {}/{} waypoints",
        m.pose_error_mean_m.unwrap(),
        m.odometry_error_mean_m.unwrap(),
        m.waypoints_reached,
        m.waypoints_total
    );
    assert_eq!(m.mission_status, MissionStatus::Completed);
    assert_eq!(m.waypoints_reached, m.waypoints_total);
    assert!(m.waypoints_total > 0);
    assert_eq!(m.collisions, Some(0));
    assert_ne!(tum, default_tum, "the report's models changed nothing");
}
