//! The view's server: one thread accepts connections, one thread per connection serves
//! it, and a hub thread folds the observer's frames into the picture and hands each
//! viewer its messages through a bounded queue.
//!
//! Nothing here can hold up a tick: the observer only ever `try_send`s into the hub's
//! queue, the hub only `try_send`s into the viewers' (a viewer whose queue is full
//! loses frames and is sent the whole picture once it has room again), and no lock is
//! held across I/O (the status is copied out under its lock, then written).

use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded, never, select};
use serde_json::{Value, json};
use tungstenite::Utf8Bytes;

use super::api::{api_command, api_goal};
use super::http::{read_request, respond, respond_json};
use super::shared::{Envelope, Shared};
use super::snapshot::Frame;
use super::state::{ViewState, delta_message};
use super::status::SourceKind;
use super::viewer::websocket;
use crate::mapping::OccupancyGrid;
use crate::mapping::map_file::format_map;
use crate::mapping::ros_map::{encode_pgm, yaml_text};
use crate::run::hooks::Pace;

/// The page and its script, embedded (no CDN, no build step: the robot has no
/// internet).
const PAGE: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");

/// A running server: its address and what its threads share.
#[derive(Debug, Clone)]
pub struct Server {
    /// Where it listens.
    pub addr: SocketAddr,
    /// Its shared state.
    pub shared: Arc<Shared>,
}

impl Server {
    /// The URL to open (with the token where one is needed).
    pub fn url(&self) -> String {
        match &self.shared.token {
            Some(t) => format!("http://{}/?token={t}", self.addr),
            None => format!("http://{}/", self.addr),
        }
    }
}

/// Starts serving on `addr`: `state` is the picture so far (empty for a live run),
/// `frames` the observer's queue (`never()` for a finished run), `requests` where
/// requests go.
pub fn start(
    addr: SocketAddr,
    source: SourceKind,
    token: Option<String>,
    pace: Option<Arc<Pace>>,
    state: ViewState,
    frames: Receiver<Frame>,
    requests: Sender<Envelope>,
) -> std::io::Result<Server> {
    let listener = TcpListener::bind(addr)?;
    let addr = listener.local_addr()?;
    let (joins_tx, joins) = crossbeam_channel::unbounded();
    let (maps_tx, maps) = crossbeam_channel::unbounded();
    let shared = Arc::new(Shared {
        token,
        pace,
        source,
        requests,
        status: Mutex::new(
            state
                .status()
                .and_then(|s| serde_json::to_value(s).ok())
                .unwrap_or(Value::Null),
        ),
        malformed: AtomicU64::new(0),
        refused: AtomicU64::new(0),
        viewers: AtomicUsize::new(0),
        viewer_drops: AtomicU64::new(0),
        observer_drops: AtomicU64::new(0),
        save_dir: std::sync::OnceLock::new(),
        joins: joins_tx,
        maps: maps_tx,
    });
    let hub_shared = shared.clone();
    std::thread::Builder::new()
        .name("view-hub".into())
        .spawn(move || hub(state, frames, joins, maps, &hub_shared))?;
    let accept_shared = shared.clone();
    std::thread::Builder::new()
        .name("view-accept".into())
        .spawn(move || {
            for stream in listener.incoming().flatten() {
                let s = accept_shared.clone();
                // A thread per connection: a viewer's slow socket stalls only itself.
                let _ = std::thread::Builder::new()
                    .name("view-conn".into())
                    .spawn(move || serve(stream, &s));
            }
        })?;
    Ok(Server { addr, shared })
}

/// Folds frames into the picture and fans them out to the viewers.
fn hub(
    mut state: ViewState,
    mut frames: Receiver<Frame>,
    joins: Receiver<Sender<Utf8Bytes>>,
    maps: Receiver<Sender<Option<OccupancyGrid>>>,
    shared: &Shared,
) {
    // Each viewer's queue, and whether it has everything so far.
    let mut viewers: Vec<(Sender<Utf8Bytes>, bool)> = Vec::new();
    loop {
        select! {
            recv(frames) -> f => {
                let Ok(f) = f else {
                    // The run is over: the last picture stays on show.
                    frames = never();
                    continue;
                };
                state.apply(&f);
                if let Some(s) = state.status().and_then(|s| serde_json::to_value(s).ok())
                    && let Ok(mut g) = shared.status.lock()
                {
                    *g = s;
                }
                let delta = Utf8Bytes::from(delta_message(&f));
                let mut full: Option<Utf8Bytes> = None;
                viewers.retain_mut(|(tx, in_sync)| {
                    let msg = if *in_sync {
                        delta.clone()
                    } else {
                        full.get_or_insert_with(|| state.full_message().into()).clone()
                    };
                    match tx.try_send(msg) {
                        Ok(()) => {
                            *in_sync = true;
                            true
                        }
                        Err(TrySendError::Full(_)) => {
                            shared.viewer_drops.fetch_add(1, Ordering::Relaxed);
                            *in_sync = false;
                            true
                        }
                        Err(TrySendError::Disconnected(_)) => false,
                    }
                });
            }
            recv(maps) -> m => {
                let Ok(tx) = m else { return };
                let _ = tx.try_send(state.map_grid());
            }
            recv(joins) -> j => {
                let Ok(tx) = j else { return };
                let in_sync = tx.try_send(state.full_message().into()).is_ok();
                viewers.push((tx, in_sync));
            }
        }
    }
}

/// Serves one connection: the page, the API, or a WebSocket.
fn serve(mut stream: TcpStream, shared: &Shared) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let req = match read_request(&mut stream) {
        Ok(r) => r,
        Err(e) => {
            shared.malformed.fetch_add(1, Ordering::Relaxed);
            respond_json(&mut stream, 400, &json!({"ok": false, "reason": e}));
            return;
        }
    };
    match (req.method.as_str(), req.path.as_str()) {
        ("GET", "/" | "/index.html") => respond(
            &mut stream,
            200,
            "text/html; charset=utf-8",
            PAGE.as_bytes(),
        ),
        ("GET", "/page.js") => respond(
            &mut stream,
            200,
            "text/javascript; charset=utf-8",
            PAGE_JS.as_bytes(),
        ),
        ("GET", "/ws") => websocket(stream, &req, shared),
        ("GET", "/api/status") => respond_json(&mut stream, 200, &shared.status_json()),
        ("GET", "/api/map.map" | "/api/map.pgm" | "/api/map.yaml") => {
            let (tx, rx) = bounded(1);
            let grid = shared
                .maps
                .send(tx)
                .ok()
                .and_then(|()| rx.recv_timeout(Duration::from_secs(10)).ok())
                .flatten();
            let Some(grid) = grid else {
                respond_json(
                    &mut stream,
                    404,
                    &json!({"ok": false, "reason": "no map yet"}),
                );
                return;
            };
            // The course's .map, or a ROS map_server pair (the YAML names `map.pgm`,
            // the name the page saves the PGM under).
            let (kind, body) = match req.path.as_str() {
                "/api/map.pgm" => ("image/x-portable-graymap", encode_pgm(&grid)),
                "/api/map.yaml" => (
                    "text/yaml; charset=utf-8",
                    yaml_text(&grid.geometry, "map.pgm").into_bytes(),
                ),
                _ => ("text/plain; charset=utf-8", format_map(&grid).into_bytes()),
            };
            respond(&mut stream, 200, kind, &body);
        }
        ("POST", "/api/goal") => api_goal(&mut stream, &req, shared),
        ("POST", "/api/command") => api_command(&mut stream, &req, shared),
        (_, "/" | "/ws" | "/api/status" | "/api/goal" | "/api/command") => respond_json(
            &mut stream,
            405,
            &json!({"ok": false, "reason": "method not allowed"}),
        ),
        _ => respond_json(
            &mut stream,
            404,
            &json!({"ok": false, "reason": "not found"}),
        ),
    }
}
