//! Issue 2: the same scenario and seed give byte-identical `slam.tum` whatever the
//! number of threads (separate processes, so the global thread pool really differs);
//! and publishing the run live (`--lcm`) changes nothing of it.

mod common;

use std::process::Command;

fn run(threads: usize, seed: u64) -> Vec<u8> {
    run_with(threads, seed, "", &[])
}

/// `botlab run` with `extra` flags, in a folder of its own (`tag`: tests run at once).
fn run_with(threads: usize, seed: u64, tag: &str, extra: &[&str]) -> Vec<u8> {
    let out = common::scratch(&format!("determinism_t{threads}_s{seed}{tag}"));
    let status = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args([
            "run",
            "scenarios/smoke.ron",
            "--quiet",
            "--threads",
            &threads.to_string(),
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(&out)
        .args(extra)
        .current_dir(common::root())
        .status()
        .expect("botlab runs");
    assert!(status.success());
    std::fs::read(out.join("slam.tum")).expect("slam.tum written")
}

#[test]
fn slam_tum_is_identical_with_one_and_two_threads() {
    let one = run(1, 7);
    let two = run(2, 7);
    assert!(!one.is_empty());
    assert!(
        one == two,
        "slam.tum differs between --threads 1 and --threads 2"
    );
    // And the seed matters (the test could fail): another seed gives another trajectory.
    assert_ne!(one, run(2, 8));
}

#[test]
fn slam_tum_is_identical_with_and_without_lcm_publishing() {
    // TTL 0: the datagrams stay on this host; port 7671, this test's own, so a viewer on
    // LCM's default port 7667 never sees them.
    let quiet = run_with(2, 7, "_unpublished", &[]);
    let published = run_with(2, 7, "_lcm", &["--lcm=udpm://239.255.76.67:7671?ttl=0"]);
    assert!(!quiet.is_empty());
    assert!(quiet == published, "slam.tum differs with --lcm");
}

#[test]
fn the_report_models_eight_lane_casts_give_the_same_slam_tum_with_one_and_two_threads() {
    // The report's ray casts (eight rays per step in vectors) are a pure function of
    // each particle, like the field's lanes.
    let report = ["--models", "report"];
    let one = run_with(1, 7, "_report", &report);
    let two = run_with(2, 7, "_report", &report);
    assert!(!one.is_empty());
    assert!(
        one == two,
        "report model: slam.tum differs between 1 and 2 threads"
    );
    let defaults = run_with(1, 7, "_report_defaults", &[]);
    assert_ne!(
        one, defaults,
        "the report's models weigh otherwise than the defaults"
    );
}

/// `botlab ARGS --out DIR` in a folder of its own; the bytes of its slam.tum.
fn slam_tum_of(tag: &str, args: &[&str]) -> Vec<u8> {
    let out = common::scratch(&format!("determinism_{tag}"));
    let status = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(args)
        .args(["--quiet", "--out"])
        .arg(&out)
        .current_dir(common::root())
        .status()
        .expect("botlab runs");
    assert!(status.success(), "{args:?}");
    std::fs::read(out.join("slam.tum")).expect("slam.tum written")
}

#[test]
fn the_looper_and_the_drive_square_replay_are_identical_with_lcm_listening() {
    // Port 7680, this test's own; botlab listens on it too (nobody publishes there).
    let lcm = "--lcm=udpm://239.255.76.67:7680?ttl=0";
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let log = log.to_str().unwrap();
    for (name, args) in [
        ("looper", vec!["run", "scenarios/looper.ron"]),
        ("drive_square", vec!["replay", log]),
    ] {
        let quiet = slam_tum_of(&format!("{name}_quiet"), &args);
        let with_lcm = slam_tum_of(&format!("{name}_lcm"), &[&args[..], &[lcm]].concat());
        assert!(!quiet.is_empty(), "{name}");
        assert!(quiet == with_lcm, "{name}: slam.tum differs with --lcm");
    }
}
