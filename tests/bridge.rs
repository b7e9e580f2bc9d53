//! `--bridge`: a client written from `../shared/docs/mbot-stack-2024.md` (section 5)
//! makes the Python API's calls (one connection per call) and the Web App's sequence
//! against `botlab run --bridge`, checking each reply field by field; a fuzzed stream
//! of malformed messages leaves the run's trajectory as it is without the bridge.

mod common;

use std::net::TcpStream;
use std::process::Command;
use std::time::{Duration, Instant};

use botlab::lcm::codec::LcmMessage;
use botlab::lcm::lidar::LidarMsg;
use botlab::lcm::types::PoseMsg;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde_json::{Value, json};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

fn connect(url: &str) -> Ws {
    let (ws, _) = tungstenite::connect(url).expect("connect to the bridge");
    if let MaybeTlsStream::Plain(s) = ws.get_ref() {
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    }
    ws
}

/// The next data message (text as JSON, or binary).
fn next(ws: &mut Ws) -> Result<Value, Vec<u8>> {
    loop {
        match ws.read().expect("a reply") {
            Message::Text(t) => return Ok(serde_json::from_str(t.as_str()).expect("JSON")),
            Message::Binary(b) => return Err(b.to_vec()),
            _ => {}
        }
    }
}

/// One call as the Python API makes it: a new connection, one message, one reply.
fn call(url: &str, msg: Value) -> Result<Value, Vec<u8>> {
    let mut ws = connect(url);
    ws.send(Message::text(msg.to_string())).unwrap();
    let r = next(&mut ws);
    let _ = ws.close(None);
    r
}

fn publish(url: &str, channel: &str, dtype: &str, data: Value) {
    let mut ws = connect(url);
    let m = json!({"type": "publish", "channel": channel, "dtype": dtype, "data": data});
    ws.send(Message::text(m.to_string())).unwrap();
    let _ = ws.close(None);
    // The close handshake: the server reads the publish before the close.
    while ws.read().is_ok() {}
}

fn pose(url: &str, channel: &str) -> PoseMsg {
    let b = call(
        url,
        json!({"type": "request", "channel": channel, "dtype": "pose2D_t", "as_bytes": true}),
    )
    .expect_err("a binary frame");
    assert_eq!(b.len(), 28, "pose2D_t is 28 bytes");
    PoseMsg::decode(&b).expect("a pose2D_t")
}

fn wall_us() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64
}

fn wait_for(what: &str, secs: f64, mut done: impl FnMut() -> bool) {
    let t = Instant::now();
    while !done() {
        assert!(
            t.elapsed().as_secs_f64() < secs,
            "{what}: not within {secs} s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_python_api_and_the_web_apps_sequence_work_against_a_simulated_run() {
    let dir = common::scratch("bridge_api");
    let scenario = common::playground(&dir);
    let out = dir.join("out");
    let (_botlab, url) = common::start_botlab(
        "ws://",
        &[
            "run",
            scenario.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--bridge=127.0.0.1:0",
        ],
    );
    // HOSTNAME and CHANNELS, exactly shaped.
    let h = call(
        &url,
        json!({"type": "request", "channel": "HOSTNAME", "as_bytes": false}),
    )
    .unwrap();
    assert_eq!(h["type"], "response");
    assert_eq!(h["channel"], "HOSTNAME");
    assert_eq!(h["dtype"], "");
    assert!(h["data"].as_str().is_some_and(|s| !s.is_empty()), "{h}");
    let mut listed = Vec::new();
    wait_for("the channels listed", 20.0, || {
        let c = call(&url, json!({"type": "request", "channel": "CHANNELS"})).unwrap();
        assert_eq!(
            (
                c["type"].as_str(),
                c["channel"].as_str(),
                c["dtype"].as_str()
            ),
            (Some("response"), Some("CHANNELS"), Some(""))
        );
        listed = c["data"].as_array().unwrap().clone();
        listed.len() >= 7
    });
    for (ch, dtype) in [
        ("SLAM_POSE", "pose2D_t"),
        ("MBOT_ODOMETRY", "pose2D_t"),
        ("LIDAR", "lidar_t"),
        ("SLAM_PARTICLES", "particles_t"),
        ("SLAM_MAP", "occupancy_grid_t"),
        ("CONTROLLER_PATH", "path2D_t"),
        ("SLAM_STATUS", "slam_status_t"),
    ] {
        let e = listed
            .iter()
            .find(|e| e["channel"] == ch)
            .unwrap_or_else(|| panic!("{ch} not in CHANNELS: {listed:?}"));
        assert_eq!(e["dtype"], dtype);
        assert_eq!(e["queue_size"], 1);
    }
    // Pose and lidar as binary (the Python API's read_slam_pose and read_lidar), with
    // wall-clock utimes the old-data rule accepts.
    let p = pose(&url, "SLAM_POSE");
    assert!(
        (wall_us() - p.utime).abs() < 5_000_000,
        "utime {} is not the wall clock",
        p.utime
    );
    let lb = call(
        &url,
        json!({"type": "request", "channel": "LIDAR", "as_bytes": true}),
    )
    .unwrap_err();
    let lidar = LidarMsg::decode(&lb).expect("a lidar_t");
    assert!(lidar.rays.len() > 100);
    assert!(
        lidar.rays.windows(2).all(|w| w[0].theta <= w[1].theta),
        "ascending thetas"
    );
    assert!(
        lidar
            .rays
            .iter()
            .all(|r| r.theta > 0.0 && r.theta <= std::f32::consts::TAU + 1e-6)
    );
    // Lidar as JSON: trimmed; the map as base64 cells.
    let lj = call(&url, json!({"type": "request", "channel": "LIDAR"})).unwrap();
    let keys: Vec<&str> = lj["data"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(lj["dtype"], "lidar_t");
    assert!(
        keys.contains(&"ranges")
            && keys.contains(&"thetas")
            && !keys.contains(&"times")
            && !keys.contains(&"intensities"),
        "{keys:?}"
    );
    assert_eq!(
        lj["data"]["num_ranges"].as_u64(),
        Some(lidar.rays.len() as u64)
    );
    let m = call(&url, json!({"type": "request", "channel": "SLAM_MAP"})).unwrap();
    let d = &m["data"];
    assert_eq!(m["dtype"], "occupancy_grid_t");
    let (w, hgt) = (d["width"].as_u64().unwrap(), d["height"].as_u64().unwrap());
    assert_eq!(d["num_cells"].as_u64(), Some(w * hgt));
    let cells = data_encoding::BASE64
        .decode(d["cells"].as_str().expect("base64 cells").as_bytes())
        .unwrap();
    assert_eq!(cells.len() as u64, w * hgt);
    assert!(cells.iter().any(|&c| (c as i8) < 0), "free cells mapped");
    // The Web App's subscription to SLAM_STATUS: pushes, full SLAM.
    let mut status = connect(&url);
    status
        .send(Message::text(
            json!({"type": "subscribe", "channel": "SLAM_STATUS"}).to_string(),
        ))
        .unwrap();
    let s = next(&mut status).unwrap();
    assert_eq!(
        (
            s["type"].as_str(),
            s["channel"].as_str(),
            s["dtype"].as_str()
        ),
        (Some("response"), Some("SLAM_STATUS"), Some("slam_status_t"))
    );
    assert_eq!(s["data"]["slam_mode"], 3);
    // Errors, word for word.
    let e = call(&url, json!({"type": "request", "channel": "NOPE"})).unwrap();
    assert_eq!(
        e,
        json!({"type": "error", "data": "Bad MBot request. No channel: NOPE"})
    );
    let mut raw = connect(&url);
    raw.send(Message::text("not json")).unwrap();
    assert_eq!(
        next(&mut raw).unwrap()["data"],
        "Bad MBot request. Ignoring. BadMBotRequestError: Message is not valid JSON: \"not json\""
    );
    // Drive (the Web App at 10 Hz for 2 s), then stop: the robot moves, then stands
    // still within 0.6 s of the last command.
    let start = pose(&url, "MBOT_ODOMETRY");
    let mut drive = connect(&url);
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(2) {
        let m = json!({"type": "publish", "channel": "MBOT_VEL_CMD", "dtype": "twist2D_t", "data": {"vx": 0.2, "vy": 0, "wz": 0}});
        drive.send(Message::text(m.to_string())).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = drive.close(None);
    let last_command = Instant::now();
    std::thread::sleep(Duration::from_millis(600));
    let stopped = pose(&url, "MBOT_ODOMETRY");
    let moved = ((stopped.x - start.x).hypot(stopped.y - start.y)) as f64;
    assert!(moved > 0.2, "drove {moved:.3} m");
    std::thread::sleep(Duration::from_millis(500));
    let later = pose(&url, "MBOT_ODOMETRY");
    let crept = ((later.x - stopped.x).hypot(later.y - stopped.y)) as f64;
    assert!(
        crept < 0.01,
        "still moving {crept:.3} m after {:?} without commands",
        last_command.elapsed()
    );
    // A path (the Python API's drive_path): the first pose is the start; the robot
    // reaches the last.
    let here = pose(&url, "SLAM_POSE");
    let (gx, gy) = (f64::from(here.x) - 0.4, f64::from(here.y) + 0.3);
    publish(
        &url,
        "CONTROLLER_PATH",
        "path2D_t",
        json!({"path_length": 2, "path": [{"x": here.x, "y": here.y, "theta": 0}, {"x": gx, "y": gy, "theta": 0}]}),
    );
    // CONTROLLER_PATH carries the client's path, as the stock bridge keeps it (for
    // 5 s: requests apply the old-data rule).
    let cp = call(
        &url,
        json!({"type": "request", "channel": "CONTROLLER_PATH"}),
    )
    .unwrap();
    assert_eq!(cp["data"]["path_length"], 2, "{cp}");
    wait_for("the path's end reached", 40.0, || {
        let p = pose(&url, "SLAM_POSE");
        (f64::from(p.x) - gx).hypot(f64::from(p.y) - gy) < 0.08
    });
    // A mode switch (the Web App's "Mapping Mode" off): localization, on SLAM_STATUS.
    publish(
        &url,
        "MBOT_SYSTEM_RESET",
        "mbot_slam_reset_t",
        json!({"slam_mode": 2, "retain_pose": true, "slam_map_location": "current.map"}),
    );
    wait_for("localization on SLAM_STATUS", 10.0, || {
        let s = next(&mut status).unwrap();
        s["data"]["slam_mode"] == 2
    });
    // Unsubscribe closes the socket with 1000.
    status
        .send(Message::text(
            json!({"type": "unsubscribe", "channel": "SLAM_STATUS"}).to_string(),
        ))
        .unwrap();
    let closed = loop {
        match status.read() {
            Ok(Message::Close(f)) => break f.map(|f| u16::from(f.code)),
            Ok(_) => {}
            Err(_) => break None,
        }
    };
    assert_eq!(closed, Some(1000));
}

/// A malformed message of one of many kinds, from `rng`.
fn malformed(rng: &mut Xoshiro256PlusPlus) -> String {
    let garbage: String = (0..rng.random_range(0..40))
        .map(|_| char::from(rng.random_range(32u8..127)))
        .collect();
    match rng.random_range(0..10) {
        0 => garbage,
        1 => json!({"type": garbage}).to_string(),
        2 => json!({"type": "request"}).to_string(),
        3 => json!({"type": "request", "channel": garbage}).to_string(),
        4 => json!({"type": "publish", "channel": "MBOT_VEL_CMD", "data": {"vx": 1}}).to_string(),
        5 => json!({"type": "publish", "channel": "MBOT_VEL_CMD", "dtype": garbage, "data": {"vx": 1}}).to_string(),
        6 => json!({"type": "subscribe", "channel": garbage}).to_string(),
        7 => json!({"type": 7, "channel": "SLAM_POSE"}).to_string(),
        8 => "[1, 2, {".to_string(),
        _ => json!({"type": "publish", "channel": "CONTROLLER_PATH", "dtype": "path2D_t", "data": {"path_length": 5, "path": []}}).to_string(),
    }
}

#[test]
fn ten_thousand_malformed_messages_change_nothing() {
    let dir = common::scratch("bridge_fuzz");
    // The Looper for 30 s (it is still lapping when time runs out, so the run with
    // the bridge, which would stay up after its task, ends at the same tick).
    let smoke = common::laps_scenario(&dir, 30.0);
    let plain = dir.join("plain");
    let st = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["run", smoke.to_str().unwrap(), "--quiet", "--out"])
        .arg(&plain)
        .status()
        .unwrap();
    // The task is still running when time is up: exit code 1 (as in tests/exit_codes.rs).
    assert!(plain.join("slam.tum").exists(), "{st}");
    let fuzzed = dir.join("fuzzed");
    let (mut botlab, url) = common::start_botlab(
        "ws://",
        &[
            "run",
            smoke.to_str().unwrap(),
            "--quiet",
            "--out",
            fuzzed.to_str().unwrap(),
            "--speed",
            "2",
            "--bridge=127.0.0.1:0",
        ],
    );
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(23);
    let (mut sent, mut errors, mut closed) = (0, 0, 0);
    let mut ws = connect(&url);
    while sent < 10_000 {
        let m = malformed(&mut rng);
        sent += 1;
        if ws.send(Message::text(m)).is_err() {
            closed += 1;
            ws = connect(&url);
            continue;
        }
        // Bad fields close the connection (1011), as the stock server does.
        if sent % 50 == 0 {
            if let MaybeTlsStream::Plain(s) = ws.get_ref() {
                s.set_read_timeout(Some(Duration::from_millis(1))).unwrap();
            }
            loop {
                match ws.read() {
                    Ok(Message::Text(t)) => {
                        assert!(t.as_str().contains(r#""type":"error""#), "{t}");
                        errors += 1;
                    }
                    Ok(Message::Close(_))
                    | Err(
                        tungstenite::Error::ConnectionClosed
                        | tungstenite::Error::AlreadyClosed
                        | tungstenite::Error::Protocol(_),
                    ) => {
                        closed += 1;
                        ws = connect(&url);
                        break;
                    }
                    Err(_) => break,
                    Ok(_) => {}
                }
            }
            if let MaybeTlsStream::Plain(s) = ws.get_ref() {
                s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            }
        }
    }
    println!("{sent} malformed messages: {errors} error replies read, {closed} connections closed");
    assert!(errors > 100 && closed > 0);
    // The run is still serving, then ends as the plain one did.
    let h = call(&url, json!({"type": "request", "channel": "HOSTNAME"})).unwrap();
    assert_eq!(h["type"], "response");
    let status = botlab.0.wait().unwrap();
    assert_eq!(
        status.code(),
        st.code(),
        "the same end as without the bridge"
    );
    assert_eq!(
        std::fs::read(plain.join("slam.tum")).unwrap(),
        std::fs::read(fuzzed.join("slam.tum")).unwrap(),
        "slam.tum differs with the fuzzed bridge"
    );
}

#[test]
fn in_chromium_a_page_draws_the_run_from_the_bridge_alone() {
    let dir = common::scratch("bridge_page");
    let smoke = common::root().join("scenarios/smoke.ron");
    let out = dir.join("out");
    let (_botlab, url) = common::start_botlab(
        "ws://",
        &[
            "run",
            smoke.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--bridge=127.0.0.1:0",
        ],
    );
    let page = common::root().join("assets/bridge/watch.html");
    let page_url = format!(
        "file://{}?bridge={}",
        page.display(),
        url.trim_start_matches("ws://")
    );
    let shot = dir.join("bridge.png");
    common::drive_page(&page_url, &shot, &["shot", "3"]);
}

/// One run of the Looper (100 s) at x10: with the bridge and a client polling as the
/// Web App does (the map every 250 ms, a drive every 100 ms, each on a new connection),
/// or without the bridge. Returns the tick time (schedule and observer) and the maps
/// the client read.
fn polled_run(name: &str, polled: bool) -> (f64, usize) {
    use botlab::run::hooks::{Hooks, Pace, Speed};
    use botlab::run::scenario::Scenario;
    use botlab::run::sim::{RunOptions, run_scenario_with};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, Mutex};
    let dir = common::scratch(name);
    let scenario = Scenario::load(&common::laps_scenario(&dir, 100.0)).unwrap();
    let timer = Arc::new(Mutex::new(common::TickTimes::default()));
    let mut hooks = Hooks {
        pace: Some(Arc::new(Pace::new(Speed::Times(10.0)))),
        ..Default::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    let mut client = None;
    if polled {
        let (observer, addr) = botlab::bridge::start(
            "127.0.0.1:0".parse().unwrap(),
            botlab::view::status::SourceKind::Sim,
            "map.map".into(),
        )
        .unwrap();
        hooks
            .observers
            .push(Box::new(common::Timed(observer, timer.clone())));
        let url = format!("ws://{addr}");
        let stop = stop.clone();
        client = Some(std::thread::spawn(move || {
            let mut maps = 0;
            let t0 = Instant::now();
            let mut next_map = 0.0;
            while !stop.load(Ordering::Acquire) {
                let t = t0.elapsed().as_secs_f64();
                if t >= next_map {
                    next_map += 0.25;
                    if let Ok(Ok(m)) = std::panic::catch_unwind(|| {
                        call(&url, json!({"type": "request", "channel": "SLAM_MAP"}))
                    }) {
                        maps += usize::from(m["type"] == "response");
                    }
                }
                let drive = json!({"vx": 0.0, "vy": 0, "wz": 0.0});
                let _ =
                    std::panic::catch_unwind(|| publish(&url, "MBOT_VEL_CMD", "twist2D_t", drive));
                std::thread::sleep(Duration::from_millis(100));
            }
            maps
        }));
    } else {
        hooks
            .observers
            .push(Box::new(common::Timed(common::Unwatched, timer.clone())));
    }
    let opts = RunOptions {
        out_dir: Some(dir),
        ..Default::default()
    };
    run_scenario_with(&scenario, &opts, None, &mut hooks).unwrap();
    stop.store(true, Ordering::Release);
    let maps = client.map_or(0, |c| c.join().unwrap());
    let t = *timer.lock().unwrap();
    ((t.schedule_s + t.observer_s) / t.ticks.max(1) as f64, maps)
}

/// Tick time with the Web App's polling against none (figures, not assertions), side
/// by side at x10, rounds alternating which goes first:
/// `cargo test --release --test bridge -- --ignored --nocapture tick_time`.
#[test]
#[ignore]
fn tick_time_with_the_web_apps_polling_against_none() {
    common::side_by_side(
        6,
        "with the Web App's polling",
        || polled_run("bridge_bench_none", false),
        || polled_run("bridge_bench_polled", true),
    );
}
