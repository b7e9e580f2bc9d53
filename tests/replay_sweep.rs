//! Real data (issue 4, in progress): the staff's Sweep-lidar log (thetas decreasing),
//! robot standing still off-centre in the convex arena: SLAM and localization on the
//! staff's map both hold the pose, and the SLAM map agrees with the staff's.

mod common;

use botlab::config::StackConfig;
use botlab::core::Mode;
use botlab::geometry::StampedPose;
use botlab::mapping::map_file::read_map;
use botlab::output::coverage::occupied_agreement;
use botlab::output::tum::read_tum;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::replay::{ReplayOptions, replay};

/// Largest position error of `est` against `truth` after aligning their first poses.
fn aligned_max_error(est: &[StampedPose], truth: &[StampedPose]) -> f64 {
    let t = truth[0]
        .pose
        .compose(&est[0].pose.relative(&Default::default()));
    est.iter()
        .zip(truth)
        .map(|(e, r)| t.compose(&e.pose).distance(&r.pose))
        .fold(0.0, f64::max)
}

fn run(mode: Mode, name: &str) -> (f64, std::path::PathBuf) {
    let log = common::shared_data("botlab/logs/sweep_convex_10mx10m_5cm_offcenter.log");
    let staff = read_map(&common::shared_data(
        "botlab/maps/sweep_convex_10mx10m_5cm_offcenter.map",
    ))
    .unwrap();
    let stream = SensorStream::from_lcm(&log, "TRUE_POSE", &ScanTiming::default()).unwrap();
    let out = common::scratch(name);
    let stack = StackConfig {
        mode,
        ..Default::default()
    };
    let map = (mode == Mode::Localization).then_some(staff);
    let m = replay(
        &log,
        stream,
        &ReplayOptions {
            stack,
            map,
            seed: 1,
            out_dir: out.clone(),
            progress: false,
            start: None,
        },
    )
    .unwrap();
    assert!(m.scans > 100, "{m:?}");
    let est = read_tum(&out.join("slam.tum")).unwrap();
    let truth = read_tum(&out.join("truth.tum")).unwrap();
    (aligned_max_error(&est, &truth), out)
}

#[test]
fn sweep_slam_and_localization_hold_the_pose_and_the_maps_agree() {
    let (slam_err, slam_out) = run(Mode::Slam, "sweep_slam");
    let (loc_err, _) = run(Mode::Localization, "sweep_localization");
    eprintln!("sweep: SLAM max aligned error {slam_err:.4} m, localization {loc_err:.4} m");
    assert!(slam_err <= 0.03 && loc_err <= 0.03);
    let ours = read_map(&slam_out.join("map.map")).unwrap();
    let staff = read_map(&common::shared_data(
        "botlab/maps/sweep_convex_10mx10m_5cm_offcenter.map",
    ))
    .unwrap();
    let (a, b) = (
        occupied_agreement(&ours, &staff),
        occupied_agreement(&staff, &ours),
    );
    eprintln!(
        "sweep: {:.1} % of our walls near the staff's, {:.1} % of the staff's near ours",
        100.0 * a,
        100.0 * b
    );
    assert!(a >= 0.9 && b >= 0.8, "map agreement {a} / {b}");
}
