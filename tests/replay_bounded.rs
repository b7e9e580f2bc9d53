//! A replay ends in bounded time whatever its stamps: the course's drive-square log with
//! one ODOMETRY stamped 5 years late replays in the ticks of the clean log (the sample is
//! counted by the plausibility gate, never delivered); and a property test over seeded
//! random logs (stamps huge, negative, extreme, duplicated, decreasing; poses NaN and
//! infinite) where every replay finishes, within the tick bound of its record counts.

mod common;

use std::path::Path;

use bevy_ecs::schedule::LogLevel;
use botlab::config::StackConfig;
use botlab::lcm::codec::LcmMessage;
use botlab::lcm::lidar::{LidarMsg, LidarRay};
use botlab::lcm::log::ReadMode;
use botlab::lcm::log_io::{LogFile, LogWriter};
use botlab::lcm::types::PoseMsg;
use botlab::replay::plugin::MAX_IDLE_TICKS;
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::replay::{ReplayOptions, build_replay_app, replay_tick_limit};
use botlab::run::tick_loop::{Clock, Ended, StopWhen, run_loop};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const FIVE_YEARS_US: i64 = 5 * 365 * 86_400 * 1_000_000;

fn options(particles: usize) -> ReplayOptions {
    let mut stack = StackConfig::default();
    stack.filter.particles = particles;
    ReplayOptions {
        stack,
        map: None,
        seed: 1,
        out_dir: std::env::temp_dir(),
        progress: false,
        start: None,
    }
}

/// Replays `stream` as `botlab replay` does (the same limit, the same stop); returns
/// the ticks and why it ended.
fn replay_ticks(stream: SensorStream, particles: usize) -> (u64, Ended) {
    let limit = replay_tick_limit(&stream);
    let mut app = build_replay_app(stream, &options(particles), LogLevel::Warn);
    let stop = StopWhen {
        max_ticks: Some(limit),
        source_finished: true,
        ..Default::default()
    };
    let r = run_loop(&mut app, Clock::Stepped, &stop, |_, _| {
        std::ops::ControlFlow::Continue(())
    });
    (r.ticks, r.ended)
}

/// A copy of `log` with the `which`-th ODOMETRY's utime moved by `shift_us`.
fn shift_one_odometry(log: &Path, out: &Path, which: usize, shift_us: i64) {
    let file = LogFile::open(log).unwrap();
    let events = file.read(ReadMode::Strict).events;
    let mut w = LogWriter::create(out).unwrap();
    let mut seen = 0;
    for e in &events {
        if e.channel == "ODOMETRY" {
            if seen == which {
                let mut p = PoseMsg::decode(e.data).unwrap();
                p.utime += shift_us;
                w.write_event(e.timestamp_us, &e.channel, &p.encode())
                    .unwrap();
                seen += 1;
                continue;
            }
            seen += 1;
        }
        w.write_event(e.timestamp_us, &e.channel, e.data).unwrap();
    }
    w.flush().unwrap();
}

#[test]
fn a_course_log_with_one_odometry_five_years_late_replays_in_the_clean_logs_ticks() {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let dir = common::scratch("replay_bounded_late");
    let late = dir.join("late.log");
    shift_one_odometry(&log, &late, 500, FIVE_YEARS_US);
    let t = ScanTiming::default();
    let clean = SensorStream::from_lcm(&log, "TRUE_POSE", &t).unwrap();
    let s = SensorStream::from_lcm(&late, "TRUE_POSE", &t).unwrap();
    // The late sample is counted, for its reason, and dropped.
    assert_eq!(s.odometry_gate.rejected_total(), 1, "{:?}", s.odometry_gate);
    assert_eq!(s.odometry_gate.rejected.get("stamp_gap"), Some(&1));
    assert_eq!(s.odometry.len() + 1, clean.odometry.len());
    assert_eq!(
        clean.odometry_gate.rejected_total(),
        0,
        "{:?}",
        clean.odometry_gate
    );
    let (clean_limit, limit) = (replay_tick_limit(&clean), replay_tick_limit(&s));
    let (ticks, ended) = replay_ticks(s, 100);
    let (clean_ticks, _) = replay_ticks(clean, 100);
    eprintln!(
        "5 years late: {ticks} ticks (limit {limit}); clean log {clean_ticks} (limit {clean_limit})"
    );
    assert_eq!(ended, Ended::SourceFinished);
    assert_eq!(limit, clean_limit);
    assert!(
        ticks <= clean_ticks + 1,
        "{ticks} ticks against {clean_ticks}"
    );
}

#[test]
fn a_scan_stamped_before_the_one_logged_before_it_keeps_its_place_in_the_log() {
    // The 100th LIDAR event's utime moved 2 s back: it stays 100th, re-timed between
    // its neighbours, with a warning; no scan is lost.
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let dir = common::scratch("replay_bounded_scan_back");
    let back = dir.join("back.log");
    let file = LogFile::open(&log).unwrap();
    let events = file.read(ReadMode::Strict).events;
    let mut w = LogWriter::create(&back).unwrap();
    let mut seen = 0;
    for e in &events {
        if e.channel == "LIDAR" {
            seen += 1;
            if seen == 100 {
                let mut l = LidarMsg::decode(e.data).unwrap();
                l.utime -= 2_000_000;
                w.write_event(e.timestamp_us, &e.channel, &l.encode())
                    .unwrap();
                continue;
            }
        }
        w.write_event(e.timestamp_us, &e.channel, e.data).unwrap();
    }
    w.flush().unwrap();
    let t = ScanTiming::default();
    let clean = SensorStream::from_lcm(&log, "TRUE_POSE", &t).unwrap();
    let s = SensorStream::from_lcm(&back, "TRUE_POSE", &t).unwrap();
    assert_eq!(s.scans.len(), clean.scans.len());
    assert!(
        s.damage
            .iter()
            .any(|d| d.contains("1 scans are stamped earlier")),
        "{:?}",
        s.damage
    );
    // Every scan but the moved one has its stamp; the moved one lies between its
    // neighbours, with its own beams (their ranges and angles; their times are offsets
    // from the scan's stamp).
    let shape = |s: &botlab::sensor::Scan| -> Vec<(f32, f32)> {
        s.beams.iter().map(|b| (b.range_m, b.angle_rad)).collect()
    };
    for (k, (a, b)) in s.scans.iter().zip(&clean.scans).enumerate() {
        assert_eq!(shape(a), shape(b), "scan {k} moved");
        if k != 99 {
            assert_eq!(a.time_s, b.time_s, "scan {k}");
        }
    }
    assert!(s.scans[99].time_s > s.scans[98].time_s && s.scans[99].time_s < s.scans[100].time_s);
}

/// A stamp near `t`, or (one time in four) an absurd one.
fn stamp(rng: &mut Xoshiro256PlusPlus, t: i64, prev: i64) -> i64 {
    if rng.random::<f64>() >= 0.25 {
        return t;
    }
    match rng.random_range(0..8) {
        0 => t + FIVE_YEARS_US * rng.random_range(1..1000),
        1 => -t - rng.random_range(0..i64::MAX / 4),
        2 => i64::MAX,
        3 => i64::MIN,
        4 => prev,
        5 => prev - rng.random_range(1..10_000_000),
        6 => 0,
        _ => t + rng.random_range(-100_000_000..100_000_000),
    }
}

/// A pose value, or (rarely) a NaN, an infinity or an absurd one.
fn value(rng: &mut Xoshiro256PlusPlus, v: f32) -> f32 {
    match rng.random_range(0..40) {
        0 => f32::NAN,
        1 => f32::INFINITY,
        2 => -3.0e38,
        3 => v + 50.0,
        _ => v,
    }
}

/// A random log: scans of 120 beams at 10 Hz, odometry at 50 Hz, reference poses,
/// with random absurd stamps and values.
fn random_log(path: &Path, rng: &mut Xoshiro256PlusPlus) {
    let mut w = LogWriter::create(path).unwrap();
    let t0: i64 = rng.random_range(-10_000_000_000..10_000_000_000_000);
    let duration_us = rng.random_range(500_000..4_000_000i64);
    let (mut prev_odom, mut prev_scan, mut prev_truth) = (t0, t0, t0);
    let mut t = t0;
    while t < t0 + duration_us {
        let dt = t - t0;
        let x = dt as f32 * 1e-7;
        if dt % 100_000 == 0 {
            let utime = stamp(rng, t, prev_scan);
            prev_scan = utime;
            let rays = (0..120)
                .map(|i| LidarRay {
                    range: 1.0 + (i % 7) as f32 * 0.3,
                    theta: i as f32 * 0.05,
                    time: match rng.random_range(0..30) {
                        0 => i64::MAX,
                        1 => i64::MIN,
                        _ => utime.wrapping_add(i * 800),
                    },
                    intensity: 0.0,
                })
                .collect();
            let msg = LidarMsg { utime, rays };
            w.write_event(t, "LIDAR", &msg.encode()).unwrap();
        }
        let utime = stamp(rng, t, prev_odom);
        prev_odom = utime;
        let odom = PoseMsg {
            utime,
            x: value(rng, x),
            y: value(rng, 0.0),
            theta: value(rng, 0.0),
        };
        w.write_event(t, "ODOMETRY", &odom.encode()).unwrap();
        if rng.random_range(0..2) == 0 {
            let utime = stamp(rng, t, prev_truth);
            prev_truth = utime;
            let p = PoseMsg {
                utime,
                x,
                y: 0.0,
                theta: 0.0,
            };
            w.write_event(t, "TRUE_POSE", &p.encode()).unwrap();
        }
        t += 20_000;
    }
    w.flush().unwrap();
}

#[test]
fn every_replay_of_random_stamps_ends_within_the_bound_of_its_record_counts() {
    let dir = common::scratch("replay_bounded_random");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(20_261_217);
    let (mut replayed, mut empty, mut worst) = (0, 0, 0.0f64);
    for case in 0..40 {
        let path = dir.join(format!("case{case}.log"));
        random_log(&path, &mut rng);
        let s = match SensorStream::from_lcm(&path, "TRUE_POSE", &ScanTiming::default()) {
            Ok(s) => s,
            Err(botlab::replay::stream::StreamError::Empty(_)) => {
                empty += 1;
                continue;
            }
            Err(e) => panic!("case {case}: {e}"),
        };
        let records = (s.scans.len() + s.odometry.len()) as u64;
        let bound = records * (MAX_IDLE_TICKS + 1) + 2;
        let limit = replay_tick_limit(&s);
        assert!(limit <= bound, "case {case}: limit {limit} > {bound}");
        let (ticks, ended) = replay_ticks(s, 30);
        assert_eq!(ended, Ended::SourceFinished, "case {case}: {ticks} ticks");
        assert!(ticks <= bound, "case {case}: {ticks} ticks > {bound}");
        worst = worst.max(ticks as f64 / records as f64);
        replayed += 1;
    }
    eprintln!(
        "{replayed} random logs replayed ({empty} had nothing to replay); at most {worst:.2} ticks per record"
    );
    assert!(replayed >= 30, "only {replayed} replayed");
}
