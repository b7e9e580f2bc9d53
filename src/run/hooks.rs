//! What watches or steers a run from outside the stack, tick by tick: observers (a
//! browser view, a live LCM publisher) and the pace of a stepped run (real time, x10,
//! as fast as possible; pause and single step).
//!
//! The stack never sees these: observers read and change the app only between ticks,
//! on the loop's thread, and the pace only decides when the next tick starts. A run's
//! results are the same at any pace and with any observer that only reads.

use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use bevy_app::App;

use super::tick_loop::{LoopReport, TickInfo};

/// Hears every tick of a run, on the loop's thread.
pub trait TickObserver {
    /// After each tick: may read the app, change it before the next tick (a goal, a
    /// teleop command, a mode) or end the loop. Must not block on I/O: a slow consumer
    /// loses frames, never a tick.
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()>;
    /// Once, after the loop has ended and the outputs are written.
    fn finished(&mut self, _app: &mut App, _report: &LoopReport) {}
}

/// How fast stepped time runs against the wall clock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Speed {
    /// As fast as the CPU allows (the default without a viewer).
    Max,
    /// This many seconds of stepped time per wall second (1: real time).
    Times(f64),
}

impl Speed {
    /// The value of `--speed`: `max`, or a factor > 0 (`1` is real time, `10` ten
    /// times faster).
    pub fn parse(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Self::Max);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Self::Times(v)),
            _ => Err(format!(
                "`{s}` is neither `max` nor a speed factor > 0 (1 is real time)"
            )),
        }
    }

    fn to_bits(self) -> u64 {
        match self {
            Self::Max => f64::INFINITY.to_bits(),
            Self::Times(v) => v.to_bits(),
        }
    }

    fn from_bits(b: u64) -> Self {
        let v = f64::from_bits(b);
        if v.is_finite() {
            Self::Times(v)
        } else {
            Self::Max
        }
    }
}

/// The pace of a stepped run, shared between the loop and whoever steers it (a view's
/// server thread): the speed, a pause, and single steps while paused.
#[derive(Debug)]
pub struct Pace {
    speed: AtomicU64,
    paused: AtomicBool,
    steps: AtomicU64,
}

impl Pace {
    /// A pace at `speed`, running.
    pub fn new(speed: Speed) -> Self {
        Self {
            speed: AtomicU64::new(speed.to_bits()),
            paused: AtomicBool::new(false),
            steps: AtomicU64::new(0),
        }
    }

    /// The current speed.
    pub fn speed(&self) -> Speed {
        Speed::from_bits(self.speed.load(Ordering::Acquire))
    }

    /// Changes the speed from the next tick on.
    pub fn set_speed(&self, speed: Speed) {
        self.speed.store(speed.to_bits(), Ordering::Release);
    }

    /// Pauses (true) or resumes (false) before the next tick.
    pub fn set_paused(&self, paused: bool) {
        self.paused.store(paused, Ordering::Release);
    }

    /// True while paused.
    pub fn is_paused(&self) -> bool {
        self.paused.load(Ordering::Acquire)
    }

    /// Lets one more tick run while paused.
    pub fn step_once(&self) {
        self.steps.fetch_add(1, Ordering::AcqRel);
    }

    /// Takes one pending single step, if any.
    fn take_step(&self) -> bool {
        self.steps
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
            .is_ok()
    }
}

/// Drift past which the pacer stops trying to catch up and starts afresh from now: a
/// tick slower than real time is not followed by a burst of ticks.
const MAX_LAG_S: f64 = 0.25;

/// The loop's side of a [`Pace`]: when the next tick may start.
#[derive(Debug)]
pub(super) struct Pacer<'a> {
    pace: &'a Pace,
    /// Wall instant and stepped time of the last re-anchoring, and the speed then.
    anchor: Option<(Instant, f64, Speed)>,
}

impl<'a> Pacer<'a> {
    pub(super) fn new(pace: &'a Pace) -> Self {
        Self { pace, anchor: None }
    }

    /// Before the tick that will stand for `sim_time_s`: waits while paused (unless a
    /// single step is pending or `stop` says to end), then until the wall clock has
    /// reached that time at the current speed. Returns false when `stop` ended the wait.
    pub(super) fn wait_for(&mut self, sim_time_s: f64, stop: impl Fn() -> bool) -> bool {
        if self.pace.is_paused() {
            while !self.pace.take_step() {
                if stop() {
                    return false;
                }
                if !self.pace.is_paused() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            // After a pause, time starts afresh.
            self.anchor = None;
        }
        let speed = self.pace.speed();
        let Speed::Times(factor) = speed else {
            self.anchor = None;
            return true;
        };
        let now = Instant::now();
        let (wall0, sim0, _) = match self.anchor {
            Some(a) if a.2 == speed => a,
            _ => {
                // Anchored one period back, so the first paced tick starts at once.
                let a = (now, sim_time_s, speed);
                self.anchor = Some(a);
                a
            }
        };
        let due_s = (sim_time_s - sim0) / factor;
        let elapsed_s = now.duration_since(wall0).as_secs_f64();
        if due_s > elapsed_s {
            std::thread::sleep(Duration::from_secs_f64(due_s - elapsed_s));
        } else if elapsed_s - due_s > MAX_LAG_S {
            self.anchor = Some((now, sim_time_s, speed));
        }
        true
    }
}

/// The observers and pace of one run (none by default: as fast as possible, unwatched).
#[derive(Default)]
pub struct Hooks {
    /// Called after every tick, in this order.
    pub observers: Vec<Box<dyn TickObserver>>,
    /// The pace of a stepped run (none: as fast as possible).
    pub pace: Option<Arc<Pace>>,
    /// A run in simulation goes on after its task is done, until its time limit or a
    /// stop (a view that steers it wants the robot to stay: more goals may come).
    pub keep_running: bool,
}

impl std::fmt::Debug for Hooks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hooks")
            .field("observers", &self.observers.len())
            .field("pace", &self.pace)
            .field("keep_running", &self.keep_running)
            .finish()
    }
}

impl Hooks {
    /// Hooks pacing at `speed` (none for [`Speed::Max`] without observers).
    pub fn at_speed(speed: Option<Speed>) -> Self {
        Self {
            observers: Vec::new(),
            pace: speed.map(|s| Arc::new(Pace::new(s))),
            keep_running: false,
        }
    }

    /// Every observer's [`TickObserver::after_tick`]; breaks when one does (all still
    /// hear the tick).
    pub fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        let mut flow = ControlFlow::Continue(());
        for o in &mut self.observers {
            if o.after_tick(app, info).is_break() {
                flow = ControlFlow::Break(());
            }
        }
        flow
    }

    /// Every observer's [`TickObserver::finished`].
    pub fn finished(&mut self, app: &mut App, report: &LoopReport) {
        for o in &mut self.observers {
            o.finished(app, report);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_parses_max_and_factors_and_refuses_the_rest() {
        assert_eq!(Speed::parse("max"), Ok(Speed::Max));
        assert_eq!(Speed::parse("MAX"), Ok(Speed::Max));
        assert_eq!(Speed::parse("1"), Ok(Speed::Times(1.0)));
        assert_eq!(Speed::parse("0.5"), Ok(Speed::Times(0.5)));
        for bad in ["0", "-1", "inf", "NaN", "fast", ""] {
            assert!(Speed::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn pace_round_trips_speed_and_counts_single_steps() {
        let p = Pace::new(Speed::Times(10.0));
        assert_eq!(p.speed(), Speed::Times(10.0));
        p.set_speed(Speed::Max);
        assert_eq!(p.speed(), Speed::Max);
        p.step_once();
        p.step_once();
        assert!(p.take_step() && p.take_step() && !p.take_step());
    }

    #[test]
    fn a_paused_pacer_waits_for_a_step_or_the_stop() {
        let p = Pace::new(Speed::Max);
        p.set_paused(true);
        let mut pacer = Pacer::new(&p);
        // Stopped while paused: the wait ends and says so.
        assert!(!pacer.wait_for(0.1, || true));
        // A pending step lets exactly one tick through.
        p.step_once();
        assert!(pacer.wait_for(0.1, || false));
        assert!(!pacer.wait_for(0.2, || true));
    }

    #[test]
    fn real_time_pace_spaces_ticks_by_their_stepped_time() {
        let p = Pace::new(Speed::Times(2.0));
        let mut pacer = Pacer::new(&p);
        let t0 = Instant::now();
        // Four ticks of 0.1 s at x2: the last is due 0.15 s after the first.
        for k in 0..4 {
            assert!(pacer.wait_for(0.1 * k as f64, || false));
        }
        let took = t0.elapsed().as_secs_f64();
        assert!(took >= 0.14, "{took}");
    }
}
