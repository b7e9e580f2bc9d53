//! The bridge's tick observer: after each tick it applies what clients published
//! ([`Steering`]) and puts this tick's 2024 messages ([`Messages2024`]) on the
//! bridge's channels. It only reads the app for the messages, so a run's results are
//! the same with and without it.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use bevy_app::App;
use crossbeam_channel::Receiver;

use super::channels::wall_clock_us;
use super::messages::Messages2024;
use super::publish::Act;
use super::server::BridgeShared;
use super::steer::Steering;
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::view::status::SourceKind;

/// Watches a run for the bridge's clients, and steers it with what they publish.
pub struct BridgeObserver {
    shared: Arc<BridgeShared>,
    acts: Receiver<Act>,
    steering: Steering,
    messages: Messages2024,
}

impl BridgeObserver {
    /// An observer for `shared`'s clients, taking `acts`; SLAM_STATUS names `map_path`.
    pub fn new(
        shared: Arc<BridgeShared>,
        acts: Receiver<Act>,
        source: SourceKind,
        map_path: String,
    ) -> Self {
        Self {
            shared,
            acts,
            steering: Steering::new(source, "bridge"),
            messages: Messages2024::new(map_path),
        }
    }
}

impl TickObserver for BridgeObserver {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        while let Ok(act) = self.acts.try_recv() {
            self.steering.apply(app, act);
        }
        self.steering.expire(app);
        let now = wall_clock_us();
        for (channel, dtype, bytes) in
            self.messages
                .collect(app, &mut self.steering, info.ticks == 1, now)
        {
            self.shared.channels.put(channel, dtype, bytes, now);
        }
        ControlFlow::Continue(())
    }

    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {
        let now = wall_clock_us();
        let (channel, dtype, bytes) = self.messages.shutdown_status(now);
        self.shared.channels.put(channel, dtype, bytes, now);
        eprintln!(
            "bridge: {} malformed messages, {} connections closed for flooding, {} requests refused",
            self.shared.malformed.load(Ordering::Relaxed),
            self.shared.flooded.load(Ordering::Relaxed),
            self.steering.refused(),
        );
    }
}
