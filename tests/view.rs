//! The cockpit (`--view`, `botlab view DIR`, `/api/`): a real headless Chromium drives
//! the page against a running simulation; the API refuses controls without the token
//! on a non-loopback bind; a fuzzed stream of browser messages is counted and ignored;
//! a run watched by a viewer writes the same trajectory as an unwatched one.
//!
//! The browser test needs Debian's `chromium` (and Node for its DevTools client, in
//! tests/browser/cockpit.mjs); it fails, saying how to install them, when they are
//! missing (`.ci/run` installs them). `CHROMIUM=/path` chooses another browser.

mod common;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use botlab::run::hooks::Hooks;
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, run_scenario_with};
use botlab::view::commands::parse_request;
use botlab::view::start_live;
use botlab::view::status::SourceKind;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Runs `botlab COMMAND INPUT --speed SPEED` with `--view` (its outputs in `dir/out`)
/// and the page's `checks` against it in Chromium (screenshot `dir/CHECKS.png`).
fn check_page_of(dir: &Path, command: &str, input: &Path, speed: &str, checks: &str) {
    let out = dir.join("out");
    let (_botlab, url) = common::start_botlab(
        "http://",
        &[
            command,
            input.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
            "--speed",
            speed,
            "--view=127.0.0.1:0",
        ],
    );
    common::drive_page(&url, &dir.join(format!("{checks}.png")), &[checks]);
}

#[test]
fn in_chromium_the_map_shows_a_click_sets_a_reached_goal_and_a_held_key_drives() {
    let dir = common::scratch("view_browser");
    let scenario = common::playground(&dir);
    check_page_of(&dir, "run", &scenario, "2", "live");
}

#[test]
fn in_chromium_a_live_replays_time_slider_shows_the_past_and_live_follows_again() {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let dir = common::scratch("view_replay_slider");
    check_page_of(&dir, "replay", &log, "1", "replay");
    assert!(dir.join("replay_past.png").exists());
}

#[test]
fn a_finished_run_opens_in_the_view_with_its_time_slider() {
    let dir = common::scratch("view_dir");
    let out = dir.join("out");
    let smoke = common::root().join("scenarios/smoke.ron");
    let st = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["run", smoke.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let (_view, url) = common::start_botlab(
        "http://",
        &["view", out.to_str().unwrap(), "--addr", "127.0.0.1:0"],
    );
    let status = http(&url, "GET", "/api/status", "");
    assert!(status.starts_with("HTTP/1.1 200"), "{status}");
    assert!(status.contains(r#""source":"recorded""#), "{status}");
    common::drive_page(&url, &dir.join("recorded.png"), &["shot"]);
    // Download map: the run's map.map as it was written.
    let map = http(&url, "GET", "/api/map.map", "");
    let body = map.split("\r\n\r\n").nth(1).unwrap_or("");
    let written = std::fs::read_to_string(out.join("map.map")).unwrap();
    assert!(map.starts_with("HTTP/1.1 200"), "{map}");
    assert_eq!(body, written);
    // And as a ROS map_server pair, which botlab's own reader takes back cell for cell.
    let yaml = http(&url, "GET", "/api/map.yaml", "");
    assert!(yaml.starts_with("HTTP/1.1 200"), "{yaml}");
    let yaml_body = yaml.split("\r\n\r\n").nth(1).unwrap_or("");
    assert!(yaml_body.contains("image: map.pgm"), "{yaml_body}");
    let pgm = http_bytes(&url, "/api/map.pgm");
    let at = pgm
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("headers end");
    let (head, pgm_body) = (&pgm[..at], &pgm[at + 4..]);
    assert!(head.starts_with(b"HTTP/1.1 200"));
    let saved = dir.join("saved");
    std::fs::create_dir_all(&saved).unwrap();
    std::fs::write(saved.join("map.yaml"), yaml_body).unwrap();
    std::fs::write(saved.join("map.pgm"), pgm_body).unwrap();
    let back = botlab::mapping::ros_map::read_pgm_yaml(&saved.join("map.yaml")).unwrap();
    let original = botlab::mapping::map_io::read_any_map(&out.join("map.map")).unwrap();
    assert_eq!(back.geometry.width, original.geometry.width);
    assert_eq!(back.geometry.height, original.geometry.height);
    // Trinary: occupied, free and unknown cells come back as such.
    use botlab::mapping::log_odds::{is_free, is_occupied};
    let class = |l: i8| (is_occupied(l), is_free(l));
    let differ = back
        .cells
        .iter()
        .zip(&original.cells)
        .filter(|(a, b)| class(**a) != class(**b))
        .count();
    assert_eq!(differ, 0, "cells whose class changed through PGM/YAML");
    // Nothing runs: the mode and Save are refused with the reason.
    let save = http(&url, "POST", "/api/command", r#"{"type":"save_map"}"#);
    assert!(
        save.starts_with("HTTP/1.1 409") && save.contains("nothing running"),
        "{save}"
    );
    // A bad folder is an error that says so, not a panic.
    let bad = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["view", dir.join("nothing").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("is not a folder"));
}

/// One HTTP exchange; the whole response.
fn http(url: &str, method: &str, path: &str, body: &str) -> String {
    let host = url.trim_start_matches("http://").split('/').next().unwrap();
    let addr: SocketAddr = host.parse().unwrap();
    http_to(addr, method, path, body)
}

fn http_to(addr: SocketAddr, method: &str, path: &str, body: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: x\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut r = String::new();
    let _ = s.read_to_string(&mut r);
    r
}

/// A GET whose body is binary (a PGM): the whole response, headers included.
fn http_bytes(url: &str, path: &str) -> Vec<u8> {
    let host = url.trim_start_matches("http://").split('/').next().unwrap();
    let mut s = TcpStream::connect(host.parse::<SocketAddr>().unwrap()).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut r = Vec::new();
    let _ = s.read_to_end(&mut r);
    r
}

fn loopback(addr: SocketAddr) -> SocketAddr {
    SocketAddr::new([127, 0, 0, 1].into(), addr.port())
}

#[test]
fn controls_on_a_non_loopback_bind_need_the_token() {
    // Bound to every interface (so a token is made), reached over loopback only.
    let (observer, server) =
        start_live("0.0.0.0:0".parse().unwrap(), SourceKind::Sim, None).unwrap();
    let token = server.shared.token.clone().expect("a token off loopback");
    assert!(server.url().ends_with(&format!("?token={token}")));
    let addr = loopback(server.addr);
    let goal = r#"{"x":0.5,"y":0.5}"#;
    let refused = http_to(addr, "POST", "/api/goal", goal);
    assert!(refused.starts_with("HTTP/1.1 403"), "{refused}");
    assert!(refused.contains("token"), "{refused}");
    let wrong = http_to(addr, "POST", "/api/goal?token=0123", goal);
    assert!(wrong.starts_with("HTTP/1.1 403"), "{wrong}");
    let cmd = http_to(addr, "POST", "/api/command", r#"{"type":"cancel"}"#);
    assert!(cmd.starts_with("HTTP/1.1 403"), "{cmd}");
    // Viewing needs no token.
    assert!(http_to(addr, "GET", "/api/status", "").starts_with("HTTP/1.1 200"));
    // With the token (in the URL or the body) the goal is taken: a run answers it.
    let scenario = Scenario::load(&common::root().join("scenarios/smoke.ron")).unwrap();
    let dir = common::scratch("view_token");
    let run = std::thread::spawn(move || {
        let mut hooks = Hooks {
            observers: vec![Box::new(observer)],
            ..Default::default()
        };
        let opts = RunOptions {
            out_dir: Some(dir),
            ..Default::default()
        };
        run_scenario_with(&scenario, &opts, None, &mut hooks).unwrap()
    });
    let ok = http_to(addr, "POST", &format!("/api/goal?token={token}"), goal);
    assert!(ok.starts_with("HTTP/1.1 200"), "{ok}");
    assert!(ok.contains("planned"), "{ok}");
    // Reset Map, with the token, on a SLAM run: the map built so far is forgotten.
    let reset = http_to(
        addr,
        "POST",
        &format!("/api/command?token={token}"),
        r#"{"type":"reset_map"}"#,
    );
    assert!(
        reset.starts_with("HTTP/1.1 200") && reset.contains("map reset"),
        "{reset}"
    );
    let body = format!(r#"{{"x":50,"y":0.5,"token":"{token}"}}"#);
    let off = http_to(addr, "POST", "/api/goal", &body);
    assert!(
        off.starts_with("HTTP/1.1 409") && off.contains("off the map"),
        "{off}"
    );
    let status = http_to(addr, "GET", "/api/status", "");
    // Three without the token, one off the map.
    assert!(status.contains(r#""refused_requests":4"#), "{status}");
    run.join().unwrap();
}

/// Random messages: byte soup, and valid messages mutated (bytes changed, cut,
/// numbers replaced by awkward ones).
fn fuzzed_messages(rng: &mut Xoshiro256PlusPlus, n: usize) -> Vec<String> {
    const VALID: [&str; 8] = [
        r#"{"type":"goal","x":1.5,"y":-2}"#,
        r#"{"type":"set_mode","mode":"localization"}"#,
        r#"{"type":"save_map"}"#,
        r#"{"type":"drive","linear":1,"angular":-0.5}"#,
        r#"{"type":"speed","speed":"max"}"#,
        r#"{"type":"pause","paused":true}"#,
        r#"{"type":"step"}"#,
        r#"{"type":"cancel"}"#,
    ];
    const AWKWARD: [&str; 8] = [
        "1e999",
        "-0",
        "NaN",
        "null",
        "\"\"",
        "[]",
        "{}",
        "99999999999999999999",
    ];
    (0..n)
        .map(|_| {
            let mut m: Vec<u8> = if rng.random_bool(0.2) {
                (0..rng.random_range(0..64)).map(|_| rng.random()).collect()
            } else {
                VALID[rng.random_range(0..VALID.len())].as_bytes().to_vec()
            };
            for _ in 0..rng.random_range(0..4) {
                if m.is_empty() {
                    break;
                }
                let i = rng.random_range(0..m.len());
                match rng.random_range(0..4) {
                    0 => m[i] = rng.random(),
                    1 => m.truncate(i),
                    2 => {
                        let a = AWKWARD[rng.random_range(0..AWKWARD.len())];
                        m.splice(i..i, a.bytes());
                    }
                    _ => {
                        m.remove(i);
                    }
                }
            }
            String::from_utf8_lossy(&m).into_owned()
        })
        .collect()
}

#[test]
fn fuzzed_browser_messages_never_panic_and_are_counted() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(14);
    // The parser alone, many times.
    let mut accepted = 0;
    for m in fuzzed_messages(&mut rng, 20_000) {
        if parse_request(&m).is_ok() {
            accepted += 1;
        }
    }
    assert!(accepted > 0 && accepted < 20_000, "{accepted}");
    // Over a real WebSocket to a live server: each malformed message is counted and
    // the server keeps answering.
    let (_observer, server) =
        start_live("127.0.0.1:0".parse().unwrap(), SourceKind::Replay, None).unwrap();
    let (mut ws, _) = tungstenite::client::connect(format!("ws://{}/ws", server.addr)).unwrap();
    let msgs = fuzzed_messages(&mut rng, 300);
    let malformed = msgs.iter().filter(|m| parse_request(m).is_err()).count();
    for m in &msgs {
        ws.send(tungstenite::Message::text(m.clone())).unwrap();
    }
    ws.send(tungstenite::Message::binary(vec![0u8, 1, 2]))
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let counted = loop {
        let s = http_to(server.addr, "GET", "/api/status", "");
        let v: serde_json::Value =
            serde_json::from_str(s.split("\r\n\r\n").nth(1).unwrap()).unwrap();
        let n = v["server"]["malformed_messages"].as_u64().unwrap() as usize;
        if n > malformed || Instant::now() > deadline {
            break n;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(counted, malformed + 1);
    // Garbage HTTP too.
    let r = http_to(server.addr, "BREW", "/coffee", "");
    assert!(r.starts_with("HTTP/1.1 404"), "{r}");
    let mut raw = TcpStream::connect(server.addr).unwrap();
    raw.write_all(b"\x00\x01garbage\r\n\r\n").unwrap();
    let mut r = String::new();
    let _ = raw.read_to_string(&mut r);
    assert!(r.starts_with("HTTP/1.1 400"), "{r}");
}

/// Reads the WebSocket of a viewer until told to stop; counts the messages.
fn viewer(
    addr: SocketAddr,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> std::thread::JoinHandle<usize> {
    std::thread::spawn(move || {
        let (mut ws, _) = tungstenite::client::connect(format!("ws://{addr}/ws")).unwrap();
        if let tungstenite::stream::MaybeTlsStream::Plain(s) = ws.get_ref() {
            s.set_read_timeout(Some(Duration::from_millis(100)))
                .unwrap();
        }
        let mut n = 0;
        while !stop.load(std::sync::atomic::Ordering::Acquire) {
            if ws.read().is_ok() {
                n += 1;
            }
        }
        n
    })
}

/// One smoke run: its `slam.tum`, wall time per tick, the messages the slowest viewer
/// read, and its ticks' times.
struct SmokeRun {
    slam: Vec<u8>,
    wall_per_tick_s: f64,
    frames: usize,
    times: common::TickTimes,
}

impl SmokeRun {
    /// The tick time a watched run pays: the schedule and the view's observer, s.
    fn tick_s(&self) -> f64 {
        (self.times.schedule_s + self.times.observer_s) / self.times.ticks.max(1) as f64
    }
}

/// The smoke scenario with `viewers` WebSocket viewers reading frames (none: no view),
/// as fast as possible or at `speed` times real time.
fn smoke_run(name: &str, viewers: usize, speed: Option<f64>) -> SmokeRun {
    use botlab::run::hooks::{Pace, Speed};
    let scenario = Scenario::load(&common::root().join("scenarios/smoke.ron")).unwrap();
    let dir = common::scratch(name);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut hooks = Hooks {
        pace: speed.map(|s| std::sync::Arc::new(Pace::new(Speed::Times(s)))),
        ..Default::default()
    };
    let mut readers = Vec::new();
    let timer = std::sync::Arc::new(std::sync::Mutex::new(common::TickTimes::default()));
    if viewers > 0 {
        let (observer, server) =
            start_live("127.0.0.1:0".parse().unwrap(), SourceKind::Sim, None).unwrap();
        for _ in 0..viewers {
            readers.push(viewer(server.addr, stop.clone()));
        }
        let t0 = Instant::now();
        while server
            .shared
            .viewers
            .load(std::sync::atomic::Ordering::Acquire)
            < viewers
        {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "viewers did not connect"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        hooks
            .observers
            .push(Box::new(common::Timed(observer, timer.clone())));
    } else {
        hooks
            .observers
            .push(Box::new(common::Timed(common::Unwatched, timer.clone())));
    }
    let opts = RunOptions {
        out_dir: Some(dir.clone()),
        ..Default::default()
    };
    let m = run_scenario_with(&scenario, &opts, None, &mut hooks).unwrap();
    std::thread::sleep(Duration::from_millis(300));
    stop.store(true, std::sync::atomic::Ordering::Release);
    let frames = readers
        .into_iter()
        .map(|r| r.join().unwrap())
        .min()
        .unwrap_or(0);
    let times = *timer.lock().unwrap();
    SmokeRun {
        slam: std::fs::read(dir.join("slam.tum")).unwrap(),
        wall_per_tick_s: m.wall_time_s / m.steps as f64,
        frames,
        times,
    }
}

#[test]
fn a_watched_run_writes_the_same_trajectory_as_an_unwatched_one() {
    let alone = smoke_run("view_det_alone", 0, None).slam;
    let watched = smoke_run("view_det_watched", 1, None);
    assert!(
        watched.frames > 10,
        "the viewer got {} messages",
        watched.frames
    );
    assert!(!alone.is_empty());
    assert!(
        alone == watched.slam,
        "slam.tum differs with a viewer connected"
    );
}

/// A figure of a run, by name.
type Figure = (&'static str, fn(&SmokeRun) -> f64);

/// Runs `rounds` of the smoke scenario alone and with three viewers (alternating which
/// goes first, so that a machine getting busier or quieter favours neither) and prints
/// each round and, for each figure, the best round of each (the least disturbed by
/// other work on the machine), the median of the rounds' ratios and the means.
fn compare_viewers(label: &str, rounds: usize, speed: Option<f64>) {
    let mut runs = Vec::new();
    for round in 0..rounds {
        let (none, three) = if round % 2 == 0 {
            let none = smoke_run("view_bench_none", 0, speed);
            (none, smoke_run("view_bench_three", 3, speed))
        } else {
            let three = smoke_run("view_bench_three", 3, speed);
            (smoke_run("view_bench_none", 0, speed), three)
        };
        println!(
            "{label} round {round}: tick {:.3} / {:.3} ms (schedule + view), wall {:.3} / {:.3} ms per tick, alone / 3 viewers ({} messages each); the view's observer {:.1} us per tick",
            none.tick_s() * 1e3,
            three.tick_s() * 1e3,
            none.wall_per_tick_s * 1e3,
            three.wall_per_tick_s * 1e3,
            three.frames,
            three.times.observer_s / three.times.ticks.max(1) as f64 * 1e6,
        );
        runs.push((none, three));
    }
    let pct = |r: f64| (r - 1.0) * 100.0;
    let figures: [Figure; 2] = [
        ("tick time (schedule + view)", SmokeRun::tick_s),
        ("wall time per tick", |r| r.wall_per_tick_s),
    ];
    for (name, f) in figures {
        let none: Vec<f64> = runs.iter().map(|(n, _)| f(n)).collect();
        let three: Vec<f64> = runs.iter().map(|(_, t)| f(t)).collect();
        let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let mut ratios: Vec<f64> = three.iter().zip(&none).map(|(t, n)| t / n).collect();
        ratios.sort_by(f64::total_cmp);
        let median = (ratios[(rounds - 1) / 2] + ratios[rounds / 2]) / 2.0;
        println!(
            "{label} {name}: best of {rounds} {:.3} ms alone, {:.3} ms with 3 viewers ({:+.1} %); median ratio {:+.1} % (rounds {:+.1} % to {:+.1} %); means {:+.1} %",
            best(&none) * 1e3,
            best(&three) * 1e3,
            pct(best(&three) / best(&none)),
            pct(median),
            pct(ratios[0]),
            pct(ratios[rounds - 1]),
            pct(mean(&three) / mean(&none)),
        );
    }
}

/// Tick time with three viewers against none (figures, not assertions), side by side
/// in one process on the smoke scenario: as fast as possible (hundreds of frames a
/// second for the viewers, on the same 2 cores as the run) and paced at x10 (100 ticks
/// a second, ten times the robot's rate):
/// `cargo test --release --test view -- --ignored --nocapture tick_time`.
#[test]
#[ignore]
fn tick_time_with_three_viewers_against_none() {
    compare_viewers("max", 8, None);
    compare_viewers("x10", 4, Some(10.0));
}

#[test]
fn pause_and_speed_requests_change_the_runs_pace_at_once() {
    use botlab::run::hooks::{Pace, Speed};
    let pace = std::sync::Arc::new(Pace::new(Speed::Times(1.0)));
    let (_observer, server) = start_live(
        "127.0.0.1:0".parse().unwrap(),
        SourceKind::Sim,
        Some(pace.clone()),
    )
    .unwrap();
    let post = |body: &str| http_to(server.addr, "POST", "/api/command", body);
    assert!(post(r#"{"type":"pause","paused":true}"#).starts_with("HTTP/1.1 200"));
    assert!(pace.is_paused());
    assert!(post(r#"{"type":"speed","speed":"max"}"#).starts_with("HTTP/1.1 200"));
    assert_eq!(pace.speed(), Speed::Max);
    assert!(post(r#"{"type":"speed","speed":10}"#).starts_with("HTTP/1.1 200"));
    assert_eq!(pace.speed(), Speed::Times(10.0));
    let status = http_to(server.addr, "GET", "/api/status", "");
    assert!(
        status.contains(r#""pace":{"paused":true,"speed":10.0}"#),
        "{status}"
    );
    assert!(post(r#"{"type":"pause","paused":false}"#).starts_with("HTTP/1.1 200"));
    assert!(!pace.is_paused());
    // Malformed: refused, the pace untouched.
    assert!(post(r#"{"type":"speed","speed":-3}"#).starts_with("HTTP/1.1 400"));
    assert_eq!(pace.speed(), Speed::Times(10.0));
}

/// The JSON of `GET /api/status`.
fn status_of(addr: SocketAddr) -> serde_json::Value {
    let s = http_to(addr, "GET", "/api/status", "");
    serde_json::from_str(s.split("\r\n\r\n").nth(1).unwrap_or("null")).unwrap()
}

/// Polls the status until `ok` holds (a run's state, not a time, is what is waited
/// for; the deadline only keeps a broken run from hanging the test).
fn status_until(
    addr: SocketAddr,
    what: &str,
    ok: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let v = status_of(addr);
        if ok(&v) {
            return v;
        }
        assert!(Instant::now() < deadline, "{what}: never; last status {v}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn localization_mode_freezes_the_map_mapping_mode_resumes_it_and_save_writes_it() {
    use botlab::run::hooks::{Pace, Speed};
    let dir = common::scratch("view_modes");
    let scenario = Scenario::load(&common::playground(&dir)).unwrap();
    let out = dir.join("out");
    let (observer, server) =
        start_live("127.0.0.1:0".parse().unwrap(), SourceKind::Sim, None).unwrap();
    let observer = observer.with_out_dir(out.clone());
    let addr = server.addr;
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let run_stop = stop.clone();
    let run = std::thread::spawn(move || {
        let mut hooks = Hooks {
            observers: vec![Box::new(observer)],
            pace: Some(std::sync::Arc::new(Pace::new(Speed::Times(5.0)))),
            keep_running: true,
        };
        let opts = RunOptions {
            out_dir: Some(out),
            ..Default::default()
        };
        run_scenario_with(&scenario, &opts, Some(&run_stop), &mut hooks).unwrap()
    });
    let post = |body: &str| http_to(addr, "POST", "/api/command", body);
    // Arrange: a SLAM run that has inserted a few scans.
    let s = status_until(addr, "a few scans in", |v| {
        v["map_version"].as_u64() > Some(3)
    });
    assert_eq!(s["mode"], "Slam");
    // Act: Localization Mode.
    let r = post(r#"{"type":"set_mode","mode":"localization"}"#);
    assert!(
        r.starts_with("HTTP/1.1 200") && r.contains("no longer updated"),
        "{r}"
    );
    // Assert: the status says so, and the map stops changing while ticks go on.
    let frozen = status_until(addr, "localization mode", |v| v["mode"] == "Localization");
    let (v0, t0) = (
        frozen["map_version"].as_u64(),
        frozen["tick"].as_u64().unwrap(),
    );
    let later = status_until(addr, "20 more ticks", |v| {
        v["tick"].as_u64() > Some(t0 + 20)
    });
    assert_eq!(
        later["map_version"].as_u64(),
        v0,
        "the map changed in localization"
    );
    assert_eq!(later["mode"], "Localization");
    // Reset Map is refused in localization; mapping from known poses cannot be had.
    let reset = post(r#"{"type":"reset_map"}"#);
    assert!(reset.starts_with("HTTP/1.1 409"), "{reset}");
    let mapping = post(r#"{"type":"set_mode","mode":"mapping"}"#);
    assert!(
        mapping.starts_with("HTTP/1.1 409") && mapping.contains("true poses"),
        "{mapping}"
    );
    // Mapping Mode (SLAM) again: the map is updated again.
    let r = post(r#"{"type":"set_mode","mode":"slam"}"#);
    assert!(
        r.starts_with("HTTP/1.1 200") && r.contains("updated from here on"),
        "{r}"
    );
    status_until(addr, "the map updated again", |v| {
        v["mode"] == "Slam" && v["map_version"].as_u64() > v0
    });
    // Save: the map as it is now, in the run's output folder, which reads back.
    let saved = post(r#"{"type":"save_map"}"#);
    assert!(saved.starts_with("HTTP/1.1 200"), "{saved}");
    let body: serde_json::Value =
        serde_json::from_str(saved.split("\r\n\r\n").nth(1).unwrap()).unwrap();
    let saved_dir = PathBuf::from(body["dir"].as_str().expect("the reply says where"));
    assert!(saved_dir.ends_with("out/saved_map"), "{saved_dir:?}");
    assert_eq!(status_of(addr)["server"]["save_dir"], body["dir"]);
    let map = botlab::mapping::map_io::read_any_map(&saved_dir.join("map.map")).unwrap();
    let ros = botlab::mapping::ros_map::read_pgm_yaml(&saved_dir.join("map.yaml")).unwrap();
    assert_eq!(map.geometry.width, ros.geometry.width);
    assert!(map.cells.iter().any(|&c| c > 0), "no wall in the saved map");
    stop.store(true, std::sync::atomic::Ordering::Release);
    run.join().unwrap();
}
