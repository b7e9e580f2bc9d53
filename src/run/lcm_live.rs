//! `--lcm`: the run's messages published live in the course's LCM types over LCM's UDP
//! multicast, so that botgui, `lcm-spy` or any LCM subscriber can watch a run, a
//! replay as it happens.
//!
//! An observer of the tick loop: after each tick it encodes this tick's messages
//! ([`TickMessages`]: cheap, a map once a second is the largest) and queues them for
//! the sender thread ([`UdpmPublisher`]); a full queue drops messages, never a tick.
//! It only reads the app, so a run's results are the same with and without it.

use std::ops::ControlFlow;

use anyhow::{Context, Result};
use bevy_app::App;

use super::hooks::TickObserver;
use super::tick_loop::{LoopReport, TickInfo};
use crate::lcm::udpm::UdpmUrl;
use crate::lcm::udpm_sender::{PublishStats, UdpmPublisher};
use crate::output::course_lcm::TickMessages;

/// Publishes every tick's messages to one `udpm://` URL.
#[derive(Debug)]
pub struct LcmLive {
    url: UdpmUrl,
    publisher: UdpmPublisher,
    messages: TickMessages,
}

impl LcmLive {
    /// A publisher to `url` (fails when the host cannot reach the group).
    pub fn open(url: &UdpmUrl) -> Result<Self> {
        let publisher =
            UdpmPublisher::open(url).with_context(|| format!("--lcm: cannot publish to {url}"))?;
        Ok(Self {
            url: *url,
            publisher,
            messages: TickMessages::default(),
        })
    }

    /// The figures so far.
    pub fn stats(&self) -> PublishStats {
        self.publisher.stats()
    }
}

impl TickObserver for LcmLive {
    fn after_tick(&mut self, app: &mut App, _info: &TickInfo) -> ControlFlow<()> {
        for (channel, payload) in self.messages.collect(app) {
            // Dropped messages are counted by the publisher and reported at the end.
            self.publisher.publish(channel, payload);
        }
        ControlFlow::Continue(())
    }

    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {
        let s = self.publisher.close();
        eprintln!(
            "lcm: {} messages ({} datagrams) published to {}; {} dropped (queue full), {} send errors",
            s.messages, s.datagrams, self.url, s.dropped, s.send_errors
        );
    }
}
