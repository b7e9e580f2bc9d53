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
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, Utf8Bytes, WebSocket};

use super::commands::{MAX_MESSAGE_BYTES, Request, parse_goal_body, parse_request};
use super::http::{self, read_request, respond, respond_json};
use super::snapshot::Frame;
use super::state::{ViewState, delta_message};
use super::status::SourceKind;
use crate::run::hooks::{Pace, Speed};

/// The page, embedded (no CDN, no build step: the robot has no internet).
const PAGE: &str = include_str!("page.html");
/// Messages queued for one viewer before it starts losing frames.
const VIEWER_QUEUE: usize = 8;
/// How long a goal's answer (planned, or why not) is waited for, s.
const GOAL_REPLY_S: f64 = 5.0;

/// The answer to a request: done (what was done) or refused (why).
pub type Reply = Result<String, String>;

/// A request on its way to the observer, with where to send its answer.
#[derive(Debug)]
pub struct Envelope {
    /// The request.
    pub request: Request,
    /// Where the answer goes, if anyone waits for it.
    pub reply: Option<Sender<Reply>>,
}

/// What the server's threads share.
#[derive(Debug)]
pub struct Shared {
    /// The token controls need (none on a loopback address).
    pub token: Option<String>,
    /// The pace of a stepped run (none on the robot and for recorded runs).
    pub pace: Option<Arc<Pace>>,
    /// What feeds the stack.
    pub source: SourceKind,
    /// Requests for the observer (applied between ticks).
    pub requests: Sender<Envelope>,
    /// The latest status, as JSON.
    pub status: Mutex<Value>,
    /// Malformed messages and requests, ignored.
    pub malformed: AtomicU64,
    /// Control requests refused (no token, nothing to steer).
    pub refused: AtomicU64,
    /// Viewers connected.
    pub viewers: AtomicUsize,
    /// Frames a viewer lost (its queue was full).
    pub viewer_drops: AtomicU64,
    /// Frames the observer could not hand over (the hub's queue was full).
    pub observer_drops: AtomicU64,
    joins: Sender<Sender<Utf8Bytes>>,
    /// Asks the hub for the map in the course's `.map` text (none yet: no map).
    maps: Sender<Sender<Option<String>>>,
}

impl Shared {
    /// The status with the server's own counters.
    pub fn status_json(&self) -> Value {
        let mut s = self.status.lock().map(|s| s.clone()).unwrap_or(Value::Null);
        if !s.is_object() {
            s = json!({});
        }
        s["server"] = json!({
            "viewers": self.viewers.load(Ordering::Relaxed),
            "malformed_messages": self.malformed.load(Ordering::Relaxed),
            "refused_requests": self.refused.load(Ordering::Relaxed),
            "frames_dropped_by_viewers": self.viewer_drops.load(Ordering::Relaxed),
            "frames_dropped_by_observer": self.observer_drops.load(Ordering::Relaxed),
            "token_required": self.token.is_some(),
        });
        if let Some(p) = &self.pace {
            s["pace"] = json!({
                "paused": p.is_paused(),
                "speed": match p.speed() { Speed::Max => json!("max"), Speed::Times(f) => json!(f) },
            });
        }
        s
    }

    /// True when `given` opens the controls.
    fn allows(&self, given: Option<&str>) -> bool {
        match &self.token {
            None => true,
            Some(t) => given == Some(t.as_str()),
        }
    }
}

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
    maps: Receiver<Sender<Option<String>>>,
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
                let _ = tx.try_send(state.map_text());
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
        ("GET", "/ws") => websocket(stream, &req, shared),
        ("GET", "/api/status") => respond_json(&mut stream, 200, &shared.status_json()),
        ("GET", "/api/map.map") => {
            let (tx, rx) = bounded(1);
            let text = shared
                .maps
                .send(tx)
                .ok()
                .and_then(|()| rx.recv_timeout(Duration::from_secs(10)).ok())
                .flatten();
            match text {
                Some(t) => respond(&mut stream, 200, "text/plain; charset=utf-8", t.as_bytes()),
                None => respond_json(
                    &mut stream,
                    404,
                    &json!({"ok": false, "reason": "no map yet"}),
                ),
            }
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

/// The token a request carries: `?token=`, or `Authorization: Bearer`.
fn request_token(req: &http::Request) -> Option<&str> {
    req.param("token").or_else(|| {
        req.header("authorization")
            .and_then(|a| a.strip_prefix("Bearer "))
    })
}

/// Carries out `request` (pace requests at once, the rest by the observer between
/// ticks). `reply`, when given, hears the observer's answer.
fn dispatch(request: Request, reply: Option<Sender<Reply>>, shared: &Shared) -> Option<Reply> {
    let pace = || {
        shared
            .pace
            .as_deref()
            .ok_or_else(|| format!("a {:?} source has no pace to change", shared.source))
    };
    // Pause, step and speed act at once: a paused loop has no tick to apply them in.
    let done = match request {
        Request::Pause(p) => pace().map(|pace| {
            pace.set_paused(p);
            (if p { "paused" } else { "running" }).to_string()
        }),
        Request::Step => pace().map(|pace| {
            pace.step_once();
            "one step".to_string()
        }),
        Request::Speed(s) => pace().map(|pace| {
            pace.set_speed(s);
            format!("speed {s:?}")
        }),
        _ => {
            return match shared.requests.try_send(Envelope { request, reply }) {
                Ok(()) => None,
                Err(_) => Some(Err("too many requests waiting for the next tick".into())),
            };
        }
    };
    Some(done)
}

fn refuse_without_token(shared: &Shared) -> Value {
    shared.refused.fetch_add(1, Ordering::Relaxed);
    json!({"ok": false, "reason": "view only: controls need the token printed when botlab started (?token=...)"})
}

fn api_goal(stream: &mut TcpStream, req: &http::Request, shared: &Shared) {
    let text = String::from_utf8_lossy(&req.body);
    let (goal, body_token) = match parse_goal_body(&text) {
        Ok(g) => g,
        Err(e) => {
            shared.malformed.fetch_add(1, Ordering::Relaxed);
            return respond_json(stream, 400, &json!({"ok": false, "reason": e}));
        }
    };
    if !shared.allows(request_token(req).or(body_token.as_deref())) {
        return respond_json(stream, 403, &refuse_without_token(shared));
    }
    let (tx, rx) = bounded(1);
    if let Some(Err(e)) = dispatch(goal, Some(tx), shared) {
        return respond_json(stream, 409, &json!({"ok": false, "reason": e}));
    }
    match rx.recv_timeout(Duration::from_secs_f64(GOAL_REPLY_S)) {
        Ok(Ok(m)) => respond_json(stream, 200, &json!({"ok": true, "message": m})),
        Ok(Err(e)) => respond_json(stream, 409, &json!({"ok": false, "reason": e})),
        Err(_) => respond_json(
            stream,
            202,
            &json!({"ok": true, "message": "accepted; planned at the next tick (the run is paused or slow)"}),
        ),
    }
}

fn api_command(stream: &mut TcpStream, req: &http::Request, shared: &Shared) {
    let request = match parse_request(&String::from_utf8_lossy(&req.body)) {
        Ok(r) => r,
        Err(e) => {
            shared.malformed.fetch_add(1, Ordering::Relaxed);
            return respond_json(stream, 400, &json!({"ok": false, "reason": e}));
        }
    };
    if !shared.allows(request_token(req)) {
        return respond_json(stream, 403, &refuse_without_token(shared));
    }
    match dispatch(request, None, shared) {
        Some(Err(e)) => respond_json(stream, 409, &json!({"ok": false, "reason": e})),
        Some(Ok(m)) => respond_json(stream, 200, &json!({"ok": true, "message": m})),
        None => respond_json(stream, 200, &json!({"ok": true, "message": "queued"})),
    }
}

/// Upgrades to a WebSocket and serves the viewer until it leaves.
fn websocket(mut stream: TcpStream, req: &http::Request, shared: &Shared) {
    let Some(key) = req.header("sec-websocket-key") else {
        shared.malformed.fetch_add(1, Ordering::Relaxed);
        return respond_json(
            &mut stream,
            400,
            &json!({"ok": false, "reason": "not a WebSocket upgrade"}),
        );
    };
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head = format!(
        "HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Accept: {accept}\r\n\r\n"
    );
    if std::io::Write::write_all(&mut stream, head.as_bytes()).is_err() {
        return;
    }
    let can_control = shared.allows(request_token(req));
    // Short reads, so that the loop also gets to the outgoing queue.
    let _ = stream.set_read_timeout(Some(Duration::from_millis(20)));
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE_BYTES * 4))
        .max_frame_size(Some(MAX_MESSAGE_BYTES * 4));
    let mut ws = WebSocket::from_raw_socket(stream, Role::Server, Some(config));
    let (tx, outgoing) = bounded::<Utf8Bytes>(VIEWER_QUEUE);
    if shared.joins.send(tx).is_err() {
        return;
    }
    let (reply_tx, replies) = crossbeam_channel::unbounded::<Reply>();
    shared.viewers.fetch_add(1, Ordering::Relaxed);
    let hello = json!({"kind": "hello", "can_control": can_control, "source": shared.source,
                       "paced": shared.pace.is_some()});
    let mut ok = ws.send(Message::text(hello.to_string())).is_ok();
    while ok {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let answer = match parse_request(t.as_str()) {
                    Err(e) => {
                        shared.malformed.fetch_add(1, Ordering::Relaxed);
                        Some(Err(e))
                    }
                    Ok(_) if !can_control => Some(Err(refuse_without_token(shared)["reason"]
                        .as_str()
                        .unwrap_or_default()
                        .to_string())),
                    Ok(r) => dispatch(r, Some(reply_tx.clone()), shared),
                };
                if let Some(a) = answer {
                    let _ = reply_tx.send(a);
                }
            }
            Ok(Message::Binary(_)) => {
                shared.malformed.fetch_add(1, Ordering::Relaxed);
            }
            Ok(Message::Close(_)) => break,
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(tungstenite::Error::Capacity(_) | tungstenite::Error::Utf8(_)) => {
                shared.malformed.fetch_add(1, Ordering::Relaxed);
                break;
            }
            Err(_) => break,
        }
        while let Ok(r) = replies.try_recv() {
            let (ok_, text) = match r {
                Ok(m) => (true, m),
                Err(e) => (false, e),
            };
            let m = json!({"kind": "reply", "ok": ok_, "message": text});
            ok &= ws.send(Message::text(m.to_string())).is_ok();
        }
        loop {
            match outgoing.try_recv() {
                Ok(m) => ok &= ws.send(Message::Text(m)).is_ok(),
                Err(crossbeam_channel::TryRecvError::Empty) => break,
                Err(crossbeam_channel::TryRecvError::Disconnected) => {
                    ok = false;
                    break;
                }
            }
            if !ok {
                break;
            }
        }
    }
    shared.viewers.fetch_sub(1, Ordering::Relaxed);
}
