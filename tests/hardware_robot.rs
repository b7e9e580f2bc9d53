//! Issue 6: `botlab robot`'s code path (`run_robot`, the same function the command
//! calls) against a fake control board and a fake RPLidar on pseudo-terminals, driven
//! by the simulator's world: the Looper end to end, and the faults (silent lidar,
//! board port unplugged, corrupt packets). Everything runs on the wall clock.

mod common;

use std::sync::atomic::Ordering;
use std::time::Duration;

use botlab::geometry::{Pose2, StampedPose};
use botlab::hardware::config::OdometrySource;
use botlab::hardware::fake::{FakeRig, RigConfig};
use botlab::hardware::ports::Shared;
use botlab::hardware::recorder::RecordSummary;
use botlab::mapping::map_file::read_map;
use botlab::output::metrics::error_stats;
use botlab::output::record::RunRecord;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::robot::{RobotOptions, RobotReport, RobotTask, run_robot};
use botlab::sim::lidar_sim::LidarConfig;
use botlab::sim::world::World;

fn rig_config(seed: u64) -> RigConfig {
    let grid = read_map(&common::root().join("assets/hex_arena.map")).expect("hex arena");
    RigConfig {
        world: World::from_grid(grid),
        start: Pose2::new(0.0, 0.0, 0.0),
        robot: Default::default(),
        odometry_noise: Default::default(),
        lidar: LidarConfig {
            beams_per_turn: 250,
            scan_period_s: 0.1,
            ..Default::default()
        },
        board_hz: 50.0,
        seed,
    }
}

/// Faster than the report's 0.1 m/s so that laps take seconds, not minutes; fewer
/// particles, as the test shares two cores.
fn robot_config(
    rig: &FakeRig,
    rc: &RigConfig,
    laps: u32,
) -> botlab::hardware::config::HardwareConfig {
    let mut cfg = rig.robot_config(rc);
    cfg.looper.laps = laps;
    cfg.looper.side_m = 0.8;
    cfg.stack.filter.particles = 300;
    let c = &mut cfg.stack.controller;
    (c.kt, c.kr, c.max_linear_mps, c.max_angular_radps) = (1.5, 2.0, 0.25, 1.2);
    c.position_tolerance_m = 0.03;
    cfg.validate().expect("valid config");
    cfg
}

/// The estimate's position error against the fake's true track.
fn localization_error(app: &bevy_app::App, truth: &[StampedPose]) -> (f64, f64, f64) {
    let est = &app.world().resource::<RunRecord>().estimates;
    let s = error_stats(est, truth);
    let last = est.last().expect("estimates");
    let true_last = botlab::geometry::interpolate_track(truth, last.t).expect("truth covers it");
    (s.mean_m, s.max_m, last.pose.distance(&true_last))
}

fn print_report(name: &str, r: &RobotReport) {
    eprintln!(
        "{name}: {} ticks in {:.1} s, {} overruns (longest {:.0} ms), {:?}\n  {:?}\n  recorded {:?}",
        r.ticks,
        r.wall_time_s,
        r.overruns,
        r.longest_tick_s * 1e3,
        r.mission_status,
        r.counters,
        r.record.counts
    );
}

/// Replays the log as `botlab replay` reads it and checks every channel's count.
fn assert_log_reads_back(record: &RecordSummary) {
    assert_eq!(record.error, None);
    let s = SensorStream::from_lcm(&record.path, "TRUE_POSE", &ScanTiming::default())
        .expect("log replays");
    assert!(s.damage.is_empty(), "{:?}", s.damage);
    let count = |c: &str| record.counts.get(c).copied().unwrap_or(0) as usize;
    assert_eq!(s.scans.len() + s.short_scans, count("LIDAR"));
    // Every recorded ODOMETRY is replayed or counted by the plausibility gate.
    assert_eq!(
        s.odometry.len() as u64 + s.odometry_gate.rejected_total(),
        count("ODOMETRY") as u64
    );
    for (channel, n) in &record.counts {
        if channel != "LIDAR" && channel != "ODOMETRY" {
            assert_eq!(
                s.skipped_channels.get(channel).copied(),
                Some(*n as usize),
                "{channel}"
            );
        }
    }
}

/// The rigs run on the wall clock, each with a fake world, a fake board, a fake lidar
/// and the stack's threads: run in parallel on a 2-core machine, they starve each
/// other's timing (a 1.4 s timesync gap was seen). One rig at a time.
static ONE_RIG: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_rig() -> std::sync::MutexGuard<'static, ()> {
    // A failed test poisons the lock; the next rig is independent of it.
    ONE_RIG.lock().unwrap_or_else(|e| e.into_inner())
}

#[test]
fn looper_on_the_fake_robot_localizes_keeps_timesync_and_records_a_replayable_log() {
    let _rig = one_rig();
    // Arrange: the fakes in the hex arena, the robot config pointing at them.
    let rc = rig_config(11);
    let rig = FakeRig::start("e2e", &rc).expect("fakes start");
    let cfg = robot_config(&rig, &rc, 3);
    let out = common::scratch("hardware_e2e");
    let opts = RobotOptions {
        task: RobotTask::Looper,
        map: None,
        log: out.join("robot.log"),
        max_duration_s: Some(150.0),
        over_lcm: None,
    };
    // Act.
    let (app, report) = run_robot(&cfg, &opts, Shared::default()).expect("run");
    let truth = rig.world.truth();
    let collisions = rig.world.lock().collisions();
    let board = rig.board.control.log();
    drop(rig);
    print_report("e2e", &report);
    // Assert: three laps, no collision, localized within 5 cm of the true pose.
    assert_eq!(format!("{:?}", report.mission_status), "Completed");
    assert_eq!(collisions, 0);
    let (mean, max, last) = localization_error(&app, &truth);
    eprintln!("e2e localization: mean {mean:.4} m, max {max:.4} m, final {last:.4} m");
    assert!(mean <= 0.05, "mean error {mean:.4} m");
    assert!(last <= 0.05, "final error {last:.4} m");
    // Timesync kept coming at 10 Hz on average, never with a gap the board's 1 s
    // watchdog would see (the worst gap is printed: on a loaded two-core machine the
    // threads are sometimes not scheduled for a few hundred ms); nothing was published
    // before the first.
    let gaps = board.timesyncs.windows(2).map(|w| w[1] - w[0]);
    let worst = gaps.fold(0.0, f64::max);
    let rate = board.timesyncs.len() as f64 / report.wall_time_s;
    eprintln!(
        "e2e timesync: {} at {rate:.1} Hz, worst gap {worst:.3} s",
        board.timesyncs.len()
    );
    assert!(worst < 1.0 && rate >= 8.0, "worst gap {worst} s, {rate} Hz");
    assert_eq!(board.published_before_timesync, 0);
    assert_eq!(board.motor_timeouts, 0);
    assert_eq!(
        report.counters.board_bad_checksums + report.counters.board_bad_headers,
        0
    );
    // The last command the board got is a stop.
    assert_eq!(board.commands.last().map(|c| (c.1, c.2)), Some((0.0, 0.0)));
    // The log reads back with every channel's count, and `botlab replay` runs on it.
    assert_log_reads_back(&report.record);
    let lidar = report.record.counts["LIDAR"];
    assert!(lidar as f64 >= 8.0 * report.wall_time_s, "{lidar} turns");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["replay", "--quiet", "--particles", "100", "--out"])
        .arg(out.join("replay"))
        .arg(&report.record.path)
        .status()
        .expect("botlab replay runs");
    assert!(status.success());
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(
        metrics["scans"].as_u64().unwrap() + metrics["short_scans"].as_u64().unwrap(),
        lidar
    );
}

#[test]
fn faults_silent_lidar_unplugged_board_and_corrupt_packets_stop_the_robot_and_recover() {
    let _rig = one_rig();
    // Arrange: 10 % of the board's packets and of the lidar's samples corrupted.
    let rc = rig_config(12);
    let rig = FakeRig::start("faults", &rc).expect("fakes start");
    *rig.board.control.corrupt_fraction.lock().unwrap() = 0.1;
    *rig.lidar.control.corrupt_fraction.lock().unwrap() = 0.1;
    let cfg = robot_config(&rig, &rc, 2);
    let out = common::scratch("hardware_faults");
    let opts = RobotOptions {
        task: RobotTask::Looper,
        map: None,
        log: out.join("robot.log"),
        max_duration_s: Some(60.0),
        over_lcm: None,
    };
    let shared = Shared::default();
    let (board, lidar) = (rig.board.control.clone(), rig.lidar.control.clone());
    let safety = shared.safety.clone();
    // The fault script, on the wall clock, while the robot runs.
    let script = std::thread::spawn(move || {
        let moving = |b: &botlab::hardware::fake::board::BoardLog| {
            b.commands.iter().any(|c| c.1 != 0.0 || c.2 != 0.0)
        };
        // A robot that never moves must fail the asserts below, not hang the join.
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        while !moving(&board.log()) {
            if std::time::Instant::now() > deadline {
                safety.stop.store(true, Ordering::Release);
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        std::thread::sleep(Duration::from_secs(4));
        lidar.silent.store(true, Ordering::Release);
        std::thread::sleep(Duration::from_millis(1500));
        lidar.silent.store(false, Ordering::Release);
        std::thread::sleep(Duration::from_secs(5));
        board.unplug_for(Duration::from_millis(1000));
        std::thread::sleep(Duration::from_secs(5));
        lidar.unplug_for(Duration::from_millis(1000));
        std::thread::sleep(Duration::from_secs(6));
        safety.stop.store(true, Ordering::Release);
    });
    // Act.
    let (app, report) = run_robot(&cfg, &opts, shared).expect("the run survives the faults");
    script.join().unwrap();
    let truth = rig.world.truth();
    let (board, lidar) = (rig.board.control.log(), rig.lidar.control.log());
    drop(rig);
    print_report("faults", &report);
    let c = &report.counters;
    let is_zero = |c: &(f64, f64, f64)| c.1 == 0.0 && c.2 == 0.0;

    // Silent lidar: the first zero command after the last sample came within 0.6 s,
    // motion resumed once scans returned.
    let (last_sample, first_again) = lidar.silences[0];
    let zero_at = board
        .commands
        .iter()
        .find(|c| c.0 > last_sample && is_zero(c))
        .expect("a stop")
        .0;
    let was_moving = board
        .commands
        .iter()
        .rev()
        .find(|c| c.0 <= last_sample)
        .is_some_and(|c| !is_zero(c));
    let resumed_at = board
        .commands
        .iter()
        .find(|c| c.0 > first_again && !is_zero(c))
        .expect("moves again")
        .0;
    eprintln!(
        "silent lidar: stop {:.3} s after the last sample, moving again {:.3} s after the first new one",
        zero_at - last_sample,
        resumed_at - first_again
    );
    assert!(
        was_moving,
        "the robot was moving when the lidar fell silent"
    );
    assert!(
        zero_at - last_sample <= 0.6,
        "stop after {:.3} s",
        zero_at - last_sample
    );
    assert!(c.lidar_restarts >= 1, "the scan was restarted");

    // Unplugged board: reopened, the new port's first command is a stop, then motion.
    assert_eq!(board.plugs.len(), 2);
    assert_eq!(c.board_opens, 2);
    let replug = board.plugs[1];
    let after: Vec<_> = board.commands.iter().filter(|c| c.0 >= replug).collect();
    assert!(
        is_zero(after[0]),
        "first command after reopening: {:?}",
        after[0]
    );
    assert!(
        after.iter().any(|c| !is_zero(c)),
        "moving again after the reopen"
    );
    eprintln!(
        "unplugged board: reopened {:.3} s after it came back",
        after[0].0 - replug
    );

    // Unplugged lidar: a stop at once (the port is down), reopened, scanning again.
    let (gone, back) = lidar.unplugs[0];
    let zero_at = board
        .commands
        .iter()
        .find(|c| c.0 > gone && is_zero(c))
        .expect("a stop")
        .0;
    let resumed_at = board
        .commands
        .iter()
        .find(|c| c.0 > back && !is_zero(c))
        .expect("moves again")
        .0;
    eprintln!(
        "unplugged lidar: stop {:.3} s after, moving again {:.3} s after it came back",
        zero_at - gone,
        resumed_at - back
    );
    assert!(zero_at - gone <= 0.3, "stop after {:.3} s", zero_at - gone);
    assert_eq!(c.lidar_opens, 2);

    // Corrupt packets: counted and dropped, the run went on and still localized.
    let dropped = c.board_bad_checksums + c.board_bad_headers;
    eprintln!(
        "corruption: board {} corrupted, {} candidates dropped, {} bad messages; lidar {} corrupted, {} positions failed the checks, {} implausible; {} of {} turns sent delivered, {} dropped",
        board.corrupted,
        dropped,
        c.board_bad_messages,
        lidar.corrupted,
        c.lidar_bad_samples,
        c.lidar_implausible_samples,
        c.scans,
        lidar.turns,
        c.dropped_turns
    );
    assert!(board.corrupted > 100 && dropped >= board.corrupted * 9 / 10);
    assert!(lidar.corrupted > 100 && c.lidar_bad_samples > 0);
    assert!(
        c.scans * 10 >= lidar.turns * 8,
        "only {} of {} turns delivered",
        c.scans,
        lidar.turns
    );
    let (mean, max, last) = localization_error(&app, &truth);
    eprintln!("faults localization: mean {mean:.4} m, max {max:.4} m, final {last:.4} m");
    assert!(mean <= 0.1, "mean error {mean:.4} m");
    let waypoints = app
        .world()
        .resource::<botlab::control::plugin::Mission>()
        .index;
    assert!(waypoints >= 3, "only {waypoints} waypoints reached");
    // Even so, the log reads back whole.
    assert_log_reads_back(&report.record);
}

#[test]
fn botlab_robot_stops_the_robot_and_closes_the_log_on_sigterm() {
    let _rig = one_rig();
    // Arrange: the fakes, and a config file naming their ports.
    let rc = rig_config(13);
    let rig = FakeRig::start("sigterm", &rc).expect("fakes start");
    // Odometry from the raw encoder counts, so that path runs end to end too.
    let mut cfg = robot_config(&rig, &rc, 2);
    cfg.odometry = OdometrySource::Encoders(Default::default());
    let out = common::scratch("hardware_sigterm");
    let config = out.join("robot.ron");
    std::fs::write(
        &config,
        ron::ser::to_string_pretty(&cfg, Default::default()).unwrap(),
    )
    .unwrap();
    // Published live too (TTL 0: this host only; port 7672, this test's own, not LCM's
    // default 7667 a viewer listens on), which must not disturb the robot.
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["robot", "--task", "looper", "--out"])
        .arg(&out)
        .arg(&config)
        .arg("--lcm=udpm://239.255.76.67:7672?ttl=0")
        .arg("--bridge=127.0.0.1:5172")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("botlab robot starts");
    // Act: once the robot moves, SIGTERM.
    let moving = || {
        rig.board
            .control
            .log()
            .commands
            .iter()
            .any(|c| c.1 != 0.0 || c.2 != 0.0)
    };
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while !moving() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(moving(), "the robot never moved");
    std::thread::sleep(Duration::from_secs(3));
    // The mbot_bridge protocol is served from the robot too (`--bridge`): SLAM_POSE
    // as a pose2D_t frame, as the Python API's read_slam_pose asks for it.
    let (mut ws, _) = tungstenite::connect("ws://127.0.0.1:5172").expect("the bridge serves");
    ws.send(tungstenite::Message::text(
        r#"{"type":"request","channel":"SLAM_POSE","dtype":"pose2D_t","as_bytes":true}"#,
    ))
    .unwrap();
    let reply = ws.read().unwrap();
    let _ = ws.close(None);
    let tungstenite::Message::Binary(pose) = reply else {
        panic!("SLAM_POSE: {reply:?}")
    };
    assert_eq!(pose.len(), 28);
    let signalled = botlab::hardware::safety::now_us() as f64 * 1e-6;
    let kill = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let output = child.wait_with_output().unwrap();
    let status = output.status;
    let stderr = String::from_utf8_lossy(&output.stderr);
    let board = rig.board.control.log();
    drop(rig);
    // Assert: a clean exit, a stop sent after the signal and nothing but stops after
    // it, and a log that reads back.
    assert!(status.success(), "{status:?}: {stderr}");
    // The publisher's closing figures: messages went out, none failed.
    let published = stderr
        .lines()
        .find_map(|l| {
            l.strip_prefix("lcm: ")
                .filter(|r| r.contains(" messages ("))
        })
        .unwrap_or_else(|| panic!("no lcm summary in {stderr}"));
    let messages: u64 = published.split(' ').next().unwrap().parse().unwrap();
    assert!(messages > 0, "{published}");
    assert!(published.contains(" 0 send errors"), "{published}");
    let after: Vec<_> = board.commands.iter().filter(|c| c.0 >= signalled).collect();
    let first_stop = after
        .iter()
        .find(|c| c.1 == 0.0 && c.2 == 0.0)
        .expect("a stop after the signal");
    eprintln!(
        "sigterm: stop {:.3} s after the signal",
        first_stop.0 - signalled
    );
    assert!(first_stop.0 - signalled <= 0.5);
    assert!(
        after
            .iter()
            .skip_while(|c| c.1 != 0.0 || c.2 != 0.0)
            .all(|c| c.1 == 0.0 && c.2 == 0.0)
    );
    let s = SensorStream::from_lcm(&out.join("robot.log"), "TRUE_POSE", &ScanTiming::default())
        .expect("log replays");
    assert!(s.damage.is_empty() && !s.scans.is_empty() && !s.odometry.is_empty());
    // The encoder odometry fed to the stack (ODOMETRY) follows the board's own
    // (MBOT_ODOMETRY, kept in the log): the polarities and scale are right.
    use botlab::lcm::codec::LcmMessage;
    let log = botlab::lcm::log_io::LogFile::open(out.join("robot.log")).unwrap();
    let events = log.read(botlab::lcm::log::ReadMode::Strict).events;
    let last = |channel: &str| {
        let e = events
            .iter()
            .rev()
            .find(|e| e.channel == channel)
            .expect(channel);
        botlab::lcm::types::PoseMsg::decode(e.data)
            .unwrap()
            .to_stamped()
            .pose
    };
    let (encoders, board) = (last("ODOMETRY"), last("MBOT_ODOMETRY"));
    eprintln!("sigterm: encoder odometry {encoders:?}, board odometry {board:?}");
    assert!(board.distance(&Pose2::default()) > 0.2, "the robot drove");
    assert!(encoders.distance(&board) < 0.05 && (encoders.theta - board.theta).abs() < 0.1);
    assert!(out.join("slam.tum").exists());
}

#[test]
fn localize_task_on_the_map_stays_put_and_finds_the_true_pose() {
    let _rig = one_rig();
    // Arrange: the robot away from the origin, the particles spread around a start
    // guess that is 5 cm and 0.1 rad off; the true world as the map.
    let mut rc = rig_config(14);
    rc.start = Pose2::new(0.1, -0.1, 0.3);
    let rig = FakeRig::start("localize", &rc).expect("fakes start");
    let mut cfg = robot_config(&rig, &rc, 1);
    cfg.start = Pose2::new(0.14, -0.07, 0.4);
    cfg.stack.filter.initial_xy_std_m = 0.05;
    cfg.stack.filter.initial_theta_std_rad = 0.1;
    let out = common::scratch("hardware_localize");
    let opts = RobotOptions {
        task: RobotTask::Localize,
        map: Some(read_map(&common::root().join("assets/hex_arena.map")).unwrap()),
        log: out.join("robot.log"),
        max_duration_s: Some(4.0),
        over_lcm: None,
    };
    // Act.
    let (app, report) = run_robot(&cfg, &opts, Shared::default()).expect("run");
    let truth = rig.world.truth();
    let board = rig.board.control.log();
    drop(rig);
    print_report("localize", &report);
    // Assert: never commanded to move, never moved, and the estimate converged.
    assert!(board.commands.iter().all(|c| c.1 == 0.0 && c.2 == 0.0));
    let moved = truth.last().unwrap().pose.distance(&rc.start);
    assert!(moved < 1e-9, "moved {moved} m");
    let est = app.world().resource::<RunRecord>().estimates.clone();
    assert!(est.len() >= 20, "{} estimates", est.len());
    let last = est.last().unwrap().pose;
    let (d, dth) = (
        last.distance(&rc.start),
        (last.theta - rc.start.theta).abs(),
    );
    eprintln!(
        "localize: final error {d:.4} m, {dth:.4} rad after {} scans",
        est.len()
    );
    assert!(d <= 0.03 && dth <= 0.05, "{d} m, {dth} rad");
}

#[test]
fn checksum_valid_absurd_odometry_never_reaches_the_filter_and_its_log_replays_in_bounded_ticks() {
    use botlab::hardware::fake::board::AbsurdOdometry;
    let _rig = one_rig();
    // Arrange: the fakes; once the robot moves, 4 rounds of every kind of absurd packet
    // (NaN theta, theta -2.41e38, x = -4,066,405 m, a 1.1 m / 158 degree jump, a stamp
    // 5 years ahead), one every 0.3 s.
    let rc = rig_config(15);
    let rig = FakeRig::start("absurd", &rc).expect("fakes start");
    let cfg = robot_config(&rig, &rc, 2);
    let out = common::scratch("hardware_absurd");
    let opts = RobotOptions {
        task: RobotTask::Looper,
        map: None,
        log: out.join("robot.log"),
        max_duration_s: Some(120.0),
        over_lcm: None,
    };
    const ROUNDS: usize = 4;
    let board = rig.board.control.clone();
    let script = std::thread::spawn(move || {
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        while !board
            .log()
            .commands
            .iter()
            .any(|c| c.1 != 0.0 || c.2 != 0.0)
        {
            if std::time::Instant::now() > deadline {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        for _ in 0..ROUNDS {
            for kind in AbsurdOdometry::ALL {
                board.inject.lock().unwrap().push_back(kind);
                std::thread::sleep(Duration::from_millis(300));
            }
        }
    });
    // Act.
    let (app, report) = run_robot(&cfg, &opts, Shared::default()).expect("run");
    script.join().unwrap();
    let board = rig.board.control.log();
    drop(rig);
    print_report("absurd", &report);
    // Assert: every absurd packet was published and rejected, for its reason.
    let n = ROUNDS as u64;
    assert_eq!(board.injected.len() as u64, 5 * n, "{:?}", board.injected);
    let c = &report.counters;
    eprintln!(
        "absurd: {} injected, {} rejected {:?}, {} resyncs",
        board.injected.len(),
        c.odometry_rejected,
        c.odometry_rejected_by,
        c.odometry_resyncs
    );
    for reason in [
        "non_finite",
        "theta_range",
        "position_range",
        "jump",
        "host_clock",
    ] {
        assert_eq!(
            c.odometry_rejected_by.get(reason).copied(),
            Some(n),
            "{reason}"
        );
    }
    assert_eq!((c.odometry_rejected, c.odometry_resyncs), (5 * n, 0));
    // The laps were completed, and the estimate never jumped more than 0.1 m.
    assert_eq!(format!("{:?}", report.mission_status), "Completed");
    let est = &app.world().resource::<RunRecord>().estimates;
    let worst = est
        .windows(2)
        .map(|w| w[0].pose.distance(&w[1].pose))
        .fold(0.0, f64::max);
    eprintln!(
        "absurd: largest step of the estimate {worst:.4} m over {} scans",
        est.len()
    );
    assert!(worst <= 0.1, "the estimate jumped {worst} m");
    // The log holds the absurd packets as received; replay gates them the same way (the
    // stamps 5 years ahead as far from their neighbours) and its tick count is bounded
    // by the run's length, not by the stamps.
    assert_log_reads_back(&report.record);
    let s = SensorStream::from_lcm(&report.record.path, "TRUE_POSE", &ScanTiming::default())
        .expect("log replays");
    let g = &s.odometry_gate;
    eprintln!("absurd replay gate: {g:?}");
    assert_eq!(g.rejected_total(), 5 * n);
    assert_eq!(g.rejected.get("stamp_gap").copied(), Some(n));
    let span = s.end_time() - s.start_time();
    let limit = botlab::run::replay::replay_tick_limit(&s);
    let bound = ((report.wall_time_s + 5.0) / 0.1) as u64 + s.scans.len() as u64 + 2;
    eprintln!("absurd replay: span {span:.1} s, tick limit {limit} (bound {bound})");
    assert!(span <= report.wall_time_s + 5.0, "span {span} s");
    assert!(limit <= bound, "{limit} > {bound}");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["replay", "--quiet", "--particles", "100", "--out"])
        .arg(out.join("replay"))
        .arg(&report.record.path)
        .status()
        .expect("botlab replay runs");
    assert!(status.success());
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("replay/metrics.json")).unwrap())
            .unwrap();
    let steps = metrics["steps"].as_u64().unwrap();
    eprintln!("absurd replay: {steps} ticks");
    assert!(steps <= limit, "{steps} ticks");
    assert_eq!(metrics["partial"], false);
    assert_eq!(metrics["odometry_gate"]["rejected"]["stamp_gap"], n);
}

#[test]
fn over_lcm_the_looper_drives_beside_a_stock_robot_and_a_silent_lidar_stops_it() {
    use botlab::hardware::fake::stock_lcm::FakeStockRobot;
    use botlab::lcm::profile::LcmProfile;
    use botlab::lcm::udpm::UdpmUrl;
    let _rig = one_rig();
    // Arrange: a stock robot on LCM (this test's own port, 7678), botlab beside it.
    let rc = rig_config(17);
    let url = UdpmUrl::parse("udpm://239.255.76.67:7678?ttl=0").unwrap();
    let robot = FakeStockRobot::start(&rc, &url).expect("the fake stock robot starts");
    let mut cfg = botlab::hardware::config::HardwareConfig {
        robot: rc.robot,
        start: rc.start,
        ..Default::default()
    };
    cfg.looper.laps = 2;
    cfg.looper.side_m = 0.8;
    cfg.stack.filter.particles = 300;
    let c = &mut cfg.stack.controller;
    (c.kt, c.kr, c.max_linear_mps, c.max_angular_radps) = (1.5, 2.0, 0.25, 1.2);
    c.position_tolerance_m = 0.03;
    let out = common::scratch("hardware_over_lcm");
    let opts = RobotOptions {
        task: RobotTask::Looper,
        map: None,
        log: out.join("robot.log"),
        max_duration_s: Some(120.0),
        over_lcm: Some((url, LcmProfile::Y2024)),
    };
    // The lidar driver dies for 3 s once the robot is under way.
    let silenced_at = std::sync::Arc::new(std::sync::Mutex::new(None::<f64>));
    let at = silenced_at.clone();
    let run = std::thread::scope(|s| {
        let r = &robot;
        s.spawn(move || {
            std::thread::sleep(Duration::from_secs(8));
            *at.lock().unwrap() = Some(botlab::hardware::safety::now_us() as f64 * 1e-6);
            r.silence_lidar_for(Duration::from_secs(3));
        });
        run_robot(&cfg, &opts, Shared::default()).expect("run")
    });
    let (app, report) = run;
    let truth = robot.world.truth();
    let collisions = robot.world.lock().collisions();
    let log = robot.log();
    drop(robot);
    print_report("over_lcm", &report);
    // Assert: the laps done, localized, commands streamed at 20 Hz, and zeros while
    // the lidar was silent (from the watchdog's timeout on) until it spoke again.
    assert_eq!(format!("{:?}", report.mission_status), "Completed");
    assert_eq!(collisions, 0);
    let (mean, _, last) = localization_error(&app, &truth);
    eprintln!("over_lcm localization: mean {mean:.4} m, final {last:.4} m");
    assert!(
        mean <= 0.05 && last <= 0.05,
        "mean {mean:.4} m, final {last:.4} m"
    );
    let rate = log.commands.len() as f64 / report.wall_time_s;
    eprintln!(
        "over_lcm: {} MBOT_VEL_CMD at {rate:.1} Hz",
        log.commands.len()
    );
    assert!(rate >= 15.0, "{rate} Hz");
    let t0 = silenced_at.lock().unwrap().expect("the lidar was silenced");
    let timeout = cfg.watchdog_timeout_s;
    let during: Vec<_> = log
        .commands
        .iter()
        .filter(|c| c.0 > t0 + timeout + 0.1 && c.0 < t0 + 2.9)
        .collect();
    assert!(
        !during.is_empty(),
        "commands kept coming while the lidar was silent"
    );
    assert!(
        during.iter().all(|c| c.1 == 0.0 && c.2 == 0.0),
        "moving while the lidar was silent: {during:?}"
    );
    assert_eq!(log.commands.last().map(|c| (c.1, c.2)), Some((0.0, 0.0)));
}
