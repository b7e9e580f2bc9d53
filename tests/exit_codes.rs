//! The `botlab run` and `replay` exit codes and outputs (README, Commands): Ctrl-C or SIGTERM ends the
//! run after the tick in progress with every output written and `"partial": true`, exit
//! 130; a mission that fails exits 3; a run into a folder holding another run's files
//! leaves none of them looking like its own; a bad `--lcm` URL is refused at the flag.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// A Looper scenario in the hex arena, written to `dir/name.ron`.
fn scenario(dir: &Path, name: &str, laps: u32, duration_s: f64) -> PathBuf {
    let map = common::root().join("assets/hex_arena.map");
    let text = format!(
        r#"(
    name: "{name}",
    world: MapFile("{}"),
    start: (x: 0.0, y: 0.0, theta: 0.0),
    stack: (filter: (particles: 300)),
    task: Looper(laps: {laps}, side_m: 0.5),
    duration_s: {duration_s:?},
    seed: 3,
)"#,
        map.display()
    );
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Files another run left: a metrics.json, map.png and slam.log of its own, and a file
/// that is not botlab's.
fn prefill_stale(out: &Path) {
    std::fs::create_dir_all(out).unwrap();
    std::fs::write(
        out.join("metrics.json"),
        r#"{"name": "stale", "partial": false}"#,
    )
    .unwrap();
    std::fs::write(out.join("map.png"), "stale").unwrap();
    std::fs::write(out.join("slam.log"), "stale").unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
}

/// Runs botlab with `args`, lets it work for 4 s, sends it `signal` (`-INT`, `-TERM`)
/// and returns what it printed and how it exited.
fn interrupted(args: &[std::ffi::OsString], signal: &str) -> std::process::Output {
    let child = spawn(args);
    std::thread::sleep(Duration::from_secs(4));
    send(signal, &child);
    child.wait_with_output().unwrap()
}

/// botlab started with `args`, its stdout and stderr piped.
fn spawn(args: &[std::ffi::OsString]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("botlab starts")
}

/// Sends `signal` (`-INT`, `-TERM`) to `child`.
fn send(signal: &str, child: &std::process::Child) {
    let kill = Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
}

fn metrics(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap()
}

/// The run's files are its own: the stale ones are gone or rewritten, others kept.
fn assert_no_stale_files(out: &Path, name: &str) {
    let m = metrics(out);
    assert_eq!(m["name"], name);
    assert_ne!(std::fs::read(out.join("map.png")).unwrap(), b"stale");
    // `run` writes slam.log as `replay` does: the estimates and the map once a second.
    let (channels, ordered) = common::log_channels(&out.join("slam.log"));
    assert!(ordered, "slam.log events go back in time");
    let steps = m["steps"].as_u64().unwrap();
    assert_eq!(
        channels["SLAM_MAP"],
        common::slam_maps_for(steps),
        "{channels:?}"
    );
    assert!(channels["SLAM_POSE"] > 0, "{channels:?}");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    for f in [
        "slam.tum",
        "truth.tum",
        "odometry.tum",
        "map.map",
        "map.pgm",
        "map.yaml",
        "localization.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
}

/// A run that would go on for ever (`long`, 1000 laps) into `dir/out`, stale files put
/// there first: its output folder and arguments.
fn long_run(dir: &Path) -> (PathBuf, Vec<std::ffi::OsString>) {
    let long = scenario(dir, "long", 1000, 100_000.0);
    let out = dir.join("out");
    prefill_stale(&out);
    let mut args = vec!["run".into(), "--quiet".into(), "--out".into()];
    args.extend([out.clone().into_os_string(), long.into_os_string()]);
    (out, args)
}

#[test]
fn ctrl_c_during_run_writes_every_output_marked_partial_and_exits_130() {
    let dir = common::scratch("exit_codes_sigint");
    let (out, args) = long_run(&dir);
    let output = interrupted(&args, "-INT");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(130), "{stdout}");
    let m = metrics(&out);
    assert_eq!(m["partial"], true);
    assert!(m["steps"].as_u64().unwrap() > 0);
    assert_eq!(m["mission_status"], "Running");
    assert!(stdout.contains("PARTIAL"), "{stdout}");
    assert_no_stale_files(&out, "long");
}

#[test]
fn two_ctrl_c_a_millisecond_apart_are_one_stop_with_every_output_written() {
    // As GNU timeout delivers SIGINT: to the child, then to its process group.
    let dir = common::scratch("exit_codes_sigint_twice");
    let (out, args) = long_run(&dir);
    let child = spawn(&args);
    std::thread::sleep(Duration::from_secs(4));
    send("-INT", &child);
    std::thread::sleep(Duration::from_millis(1));
    send("-INT", &child);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(!stderr.contains("exiting at once"), "{stderr}");
    let m = metrics(&out);
    assert_eq!(m["partial"], true);
    assert!(String::from_utf8_lossy(&output.stdout).contains("PARTIAL"));
    assert_no_stale_files(&out, "long");
}

#[test]
fn a_second_ctrl_c_two_seconds_later_exits_at_once() {
    // The first stop's outputs cannot be written: slam.tum, the first of them, is a
    // pipe nobody reads (made once the run has cleared its folder), so the writing
    // would wait forever. The second signal, 2 s later, ends the process.
    let dir = common::scratch("exit_codes_sigint_later");
    let (out, args) = long_run(&dir);
    let mut child = spawn(&args);
    std::thread::sleep(Duration::from_secs(4));
    let fifo = Command::new("mkfifo")
        .arg(out.join("slam.tum"))
        .status()
        .unwrap();
    assert!(fifo.success());
    send("-INT", &child);
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "still writing the outputs after the first signal"
    );
    send("-INT", &child);
    // Without the exit it would wait on the pipe for ever: 60 s is a hang, not a pace.
    let mut waited = 0;
    while child.try_wait().unwrap().is_none() && waited < 600 {
        std::thread::sleep(Duration::from_millis(100));
        waited += 1;
    }
    if child.try_wait().unwrap().is_none() {
        let _ = child.kill();
        panic!("no exit 60 s after the second signal");
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    eprintln!(
        "exited {:.1} s after the second signal",
        waited as f64 * 0.1
    );
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("second stop signal: exiting at once"),
        "{stderr}"
    );
    assert!(
        !out.join("metrics.json").exists(),
        "no output after slam.tum"
    );
}

#[test]
fn a_failed_mission_exits_3_and_leaves_no_stale_file() {
    let dir = common::scratch("exit_codes_failed");
    // One lap cannot be driven in 3 s.
    let short = scenario(&dir, "too_short", 1, 3.0);
    let out = dir.join("out");
    prefill_stale(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .arg(&short)
        .output()
        .expect("botlab run runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("task failed"), "{stderr}");
    let m = metrics(&out);
    assert_eq!(m["partial"], false);
    assert_eq!(m["mission_status"], "Running");
    assert_no_stale_files(&out, "too_short");
}

#[test]
fn bad_input_exits_1() {
    let dir = common::scratch("exit_codes_bad");
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, "(name: \"x\"").unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("out"))
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&output.stderr).starts_with("error: "));
}

#[test]
fn explore_suite_refuses_a_scenario_that_does_not_explore_naming_it() {
    let dir = common::scratch("exit_codes_suite_scenario");
    let looper = scenario(&dir, "laps", 1, 10.0);
    let output = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["explore-suite", "--worlds", "1", "--out"])
        .arg(dir.join("out"))
        .arg("--scenario")
        .arg(&looper)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        err.contains("laps.ron") && err.contains("task: Explore"),
        "{err}"
    );
    assert!(!dir.join("out").join("arena_1").exists(), "no arena ran");
}

#[test]
fn sigterm_during_a_paced_replay_writes_every_output_marked_partial_and_exits_130() {
    // At real time the 30 s log is still replaying when the signal comes.
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let dir = common::scratch("exit_codes_replay_sigterm");
    let out = dir.join("out");
    prefill_stale(&out);
    let mut args: Vec<std::ffi::OsString> = ["replay", "--quiet", "--speed", "1", "--out"]
        .map(Into::into)
        .into();
    args.extend([out.clone().into_os_string(), log.clone().into_os_string()]);
    let output = interrupted(&args, "-TERM");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(130), "{stdout}");
    let m = metrics(&out);
    assert_eq!(m["partial"], true);
    // Some ticks ran, and fewer than the whole log's (about 305 at 10 Hz).
    let steps = m["steps"].as_u64().unwrap();
    assert!(steps > 0 && steps < 290, "{steps} steps");
    assert!(stdout.contains("PARTIAL"), "{stdout}");
    // A replay writes slam.log: the stale one was replaced by this replay's.
    assert_ne!(std::fs::read(out.join("slam.log")).unwrap(), b"stale");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(m["name"], log.display().to_string());
}

#[test]
fn a_bad_lcm_url_is_refused_naming_the_flag() {
    let dir = common::scratch("exit_codes_bad_lcm");
    for url in [
        "udpm://10.1.2.3:7667",
        "udpm://239.255.76.67:7673?ttl=x",
        "tcpq://x",
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_botlab"))
            .args(["run", "scenarios/smoke.ron", "--quiet", "--out"])
            .arg(dir.join("out"))
            .arg(format!("--lcm={url}"))
            .current_dir(common::root())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{url}: {stderr}");
        assert!(
            stderr.contains("--lcm") && stderr.contains(url),
            "{url}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn a_reader_that_goes_away_ends_botlab_quietly_not_with_a_panic() {
    // `botlab config | head -0`: the pipe's read end is closed before botlab starts.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let output = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .arg("config")
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(141), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
