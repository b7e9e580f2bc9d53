//! The JSON API beside the page (`POST /api/goal`, `POST /api/command`) and what the
//! page's WebSocket shares with it: the token check and the dispatch of a request (the
//! pace at once, the rest to the observer, between ticks).

use std::net::TcpStream;
use std::sync::atomic::Ordering;
use std::time::Duration;

use crossbeam_channel::{Sender, TrySendError, bounded};
use serde_json::{Value, json};

use super::commands::{Request, parse_goal_body, parse_request};
use super::http::{self, respond_json};
use super::shared::{Envelope, Reply, Shared};

/// How long a goal's answer (planned, or why not) is waited for, s.
const GOAL_REPLY_S: f64 = 5.0;

/// The token a request carries: `?token=`, or `Authorization: Bearer`.
pub(super) fn request_token(req: &http::Request) -> Option<&str> {
    req.param("token").or_else(|| {
        req.header("authorization")
            .and_then(|a| a.strip_prefix("Bearer "))
    })
}

/// Carries out `request` (pace requests at once, the rest by the observer between
/// ticks). `reply`, when given, hears the observer's answer.
pub(super) fn dispatch(
    request: Request,
    reply: Option<Sender<Reply>>,
    shared: &Shared,
) -> Option<Reply> {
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
                Err(TrySendError::Full(_)) => {
                    Some(Err("too many requests waiting for the next tick".into()))
                }
                Err(TrySendError::Disconnected(_)) => Some(Err(format!(
                    "a {:?} source has nothing running to change",
                    shared.source
                ))),
            };
        }
    };
    Some(done)
}

pub(super) fn refuse_without_token(shared: &Shared) -> Value {
    shared.refused.fetch_add(1, Ordering::Relaxed);
    json!({"ok": false, "reason": "view only: controls need the token printed when botlab started (?token=...)"})
}

pub(super) fn api_goal(stream: &mut TcpStream, req: &http::Request, shared: &Shared) {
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

pub(super) fn api_command(stream: &mut TcpStream, req: &http::Request, shared: &Shared) {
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
    // A map reset, a mode switch and a save are answered by the observer (done, or
    // why not); the rest are queued for the next tick.
    let (tx, rx) = bounded(1);
    let saving = request == Request::SaveMap;
    let answered = matches!(
        request,
        Request::ResetMap | Request::SetMode(_) | Request::SaveMap
    );
    let reply = answered.then_some(tx);
    match dispatch(request, reply, shared) {
        Some(Err(e)) => respond_json(stream, 409, &json!({"ok": false, "reason": e})),
        Some(Ok(m)) => respond_json(stream, 200, &json!({"ok": true, "message": m})),
        None if answered => match rx.recv_timeout(Duration::from_secs_f64(GOAL_REPLY_S)) {
            Ok(Ok(m)) => {
                let mut body = json!({"ok": true, "message": m});
                if saving && let Some(d) = shared.save_dir.get() {
                    body["dir"] = d.display().to_string().into();
                }
                respond_json(stream, 200, &body)
            }
            Ok(Err(e)) => respond_json(stream, 409, &json!({"ok": false, "reason": e})),
            Err(_) => respond_json(stream, 202, &json!({"ok": true, "message": "queued"})),
        },
        None => respond_json(stream, 200, &json!({"ok": true, "message": "queued"})),
    }
}
