//! The replay source plugin: in `Sense` it delivers every recorded scan, odometry
//! sample and pose whose time has come (the stream's start plus the tick clock), in
//! time order; it ignores commands. The core stack cannot tell it from the simulator.
//!
//! A replay takes a bounded number of ticks whatever its stamps: items with a
//! non-finite time are dropped when the plugin is built, and when nothing is due and the
//! next scan or odometry sample is more than [`MAX_IDLE_S`] away, the replay skips ahead
//! to it (a stamp far from its neighbours must not stretch the replay); so every tick
//! delivers something or waits at most [`MAX_IDLE_S`] (see
//! `run::replay::replay_tick_limit`).

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::stream::SensorStream;
use crate::core::schedule::{RobotSystems, TICK_PERIOD_S, Tick};
use crate::core::{SensorInbox, TickClock};

/// The longest a replay waits, in recording time, for its next scan or odometry sample
/// before skipping ahead to it, s. Longer than any pause of a real log's sensors.
pub const MAX_IDLE_S: f64 = 5.0;

/// The most ticks in a row on which a replay delivers no scan and no odometry.
pub const MAX_IDLE_TICKS: u64 = (MAX_IDLE_S / TICK_PERIOD_S) as u64 + 2;

/// The stream and how far it has been delivered.
#[derive(Resource, Clone, Debug)]
pub struct ReplayState {
    /// The recording.
    pub stream: SensorStream,
    /// Recording time at tick time 0.
    pub start_s: f64,
    next: [usize; 4],
    /// Gaps skipped (see [`MAX_IDLE_S`]).
    pub gaps_skipped: u64,
    /// Recording time skipped over, s.
    pub skipped_s: f64,
    /// Items dropped for a non-finite time.
    pub non_finite_dropped: usize,
}

impl ReplayState {
    /// When the tick due at stepped time `due_s` is to be shown, in stepped time, so
    /// that every record is shown at its own recording time: at the end of the scan it
    /// will deliver, when that scan is behind the tick (a lidar faster than 10 Hz), else
    /// at `due_s`. Pacing by it lets a replay at `--speed 1` keep up with its log.
    pub fn paced_s(&self, due_s: f64) -> f64 {
        due_s.min(self.next_scan_end() - self.start_s)
    }

    /// When the next scan not yet delivered is complete (infinite: none is left).
    fn next_scan_end(&self) -> f64 {
        self.stream
            .scans
            .get(self.next[0])
            .map_or(f64::INFINITY, scan_end)
    }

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
    let scan_due = state.next_scan_end();
    let s = &state.stream;
    let [scans, odometry, truth, known] = &mut state.next;
    // A scan behind the tick's time (a lidar faster than 10 Hz): the records up to it
    // are this tick's on one clock, the odometry and poses delivered past it are early.
    inbox.shown_until_s = (scan_due < until).then_some(scan_due);
    // A scan is complete when its last beam is: deliver it then, one a tick, so that
    // a lidar faster than 10 Hz has every turn processed (the stream runs behind and
    // the last turns come after the odometry has ended).
    inbox.scans.clear();
    if scan_due <= until {
        inbox.scans.push(s.scans[*scans].clone());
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
    if !inbox.finished && inbox.scans.is_empty() && inbox.odometry.is_empty() {
        let next = state.next_scan_end().min(
            state
                .stream
                .odometry
                .get(state.next[1])
                .map_or(f64::INFINITY, |o| o.time_s),
        );
        if next.is_finite() && next > until + MAX_IDLE_S {
            // The next tick's time reaches `next`.
            state.start_s += next - until;
            state.gaps_skipped += 1;
            state.skipped_s += next - until;
        }
    }
}

/// A scan is complete when its last beam is.
fn scan_end(sc: &crate::sensor::Scan) -> f64 {
    sc.time_s + sc.beams.iter().map(|b| b.dt_s as f64).fold(0.0, f64::max)
}

/// `stream` without the items whose time is not finite; returns how many were dropped.
fn drop_non_finite(stream: &mut SensorStream) -> usize {
    let before =
        stream.scans.len() + stream.odometry.len() + stream.truth.len() + stream.known.len();
    stream.scans.retain(|s| scan_end(s).is_finite());
    stream.odometry.retain(|o| o.time_s.is_finite());
    stream.truth.retain(|p| p.t.is_finite());
    stream.known.retain(|p| p.t.is_finite());
    before - (stream.scans.len() + stream.odometry.len() + stream.truth.len() + stream.known.len())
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
        let mut stream = self.stream.clone();
        let non_finite_dropped = drop_non_finite(&mut stream);
        stream.sort();
        let start_s = stream.start_time();
        app.insert_resource(ReplayState {
            stream,
            start_s: if start_s.is_finite() { start_s } else { 0.0 },
            next: [0; 4],
            gaps_skipped: 0,
            skipped_s: 0.0,
            non_finite_dropped,
        })
        .add_systems(Tick, sense_replay.in_set(RobotSystems::Sense));
    }
}
