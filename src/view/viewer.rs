//! One viewer's WebSocket: the page's messages in (validated, counted when malformed),
//! the hub's frames and the requests' answers out, on the viewer's own thread.

use std::net::TcpStream;
use std::sync::atomic::Ordering;
use std::time::Duration;

use crossbeam_channel::bounded;
use serde_json::json;
use tungstenite::protocol::{Role, WebSocketConfig};
use tungstenite::{Message, Utf8Bytes, WebSocket};

use super::api::{dispatch, refuse_without_token, request_token};
use super::commands::{MAX_MESSAGE_BYTES, parse_request};
use super::http::{self, respond_json};
use super::shared::{Reply, Shared};

/// Messages queued for one viewer before it starts losing frames.
const VIEWER_QUEUE: usize = 8;

/// Upgrades to a WebSocket and serves the viewer until it leaves.
pub(super) fn websocket(mut stream: TcpStream, req: &http::Request, shared: &Shared) {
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
