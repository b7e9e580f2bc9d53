//! Real data (issue 4): the course's drive-square log replayed through the same schedule
//! in SLAM mode, scored against its motion-capture truth.
//!
//! The log's TRUE_POSE messages are stamped on arrival, in bursts (gaps of 150-370 ms,
//! then samples 1.5 ms apart), so the reference is scored two ways: as recorded, and
//! re-stamped at the motion capture's even rate (`replay::retime`).

mod common;

use botlab::config::StackConfig;
use botlab::output::report::Metrics;
use botlab::replay::retime::retime_bursts;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::replay::{ReplayOptions, replay};

fn run(timing: ScanTiming, name: &str) -> Metrics {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let stream = SensorStream::from_lcm(&log, "TRUE_POSE", &timing).expect("the log reads");
    assert!(stream.damage.is_empty(), "{:?}", stream.damage);
    let out = common::scratch(name);
    let opts = ReplayOptions {
        stack: StackConfig::default(),
        map: None,
        seed: 1,
        out_dir: out.clone(),
        progress: false,
        start: None,
    };
    let scans = stream.scans.len();
    let m = replay(&log, stream, &opts).expect("replay");
    eprintln!("{name}: {m:?}");
    // slam.log: every estimate, the map once a second and at the end, in time order.
    let (channels, ordered) = common::log_channels(&out.join("slam.log"));
    assert!(ordered, "slam.log events go back in time");
    assert_eq!(channels["SLAM_POSE"], scans, "one estimate per scan");
    assert_eq!(channels["SLAM_MAP"], common::slam_maps_for(m.steps));
    assert_eq!(channels["SLAM_PARTICLES"], 1);
    m
}

#[test]
fn drive_square_slam_with_the_defaults_meets_the_targets_against_the_retimed_reference() {
    // Act: the defaults (stamps as recorded).
    let m = run(ScanTiming::default(), "replay_drive_square");
    // Assert: every scan used; dead reckoning as the course measured it.
    assert_eq!(m.scans, 305);
    let odom = m.odometry_error_mean_m.unwrap();
    assert!((odom - 0.064).abs() < 0.002, "odometry error {odom}");
    let r = m.retimed_reference.expect("the log has TRUE_POSE");
    assert!(
        r.pose_error_mean_m <= 0.03 && r.pose_error_max_m <= 0.15,
        "SLAM against the re-timed reference: {r:?}"
    );
    assert!(r.pose_error_mean_m < 0.6 * r.odometry_error_mean_m, "{r:?}");
}

#[test]
fn drive_square_slam_beats_dead_reckoning_against_truth_as_recorded() {
    // Arrange: scans moved 0.1 s later, where they agree best with the reference as
    // recorded (whose stamps lag); no spread.
    let m = run(
        ScanTiming {
            time_offset_s: 0.1,
            spread_period_s: 0.0,
        },
        "replay_drive_square_offset",
    );
    let odom = m.odometry_error_mean_m.unwrap();
    let slam = m.pose_error_mean_m.unwrap();
    assert!(
        slam <= 0.03 && slam < 0.6 * odom,
        "SLAM mean error {slam} m"
    );
}

#[test]
fn the_reference_arrives_in_bursts_and_retimes_to_an_even_rate() {
    // The evidence for re-timing: raw intervals from ~0 to over 300 ms at a 100 Hz mean
    // rate; afterwards every interval is the rate's.
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let mut truth = SensorStream::from_lcm(&log, "TRUE_POSE", &ScanTiming::default())
        .expect("the log reads")
        .truth;
    let gaps = |t: &[botlab::geometry::StampedPose]| -> (f64, f64) {
        t.windows(2)
            .map(|w| w[1].t - w[0].t)
            .fold((f64::INFINITY, 0.0), |(lo, hi), d| (lo.min(d), hi.max(d)))
    };
    let (lo, hi) = gaps(&truth);
    let rate = (truth.len() - 1) as f64 / (truth.last().unwrap().t - truth[0].t);
    assert!(
        lo < 0.003 && hi > 0.3 && (rate - 100.0).abs() < 3.0,
        "{lo} {hi} {rate}"
    );
    retime_bursts(&mut truth, 100);
    let even = truth
        .windows(2)
        .filter(|w| (0.0095..0.0125).contains(&(w[1].t - w[0].t)))
        .count();
    let (lo, hi) = gaps(&truth);
    eprintln!(
        "re-timed: {even} of {} intervals 9.5-12.5 ms; {lo}..{hi}",
        truth.len() - 1
    );
    assert!(
        lo > 0.0095 && even as f64 > 0.95 * (truth.len() - 1) as f64,
        "{even} {lo} {hi}"
    );
}

#[test]
fn the_drive_square_written_as_a_2024_log_replays_as_the_original() {
    use botlab::lcm::codec::LcmMessage;
    use botlab::lcm::lidar::LidarMsg;
    use botlab::lcm::log::ReadMode;
    use botlab::lcm::log_io::{LogFile, LogWriter};
    use botlab::lcm::types::PoseMsg;
    // Arrange: the log as the 2024 software would have recorded it: MBOT_ODOMETRY,
    // thetas counter-clockwise, utimes on a 2026 wall clock, an IMU message of the
    // 2024 type (a fingerprint the 2021 decoder refuses), no 2021 motor commands.
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let file = LogFile::open(&log).expect("the log reads");
    let shift_us: i64 = 284_000_000_000_000;
    let dir = common::scratch("replay_drive_square_2024");
    let path = dir.join("drive_square_2024.log");
    let mut w = LogWriter::create(&path).unwrap();
    let mut imu_written = false;
    for ev in file.read(ReadMode::Strict).events {
        let t = ev.timestamp_us + shift_us;
        match ev.channel.as_str() {
            "LIDAR" => {
                let mut m = LidarMsg::decode(ev.data).unwrap();
                m.utime += shift_us;
                for r in &mut m.rays {
                    r.theta = (-f64::from(r.theta)).rem_euclid(std::f64::consts::TAU) as f32;
                    r.time += shift_us;
                }
                w.write_event(t, "LIDAR", &m.encode()).unwrap();
            }
            "ODOMETRY" | "TRUE_POSE" => {
                let mut p = PoseMsg::decode(ev.data).unwrap();
                p.utime += shift_us;
                let channel = match ev.channel.as_str() {
                    "ODOMETRY" => "MBOT_ODOMETRY",
                    c => c,
                };
                w.write_event(t, channel, &p.encode()).unwrap();
            }
            "MBOT_IMU" if !imu_written => {
                let mut data = vec![0x12, 0x34, 0x56, 0x78, 0x9a, 0xbc, 0xde, 0xf0];
                data.extend_from_slice(&[0; 40]);
                w.write_event(t, "MBOT_IMU", &data).unwrap();
                imu_written = true;
            }
            _ => {}
        }
    }
    w.flush().unwrap();
    drop(w);
    let read = |p: &std::path::Path| SensorStream::from_lcm(p, "TRUE_POSE", &ScanTiming::default());
    let original = read(&log).unwrap();
    let rewritten = read(&path).expect("the 2024 log reads");
    // Assert: the same scans in the stack's convention, the same odometry, then the
    // same figures from the replay.
    assert_eq!(
        rewritten.generation,
        Some(botlab::lcm::profile::LcmProfile::Y2024)
    );
    assert_eq!(rewritten.skipped_channels.get("MBOT_IMU"), Some(&1));
    assert_eq!(rewritten.scans.len(), original.scans.len());
    assert_eq!(rewritten.odometry.len(), original.odometry.len());
    for (a, b) in rewritten.scans.iter().zip(&original.scans) {
        for (x, y) in a.beams.iter().zip(&b.beams) {
            let d = botlab::geometry::wrap_angle(f64::from(x.angle_rad - y.angle_rad));
            assert!(d.abs() < 1e-5 && x.range_m == y.range_m, "{x:?} {y:?}");
        }
    }
    let opts = |name: &str| ReplayOptions {
        stack: StackConfig::default(),
        map: None,
        seed: 1,
        out_dir: dir.join(name),
        progress: false,
        start: None,
    };
    let m21 = replay(&log, original, &opts("y2021")).unwrap();
    let m24 = replay(&path, rewritten, &opts("y2024")).unwrap();
    let (a, b) = (
        m21.retimed_reference.unwrap().pose_error_mean_m,
        m24.retimed_reference.unwrap().pose_error_mean_m,
    );
    eprintln!("drive square, 2021 log {a:.4} m, as a 2024 log {b:.4} m");
    assert_eq!(m24.scans, m21.scans);
    assert!((a - b).abs() < 0.003, "2021 {a} m, 2024 {b} m");
}
