//! The command watchdog: what the board is told to do, decided from how fresh the
//! robot's inputs are.
//!
//! [`Watchdog::check`] is a pure function of the times last seen. The board's I/O thread
//! applies it every loop (≤ 10 ms), so the robot stops within the timeout plus one loop
//! even when the schedule itself stalls; the schedule only reports what it has (the
//! command it produced, a fresh estimate) into [`SafetyState`].

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};

use crate::sensor::VelocityCommand;

/// Why the robot is held still.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Hold {
    /// Shutting down (Ctrl-C, SIGTERM, end of the run).
    Stopping,
    /// The lidar port is closed or failed.
    LidarPortDown,
    /// No full lidar turn within the timeout.
    StaleScan,
    /// No board odometry within the timeout.
    StaleOdometry,
    /// No fresh pose estimate within the timeout.
    StaleEstimate,
    /// The schedule has produced no command within the timeout (it stalled).
    StaleCommand,
}

/// The times the watchdog judges, µs on the Pi clock (`None`: never seen).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Freshness {
    /// Last full lidar turn.
    pub scan_us: Option<i64>,
    /// Last odometry from the board.
    pub odometry_us: Option<i64>,
    /// Last fresh pose estimate.
    pub estimate_us: Option<i64>,
    /// Last command from the schedule.
    pub command_us: Option<i64>,
    /// The lidar port is open.
    pub lidar_up: bool,
    /// A stop was asked for.
    pub stopping: bool,
}

/// The watchdog's one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Watchdog {
    /// Inputs older than this hold the robot, µs.
    pub timeout_us: i64,
}

impl Watchdog {
    /// `None` when the schedule's command may go to the board, else why not (the most
    /// basic reason first).
    pub fn check(&self, now_us: i64, f: &Freshness) -> Option<Hold> {
        let stale = |t: Option<i64>| t.is_none_or(|t| now_us - t > self.timeout_us);
        if f.stopping {
            Some(Hold::Stopping)
        } else if !f.lidar_up {
            Some(Hold::LidarPortDown)
        } else if stale(f.scan_us) {
            Some(Hold::StaleScan)
        } else if stale(f.odometry_us) {
            Some(Hold::StaleOdometry)
        } else if stale(f.estimate_us) {
            Some(Hold::StaleEstimate)
        } else if stale(f.command_us) {
            Some(Hold::StaleCommand)
        } else {
            None
        }
    }
}

/// What the threads and the schedule share: times last seen, the schedule's command,
/// the stop flag.
#[derive(Debug, Default)]
pub struct SafetyState {
    scan_us: AtomicI64,
    odometry_us: AtomicI64,
    estimate_us: AtomicI64,
    command_us: AtomicI64,
    lidar_up: AtomicBool,
    /// Set on Ctrl-C / SIGTERM / end of run: every thread stops the robot and exits.
    pub stop: AtomicBool,
    command: Mutex<VelocityCommand>,
}

/// 0 stands for "never" in the atomics (no real time is 0 µs since the epoch).
fn load(a: &AtomicI64) -> Option<i64> {
    Some(a.load(Ordering::Acquire)).filter(|&t| t != 0)
}

impl SafetyState {
    /// A full lidar turn arrived at `t_us`.
    pub fn scan_seen(&self, t_us: i64) {
        self.scan_us.store(t_us, Ordering::Release);
    }
    /// Board odometry arrived at `t_us`.
    pub fn odometry_seen(&self, t_us: i64) {
        self.odometry_us.store(t_us, Ordering::Release);
    }
    /// The schedule produced a fresh estimate at `t_us`.
    pub fn estimate_seen(&self, t_us: i64) {
        self.estimate_us.store(t_us, Ordering::Release);
    }
    /// The lidar port opened or closed.
    pub fn set_lidar_up(&self, up: bool) {
        self.lidar_up.store(up, Ordering::Release);
    }
    /// The schedule's command at `t_us`.
    pub fn set_command(&self, cmd: VelocityCommand, t_us: i64) {
        *self.command.lock().unwrap_or_else(|e| e.into_inner()) = cmd;
        self.command_us.store(t_us, Ordering::Release);
    }
    /// The schedule's latest command.
    pub fn command(&self) -> VelocityCommand {
        *self.command.lock().unwrap_or_else(|e| e.into_inner())
    }
    /// True once a stop was asked for.
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Acquire)
    }
    /// Everything the watchdog judges, now.
    pub fn freshness(&self) -> Freshness {
        Freshness {
            scan_us: load(&self.scan_us),
            odometry_us: load(&self.odometry_us),
            estimate_us: load(&self.estimate_us),
            command_us: load(&self.command_us),
            lidar_up: self.lidar_up.load(Ordering::Acquire),
            stopping: self.stopping(),
        }
    }
}

/// Microseconds since the Unix epoch, the Pi clock the board is synchronised to.
pub fn now_us() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holds_on_each_stale_input_and_releases_when_all_are_fresh() {
        let w = Watchdog {
            timeout_us: 500_000,
        };
        let now = 10_000_000;
        let fresh = Freshness {
            scan_us: Some(now - 100_000),
            odometry_us: Some(now - 10_000),
            estimate_us: Some(now - 100_000),
            command_us: Some(now - 50_000),
            lidar_up: true,
            stopping: false,
        };
        assert_eq!(w.check(now, &fresh), None);
        let old = Some(now - 500_001);
        let cases = [
            (
                Freshness {
                    scan_us: old,
                    ..fresh
                },
                Hold::StaleScan,
            ),
            (
                Freshness {
                    scan_us: None,
                    ..fresh
                },
                Hold::StaleScan,
            ),
            (
                Freshness {
                    odometry_us: old,
                    ..fresh
                },
                Hold::StaleOdometry,
            ),
            (
                Freshness {
                    estimate_us: old,
                    ..fresh
                },
                Hold::StaleEstimate,
            ),
            (
                Freshness {
                    command_us: old,
                    ..fresh
                },
                Hold::StaleCommand,
            ),
            (
                Freshness {
                    lidar_up: false,
                    ..fresh
                },
                Hold::LidarPortDown,
            ),
            (
                Freshness {
                    stopping: true,
                    scan_us: old,
                    ..fresh
                },
                Hold::Stopping,
            ),
        ];
        for (f, hold) in cases {
            assert_eq!(w.check(now, &f), Some(hold), "{f:?}");
        }
        // Exactly at the timeout still counts as fresh.
        let edge = Freshness {
            scan_us: Some(now - 500_000),
            ..fresh
        };
        assert_eq!(w.check(now, &edge), None);
    }

    #[test]
    fn shared_state_reports_what_was_set() {
        let s = SafetyState::default();
        assert_eq!(s.freshness(), Freshness::default());
        s.scan_seen(5);
        s.set_lidar_up(true);
        let cmd = VelocityCommand {
            linear_mps: 0.2,
            angular_radps: -0.1,
        };
        s.set_command(cmd, 7);
        let f = s.freshness();
        assert_eq!(
            (f.scan_us, f.command_us, f.lidar_up),
            (Some(5), Some(7), true)
        );
        assert_eq!(s.command(), cmd);
        assert!(now_us() > 1_600_000_000_000_000);
    }
}
