//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target").join("test-out").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// `../shared/data/<rel>`, or a panic that says where the data was looked for.
pub fn shared_data(rel: &str) -> PathBuf {
    let p = root().join("..").join("shared").join("data").join(rel);
    assert!(
        p.exists(),
        "reference data missing: {} not found (tests read ../shared/data beside the checkout; see README)",
        p.display()
    );
    p
}

/// Events per channel of an LCM log (a run's `slam.log`), and whether their timestamps
/// never go back.
pub fn log_channels(path: &std::path::Path) -> (std::collections::BTreeMap<String, usize>, bool) {
    use botlab::lcm::log::ReadMode;
    let file = botlab::lcm::log_io::LogFile::open(path).expect("the log reads");
    let out = file.read(ReadMode::Strict);
    assert!(out.damage.is_empty(), "{:?}", file.describe_damage(&out));
    let mut counts = std::collections::BTreeMap::new();
    for e in &out.events {
        *counts.entry(e.channel.clone()).or_insert(0) += 1;
    }
    let ordered = out
        .events
        .windows(2)
        .all(|w| w[0].timestamp_us <= w[1].timestamp_us);
    (counts, ordered)
}

/// SLAM_MAP events a `slam.log` of `ticks` ticks holds: one on the first tick, one
/// every 10 ticks (a second) after, and the final map.
pub fn slam_maps_for(ticks: u64) -> usize {
    (ticks as usize).div_ceil(10) + 1
}
