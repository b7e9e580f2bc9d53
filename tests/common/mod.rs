//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch directory for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target").join("test-out").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// `../shared/data/<rel>`, or a panic that says where the data was looked for.
pub fn shared_data(rel: &str) -> PathBuf {
    let p = root().join("..").join("shared").join("data").join(rel);
    assert!(
        p.exists(),
        "reference data missing: {} not found (tests read ../shared/data beside the checkout; see README)",
        p.display()
    );
    p
}

/// Events per channel of an LCM log (a run's `slam.log`), and whether their timestamps
/// never go back.
pub fn log_channels(path: &std::path::Path) -> (std::collections::BTreeMap<String, usize>, bool) {
    use botlab::lcm::log::ReadMode;
    let file = botlab::lcm::log_io::LogFile::open(path).expect("the log reads");
    let out = file.read(ReadMode::Strict);
    assert!(out.damage.is_empty(), "{:?}", file.describe_damage(&out));
    let mut counts = std::collections::BTreeMap::new();
    for e in &out.events {
        *counts.entry(e.channel.clone()).or_insert(0) += 1;
    }
    let ordered = out
        .events
        .windows(2)
        .all(|w| w[0].timestamp_us <= w[1].timestamp_us);
    (counts, ordered)
}

/// SLAM_MAP events a `slam.log` of `ticks` ticks holds: one on the first tick, one
/// every 10 ticks (a second) after, and the final map.
pub fn slam_maps_for(ticks: u64) -> usize {
    (ticks as usize).div_ceil(10) + 1
}

/// `scenarios/playground.ron`: the Looper arena, no task (the robot waits for goals),
/// faster limits than the report's so the test's goal is reached soon. (`_dir`: kept
/// for the callers' scratch folders.)
pub fn playground(_dir: &Path) -> PathBuf {
    root().join("scenarios/playground.ron")
}

/// A `botlab` child, killed when dropped.
pub struct Botlab(pub Child);

impl Drop for Botlab {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `botlab ARGS` and waits for the first line it prints with a URL starting
/// `scheme` (`http://`, `ws://`); returns the child and the URL.
pub fn start_botlab(scheme: &str, args: &[&str]) -> (Botlab, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_botlab"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start botlab");
    let stderr = child.stderr.take().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = crossbeam_channel::unbounded();
    for pipe in [Box::new(stderr) as Box<dyn Read + Send>, Box::new(stdout)] {
        let tx = tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
    }
    let guard = Botlab(child);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let line = rx
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
            .unwrap_or_else(|_| panic!("botlab printed no {scheme} URL"));
        if let Some(i) = line.find(scheme) {
            let url = line[i..].split_whitespace().next().unwrap().to_string();
            return (guard, url);
        }
    }
}

/// Debian's Chromium (or `CHROMIUM`), or a panic that says how to install it.
pub fn chromium() -> String {
    let c = std::env::var("CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    assert!(
        Path::new(&c).exists(),
        "no Chromium at {c}: the browser test needs Debian's chromium \
         (`apt-get install -y chromium`; .ci/run installs it) or CHROMIUM=/path/to/chromium"
    );
    c
}

/// Runs tests/browser/cockpit.mjs against `url` with `args` (`CHECKS [WAIT_S ...]`:
/// live, replay or shot), its screenshot to `shot`.
pub fn drive_page(url: &str, shot: &Path, args: &[&str]) {
    let chromium = chromium();
    let out = Command::new("node")
        .arg("--experimental-websocket")
        .arg("--no-warnings")
        .arg(root().join("tests/browser/cockpit.mjs"))
        .args([chromium.as_str(), url, shot.to_str().unwrap()])
        .args(args)
        .output()
        .expect("node is needed to drive Chromium (apt-get install -y nodejs)");
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "the page failed a check:\n{text}");
    assert!(shot.exists());
}

/// What a timed run's ticks took: the schedules (the status panel's tick time) and the
/// observer after them (the view's, the bridge's).
#[derive(Clone, Copy, Debug, Default)]
pub struct TickTimes {
    /// The schedules, s.
    pub schedule_s: f64,
    /// The wrapped observer, s.
    pub observer_s: f64,
    /// Ticks heard of.
    pub ticks: u64,
}

/// Times the observer it wraps (its own cost in the tick loop) and adds up the
/// schedule times of the ticks it hears of.
pub struct Timed<T>(pub T, pub std::sync::Arc<std::sync::Mutex<TickTimes>>);

impl<T: botlab::run::hooks::TickObserver> botlab::run::hooks::TickObserver for Timed<T> {
    fn after_tick(
        &mut self,
        app: &mut bevy_app::App,
        info: &botlab::run::tick_loop::TickInfo,
    ) -> std::ops::ControlFlow<()> {
        let t0 = Instant::now();
        let flow = self.0.after_tick(app, info);
        let mut g = self.1.lock().unwrap();
        g.observer_s += t0.elapsed().as_secs_f64();
        g.schedule_s += info.took_s;
        g.ticks += 1;
        flow
    }
}

/// The unwatched run's stand-in for the view (its timer hears the ticks).
pub struct Unwatched;

impl botlab::run::hooks::TickObserver for Unwatched {
    fn after_tick(
        &mut self,
        _app: &mut bevy_app::App,
        _info: &botlab::run::tick_loop::TickInfo,
    ) -> std::ops::ControlFlow<()> {
        std::ops::ControlFlow::Continue(())
    }
}

/// Runs `alone` and `watched` (each gives a mean tick time, s, and a count of what its
/// client read) `rounds` times side by side, alternating which goes first, and prints
/// each round and the best and median ratios: the machines are noisy, so only a ratio
/// measured in one run means anything.
pub fn side_by_side(
    rounds: usize,
    what: &str,
    mut alone: impl FnMut() -> (f64, usize),
    mut watched: impl FnMut() -> (f64, usize),
) {
    let mut ratios = Vec::new();
    let (mut best_alone, mut best_watched) = (f64::INFINITY, f64::INFINITY);
    for round in 0..rounds {
        let ((a, _), (w, read)) = if round % 2 == 0 {
            let a = alone();
            (a, watched())
        } else {
            let w = watched();
            (alone(), w)
        };
        println!(
            "round {round}: tick {:.3} ms alone, {:.3} ms {what} ({read} read)",
            a * 1e3,
            w * 1e3
        );
        best_alone = best_alone.min(a);
        best_watched = best_watched.min(w);
        ratios.push(w / a);
    }
    ratios.sort_by(f64::total_cmp);
    let median = (ratios[(rounds - 1) / 2] + ratios[rounds / 2]) / 2.0;
    println!(
        "tick time: best of {rounds} {:.3} ms alone, {:.3} ms {what} ({:+.1} %); median ratio {:+.1} % (rounds {:+.1} % to {:+.1} %)",
        best_alone * 1e3,
        best_watched * 1e3,
        (best_watched / best_alone - 1.0) * 100.0,
        (median - 1.0) * 100.0,
        (ratios[0] - 1.0) * 100.0,
        (ratios[rounds - 1] - 1.0) * 100.0
    );
}

/// The smoke scenario's Looper lapping for `seconds` (it never finishes first).
pub fn laps_scenario(dir: &std::path::Path, seconds: f64) -> std::path::PathBuf {
    let p = dir.join("laps.ron");
    std::fs::write(
        &p,
        format!(
            r#"(
    name: "laps",
    world: MapFile("{}"),
    start: (x: 0.0, y: 0.0, theta: 0.0),
    stack: (filter: (particles: 600)),
    task: Looper(laps: 100, side_m: 0.5),
    duration_s: {seconds:?},
    seed: 7,
)"#,
            root().join("assets/hex_arena.map").display()
        ),
    )
    .unwrap();
    p
}
