//! The replay source plugin: in `Sense` it delivers every recorded scan, odometry
//! sample and pose whose time has come (the stream's start plus the tick clock), in
//! time order; it ignores commands. The core stack cannot tell it from the simulator.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::stream::SensorStream;
use crate::core::{SensorInbox, TickClock};
use crate::core::schedule::{RobotSystems, Tick};

/// The stream and how far it has been delivered.
#[derive(Resource, Clone, Debug)]
pub struct ReplayState {
    /// The recording.
    pub stream: SensorStream,
    /// Recording time at tick time 0.
    pub start_s: f64,
    next: [usize; 4],
}

impl ReplayState {
    /// True once everything was delivered.
    pub fn finished(&self) -> bool {
        let s = &self.stream;
        self.next[0] >= s.scans.len() && self.next[1] >= s.odometry.len()
    }
}

/// Moves the items of `items` up to time `until` into `out`, from `*next` on.
fn deliver<T: Clone>(
    items: &[T],
    time: impl Fn(&T) -> f64,
    until: f64,
    next: &mut usize,
    out: &mut Vec<T>,
) {
    out.clear();
    while let Some(item) = items.get(*next)
        && time(item) <= until
    {
        out.push(item.clone());
        *next += 1;
    }
}

/// Delivers this tick's share of the recording.
fn sense_replay(
    clock: Res<TickClock>,
    mut state: ResMut<ReplayState>,
    mut inbox: ResMut<SensorInbox>,
) {
    let state = &mut *state;
    // A microsecond of slack: stepped times summed in floating point may land a hair
    // past the tick they belong to.
    let until = state.start_s + clock.time_s + 1e-6;
    let s = &state.stream;
    let [scans, odometry, truth, known] = &mut state.next;
    // A scan is complete when its last beam is: deliver it then, one a tick, so that
    // a lidar faster than 10 Hz has every turn processed (the stream runs behind and
    // the last turns come after the odometry has ended).
    let end = |sc: &crate::sensor::Scan| {
        sc.time_s + sc.beams.iter().map(|b| b.dt_s as f64).fold(0.0, f64::max)
    };
    inbox.scans.clear();
    if let Some(scan) = s.scans.get(*scans)
        && end(scan) <= until
    {
        inbox.scans.push(scan.clone());
        *scans += 1;
    }
    deliver(
        &s.odometry,
        |o| o.time_s,
        until,
        odometry,
        &mut inbox.odometry,
    );
    deliver(&s.truth, |p| p.t, until, truth, &mut inbox.truth);
    deliver(&s.known, |p| p.t, until, known, &mut inbox.known_poses);
    inbox.finished = state.finished();
}

/// The replay source.
pub struct ReplayPlugin {
    stream: SensorStream,
}

impl ReplayPlugin {
    /// A source replaying `stream`.
    pub fn new(stream: SensorStream) -> Self {
        Self { stream }
    }
}

impl Plugin for ReplayPlugin {
    fn build(&self, app: &mut App) {
        let start_s = self.stream.start_time();
        app.insert_resource(ReplayState {
            stream: self.stream.clone(),
            start_s,
            next: [0; 4],
        })
        .add_systems(Tick, sense_replay.in_set(RobotSystems::Sense));
    }
}
