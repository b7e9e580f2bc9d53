//! The bridge's WebSocket server: one thread accepts, one thread serves each
//! connection (any URL path, no subprotocol, many messages per connection), answering
//! requests from [`Channels`], pushing subscribed channels as they change, and handing
//! what clients publish to the tick through a bounded queue.
//!
//! Nothing here holds up a tick: the queue is `try_send` only (a client that fills it
//! is disconnected), and the channels' lock is held only to copy an `Arc` out.

use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

use crossbeam_channel::{Sender, TrySendError};
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{CloseFrame, WebSocketConfig};
use tungstenite::{Message, WebSocket};

use super::channels::Channels;
use super::channels::wall_clock_us;
use super::json::{Form, data_json};
use super::publish::{Act, Refused, apply};
use super::wire::{self, ClientMessage, errors};

/// Connections served at once; more are closed at once.
const MAX_CONNECTIONS: usize = 64;
/// The largest message a client may send (the stock server's websockets default).
const MAX_MESSAGE_BYTES: usize = 1 << 20;

/// What the server's threads share.
#[derive(Debug)]
pub struct BridgeShared {
    /// The latest message of every channel.
    pub channels: Channels,
    /// HOSTNAME's answer.
    pub hostname: String,
    /// What clients asked of the run, for the next tick.
    pub acts: Sender<Act>,
    /// Messages that were not understood (answered with an error, or closed).
    pub malformed: AtomicU64,
    /// Connections closed for flooding the queue.
    pub flooded: AtomicU64,
    /// Connections open.
    pub connections: AtomicUsize,
}

/// Starts serving `shared` on `addr`; returns the address bound.
pub fn serve(addr: SocketAddr, shared: Arc<BridgeShared>) -> std::io::Result<SocketAddr> {
    let names = ("bridge-accept", "bridge-conn");
    crate::view::accept_each(
        addr,
        names,
        MAX_CONNECTIONS,
        shared,
        |s| &s.connections,
        connection,
    )
}

/// What to do after a message.
enum Next {
    Go,
    Close(CloseCode, &'static str),
}

/// Serves one client until it leaves.
fn connection(stream: TcpStream, shared: &BridgeShared) {
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(5)));
    let _ = stream.set_nodelay(true);
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE_BYTES))
        .max_frame_size(Some(MAX_MESSAGE_BYTES));
    let Ok(mut ws) = tungstenite::accept_with_config(stream, Some(config)) else {
        shared.malformed.fetch_add(1, Ordering::Relaxed);
        return;
    };
    // Short reads, so that the loop also gets to the subscriptions.
    let _ = ws
        .get_mut()
        .set_read_timeout(Some(Duration::from_millis(10)));
    // Each subscription: the channel and the number of its last message pushed.
    let mut subs: Vec<(String, u64)> = Vec::new();
    loop {
        let next = match ws.read() {
            Ok(Message::Text(t)) => handle(t.as_str(), &mut ws, &mut subs, shared),
            Ok(Message::Binary(b)) => {
                handle(&String::from_utf8_lossy(&b), &mut ws, &mut subs, shared)
            }
            Ok(Message::Close(_)) => return,
            Ok(_) => Next::Go,
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Next::Go
            }
            Err(tungstenite::Error::Capacity(_) | tungstenite::Error::Utf8(_)) => {
                shared.malformed.fetch_add(1, Ordering::Relaxed);
                Next::Close(CloseCode::Size, "message too large")
            }
            Err(_) => return,
        };
        if let Next::Close(code, why) = next {
            let _ = ws.close(Some(CloseFrame {
                code,
                reason: why.into(),
            }));
            let _ = ws.flush();
            return;
        }
        for (channel, seen) in &mut subs {
            if let Some(l) = shared.channels.newer(channel, *seen) {
                *seen = l.seq;
                let text = match data_json(l.dtype, &l.bytes, Form::Push) {
                    Ok(data) => wire::response(channel, l.dtype, &data),
                    Err(e) => wire::error(&format!("Can't decode data on channel {channel}: {e}")),
                };
                if ws.send(Message::text(text)).is_err() {
                    return;
                }
            }
        }
    }
}

fn send_text(ws: &mut WebSocket<TcpStream>, text: String) -> Next {
    match ws.send(Message::text(text)) {
        Ok(()) => Next::Go,
        Err(_) => Next::Close(CloseCode::Away, "send failed"),
    }
}

/// Answers one client message.
fn handle(
    text: &str,
    ws: &mut WebSocket<TcpStream>,
    subs: &mut Vec<(String, u64)>,
    shared: &BridgeShared,
) -> Next {
    let msg = match wire::parse(text) {
        Ok(m) => m,
        Err(e) => {
            shared.malformed.fetch_add(1, Ordering::Relaxed);
            return send_text(ws, wire::error(&e));
        }
    };
    match msg {
        ClientMessage::Ignored => Next::Go,
        ClientMessage::Request { channel, as_bytes } => match channel.as_str() {
            "HOSTNAME" => send_text(
                ws,
                wire::response(
                    "HOSTNAME",
                    "",
                    &serde_json::Value::String(shared.hostname.clone()).to_string(),
                ),
            ),
            "CHANNELS" => send_text(
                ws,
                wire::response("CHANNELS", "", &shared.channels.listing().to_string()),
            ),
            _ => match shared.channels.request(&channel, wall_clock_us()) {
                Err(e) => send_text(ws, wire::error(&e)),
                Ok(l) if as_bytes => match ws.send(Message::binary(l.bytes.to_vec())) {
                    Ok(()) => Next::Go,
                    Err(_) => Next::Close(CloseCode::Away, "send failed"),
                },
                Ok(l) => {
                    let text = match data_json(l.dtype, &l.bytes, Form::Request) {
                        Ok(data) => wire::response(&channel, l.dtype, &data),
                        Err(e) => {
                            wire::error(&format!("Can't decode data on channel {channel}: {e}"))
                        }
                    };
                    send_text(ws, text)
                }
            },
        },
        ClientMessage::Publish {
            channel,
            dtype,
            data,
        } => {
            let now = wall_clock_us();
            match apply(&channel, &dtype, &data, now) {
                Ok(p) => {
                    shared.channels.put(&channel, p.dtype, p.bytes, now);
                    match p.act.map(|a| shared.acts.try_send(a)) {
                        Some(Err(TrySendError::Full(_))) => {
                            shared.flooded.fetch_add(1, Ordering::Relaxed);
                            Next::Close(CloseCode::Policy, "too many messages")
                        }
                        _ => Next::Go,
                    }
                }
                Err(Refused::Reply(e)) => {
                    shared.malformed.fetch_add(1, Ordering::Relaxed);
                    send_text(ws, wire::error(&e))
                }
                Err(Refused::Close(_)) => {
                    shared.malformed.fetch_add(1, Ordering::Relaxed);
                    Next::Close(CloseCode::Error, "bad message data")
                }
            }
        }
        ClientMessage::Subscribe(channel) => {
            if !shared.channels.known(&channel) {
                return send_text(ws, wire::error(&errors::subscribe_no_channel(&channel)));
            }
            if !subs.iter().any(|(c, _)| *c == channel) {
                let seq = shared.channels.seq(&channel);
                subs.push((channel, seq));
            }
            Next::Go
        }
        ClientMessage::Unsubscribe(channel) => {
            if !shared.channels.known(&channel) {
                return send_text(ws, wire::error(&errors::unsubscribe_no_channel(&channel)));
            }
            Next::Close(CloseCode::Normal, "unsubscribed")
        }
    }
}
