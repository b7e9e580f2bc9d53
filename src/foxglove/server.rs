//! `--foxglove`: a Foxglove WebSocket server (the `foxglove.websocket.v1` protocol, also
//! accepted under the SDK's name `foxglove.sdk.v1`): on connecting a client gets
//! `serverInfo` and the `advertise` of every channel of [`super::messages::TOPICS`]
//! with its JSON Schema (but /metrics, which only `run.mcap` holds, at its end); it subscribes and receives each message as a binary Message
//! Data frame (opcode 1, subscription id, log time in ns, the JSON). A client may
//! advertise channels of its own (`clientPublish`) and publish on them: a pose or a
//! point is a goal, a twist is a velocity command ([`super::client_input`]).
//!
//! One thread accepts, one serves each connection; the tick only copies its messages
//! into [`FoxShared`] under a short lock and never waits for a client.

use std::collections::{BTreeMap, VecDeque};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam_channel::{Sender, TrySendError};
use serde_json::{Value, json};
use tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tungstenite::http::HeaderValue;
use tungstenite::protocol::WebSocketConfig;
use tungstenite::{Message, WebSocket};

use super::client_input::act_of;
use super::messages::{TOPICS, schema_text};
use crate::bridge::publish::Act;

/// The subprotocols a client may offer (the reference client's, the SDK's).
pub const SUBPROTOCOLS: [&str; 2] = ["foxglove.websocket.v1", "foxglove.sdk.v1"];
/// Connections served at once.
const MAX_CONNECTIONS: usize = 32;
/// The largest message a client may send.
const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Messages kept per channel for connections to catch up on.
const KEPT: usize = 32;

/// What the threads share: the recent messages of each channel, and the way back.
#[derive(Debug)]
pub struct FoxShared {
    /// Per channel: (sequence, log time ns, JSON), oldest first.
    recent: Mutex<Vec<VecDeque<(u64, u64, Arc<str>)>>>,
    /// Goals and velocity commands for the next tick.
    pub acts: Sender<Act>,
    /// Connections open.
    pub connections: AtomicUsize,
    /// Client messages not understood or refused.
    pub refused: AtomicU64,
}

impl FoxShared {
    /// Shared state sending clients' acts to `acts`.
    pub fn new(acts: Sender<Act>) -> Self {
        Self {
            recent: Mutex::new(vec![VecDeque::new(); TOPICS.len()]),
            acts,
            connections: AtomicUsize::new(0),
            refused: AtomicU64::new(0),
        }
    }

    /// Adds a message of channel `id`.
    pub fn put(&self, id: u16, log_ns: u64, json: String) {
        let mut recent = self.recent.lock().unwrap_or_else(|e| e.into_inner());
        let q = &mut recent[id as usize];
        let seq = q.back().map_or(1, |m| m.0 + 1);
        if q.len() == KEPT {
            q.pop_front();
        }
        q.push_back((seq, log_ns, json.into()));
    }

    /// The messages of channel `id` after sequence `after` (the latest one only when
    /// `after` is 0: a new subscriber).
    fn since(&self, id: u16, after: u64) -> Vec<(u64, u64, Arc<str>)> {
        let recent = self.recent.lock().unwrap_or_else(|e| e.into_inner());
        let q = &recent[id as usize];
        if after == 0 {
            return q.back().cloned().into_iter().collect();
        }
        q.iter().filter(|m| m.0 > after).cloned().collect()
    }
}

/// Starts serving on `addr`; returns the address bound.
pub fn serve(addr: SocketAddr, shared: Arc<FoxShared>) -> std::io::Result<SocketAddr> {
    let names = ("foxglove-accept", "foxglove-conn");
    crate::view::accept_each(
        addr,
        names,
        MAX_CONNECTIONS,
        shared,
        |s| &s.connections,
        connection,
    )
}

/// Accepts the handshake, answering with the first of [`SUBPROTOCOLS`] the client
/// offered (none offered: no subprotocol, as lenient servers do).
fn handshake(stream: TcpStream) -> Option<WebSocket<TcpStream>> {
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_MESSAGE_BYTES));
    let pick = |req: &Request, mut resp: Response| -> Result<Response, ErrorResponse> {
        let offered: Vec<String> = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(',').map(|p| p.trim().to_string()))
            .collect();
        if let Some(p) = SUBPROTOCOLS
            .iter()
            .find(|p| offered.iter().any(|o| o == *p))
        {
            resp.headers_mut()
                .insert("Sec-WebSocket-Protocol", HeaderValue::from_static(p));
        }
        Ok(resp)
    };
    tungstenite::accept_hdr_with_config(stream, pick, Some(config)).ok()
}

/// The server's first two messages: serverInfo, and every channel advertised.
fn hello() -> [String; 2] {
    let info = json!({"op": "serverInfo", "name": "botlab",
        "capabilities": ["clientPublish"], "supportedEncodings": ["json"],
        "metadata": {}, "sessionId": format!("{}", std::process::id())});
    // /metrics is written once, at the end, to run.mcap; live, /status carries them.
    let channels: Vec<Value> = TOPICS
        .iter()
        .enumerate()
        .filter(|(_, (topic, _))| *topic != "/metrics")
        .map(|(id, (topic, schema))| {
            json!({"id": id, "topic": topic, "encoding": "json", "schemaName": schema,
                   "schema": schema_text(id as u16), "schemaEncoding": "jsonschema"})
        })
        .collect();
    let advertise = json!({"op": "advertise", "channels": channels});
    [info.to_string(), advertise.to_string()]
}

/// One client's state: its subscriptions (id → channel, last sequence sent) and its
/// advertised channels (id → schema name).
#[derive(Default)]
struct Client {
    subs: BTreeMap<u32, (u16, u64)>,
    published: BTreeMap<u32, String>,
    loopback: bool,
}

fn status(level: u8, message: &str) -> Message {
    Message::text(json!({"op": "status", "level": level, "message": message}).to_string())
}

/// Serves one client until it leaves.
fn connection(stream: TcpStream, shared: &FoxShared) {
    let loopback = stream.peer_addr().is_ok_and(|a| a.ip().is_loopback());
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_nodelay(true);
    let Some(mut ws) = handshake(stream) else {
        return;
    };
    let _ = ws
        .get_mut()
        .set_read_timeout(Some(Duration::from_millis(10)));
    for m in hello() {
        if ws.send(Message::text(m)).is_err() {
            return;
        }
    }
    let mut client = Client {
        loopback,
        ..Default::default()
    };
    loop {
        let reply = match ws.read() {
            Ok(Message::Text(t)) => on_text(t.as_str(), &mut client, shared),
            Ok(Message::Binary(b)) => on_binary(&b, &client, shared),
            Ok(Message::Close(_)) => return,
            Ok(_) => None,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                None
            }
            Err(_) => return,
        };
        if let Some(r) = reply
            && ws.send(r).is_err()
        {
            return;
        }
        for (sub, (channel, seen)) in &mut client.subs {
            for (seq, log_ns, json) in shared.since(*channel, *seen) {
                *seen = seq;
                let mut frame = Vec::with_capacity(13 + json.len());
                frame.push(1u8);
                frame.extend_from_slice(&sub.to_le_bytes());
                frame.extend_from_slice(&log_ns.to_le_bytes());
                frame.extend_from_slice(json.as_bytes());
                if ws.send(Message::binary(frame)).is_err() {
                    return;
                }
            }
        }
    }
}

/// A client's JSON operation; the status to send back, if any.
fn on_text(text: &str, client: &mut Client, shared: &FoxShared) -> Option<Message> {
    let refuse = |why: String| {
        shared.refused.fetch_add(1, Ordering::Relaxed);
        Some(status(2, &why))
    };
    let Ok(v) = serde_json::from_str::<Value>(text) else {
        return refuse("not JSON".into());
    };
    match v["op"].as_str() {
        Some("subscribe") => {
            for s in v["subscriptions"].as_array().into_iter().flatten() {
                match (s["id"].as_u64(), s["channelId"].as_u64()) {
                    (Some(id), Some(ch)) if (ch as usize) < TOPICS.len() => {
                        client.subs.insert(id as u32, (ch as u16, 0));
                    }
                    _ => return refuse(format!("subscribe: bad subscription {s}")),
                }
            }
            None
        }
        Some("unsubscribe") => {
            for id in v["subscriptionIds"].as_array().into_iter().flatten() {
                if let Some(id) = id.as_u64() {
                    client.subs.remove(&(id as u32));
                }
            }
            None
        }
        Some("advertise") => {
            for c in v["channels"].as_array().into_iter().flatten() {
                match (c["id"].as_u64(), c["encoding"].as_str()) {
                    (Some(id), Some("json")) => {
                        let schema = c["schemaName"].as_str().unwrap_or("").to_string();
                        client.published.insert(id as u32, schema);
                    }
                    _ => return refuse(format!("advertise: only json channels, not {c}")),
                }
            }
            None
        }
        Some("unadvertise") => {
            for id in v["channelIds"].as_array().into_iter().flatten() {
                if let Some(id) = id.as_u64() {
                    client.published.remove(&(id as u32));
                }
            }
            None
        }
        Some(op) => refuse(format!("unknown op {op}")),
        None => refuse("no op".into()),
    }
}

/// A client's binary message: opcode 1 (Client Message Data) on a channel it
/// advertised; the status to send back, if any.
fn on_binary(b: &[u8], client: &Client, shared: &FoxShared) -> Option<Message> {
    let refuse = |why: String| {
        shared.refused.fetch_add(1, Ordering::Relaxed);
        Some(status(2, &why))
    };
    if b.len() < 5 || b[0] != 1 {
        return refuse("binary: not a Client Message Data frame".into());
    }
    let id = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
    let Some(schema) = client.published.get(&id) else {
        return refuse(format!("channel {id} was not advertised"));
    };
    if !client.loopback {
        return refuse("publishing is taken from this host only".into());
    }
    match act_of(schema, &b[5..]) {
        Ok(act) => match shared.acts.try_send(act) {
            Err(TrySendError::Full(_)) => refuse("too many messages".into()),
            _ => None,
        },
        Err(e) => refuse(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hello_advertises_every_channel_with_its_schema() {
        let [info, adv] = hello();
        let info: Value = serde_json::from_str(&info).unwrap();
        assert_eq!(info["op"], "serverInfo");
        assert_eq!(info["capabilities"][0], "clientPublish");
        let adv: Value = serde_json::from_str(&adv).unwrap();
        let channels = adv["channels"].as_array().unwrap();
        assert_eq!(channels.len(), TOPICS.len() - 1, "all but /metrics");
        for c in channels {
            let schema: Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
            assert_eq!(schema["title"], c["schemaName"]);
        }
    }

    #[test]
    fn a_new_subscriber_gets_the_latest_and_others_catch_up() {
        let (tx, _rx) = crossbeam_channel::bounded(4);
        let s = FoxShared::new(tx);
        for k in 0..40 {
            s.put(1, k, format!("{k}"));
        }
        let latest = s.since(1, 0);
        assert_eq!((latest.len(), &*latest[0].2), (1, "39"));
        let after = s.since(1, 38);
        assert_eq!(
            after.iter().map(|m| &*m.2).collect::<Vec<_>>(),
            ["38", "39"]
        );
        assert!(s.since(2, 0).is_empty());
    }
}
