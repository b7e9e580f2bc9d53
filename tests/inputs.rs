//! Nothing silently accepted, lost or misreported: each case the issue measured, with its
//! input and the expected exit code, message or count. Most run the binary as a user
//! would.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use botlab::config::StackConfig;
use botlab::replay::open::{LogOptions, open_log};
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::replay::{ReplayOptions, replay};

fn botlab(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("botlab runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_embedded_default_runs_from_any_directory() {
    let dir = common::scratch("front_door");
    let o = botlab(&["run", "--quiet", "--out", "o"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("o/metrics.json").exists());
    assert!(
        stdout(&o).contains("exploration Completed"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn a_scenario_asset_resolves_beside_the_scenario_and_errors_name_both() {
    let dir = common::scratch("assets_beside");
    let scenarios = common::root().join("scenarios");
    // From another directory, a shipped scenario still finds ../assets beside it.
    let o = botlab(
        &[
            "run",
            scenarios.join("smoke.ron").to_str().unwrap(),
            "--quiet",
            "--out",
            "o",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // A scenario whose map is missing names itself, the field and the resolved path.
    let text = std::fs::read_to_string(scenarios.join("smoke.ron"))
        .unwrap()
        .replace("../assets/hex_arena.map", "maps/nosuch.map");
    std::fs::write(dir.join("mine.ron"), text).unwrap();
    let o = botlab(&["run", "mine.ron", "--quiet"], &dir);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("mine.ron: world: maps/nosuch.map"), "{e}");
    assert_eq!(e.matches("os error 2").count(), 1, "printed once: {e}");
}

#[test]
fn a_file_that_is_not_a_log_is_refused_naming_what_was_expected() {
    let dir = common::scratch("not_a_log");
    let o = botlab(
        &[
            "replay",
            common::root().join("README.md").to_str().unwrap(),
            "--quiet",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("README.md: not a log botlab reads"), "{e}");
    assert!(e.contains("LCM event log") && e.contains("CARMEN"), "{e}");
}

#[test]
fn a_pose_channel_asked_for_and_absent_is_an_error() {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let dir = common::scratch("no_such_channel");
    let o = botlab(
        &[
            "replay",
            log.to_str().unwrap(),
            "--poses",
            "NOSUCH",
            "--quiet",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("--poses NOSUCH") && e.contains("TRUE_POSE"),
        "{e}"
    );
}

#[test]
fn relations_on_no_matching_pose_are_an_error_not_nan() {
    let dir = common::scratch("relations_none");
    std::fs::write(dir.join("t.tum"), "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n").unwrap();
    let rel = common::shared_data("carmen/intel.relations");
    let o = botlab(&["relations", "t.tum", rel.to_str().unwrap()], &dir);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("no relation") && !e.contains("NaN"), "{e}");
    assert!(!stdout(&o).contains("NaN"));
}

#[test]
fn flags_are_checked_at_the_flag() {
    let dir = common::scratch("flags");
    let smoke = common::root().join("scenarios/smoke.ron");
    let o = botlab(&["run", smoke.to_str().unwrap(), "--particles", "0"], &dir);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("--particles") && e.contains("at least 1"), "{e}");
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let o = botlab(&["replay", log.to_str().unwrap(), "--particles", "0"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--particles"), "{}", stderr(&o));
    let o = botlab(&["--version"], &dir);
    assert!(stdout(&o).contains("commit"), "{}", stdout(&o));
}

#[test]
fn plan_reads_the_ros_map_botlab_wrote_and_prints_millimetres() {
    let dir = common::scratch("plan_ros");
    let map = common::shared_data("botlab/astar/wide.map");
    let grid = botlab::mapping::map_file::read_map(&map).unwrap();
    botlab::mapping::ros_map::write_pgm_yaml(&grid, &dir.join("m.pgm"), &dir.join("m.yaml"))
        .unwrap();
    for file in [map.to_str().unwrap(), "m.yaml"] {
        let o = botlab(&["plan", file, "--from", "-5,5", "--to", "5,5"], &dir);
        assert_eq!(o.status.code(), Some(0), "{file}: {}", stderr(&o));
        let out = stdout(&o);
        assert!(out.lines().count() >= 2, "{out}");
        for line in out.lines() {
            let ok = line.split(' ').all(|v| {
                let (int, frac) = v
                    .trim_start_matches('-')
                    .split_once('.')
                    .unwrap_or(("", ""));
                !int.is_empty() && frac.len() == 3 && v.parse::<f64>().is_ok()
            });
            assert!(ok, "{file}: not millimetres: {line}");
        }
    }
}

#[test]
fn carmen_stamps_going_back_keep_every_scan_in_file_order() {
    // The Intel log's laser stamps step back four times (by 0.05-0.9 s; its ODOM lines
    // more often); its poses show
    // the file order is the driven one. Every scan is kept, in file order, re-timed.
    let path = common::shared_data("carmen/intel.gfs.log");
    let file_order: Vec<(f64, f64)> = std::fs::read_to_string(&path)
        .unwrap()
        .lines()
        .filter(|l| l.starts_with("FLASER"))
        .map(|l| {
            let t: Vec<f64> = l
                .split_whitespace()
                .skip(1)
                .filter_map(|v| v.parse().ok())
                .collect();
            let n = t[0] as usize;
            (t[1 + n], t[2 + n])
        })
        .collect();
    let log = open_log(
        &path,
        &LogOptions {
            synthetic_odometry: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let w = log
        .warnings
        .iter()
        .find(|w| w.contains("stamped earlier"))
        .unwrap_or_else(|| panic!("no warning: {:?}", log.warnings));
    // 4 laser lines; the ODOM lines step back too (GFS wrote a corrected pose stamped 0
    // after every scan), which this replay does not use (synthetic odometry).
    assert!(w.contains("4 laser and "), "{w}");
    assert!(w.contains("kept in file order"), "{w}");
    assert_eq!(log.stream.scans.len(), 910);
    let times: Vec<f64> = log.stream.scans.iter().map(|s| s.time_s).collect();
    assert!(times.windows(2).all(|w| w[1] > w[0]), "times increase");
    // The reference poses (the laser poses) come in the file's order.
    let got: Vec<(f64, f64)> = log
        .stream
        .truth
        .iter()
        .map(|p| (p.pose.x, p.pose.y))
        .collect();
    assert_eq!(got.len(), file_order.len());
    for (k, (g, f)) in got.iter().zip(&file_order).enumerate() {
        assert!(
            (g.0 - f.0).abs() < 1e-9 && (g.1 - f.1).abs() < 1e-9,
            "scan {k}: {g:?} vs {f:?}"
        );
    }
}

/// `%g` with 6 significant digits, as C's printf writes it.
fn drive_square() -> SensorStream {
    SensorStream::from_lcm(
        &common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log"),
        "TRUE_POSE",
        &ScanTiming::default(),
    )
    .unwrap()
}

#[test]
fn an_estimate_in_its_own_frame_is_also_scored_after_aligning_the_first_pose() {
    // The sweep log as re-recorded: the odometry starts at the origin (a fresh board)
    // while TRUE_POSE is in the motion capture's frame, starting at (0.755, 0.878).
    let path = common::shared_data("botlab/logs/sweep_convex_10mx10m_5cm_offcenter.log");
    let mut s = SensorStream::from_lcm(&path, "TRUE_POSE", &ScanTiming::default()).unwrap();
    let first = s.truth[0].pose;
    let mocap = botlab::geometry::Pose2::new(0.755, 0.878, 0.4);
    for p in &mut s.truth {
        p.pose = mocap.compose(&first.relative(&p.pose));
    }
    let dir = common::scratch("own_frame");
    let opts = ReplayOptions {
        stack: StackConfig::default(),
        map: None,
        seed: 1,
        out_dir: dir,
        progress: false,
        start: None,
    };
    let m = replay(&path, s, &opts).unwrap();
    let raw = m.pose_error_mean_m.unwrap();
    let aligned = m
        .aligned_first_pose
        .expect("frames differ: an aligned score");
    assert!(
        raw > 0.5,
        "the raw score measures the frames' offset: {raw}"
    );
    assert!(aligned.first_pose_offset_m > 0.5, "{aligned:?}");
    assert!(aligned.pose_error_mean_m < 0.05, "{aligned:?}");
}

#[test]
fn mapping_mode_is_not_scored_against_its_own_input_and_localization_reports_lost_share() {
    let dir = common::scratch("mapping_score");
    let mut stack = StackConfig::default();
    stack.mode = botlab::core::Mode::Mapping;
    let opts = |stack: StackConfig, out: &str, map| ReplayOptions {
        stack,
        map,
        seed: 1,
        out_dir: dir.join(out),
        progress: false,
        start: None,
    };
    let path = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let m = replay(&path, drive_square(), &opts(stack, "mapping", None)).unwrap();
    assert!(m.pose_error_mean_m.is_none() && m.scored_against.is_none());
    assert!(
        m.not_scored.as_deref().unwrap().contains("mapping"),
        "{:?}",
        m.not_scored
    );
    // Localization on another arena's map: the scans Lost are counted and printed.
    let wrong =
        botlab::mapping::map_file::read_map(&common::root().join("assets/hex_arena.map")).unwrap();
    let mut stack = StackConfig::default();
    stack.mode = botlab::core::Mode::Localization;
    let m = replay(
        &path,
        drive_square(),
        &opts(stack, "wrong_map", Some(wrong)),
    )
    .unwrap();
    let l = &m.localization;
    assert_eq!(l.scans_weighed, m.scans as usize, "{l:?}");
    assert!(l.scans_lost > 0 && !l.lost_at_s.is_empty(), "{l:?}");
    let o = botlab(
        &[
            "replay",
            path.to_str().unwrap(),
            "--mode",
            "localization",
            "--map",
            common::root()
                .join("assets/hex_arena.map")
                .to_str()
                .unwrap(),
            "--quiet",
            "--out",
            dir.join("cli").to_str().unwrap(),
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let expected = format!("Lost on {} of {} scans", l.scans_lost, l.scans_weighed);
    assert!(out.contains(&expected), "{expected}: {out}");
}

#[test]
fn the_intel_log_replays_with_the_defaults() {
    // No --stack: the map is fitted to the lab, the beams to its laser, the action
    // model to the synthetic odometry, and with scans 3.4 s apart every mapped cell is
    // a wall (the default's second-hit rule scored 0.83 m here); every scan is replayed
    // and scored on the relations, within 0.005 m of assets/stacks/intel.ron's 0.131 m.
    let dir = common::scratch("intel_defaults");
    let log = common::shared_data("carmen/intel.gfs.log");
    let o = botlab(
        &[
            "replay",
            log.to_str().unwrap(),
            "--synthetic-odometry",
            "1",
            "--quiet",
            "--out",
            "o",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    for note in [
        "map sized to the log",
        "beams kept to 14 m",
        "action model matched to the synthetic odometry",
        "occupied_threshold 0",
    ] {
        assert!(err.contains(note), "{note}: {err}");
    }
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(m["scans"].as_u64(), Some(910), "every laser line replayed");
    assert_eq!(m["records"]["used"]["scans"].as_u64(), Some(910));
    let rel = common::shared_data("carmen/intel.relations");
    let o = botlab(
        &[
            "relations",
            "o/slam.tum",
            rel.to_str().unwrap(),
            "--time-offset",
            "976052857.337",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("on 195 relations"), "{out}");
    let mean: f64 = out
        .split("slam.tum: ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no score in {out}"));
    assert!(mean <= 0.131 + 0.005, "{out}");
}

#[test]
fn botlab_config_prints_a_default_that_loads_back() {
    let dir = common::scratch("config_print");
    let o = botlab(&["config"], &dir);
    assert!(o.status.success());
    let c = StackConfig::parse(&stdout(&o), "config").unwrap();
    assert_eq!(c, StackConfig::default());
}

#[test]
fn the_map_grows_only_for_logs_that_leave_the_default_arena() {
    let map = StackConfig::default().map;
    let opts = LogOptions {
        synthetic_odometry: Some(1),
        ..Default::default()
    };
    for rel in [
        "botlab/logs/drive_square_10mx10m_5cm.log",
        "botlab/logs/sweep_convex_10mx10m_5cm_offcenter.log",
    ] {
        let log = open_log(&common::shared_data(rel), &opts).unwrap();
        assert!(
            log.fit_map(&map).is_none(),
            "{rel}: the course arena's 10 m map holds it"
        );
    }
    let intel = open_log(&common::shared_data("carmen/intel.gfs.log"), &opts).unwrap();
    let (grown, why) = intel
        .fit_map(&map)
        .expect("the Intel lab needs more than 10 m");
    assert!(
        grown.size_m >= 50.0 && grown.size_m % 5.0 == 0.0,
        "{grown:?}"
    );
    assert!(why.contains("map sized to the log"), "{why}");
    // Every reference pose has the beams' reach and a metre to the map's edge.
    assert!(
        grown.insert.max_range_m > map.insert.max_range_m,
        "{grown:?}"
    );
    let margin = grown.insert.max_range_m + 1.0;
    for p in &intel.stream.truth {
        assert!(
            (p.pose.x - grown.centre_x_m).abs() + margin <= grown.size_m / 2.0 + 1e-9
                && (p.pose.y - grown.centre_y_m).abs() + margin <= grown.size_m / 2.0 + 1e-9,
            "{:?} outside {grown:?}",
            p.pose
        );
    }
}
