//! `--lcm`: the run on LCM's UDP multicast, both ways, in the 2024 or the 2021
//! generation's channels and types (`--lcm-profile`): botgui, mbot_gui, `lcm-spy` or
//! any LCM program watches the run, and paths, goals, mode switches and velocity
//! commands that other programs publish act on it (`lcm_in`, `steer`), as they would
//! on the stock software.
//!
//! An observer of the tick loop: after each tick it applies what was received, then
//! encodes this tick's messages (the 2024 set of `messages`, or the 2021 set of
//! [`TickMessages`]) and queues them for the sender thread ([`UdpmPublisher`]); a full
//! queue drops messages, never a tick. Without messages received it only reads the
//! app, so a run's results are the same with and without it.

use std::ops::ControlFlow;

use anyhow::{Context, Result};
use bevy_app::App;

use super::channels::wall_clock_us;
use super::lcm_in::act_of;
use super::messages::{Messages2024, exploration_status};
use super::publish::Act;
use super::steer::Steering;
use crate::core::{PoseEstimate, SensorInbox};
use crate::exploration::plugin::Exploration;
use crate::geometry::StampedPose;
use crate::lcm::codec::{LcmMessage, seconds_to_utime};
use crate::lcm::mbot2024::{ExplorationStatusMsg, MessageReceivedMsg};
use crate::lcm::profile::LcmProfile;
use crate::lcm::types::PoseMsg;
use crate::lcm::udpm::UdpmUrl;
use crate::lcm::udpm_receiver::UdpmReceiver;
use crate::lcm::udpm_sender::{PublishStats, UdpmPublisher};
use crate::output::course_lcm::{TickMessages, latest_estimate_s};
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::view::status::SourceKind;

/// The run on one `udpm://` URL, published and listened to.
#[derive(Debug)]
pub struct LcmLive {
    url: UdpmUrl,
    profile: LcmProfile,
    publisher: UdpmPublisher,
    receiver: UdpmReceiver,
    messages2021: TickMessages,
    messages2024: Messages2024,
    steering: Steering,
    /// What the run is on.
    source: SourceKind,
    /// The EXPLORATION_STATUS (state, status) last sent.
    exploration: Option<(i8, i8)>,
    /// Messages received that did not decode as their channel's type.
    undecodable: u64,
}

impl LcmLive {
    /// A publisher and listener on `url` in `profile`'s channels, steering a `source`
    /// run whose map file is `map_path` (fails when the host cannot reach the group).
    pub fn open(
        url: &UdpmUrl,
        profile: LcmProfile,
        source: SourceKind,
        map_path: String,
    ) -> Result<Self> {
        let publisher =
            UdpmPublisher::open(url).with_context(|| format!("--lcm: cannot publish to {url}"))?;
        let receiver = UdpmReceiver::open(url, profile.listened(), publisher.local_port())
            .with_context(|| format!("--lcm: cannot listen on {url}"))?;
        Ok(Self {
            url: *url,
            profile,
            publisher,
            receiver,
            messages2021: TickMessages::default(),
            messages2024: Messages2024::new(map_path),
            steering: Steering::new(source, "lcm"),
            source,
            exploration: None,
            undecodable: 0,
        })
    }

    /// The figures so far.
    pub fn stats(&self) -> PublishStats {
        self.publisher.stats()
    }

    /// Applies what other programs published since the last tick; confirms each path
    /// on MSG_CONFIRM, as the stock controller does.
    fn take_received(&mut self, app: &mut App) {
        while let Some(m) = self.receiver.try_recv() {
            match act_of(self.profile, &m.channel, &m.payload) {
                Some(Ok((act, confirm))) => {
                    self.steering.apply(app, act);
                    if let Some(creation_time) = confirm {
                        let c = MessageReceivedMsg {
                            utime: self.utime(app),
                            creation_time,
                            channel: "CONTROLLER_PATH".into(),
                        };
                        self.publisher.publish("MSG_CONFIRM", c.encode());
                    }
                }
                Some(Err(e)) => {
                    if self.undecodable == 0 {
                        eprintln!("lcm: {}: {e} (ignored; counted at the end)", m.channel);
                    }
                    self.undecodable += 1;
                }
                None => {}
            }
        }
    }

    /// MBOT_ODOMETRY_RESET with the pose the run starts from, as the stock SLAM sends
    /// it when an instance starts, and the odometry clients see restarted there. Only
    /// in simulation, where botlab is the board: a recording's odometry cannot be reset,
    /// and on the robot a reset would move the odometry under the running filter
    /// (botlab keeps one instance across mode switches, so it sends no more).
    fn reset_odometry(&mut self, app: &mut App, now: i64) {
        let p = app.world().resource::<PoseEstimate>().pose_now;
        let m = PoseMsg {
            utime: now,
            ..PoseMsg::from_stamped(&StampedPose { t: 0.0, pose: p })
        };
        if let Some(o) = app.world().resource::<SensorInbox>().odometry.last() {
            self.steering.odometry = Some(o.pose);
        }
        self.steering
            .apply(app, Act::OdometryReset(p.x, p.y, p.theta));
        self.publisher.publish("MBOT_ODOMETRY_RESET", m.encode());
    }

    /// A utime on this profile's clock: the wall clock (2024) or the run's (2021).
    fn utime(&self, app: &App) -> i64 {
        match self.profile {
            LcmProfile::Y2024 => wall_clock_us(),
            LcmProfile::Y2021 => seconds_to_utime(latest_estimate_s(app)),
        }
    }
}

impl TickObserver for LcmLive {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        self.take_received(app);
        self.steering.expire(app);
        let now = self.utime(app);
        match self.profile {
            LcmProfile::Y2024 => {
                let first = info.ticks == 1;
                if first && self.source == SourceKind::Sim {
                    self.reset_odometry(app, now);
                }
                for (channel, _, payload) in
                    self.messages2024
                        .collect(app, &mut self.steering, first, now)
                {
                    // Dropped messages are counted by the publisher and reported at the end.
                    self.publisher.publish(channel, payload);
                }
            }
            LcmProfile::Y2021 => {
                for (channel, payload) in self.messages2021.collect(app) {
                    self.publisher.publish(channel, payload);
                }
            }
        }
        if let Some(state) = app.world().resource::<Exploration>().state() {
            let (state, status) = exploration_status(state);
            if self.exploration != Some((state, status)) {
                self.exploration = Some((state, status));
                let m = ExplorationStatusMsg {
                    utime: now,
                    state,
                    status,
                };
                let payload = match self.profile {
                    LcmProfile::Y2024 => m.encode(),
                    LcmProfile::Y2021 => m.encode_2021(),
                };
                self.publisher.publish("EXPLORATION_STATUS", payload);
            }
        }
        ControlFlow::Continue(())
    }

    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {
        if self.profile == LcmProfile::Y2024 {
            let (channel, _, payload) = self.messages2024.shutdown_status(wall_clock_us());
            self.publisher.publish(channel, payload);
        }
        let s = self.publisher.close();
        let r = self.receiver.counters();
        let load = |c: &std::sync::atomic::AtomicU64| c.load(std::sync::atomic::Ordering::Relaxed);
        eprintln!(
            "lcm: {} messages ({} datagrams) published to {}; {} dropped (queue full), {} send errors; \
             {} received ({} dropped, {} fragmented left out, {} undecodable), {} requests refused",
            s.messages,
            s.datagrams,
            self.url,
            s.dropped,
            s.send_errors,
            load(&r.messages),
            load(&r.dropped),
            load(&r.fragmented),
            self.undecodable,
            self.steering.refused(),
        );
    }
}
