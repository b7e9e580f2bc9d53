//! Issue 4: a simulated Looper run, recorded as a RON sensor stream, replays through
//! the same schedule (the replay source instead of the simulator) to a byte-identical
//! `slam.tum`.

mod common;

use botlab::replay::recording::read_recording;
use botlab::run::replay::{ReplayOptions, replay};
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, run_scenario};

#[test]
fn recorded_looper_replays_to_identical_slam_tum() {
    // Arrange: run the Looper in simulation, recording its sensor stream.
    let scenario = Scenario::load(&common::root().join("scenarios/looper.ron")).unwrap();
    let run_dir = common::scratch("record_looper");
    let rec_path = run_dir.join("looper.ron");
    let opts = RunOptions {
        out_dir: Some(run_dir.clone()),
        record: Some(rec_path.clone()),
        ..Default::default()
    };
    run_scenario(&scenario, &opts).unwrap();
    // Act: replay the recording with the same stack and seed.
    let rec = read_recording(&rec_path).unwrap();
    let replay_dir = common::scratch("replay_looper");
    let ropts = ReplayOptions {
        stack: scenario.stack.clone(),
        map: None,
        seed: rec.seed,
        out_dir: replay_dir.clone(),
        progress: false,
        start: Some(rec.start),
    };
    replay(&rec_path, rec.to_sensor_stream(), &ropts).unwrap();
    // Assert.
    let a = std::fs::read(run_dir.join("slam.tum")).unwrap();
    let b = std::fs::read(replay_dir.join("slam.tum")).unwrap();
    assert!(a.len() > 100_000, "a full run: {} bytes", a.len());
    assert!(a == b, "slam.tum differs between the run and its replay");
}
