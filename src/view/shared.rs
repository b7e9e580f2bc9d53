//! What the view's threads share: the token, the pace, the requests' way to the
//! observer, the latest status and the counters; and a request on its way.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

use crossbeam_channel::Sender;
use serde_json::{Value, json};
use tungstenite::Utf8Bytes;

use super::commands::Request;
use super::status::SourceKind;
use crate::mapping::OccupancyGrid;
use crate::run::hooks::{Pace, Speed};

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
    /// Where *Save* writes (set once the observer knows the run's output folder).
    pub save_dir: OnceLock<PathBuf>,
    pub(super) joins: Sender<Sender<Utf8Bytes>>,
    /// Asks the hub for the map in the course's `.map` text (none yet: no map).
    pub(super) maps: Sender<Sender<Option<OccupancyGrid>>>,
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
            "save_dir": self.save_dir.get().map(|d| d.display().to_string()),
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
    pub(super) fn allows(&self, given: Option<&str>) -> bool {
        match &self.token {
            None => true,
            Some(t) => given == Some(t.as_str()),
        }
    }
}
