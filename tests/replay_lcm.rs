//! The LCM reader and the course message types on the real course logs
//! (`../shared/data/botlab/logs`, see `../shared/data/README.md`, "LCM event log
//! format"): the first LIDAR, ODOMETRY and TRUE_POSE messages decode to known values,
//! every event of a course channel decodes and re-encodes to its exact bytes, the
//! writer reproduces a whole log byte for byte, and cut, padded or corrupted copies of
//! a log give clear messages while keeping every whole event before the damage.

mod common;

use std::collections::BTreeMap;

use botlab::lcm::channels::CourseMessage;
use botlab::lcm::codec::{DecodeError, LcmMessage};
use botlab::lcm::lidar::LidarMsg;
use botlab::lcm::log::{DamageKind, LogReader, ReadMode};
use botlab::lcm::log_io::{LogFile, LogWriter};
use botlab::lcm::slam_types::{OccupancyGridMsg, ParticlesMsg, RobotPathMsg};
use botlab::lcm::types::PoseMsg;

const DRIVE_SQUARE: &str = "botlab/logs/drive_square_10mx10m_5cm.log";
const SWEEP: &str = "botlab/logs/sweep_convex_10mx10m_5cm_offcenter.log";

fn open(rel: &str) -> LogFile {
    LogFile::open(common::shared_data(rel)).expect("read log")
}

/// Re-encodes `m` and checks the bytes are the recorded ones.
fn same_bytes<M: LcmMessage>(m: &M, data: &[u8]) -> bool {
    m.encode() == data
}

#[test]
fn first_messages_decode_to_known_values() {
    let log = open(DRIVE_SQUARE);
    let out = log.read(ReadMode::Strict);
    let first = |ch: &str| out.events.iter().find(|e| e.channel == ch).expect(ch);

    let e = first("LIDAR");
    assert_eq!(
        (e.offset, e.number, e.timestamp_us),
        (0, 0, 1_524_668_943_233_127)
    );
    let lidar = LidarMsg::decode(e.data).unwrap();
    assert_eq!(
        (lidar.utime, lidar.rays.len()),
        (1_512_686_868_090_947, 293)
    );
    let (r0, rl) = (lidar.rays[0], lidar.rays[292]);
    assert_eq!(r0.range, f32::from_bits(0x3fc7_ef9e)); // 1.562 m
    assert_eq!((r0.theta, rl.theta), (0.003_272_492_4, 6.265_187));
    assert_eq!(
        (r0.time, rl.time),
        (1_512_686_868_091_731, 1_512_686_868_092_023)
    );
    assert_eq!((r0.intensity, rl.range), (47.0, 1.557));

    let e = first("TRUE_POSE");
    assert_eq!((e.offset, e.number), (6040, 3));
    let truth = PoseMsg::decode(e.data).unwrap();
    let bits = |p: &PoseMsg| (p.utime, p.x.to_bits(), p.y.to_bits(), p.theta.to_bits());
    assert_eq!(
        bits(&truth),
        (1_512_686_868_147_997, 0xbafa_a63b, 0x3a8d_9046, 0xbb9c_4086)
    );

    let e = first("ODOMETRY");
    assert_eq!((e.offset, e.number), (6820, 15));
    let odom = PoseMsg::decode(e.data).unwrap();
    assert_eq!(
        bits(&odom),
        (1_512_686_868_118_934, 0x38a1_7af6, 0xb2f2_8578, 0xba40_3d0e)
    );

    // The course conventions: thetas increase from 0 to 2π, so angles go clockwise.
    let scan = lidar.to_scan();
    assert_eq!(scan.time_s, 1_512_686_868.090_947);
    assert_eq!(scan.beams[0].angle_rad, -0.003_272_492_4);
    assert!((scan.beams[0].dt_s - 784e-6).abs() < 1e-6);
}

#[test]
fn every_course_event_decodes_and_re_encodes_exactly() {
    for (rel, expected) in [
        (
            DRIVE_SQUARE,
            &[
                ("CONTROLLER_PATH", 1),
                ("LCM_SELF_TEST", 1),
                ("LIDAR", 305),
                ("MBOT_ENCODERS", 556),
                ("MBOT_IMU", 556),
                ("MBOT_MOTOR_COMMAND", 1401),
                ("MBOT_TIMESYNC", 23),
                ("ODOMETRY", 1112),
                ("PATH_RECIEVED", 1),
                ("TRUE_POSE", 2451),
            ][..],
        ),
        (
            SWEEP,
            &[
                ("LCM_SELF_TEST", 1),
                ("LCM_TUNNEL_INTROSPECT", 1),
                ("LIDAR", 107),
                ("MBOT_ENCODERS", 530),
                ("MBOT_IMU", 530),
                ("MBOT_MOTOR_COMMAND", 1182),
                ("MBOT_TIMESYNC", 21),
                ("ODOMETRY", 1060),
                ("SLAM_MAP", 21),
                ("SLAM_PARTICLES", 101),
                ("SLAM_POSE", 101),
                ("TRUE_POSE", 1871),
            ][..],
        ),
    ] {
        let log = open(rel);
        let out = log.read(ReadMode::Strict);
        assert!(out.damage.is_empty(), "{:?}", log.describe_damage(&out));
        let mut counts = BTreeMap::new();
        for e in &out.events {
            *counts.entry(e.channel.as_str()).or_insert(0) += 1;
            let Some(decoded) = CourseMessage::decode(&e.channel, e.data) else {
                continue;
            };
            let msg = decoded.unwrap_or_else(|err| panic!("{rel}: event {}: {err}", e.number));
            let exact = match &msg {
                CourseMessage::Lidar(m) => same_bytes(m, e.data),
                CourseMessage::Odometry(m)
                | CourseMessage::TruePose(m)
                | CourseMessage::SlamPose(m) => same_bytes(m, e.data),
                CourseMessage::SlamMap(m) => same_bytes(m, e.data),
                CourseMessage::SlamParticles(m) => same_bytes(m, e.data),
                CourseMessage::ControllerPath(m) => same_bytes(m, e.data),
                CourseMessage::MotorCommand(m) => same_bytes(m, e.data),
                CourseMessage::Encoders(m) => same_bytes(m, e.data),
                CourseMessage::Imu(m) => same_bytes(m, e.data),
                CourseMessage::Timesync(m) => same_bytes(m, e.data),
            };
            assert!(
                exact,
                "{rel}: event {} on {} re-encodes differently",
                e.number, e.channel
            );
        }
        assert_eq!(
            counts,
            expected.iter().copied().collect::<BTreeMap<_, _>>(),
            "{rel}"
        );
    }
}

#[test]
fn slam_and_path_messages_hold_what_the_readme_says() {
    let log = open(SWEEP);
    let out = log.read(ReadMode::Strict);
    let data = |ch: &'static str| {
        out.events
            .iter()
            .filter(move |e| e.channel == ch)
            .map(|e| e.data)
    };
    for d in data("SLAM_PARTICLES") {
        assert_eq!(ParticlesMsg::decode(d).unwrap().particles.len(), 150);
    }
    let map = OccupancyGridMsg::decode(data("SLAM_MAP").next().unwrap()).unwrap();
    let grid = map.to_grid().unwrap();
    assert_eq!(
        (
            grid.geometry.width,
            grid.geometry.height,
            grid.geometry.origin_x
        ),
        (200, 200, -5.0)
    );
    // The Scanse Sweep's thetas decrease.
    let lidar = LidarMsg::decode(data("LIDAR").next().unwrap()).unwrap();
    assert!(
        lidar.rays.windows(2).all(|w| w[1].theta < w[0].theta),
        "thetas decrease"
    );

    let log = open(DRIVE_SQUARE);
    let out = log.read(ReadMode::Strict);
    let path = out
        .events
        .iter()
        .find(|e| e.channel == "CONTROLLER_PATH")
        .unwrap();
    let corners: Vec<(f32, f32)> = RobotPathMsg::decode(path.data)
        .unwrap()
        .path
        .iter()
        .map(|p| (p.x, p.y))
        .collect();
    assert_eq!(
        corners,
        [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)],
        "the 1 m square"
    );
}

#[test]
fn writer_reproduces_the_log_byte_for_byte() {
    let log = open(DRIVE_SQUARE);
    let out = log.read(ReadMode::Strict);
    let mut w = LogWriter::new(Vec::new(), 0);
    for e in &out.events {
        assert_eq!(
            w.write_event(e.timestamp_us, &e.channel, e.data).unwrap(),
            e.number
        );
    }
    w.flush().unwrap();
    assert!(
        w.into_inner() == log.bytes,
        "rewritten log differs from the original"
    );
}

#[test]
fn log_cut_mid_event_keeps_every_whole_event() {
    let log = open(DRIVE_SQUARE);
    let whole = log.read(ReadMode::Strict).events;
    let k = 1000;
    let cut = whole[k].offset + 20; // inside event k's header
    for mode in [ReadMode::Strict, ReadMode::Resync] {
        let out = LogReader::read_all(&log.bytes[..cut], mode);
        assert_eq!(out.events, whole[..k], "{mode:?}");
        assert_eq!(out.damage.len(), 1);
        let d = &out.damage[0];
        assert_eq!(
            d.kind,
            DamageKind::Truncated {
                needed: 28,
                available: 20
            }
        );
        assert_eq!(
            d.to_string(),
            format!(
                "byte offset {}: truncated event: needs 28 bytes, only 20 left in the file; skipped 20 bytes, reading stopped",
                whole[k].offset
            )
        );
    }
    // Cut inside the data of the last event.
    let last = whole.last().unwrap();
    let out = LogReader::read_all(&log.bytes[..log.bytes.len() - 3], ReadMode::Resync);
    assert_eq!(
        (out.events.len(), out.damage[0].offset),
        (whole.len() - 1, last.offset)
    );
}

#[test]
fn garbage_between_events_is_reported_and_skipped() {
    let log = open(DRIVE_SQUARE);
    let whole = log.read(ReadMode::Strict).events;
    let (k, at) = (500, whole[500].offset);
    let mut bytes = log.bytes.clone();
    bytes.splice(at..at, b"garbage! \xED\xA1\xDA".iter().copied());
    let strict = LogReader::read_all(&bytes, ReadMode::Strict);
    assert_eq!(strict.events, whole[..k]);
    let msg = strict.damage[0].to_string();
    assert!(
        msg.starts_with(&format!(
            "byte offset {at}: expected sync word 0xeda1da01, found 0x67617262"
        )),
        "{msg}"
    );

    let resync = LogReader::read_all(&bytes, ReadMode::Resync);
    assert_eq!(resync.events.len(), whole.len(), "every event survives");
    assert_eq!((resync.damage.len(), resync.skipped_bytes()), (1, 12));
    assert_eq!(resync.damage[0].resumed_at, Some(at + 12));
    assert!(
        resync
            .events
            .iter()
            .zip(&whole)
            .all(|(a, b)| (a.number, a.data) == (b.number, b.data))
    );
}

#[test]
fn absurd_length_is_damage_and_resync_recovers_the_rest() {
    let log = open(DRIVE_SQUARE);
    let whole = log.read(ReadMode::Strict).events;
    let k = 2000;
    let mut bytes = log.bytes.clone();
    let len_at = whole[k].offset + 24; // data length field
    bytes[len_at..len_at + 4].copy_from_slice(&0x7fff_ffffi32.to_be_bytes());
    let strict = LogReader::read_all(&bytes, ReadMode::Strict);
    assert_eq!(strict.events, whole[..k]);
    assert_eq!(
        strict.damage[0].kind,
        DamageKind::BadDataLength { len: i32::MAX }
    );
    let resync = LogReader::read_all(&bytes, ReadMode::Resync);
    assert_eq!(
        resync.events.len(),
        whole.len() - 1,
        "only the damaged event is lost"
    );
    assert_eq!(resync.damage[0].resumed_at, Some(whole[k + 1].offset));
    let file = LogFile {
        path: "x.log".into(),
        bytes: Vec::new(),
    };
    assert!(file.describe_damage(&resync)[0].starts_with(&format!(
        "x.log: byte offset {}: absurd data length",
        whole[k].offset
    )));
}

#[test]
fn corrupt_fingerprint_fails_only_that_message() {
    let log = open(DRIVE_SQUARE);
    let whole = log.read(ReadMode::Strict).events;
    let k = whole
        .iter()
        .filter(|e| e.channel == "LIDAR")
        .nth(3)
        .unwrap()
        .number as usize;
    let mut bytes = log.bytes.clone();
    let fp_at = whole[k].offset + 28 + "LIDAR".len();
    bytes[fp_at + 7] ^= 0xff;
    let out = LogReader::read_all(&bytes, ReadMode::Strict);
    assert!(out.damage.is_empty(), "the container is intact");
    let failures: Vec<(i64, DecodeError)> = out
        .events
        .iter()
        .filter_map(|e| match CourseMessage::decode(&e.channel, e.data) {
            Some(Err(err)) => Some((e.number, err)),
            _ => None,
        })
        .collect();
    assert_eq!(failures.len(), 1);
    assert_eq!(failures[0].0, k as i64);
    assert_eq!(
        failures[0].1.to_string(),
        "lidar_t: wrong fingerprint 0x89dc5b879a505630, expected 0x89dc5b879a5056cf"
    );
}
