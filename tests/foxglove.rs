//! `--foxglove` and `run.mcap` (issue 24), with a client written here from the protocol
//! (the reference client's check is `assets/foxglove/check_live.sh`, in CI): the server
//! answers the subprotocol, advertises every channel and streams what is subscribed;
//! bad client input gets a status, never a panic; a replay refuses goals and twists;
//! `slam.tum` is the same with and without a server and a file.

mod common;

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// Connects to `url` offering `subprotocol`; the socket and the protocol the server chose.
fn connect(url: &str, subprotocol: &str) -> (Ws, Option<String>) {
    let mut req = url.into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", subprotocol.parse().unwrap());
    let (ws, resp) = tungstenite::connect(req).expect("connects");
    let chosen = resp
        .headers()
        .get("Sec-WebSocket-Protocol")
        .map(|v| v.to_str().unwrap().to_string());
    (ws, chosen)
}

fn text(ws: &mut Ws) -> Value {
    loop {
        match ws.read().expect("a message") {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Binary(_) => continue,
            _ => continue,
        }
    }
}

/// `botlab ARGS`, its stderr lines sent to the returned channel once the URL is known.
fn start(args: &[&str]) -> (common::Botlab, String, crossbeam_channel::Receiver<String>) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = crossbeam_channel::unbounded();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let guard = common::Botlab(child);
    loop {
        let line = rx.recv_timeout(Duration::from_secs(60)).expect("a URL");
        if let Some(i) = line.find("ws://") {
            let url = line[i..].split_whitespace().next().unwrap().to_string();
            return (guard, url, rx);
        }
    }
}

#[test]
fn the_server_streams_what_is_subscribed_and_answers_bad_input_with_a_status() {
    let dir = common::scratch("foxglove_server");
    let playground = common::playground(&dir);
    let out = dir.join("out");
    let (_botlab, url, _err) = start(&[
        "run",
        playground.to_str().unwrap(),
        "--quiet",
        "--speed",
        "5",
        "--out",
        out.to_str().unwrap(),
        "--foxglove=127.0.0.1:0",
    ]);
    for offered in ["foxglove.websocket.v1", "foxglove.sdk.v1"] {
        let (mut ws, chosen) = connect(&url, offered);
        assert_eq!(chosen.as_deref(), Some(offered));
        let info = text(&mut ws);
        assert_eq!(info["op"], "serverInfo");
        let adv = text(&mut ws);
        assert_eq!(adv["op"], "advertise");
        let channels = adv["channels"].as_array().unwrap();
        let id_of = |topic: &str| {
            channels.iter().find(|c| c["topic"] == topic).unwrap()["id"]
                .as_u64()
                .unwrap()
        };
        // Bad input first: each gets a status of level 2 (error), the socket stays.
        for bad in [
            Message::text("not json"),
            Message::text(r#"{"op":"fly"}"#),
            Message::text(r#"{"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]}"#),
            Message::text(
                r#"{"op":"advertise","channels":[{"id":5,"topic":"/x","encoding":"cdr","schemaName":"A"}]}"#,
            ),
            Message::binary(vec![1, 9, 0, 0, 0, b'{', b'}']),
            Message::binary(vec![7]),
        ] {
            ws.send(bad).unwrap();
            let s = text(&mut ws);
            assert_eq!(
                (s["op"].as_str(), s["level"].as_u64()),
                (Some("status"), Some(2)),
                "{s}"
            );
        }
        // Subscribe to the estimate and the map: frames carry the subscription id.
        let sub = json!({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": id_of("/pose/estimate")},
            {"id": 8, "channelId": id_of("/map")}]});
        ws.send(Message::text(sub.to_string())).unwrap();
        let (mut poses, mut maps) = (0, 0);
        let t0 = Instant::now();
        while (poses < 10 || maps < 1) && t0.elapsed() < Duration::from_secs(20) {
            if let Message::Binary(b) = ws.read().unwrap() {
                assert_eq!(b[0], 1, "Message Data");
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let msg: Value = serde_json::from_slice(&b[13..]).unwrap();
                match sub {
                    7 => {
                        assert!(msg["pose"]["position"]["x"].is_number(), "{msg}");
                        poses += 1;
                    }
                    8 => {
                        assert_eq!(msg["fields"][0]["type"], 2, "int8 log odds");
                        maps += 1;
                    }
                    other => panic!("subscription {other}"),
                }
            }
        }
        assert!(poses >= 10 && maps >= 1, "{poses} poses, {maps} maps");
    }
}

#[test]
fn a_replay_refuses_goals_and_twists_from_foxglove() {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let out = common::scratch("foxglove_replay");
    let (botlab, url, err) = start(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--speed",
        "2",
        "--foxglove=127.0.0.1:0",
    ]);
    let (mut ws, _) = connect(&url, "foxglove.websocket.v1");
    text(&mut ws);
    text(&mut ws);
    let adv = json!({"op": "advertise", "channels": [
        {"id": 1, "topic": "/goal", "encoding": "json", "schemaName": "geometry_msgs/msg/PoseStamped"},
        {"id": 2, "topic": "/cmd_vel", "encoding": "json", "schemaName": "geometry_msgs/msg/Twist"}]});
    ws.send(Message::text(adv.to_string())).unwrap();
    let frame = |id: u8, body: Value| {
        let mut b = vec![1, id, 0, 0, 0];
        b.extend_from_slice(body.to_string().as_bytes());
        Message::binary(b)
    };
    ws.send(frame(
        1,
        json!({"pose": {"position": {"x": 1.0, "y": 0.0, "z": 0.0}}}),
    ))
    .unwrap();
    ws.send(frame(
        2,
        json!({"linear": {"x": 0.2}, "angular": {"z": 0.0}}),
    ))
    .unwrap();
    // Refused once said (the first of each reason), and both counted at the end.
    let said = |err: &crossbeam_channel::Receiver<String>, what: &str| {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(20) {
            if let Ok(line) = err.recv_timeout(Duration::from_millis(200))
                && line.contains(what)
            {
                return line;
            }
        }
        panic!("botlab did not say {what:?}");
    };
    let first = said(&err, "refused");
    assert!(
        first.contains("a Replay source cannot be driven"),
        "{first}"
    );
    std::thread::sleep(Duration::from_millis(300));
    let pid = botlab.0.id().to_string();
    Command::new("kill").args(["-INT", &pid]).status().unwrap();
    let end = said(&err, "requests refused by the run");
    assert!(end.contains(", 2 requests refused by the run"), "{end}");
}

/// `botlab replay` of the drive square with `extra`; its slam.tum and whether it wrote
/// run.mcap.
fn replay_with(tag: &str, extra: &[&str]) -> (Vec<u8>, bool) {
    let log = common::shared_data("botlab/logs/drive_square_10mx10m_5cm.log");
    let out = common::scratch(&format!("foxglove_identical_{tag}"));
    if extra.contains(&"--no-mcap") {
        // An earlier run's file in the folder: --no-mcap must not leave it.
        std::fs::write(out.join("run.mcap"), b"stale").unwrap();
    }
    let status = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(["replay", log.to_str().unwrap(), "--quiet", "--out"])
        .arg(&out)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    (
        std::fs::read(out.join("slam.tum")).unwrap(),
        out.join("run.mcap").exists(),
    )
}

#[test]
fn slam_tum_is_the_same_with_and_without_the_server_and_the_file() {
    let (plain, mcap) = replay_with("plain", &[]);
    let (served, _) = replay_with("served", &["--speed", "max", "--foxglove=127.0.0.1:0"]);
    let (bare, no_mcap) = replay_with("bare", &["--no-mcap"]);
    assert!(mcap && !no_mcap, "run.mcap unless --no-mcap");
    assert!(!plain.is_empty() && plain == served && plain == bare);
}

/// The Looper for `seconds` in the hex arena, at x10, with a Foxglove client subscribed
/// to every channel (`watched`) or none: the mean tick time (schedule + observer), s,
/// and the frames the client read.
fn timed_run(name: &str, watched: bool) -> (f64, usize) {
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
    if watched {
        let (observer, addr) = botlab::foxglove::observer::start(
            "127.0.0.1:0".parse().unwrap(),
            botlab::view::status::SourceKind::Sim,
        )
        .unwrap();
        hooks
            .observers
            .push(Box::new(common::Timed(observer, timer.clone())));
        let url = format!("ws://{addr}");
        let stop = stop.clone();
        client = Some(std::thread::spawn(move || {
            let (mut ws, _) = connect(&url, "foxglove.websocket.v1");
            text(&mut ws);
            let adv = text(&mut ws);
            let subs: Vec<Value> = adv["channels"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| json!({"id": c["id"], "channelId": c["id"]}))
                .collect();
            let sub = json!({"op": "subscribe", "subscriptions": subs});
            ws.send(Message::text(sub.to_string())).unwrap();
            if let MaybeTlsStream::Plain(s) = ws.get_mut() {
                s.set_read_timeout(Some(Duration::from_millis(100)))
                    .unwrap();
            }
            let mut frames = 0;
            while !stop.load(Ordering::Acquire) {
                match ws.read() {
                    Ok(Message::Binary(_)) => frames += 1,
                    Ok(_) => {}
                    Err(tungstenite::Error::Io(_)) => {}
                    Err(_) => break,
                }
            }
            frames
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
    drop(hooks);
    let frames = client.map_or(0, |c| c.join().unwrap_or(0));
    let t = *timer.lock().unwrap();
    (
        (t.schedule_s + t.observer_s) / t.ticks.max(1) as f64,
        frames,
    )
}

/// Tick time with one Foxglove client against none (figures, not assertions), side by
/// side at x10, rounds alternating which goes first:
/// `cargo test --release --test foxglove -- --ignored --nocapture tick_time`.
#[test]
#[ignore]
fn tick_time_with_one_client_against_none() {
    common::side_by_side(
        6,
        "with a Foxglove client subscribed to everything",
        || timed_run("foxglove_bench_none", false),
        || timed_run("foxglove_bench_watched", true),
    );
}
