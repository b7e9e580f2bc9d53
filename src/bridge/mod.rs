//! `--bridge`: botlab serves the mbot_bridge protocol itself (JSON over WebSocket,
//! port 5005), so the MBot Web App and the Python `mbot_bridge.api.MBot` drive and
//! watch a botlab run, simulated, replayed or on the robot, with neither the stock
//! bridge nor LCM (`../shared/docs/mbot-stack-2024.md`, sections 5-6).
//!
//! `wire` parses what clients send and holds the stock error texts; `publish` applies
//! a client's publish; `json` writes a channel's message as the stock bridge does;
//! `channels` keeps each channel's latest message; `server` serves the connections;
//! `observer` steers the run and fills the channels after each tick; `modes` is what
//! MBOT_SYSTEM_RESET does. `steer` (what outside programs ask) and `messages` (the
//! 2024 message set) serve LCM too: `lcm_live` is `--lcm` both ways, `lcm_in` what
//! LCM messages ask.

pub mod channels;
pub mod json;
pub mod lcm_in;
pub mod lcm_live;
pub mod messages;
pub mod modes;
pub mod observer;
pub mod publish;
pub mod server;
pub mod steer;
pub mod wire;

pub use self::channels::wall_clock_us;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize};

use anyhow::{Context, Result};
use crossbeam_channel::bounded;

use self::observer::BridgeObserver;
use self::server::{BridgeShared, serve};
use crate::view::status::SourceKind;

/// The stock bridge's port.
pub const DEFAULT_PORT: u16 = 5005;
/// Client requests queued for the next tick; a client that fills the queue is
/// disconnected.
const ACT_QUEUE: usize = 256;

/// `--bridge`'s value: `ADDR`, `ADDR:PORT`, `:PORT` or `PORT` (default 127.0.0.1 and
/// [`DEFAULT_PORT`]).
pub fn parse_bridge_addr(s: &str) -> Result<SocketAddr, String> {
    crate::view::parse_serve_addr(s, DEFAULT_PORT, "the mbot_bridge protocol")
}

/// HOSTNAME's answer: /etc/hostname, or `botlab`.
fn hostname() -> String {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "botlab".into())
}

/// Serves the bridge on `addr` for a `source` run whose map file is `map_path`;
/// returns the observer to add to the run's hooks and the address bound. Warns once
/// when `addr` is not loopback: the protocol has no authentication.
pub fn start(
    addr: SocketAddr,
    source: SourceKind,
    map_path: String,
) -> Result<(BridgeObserver, SocketAddr)> {
    let (acts_tx, acts) = bounded(ACT_QUEUE);
    let shared = Arc::new(BridgeShared {
        channels: channels::Channels::default(),
        hostname: hostname(),
        acts: acts_tx,
        malformed: AtomicU64::new(0),
        flooded: AtomicU64::new(0),
        connections: AtomicUsize::new(0),
    });
    let bound =
        serve(addr, shared.clone()).with_context(|| format!("--bridge: cannot serve on {addr}"))?;
    if !addr.ip().is_loopback() {
        eprintln!(
            "bridge: warning: serving on {bound}, not loopback; the mbot_bridge protocol has \
             no authentication: anyone who reaches this address can drive the robot"
        );
    }
    Ok((BridgeObserver::new(shared, acts, source, map_path), bound))
}
