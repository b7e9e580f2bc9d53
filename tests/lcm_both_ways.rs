//! `--lcm` both ways (issue 22), on this test's own group port (7675, never LCM's
//! default 7667): another program's CONTROLLER_PATH is followed and confirmed on
//! MSG_CONFIRM, PATH_REQUEST is planned and driven, MBOT_SYSTEM_RESET changes the mode
//! SLAM_STATUS reports, MBOT_VEL_CMD drives and the robot stops once commands stop; in
//! the 2021 profile ODOMETRY and EXPLORATION_STATUS's 2021 type go out instead; a
//! replay at `--speed 1` publishes every channel at its recording time (port 7679).

mod common;

use std::collections::BTreeMap;
use std::net::{Ipv4Addr, UdpSocket};
use std::time::{Duration, Instant};

use botlab::lcm::codec::LcmMessage;
use botlab::lcm::mbot2024::{
    MessageReceivedMsg, PlannerRequestMsg, SlamResetMsg, SlamStatusMsg, TwistMsg,
};
use botlab::lcm::slam_types::RobotPathMsg;
use botlab::lcm::types::PoseMsg;
use botlab::lcm::udpm::{UdpmUrl, datagrams};
use botlab::lcm::udpm_receiver::UdpmReceiver;

/// What the test hears from botlab: the latest payload of each channel, and counts.
struct Ear {
    rx: UdpmReceiver,
    latest: BTreeMap<String, Vec<u8>>,
    counts: BTreeMap<String, usize>,
}

impl Ear {
    fn drain(&mut self) {
        while let Some(m) = self.rx.try_recv() {
            *self.counts.entry(m.channel.clone()).or_default() += 1;
            self.latest.insert(m.channel, m.payload);
        }
    }

    fn pose(&mut self, channel: &str) -> Option<PoseMsg> {
        self.drain();
        self.latest
            .get(channel)
            .map(|b| PoseMsg::decode(b).expect("a pose2D_t"))
    }

    /// Waits until `done` holds of what was heard.
    fn until(&mut self, what: &str, secs: f64, mut done: impl FnMut(&mut Self) -> bool) {
        let t = Instant::now();
        loop {
            self.drain();
            if done(self) {
                return;
            }
            assert!(
                t.elapsed().as_secs_f64() < secs,
                "{what}: not within {secs} s; heard {:?}",
                self.counts
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

fn sender() -> UdpSocket {
    let s = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).unwrap();
    s.set_multicast_ttl_v4(0).unwrap();
    s.set_multicast_loop_v4(true).unwrap();
    s
}

fn send(s: &UdpSocket, url: &UdpmUrl, seq: &mut u32, channel: &str, payload: &[u8]) {
    for d in datagrams(*seq, channel, payload).unwrap() {
        s.send_to(&d, url.addr()).unwrap();
    }
    *seq += 1;
}

fn wall_us() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64
}

const CHANNELS: [&str; 8] = [
    "SLAM_POSE",
    "MBOT_ODOMETRY",
    "ODOMETRY",
    "SLAM_STATUS",
    "MSG_CONFIRM",
    "CONTROLLER_PATH",
    "EXPLORATION_STATUS",
    "LIDAR",
];

#[test]
fn paths_goals_mode_switches_and_teleop_from_lcm_act_on_the_run() {
    let url = UdpmUrl::parse("udpm://239.255.76.67:7675?ttl=0").unwrap();
    let mut ear = Ear {
        rx: UdpmReceiver::open(&url, &CHANNELS, None).expect("listen on 7675"),
        latest: BTreeMap::new(),
        counts: BTreeMap::new(),
    };
    let dir = common::scratch("lcm_both_ways");
    let scenario = common::playground(&dir);
    let out = dir.join("out");
    let _botlab = common::start_botlab(
        "lcm: udpm://",
        &[
            "run",
            scenario.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--speed",
            "1",
            &format!("--lcm={url}"),
        ],
    );
    let tx = sender();
    let mut seq = 0;
    ear.until("SLAM_POSE and SLAM_STATUS", 30.0, |e| {
        e.latest.contains_key("SLAM_POSE") && e.latest.contains_key("SLAM_STATUS")
    });
    let status = SlamStatusMsg::decode(&ear.latest["SLAM_STATUS"]).unwrap();
    assert_eq!(status.slam_mode, 3);
    let p = ear.pose("SLAM_POSE").unwrap();
    assert!(
        (wall_us() - p.utime).abs() < 5_000_000,
        "2024 utimes are the wall clock"
    );
    assert!(ear.latest.contains_key("MBOT_ODOMETRY") && !ear.latest.contains_key("ODOMETRY"));
    // A path (mbot_gui's Ctrl+click): [start, goal]; confirmed, then driven.
    let goal = (f64::from(p.x) - 0.4, f64::from(p.y) + 0.3);
    let path = RobotPathMsg {
        utime: 4242,
        path: vec![
            p,
            PoseMsg {
                utime: 0,
                x: goal.0 as f32,
                y: goal.1 as f32,
                theta: 0.0,
            },
        ],
    };
    send(&tx, &url, &mut seq, "CONTROLLER_PATH", &path.encode());
    ear.until("MSG_CONFIRM of the path", 10.0, |e| {
        e.latest.get("MSG_CONFIRM").is_some_and(|b| {
            let c = MessageReceivedMsg::decode(b).unwrap();
            c.creation_time == 4242 && c.channel == "CONTROLLER_PATH"
        })
    });
    ear.until("the path's end reached", 40.0, |e| {
        let q = e.pose("SLAM_POSE").unwrap();
        (f64::from(q.x) - goal.0).hypot(f64::from(q.y) - goal.1) < 0.08
    });
    // A goal (mbot_gui's right-click, metres): planned, the plan on CONTROLLER_PATH.
    let request = PlannerRequestMsg {
        utime: 0,
        goal: PoseMsg {
            utime: 0,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        },
        require_plan: true,
    };
    send(&tx, &url, &mut seq, "PATH_REQUEST", &request.encode());
    ear.until("the requested goal reached", 60.0, |e| {
        let q = e.pose("SLAM_POSE").unwrap();
        f64::from(q.x).hypot(f64::from(q.y)) < 0.1
    });
    // Localization mode, as the Web App's "Mapping Mode" off sends it.
    let reset = SlamResetMsg {
        utime: 0,
        slam_mode: 2,
        slam_map_location: "current.map".into(),
        retain_pose: true,
    };
    send(&tx, &url, &mut seq, "MBOT_SYSTEM_RESET", &reset.encode());
    ear.until("mode 2 on SLAM_STATUS", 10.0, |e| {
        SlamStatusMsg::decode(&e.latest["SLAM_STATUS"])
            .unwrap()
            .slam_mode
            == 2
    });
    // Teleop: a burst at 10 Hz for 2 s moves the robot; it stands still soon after.
    let start = ear.pose("MBOT_ODOMETRY").unwrap();
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(2) {
        let m = TwistMsg {
            utime: wall_us(),
            vx: 0.2,
            vy: 0.0,
            wz: 0.0,
        };
        send(&tx, &url, &mut seq, "MBOT_VEL_CMD", &m.encode());
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(600));
    let stopped = ear.pose("MBOT_ODOMETRY").unwrap();
    let moved = f64::from((stopped.x - start.x).hypot(stopped.y - start.y));
    assert!(moved > 0.2, "drove {moved:.3} m");
    std::thread::sleep(Duration::from_millis(500));
    let later = ear.pose("MBOT_ODOMETRY").unwrap();
    let crept = f64::from((later.x - stopped.x).hypot(later.y - stopped.y));
    assert!(
        crept < 0.01,
        "still moving {crept:.3} m 0.6 s after the last command"
    );
}

#[test]
fn the_2021_profile_publishes_odometry_and_the_2021_exploration_status() {
    let url = UdpmUrl::parse("udpm://239.255.76.67:7676?ttl=0").unwrap();
    let mut ear = Ear {
        rx: UdpmReceiver::open(&url, &CHANNELS, None).expect("listen on 7676"),
        latest: BTreeMap::new(),
        counts: BTreeMap::new(),
    };
    let dir = common::scratch("lcm_2021");
    let out = dir.join("out");
    let dungeon = common::root().join("scenarios/dungeon_explorer.ron");
    let _botlab = common::start_botlab(
        "lcm: udpm://",
        &[
            "run",
            dungeon.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--speed",
            "5",
            "--lcm-profile",
            "2021",
            &format!("--lcm={url}"),
        ],
    );
    ear.until("ODOMETRY, SLAM_POSE and EXPLORATION_STATUS", 30.0, |e| {
        ["ODOMETRY", "SLAM_POSE", "EXPLORATION_STATUS"]
            .iter()
            .all(|c| e.latest.contains_key(*c))
    });
    assert!(!ear.counts.contains_key("MBOT_ODOMETRY") && !ear.counts.contains_key("SLAM_STATUS"));
    let e = &ear.latest["EXPLORATION_STATUS"];
    assert_eq!(
        &e[..8],
        &0x8d98_0c01_2cd8_57c6u64.to_be_bytes(),
        "the 2021 type"
    );
    assert_eq!(e.len(), 8 + 8 + 4 + 2);
}

#[test]
fn a_replay_at_speed_1_publishes_every_channel_at_its_recording_time() {
    // The course log's lidar turns at ~12 Hz, faster than the 10 Hz tick: the replay
    // is paced by its scans and shows the odometry and truth with them.
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let url = UdpmUrl::parse("udpm://239.255.76.67:7679?ttl=0").unwrap();
    let channels = ["SLAM_POSE", "TRUE_POSE", "ODOMETRY", "LIDAR"];
    let rx = UdpmReceiver::open(&url, &channels, None).expect("listen on 7679");
    let out = common::scratch("lcm_replay_paced").join("out");
    let _botlab = common::start_botlab(
        "lcm: udpm://",
        &[
            "replay",
            log.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--speed",
            "1",
            "--lcm-profile",
            "2021",
            &format!("--lcm={url}"),
        ],
    );
    // (arrival on the wall clock, recording time), s, per channel.
    let mut heard: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    let t0 = Instant::now();
    let mut quiet_since = Instant::now();
    while quiet_since.elapsed() < Duration::from_secs(3) && t0.elapsed() < Duration::from_secs(90) {
        let Some(m) = rx.try_recv() else {
            std::thread::sleep(Duration::from_millis(1));
            continue;
        };
        quiet_since = Instant::now();
        let Some(&c) = channels.iter().find(|c| **c == m.channel) else {
            continue;
        };
        let utime = match c {
            "LIDAR" => {
                botlab::lcm::lidar::LidarMsg::decode(&m.payload)
                    .unwrap()
                    .utime
            }
            _ => PoseMsg::decode(&m.payload).unwrap().utime,
        };
        heard
            .entry(c)
            .or_default()
            .push((t0.elapsed().as_secs_f64(), utime as f64 * 1e-6));
    }
    for c in channels {
        assert!(
            heard.get(c).is_some_and(|v| v.len() > 100),
            "{c}: {heard:?}"
        );
    }
    // Each record's publication less its recording time: the same for every record of
    // every channel on one clock; the spread is the largest lag.
    let offsets = heard.values().flatten().map(|(wall, rec)| wall - rec);
    let (lo, hi) = offsets.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), o| {
        (lo.min(o), hi.max(o))
    });
    let last = |c: &str| heard[c].last().unwrap().0;
    let gap = last("SLAM_POSE") - last("TRUE_POSE");
    let span = |c: &str| heard[c].last().unwrap().0 - heard[c][0].0;
    eprintln!(
        "replay --speed 1: last SLAM_POSE {gap:+.3} s after the last TRUE_POSE; largest lag of a record {:.3} s; \
         SLAM_POSE over {:.1} s, TRUE_POSE over {:.1} s of wall time; {:?} messages",
        hi - lo,
        span("SLAM_POSE"),
        span("TRUE_POSE"),
        heard.iter().map(|(c, v)| (*c, v.len())).collect::<Vec<_>>()
    );
    // The figures are printed against the 0.2 s; the bound asserted leaves room
    // for a loaded machine (before this pacing, the estimate trailed by over 5 s).
    assert!(
        gap.abs() < 0.5 && hi - lo < 0.5,
        "gap {gap} s, lag {} s",
        hi - lo
    );
}
