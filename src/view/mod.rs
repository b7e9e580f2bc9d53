//! The cockpit: a web page served by botlab itself that shows a run while it happens
//! (the map as it is built, rays, particles, traces, path, frontiers, obstacle
//! distances, a status panel) and steers it (goals, Drive Mode, pause, step, speed,
//! Localization / Mapping Mode, Reset Map, Save), plus a small JSON API (`/api/status`, `/api/goal`, `/api/command`).
//!
//! `observer` takes a frame after each tick, `server` serves it (HTTP; `viewer`: a
//! WebSocket, a thread per viewer; bounded queues: a slow viewer loses frames, never a
//! tick; `api`: the JSON requests),
//! `snapshot` and `state` are what a frame holds and its JSON, `commands` validates
//! what the viewers send, `map_requests` says what the mode toggles and
//! Save do, `recorded` loads a finished run for `botlab view DIR`.

mod api;
pub mod commands;
pub mod http;
pub mod map_requests;
pub mod observer;
pub mod recorded;
pub mod server;
pub mod shared;
pub mod snapshot;
pub mod state;
pub mod status;
mod viewer;

use std::hash::{BuildHasher, Hasher};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;

use anyhow::{Context, Result};
use crossbeam_channel::bounded;

use self::observer::ViewObserver;
use self::server::{Server, start};
use self::state::ViewState;
use self::status::SourceKind;
use crate::run::hooks::Pace;

/// The view's port when `--view` names none.
pub const DEFAULT_PORT: u16 = 8714;
/// Frames queued between the observer and the hub before frames are dropped.
const FRAME_QUEUE: usize = 4;
/// Viewer requests queued for the next tick.
const REQUEST_QUEUE: usize = 64;

/// `--view`'s value: `ADDR`, `ADDR:PORT`, `:PORT` or `PORT` (default 127.0.0.1 and
/// [`DEFAULT_PORT`]).
pub fn parse_view_addr(s: &str) -> Result<SocketAddr, String> {
    parse_serve_addr(s, DEFAULT_PORT, "the view")
}

/// An address to serve `what` on: `ADDR`, `ADDR:PORT`, `:PORT` or `PORT` (default
/// 127.0.0.1 and `port`).
pub fn parse_serve_addr(s: &str, port: u16, what: &str) -> Result<SocketAddr, String> {
    let s = s.trim();
    if let Ok(a) = s.parse::<SocketAddr>() {
        return Ok(a);
    }
    if let Ok(ip) = s.trim_matches(['[', ']']).parse::<IpAddr>() {
        return Ok(SocketAddr::new(ip, port));
    }
    let p = s.strip_prefix(':').unwrap_or(s);
    match p.parse::<u16>() {
        Ok(p) => Ok(SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), p)),
        Err(_) => Err(format!(
            "`{s}` is not an address to serve {what} on (e.g. 127.0.0.1, 0.0.0.0:{port}, :9000)"
        )),
    }
}

/// Listens on `addr` and serves each connection on a thread of its own (`conn_name`),
/// from a thread named `accept_name`, while fewer than `max` are open (`open` counts
/// them; a connection past the limit is closed at once): the WebSocket servers' shape.
/// Returns the address bound.
pub fn accept_each<S: Send + Sync + 'static>(
    addr: SocketAddr,
    (accept_name, conn_name): (&str, &'static str),
    max: usize,
    shared: std::sync::Arc<S>,
    open: fn(&S) -> &std::sync::atomic::AtomicUsize,
    serve: fn(std::net::TcpStream, &S),
) -> std::io::Result<SocketAddr> {
    use std::sync::atomic::Ordering;
    let listener = std::net::TcpListener::bind(addr)?;
    let bound = listener.local_addr()?;
    std::thread::Builder::new()
        .name(accept_name.into())
        .spawn(move || {
            for stream in listener.incoming().flatten() {
                if open(&shared).load(Ordering::Relaxed) >= max {
                    continue; // dropped: closes the socket
                }
                let s = shared.clone();
                open(&s).fetch_add(1, Ordering::Relaxed);
                let spawned = std::thread::Builder::new()
                    .name(conn_name.into())
                    .spawn(move || {
                        serve(stream, &s);
                        open(&s).fetch_sub(1, Ordering::Relaxed);
                    });
                if spawned.is_err() {
                    open(&shared).fetch_sub(1, Ordering::Relaxed);
                }
            }
        })?;
    Ok(bound)
}

/// The token controls need on `addr`: none on a loopback address, a fresh random one
/// otherwise (from the standard library's per-process random hash keys; it is a
/// password, not part of any result, so no seed is wanted).
pub fn token_for(addr: &SocketAddr) -> Option<String> {
    if addr.ip().is_loopback() {
        return None;
    }
    let part = || {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u128(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos()),
        );
        h.finish()
    };
    Some(format!("{:016x}{:016x}", part(), part()))
}

/// Serves a live run on `addr`; returns the observer to add to the run's hooks and the
/// server (its URL to print).
pub fn start_live(
    addr: SocketAddr,
    source: SourceKind,
    pace: Option<Arc<Pace>>,
) -> Result<(ViewObserver, Server)> {
    let (frames_tx, frames) = bounded(FRAME_QUEUE);
    let (requests, requests_rx) = bounded(REQUEST_QUEUE);
    let server = start(
        addr,
        source,
        token_for(&addr),
        pace,
        ViewState::default(),
        frames,
        requests,
    )
    .with_context(|| format!("serving the view on {addr}"))?;
    let observer = ViewObserver::new(frames_tx, requests_rx, server.shared.clone());
    Ok((observer, server))
}

/// Serves a finished run's picture on `addr` (`botlab view DIR`).
pub fn start_recorded(addr: SocketAddr, state: ViewState) -> Result<Server> {
    let (requests, _) = bounded(1);
    start(
        addr,
        SourceKind::Recorded,
        token_for(&addr),
        None,
        state,
        crossbeam_channel::never(),
        requests,
    )
    .with_context(|| format!("serving the view on {addr}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn view_addresses_parse() {
        let d = |p| SocketAddr::new(IpAddr::V4(Ipv4Addr::LOCALHOST), p);
        assert_eq!(parse_view_addr("127.0.0.1"), Ok(d(DEFAULT_PORT)));
        assert_eq!(parse_view_addr(":9000"), Ok(d(9000)));
        assert_eq!(parse_view_addr("9000"), Ok(d(9000)));
        assert_eq!(
            parse_view_addr("0.0.0.0:81").unwrap().to_string(),
            "0.0.0.0:81"
        );
        assert!(parse_view_addr("scenarios/looper.ron").is_err());
    }

    #[test]
    fn only_other_than_loopback_addresses_need_a_token() {
        assert_eq!(token_for(&"127.0.0.1:1".parse().unwrap()), None);
        assert_eq!(token_for(&"[::1]:1".parse().unwrap()), None);
        let t = token_for(&"0.0.0.0:1".parse().unwrap()).unwrap();
        assert_eq!(t.len(), 32);
        assert_ne!(Some(t), token_for(&"0.0.0.0:1".parse().unwrap()));
    }
}
