//! The tick loop's side of `--foxglove`: after each tick it applies what clients
//! published (with the run's steering: goals and drives refused on a replay, a drive
//! held [`DRIVE_EXPIRY`](crate::bridge::steer::DRIVE_EXPIRY) after its last command),
//! then copies what the tick shows and hands it to an encoder thread, which puts the
//! JSON on the server's channels.

use std::net::SocketAddr;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use anyhow::{Context, Result};
use bevy_app::App;
use crossbeam_channel::{Receiver, Sender, bounded};

use super::messages::{FoxgloveMessages, Rates, TickCapture, encode};
use super::server::{FoxShared, serve};
use crate::bridge::publish::Act;
use crate::bridge::steer::Steering;
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::view::status::SourceKind;

/// Acts queued between ticks before clients are refused.
const ACT_QUEUE: usize = 256;
/// Ticks queued for the encoder before one is dropped (a slow machine loses frames,
/// never a tick).
const ENCODE_QUEUE: usize = 64;

/// The rates of a live view: particles and the map each second, up to 300 particles.
const LIVE: Rates = Rates {
    particles_every: 2,
    max_particles: 300,
    map_every: 10,
};

/// Watches a run for Foxglove clients, and steers it with what they publish.
pub struct FoxgloveObserver {
    shared: Arc<FoxShared>,
    acts: Receiver<Act>,
    steering: Steering,
    messages: FoxgloveMessages,
    source: SourceKind,
    encoder: Sender<TickCapture>,
    dropped: u64,
}

/// Serves `--foxglove` on `addr` for a run on `source`; the observer and the address
/// bound.
pub fn start(addr: SocketAddr, source: SourceKind) -> Result<(FoxgloveObserver, SocketAddr)> {
    let (tx, acts) = bounded(ACT_QUEUE);
    let shared = Arc::new(FoxShared::new(tx));
    let bound = serve(addr, shared.clone())
        .with_context(|| format!("--foxglove: cannot serve on {addr}"))?;
    if !addr.ip().is_loopback() {
        eprintln!(
            "foxglove: serving on {bound}, not loopback: anyone who reaches it can watch the \
             run; goals and drives are taken from this host only"
        );
    }
    let (encoder, captures) = bounded::<TickCapture>(ENCODE_QUEUE);
    let to = shared.clone();
    std::thread::Builder::new()
        .name("foxglove-encode".into())
        .spawn(move || {
            for mut c in captures {
                if to.connections.load(Ordering::Relaxed) == 0 {
                    // Nobody watching: only what a client joining later needs at once.
                    c = TickCapture {
                        log_ns: c.log_ns,
                        estimate_s: c.estimate_s,
                        map: c.map,
                        plan: c.plan,
                        ..Default::default()
                    };
                }
                for (id, log_ns, json) in encode(&c) {
                    to.put(id, log_ns, json);
                }
            }
        })
        .context("--foxglove: starting the encoder")?;
    let observer = FoxgloveObserver {
        encoder,
        dropped: 0,
        shared,
        acts,
        steering: Steering::new(source, "foxglove"),
        messages: FoxgloveMessages::default(),
        source,
    };
    Ok((observer, bound))
}

impl TickObserver for FoxgloveObserver {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        while let Ok(act) = self.acts.try_recv() {
            self.steering.apply(app, act);
        }
        self.steering.expire(app);
        // Captured even with nobody connected, so that a client joining late gets the
        // latest map and plan at once (the encoder makes only those then).
        let capture = self.messages.capture(app, self.source, info, LIVE);
        if self.encoder.try_send(capture).is_err() {
            self.dropped += 1;
        }
        ControlFlow::Continue(())
    }

    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {
        eprintln!(
            "foxglove: {} ticks not shown (encoder busy), {} client messages refused, {} requests refused by the run, {} clients connected at the end",
            self.dropped,
            self.shared.refused.load(Ordering::Relaxed),
            self.steering.refused(),
            self.shared.connections.load(Ordering::Relaxed)
        );
    }
}
