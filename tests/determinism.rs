//! Issue 2: the same scenario and seed give byte-identical `slam.tum` whatever the
//! number of threads (separate processes, so the global thread pool really differs).

mod common;

use std::process::Command;

fn run(threads: usize, seed: u64) -> Vec<u8> {
    let out = common::scratch(&format!("determinism_t{threads}_s{seed}"));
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
