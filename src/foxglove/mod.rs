//! Foxglove (and its open-source fork Lichtblick): a run in Foxglove's own schemas,
//! served live (`--foxglove`, [`server`]) and written to `run.mcap` beside the other
//! outputs ([`run_mcap`]), so the stock panels (3D, Plot, Raw Messages) draw it with
//! no extension.
//!
//! - [`mcap`]: an MCAP writer (plain, no ECS);
//! - [`schemas`]: the JSON Schemas of the Foxglove types used;
//! - [`messages`]: the channels of a run after each tick;
//! - [`run_mcap`]: the observer that writes them;
//! - [`server`], [`client_input`], [`observer`]: the Foxglove WebSocket protocol,
//!   spoken here over the same `tungstenite` as the cockpit (the official `foxglove`
//!   crate would bring an async runtime beside the tick thread).

pub mod client_input;
pub mod mcap;
pub mod messages;
pub mod observer;
pub mod run_mcap;
pub mod schemas;
pub mod server;

/// The port of `--foxglove` without one (Foxglove's own default).
pub const DEFAULT_PORT: u16 = 8765;

/// The value of `--foxglove`: an address (`127.0.0.1:8765`), an IP (port 8765) or a port.
pub fn parse_foxglove_addr(s: &str) -> Result<std::net::SocketAddr, String> {
    crate::view::parse_serve_addr(s, DEFAULT_PORT, "the Foxglove WebSocket protocol")
}
