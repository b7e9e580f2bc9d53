//! The course's A* test suite on its six maps (`../shared/data/botlab/astar`): every pair
//! must be judged correct, with and without the wall cost, and the template's malformed
//! convex poses file must be reported by file and record rather than misread.

use std::path::PathBuf;

use botlab::eval::course_suite::{SuiteOptions, parse_poses, run_map, run_suite, run_suite_with};
use botlab::mapping::map_file::read_map;
use botlab::planning::astar::AstarConfig;

/// The suite's folder; fails with a clear message when the shared data is absent.
fn data_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/botlab/astar");
    assert!(
        dir.join("empty.map").is_file(),
        "data missing at {}",
        dir.display()
    );
    dir
}

#[test]
fn all_six_course_maps_pass() {
    let report = run_suite(&data_dir()).expect("suite runs");
    println!("{report}");
    for m in &report.maps {
        assert!(m.passed(), "{} failed:\n{report}", m.name);
    }
    assert_eq!(report.maps.len(), 6);
    assert!(
        report
            .to_string()
            .contains("COMPLETE! All 6 were passed! Good job!")
    );
}

#[test]
fn all_six_pass_with_exact_shortest_paths() {
    let opts = SuiteOptions {
        astar: AstarConfig {
            wall_cost: None,
            ..AstarConfig::default()
        },
        ..SuiteOptions::default()
    };
    let report = run_suite_with(&data_dir(), &opts).expect("suite runs");
    assert!(report.passed(), "{report}");
}

#[test]
fn template_convex_poses_are_reported_not_misread() {
    let path = data_dir().join("convex_poses.txt");
    let text = std::fs::read_to_string(&path).expect("readable");
    let err = parse_poses(&text, "convex_poses.txt")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("convex_poses.txt: record 3 (line 4): expected 5 fields"),
        "{err}"
    );
}

#[test]
fn narrow_impassable_pair_is_rejected_without_search() {
    // The 0.15 m gap: the pair across it is unreachable, found from the components.
    let dir = data_dir();
    let grid = read_map(&dir.join("narrow.map")).expect("map");
    let pairs = parse_poses(
        &std::fs::read_to_string(dir.join("narrow_poses.txt")).unwrap(),
        "narrow",
    )
    .unwrap();
    let report = run_map("narrow", &grid, &pairs[2..3], &SuiteOptions::default());
    let o = &report.pairs[0];
    assert!(!o.found && o.correct);
    assert_eq!(
        o.no_path,
        Some(botlab::planning::astar::NoPathReason::Unreachable)
    );
    assert_eq!(o.expanded, 0);
}
