//! What the serial reader threads share: the events they send to the schedule, their
//! counters, opening a port, and the reopen back-off.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use serialport::{SerialPort, TTYPort};

use super::safety::SafetyState;
use crate::sensor::{Odometry, Scan};

/// Which device.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Device {
    /// The control board.
    Board,
    /// The lidar.
    Lidar,
}

/// What a reader thread sends to the schedule.
#[derive(Clone, Debug, PartialEq)]
pub enum HwEvent {
    /// An odometry sample (board clock, seconds).
    Odometry(Odometry),
    /// A full lidar turn, in the robot frame.
    Scan(Scan),
    /// A port opened.
    PortUp(Device),
    /// A port failed or closed (the message says how).
    PortDown(Device, String),
}

/// Counters of both links, cumulative over reopenings.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LinkCounters {
    /// Board packets decoded.
    pub board_frames: u64,
    /// Board candidates dropped for a bad header.
    pub board_bad_headers: u64,
    /// Board candidates dropped for a bad payload checksum.
    pub board_bad_checksums: u64,
    /// Board packets of an unknown topic, a wrong size, or a Pi→Pico topic.
    pub board_bad_messages: u64,
    /// Board odometry samples passed to the stack.
    pub odometry: u64,
    /// Odometry samples (board or encoder) the plausibility gate kept from the stack.
    pub odometry_rejected: u64,
    /// The same, by reason (`sensor::plausibility::Rejection::name`).
    pub odometry_rejected_by: std::collections::BTreeMap<String, u64>,
    /// Times the gate followed a run of samples away from its reference.
    pub odometry_resyncs: u64,
    /// Timesyncs sent.
    pub timesyncs_sent: u64,
    /// Velocity commands sent (zero ones included).
    pub commands_sent: u64,
    /// Times the watchdog started holding the robot.
    pub holds: u64,
    /// Lidar samples decoded.
    pub lidar_samples: u64,
    /// Lidar positions that failed the sample checks.
    pub lidar_bad_samples: u64,
    /// Samples that passed the checks but whose angle step was implausible (dropped).
    pub lidar_implausible_samples: u64,
    /// Full turns passed to the stack.
    pub scans: u64,
    /// Turns dropped (too short, or stalled).
    pub dropped_turns: u64,
    /// Scans restarted after the lidar went silent.
    pub lidar_restarts: u64,
    /// DTR (motor) changes the port refused (a pseudo-terminal has no DTR).
    pub dtr_errors: u64,
    /// Successful opens of the board port.
    pub board_opens: u64,
    /// Successful opens of the lidar port.
    pub lidar_opens: u64,
}

/// What the threads of one run share.
#[derive(Clone, Debug, Default)]
pub struct Shared {
    /// Freshness, the command, the stop flag.
    pub safety: Arc<SafetyState>,
    /// Counters.
    pub counters: Arc<Mutex<LinkCounters>>,
}

impl Shared {
    /// Updates the counters.
    pub fn count(&self, f: impl FnOnce(&mut LinkCounters)) {
        f(&mut self.counters.lock().unwrap_or_else(|e| e.into_inner()));
    }

    /// A copy of the counters.
    pub fn counters(&self) -> LinkCounters {
        self.counters
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }
}

/// What a link thread gets: the config, the shared state, where to send.
#[derive(Clone, Debug)]
pub struct LinkContext {
    /// The robot's config.
    pub cfg: super::config::HardwareConfig,
    /// Freshness, command, counters.
    pub shared: Shared,
    /// Events for the schedule.
    pub events: crossbeam_channel::Sender<HwEvent>,
    /// Messages to record.
    pub log: crossbeam_channel::Sender<super::recorder::LogItem>,
}

/// Starts a link thread named `name` running `body`.
pub fn spawn_link(
    name: &str,
    ctx: LinkContext,
    body: fn(LinkContext),
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(move || body(ctx))
}

/// How often reader loops look at the stop flag and the clock.
pub const POLL: Duration = Duration::from_millis(5);

/// Opens a serial port raw, 8N1, no flow control, with a short read timeout.
pub fn open_port(path: &str, baud: u32) -> serialport::Result<TTYPort> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(POLL)
        .open_native()
}

/// Reads what is there: `Ok(0)` after the timeout with nothing, `Err` when the port
/// failed or closed (an end of file counts as closed).
pub fn read_some(port: &mut TTYPort, buf: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read;
    match port.read(buf) {
        Ok(0) => Err(std::io::Error::new(
            std::io::ErrorKind::UnexpectedEof,
            "port closed",
        )),
        Ok(n) => Ok(n),
        Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
        Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
        Err(e) => Err(e),
    }
}

/// Sets DTR; on a pseudo-terminal (tests) this fails, which is counted, not fatal.
pub fn set_dtr(port: &mut TTYPort, level: bool, shared: &Shared) {
    if port.write_data_terminal_ready(level).is_err() {
        shared.count(|c| c.dtr_errors += 1);
    }
}

/// Exponential back-off between reopen attempts.
#[derive(Clone, Copy, Debug)]
pub struct Backoff {
    min: Duration,
    max: Duration,
    next: Duration,
}

impl Backoff {
    /// Starts at `min`, doubles up to `max`.
    pub fn new(min: Duration, max: Duration) -> Self {
        Self {
            min,
            max,
            next: min,
        }
    }

    /// The wait before the next attempt; the one after is twice as long.
    pub fn next_wait(&mut self) -> Duration {
        let w = self.next;
        self.next = (self.next * 2).min(self.max);
        w
    }

    /// Back to `min` after a success.
    pub fn reset(&mut self) {
        self.next = self.min;
    }

    /// After a port that opened was served for `served`: a session shorter than the
    /// shortest wait (a port that opens but fails at once) waits before the next open
    /// instead of reopening in a tight loop; a longer one resets. False when a stop was
    /// asked for during the wait.
    pub fn after_session(&mut self, served: Duration, safety: &SafetyState) -> bool {
        if served >= self.min {
            self.reset();
            true
        } else {
            sleep_unless_stopped(self.next_wait(), safety)
        }
    }
}

/// Sleeps `d` in short slices; returns false early if a stop was asked for.
pub fn sleep_unless_stopped(d: Duration, safety: &SafetyState) -> bool {
    let end = std::time::Instant::now() + d;
    while std::time::Instant::now() < end {
        if safety.stopping() {
            return false;
        }
        std::thread::sleep(POLL.min(end.saturating_duration_since(std::time::Instant::now())));
    }
    !safety.stopping()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_to_the_cap_and_resets() {
        let ms = Duration::from_millis;
        let mut b = Backoff::new(ms(100), ms(350));
        let waits: Vec<_> = (0..4).map(|_| b.next_wait()).collect();
        assert_eq!(waits, [ms(100), ms(200), ms(350), ms(350)]);
        b.reset();
        assert_eq!(b.next_wait(), ms(100));
    }

    #[test]
    fn a_session_that_fails_at_once_waits_and_a_long_one_resets() {
        let ms = Duration::from_millis;
        let safety = SafetyState::default();
        let mut b = Backoff::new(ms(20), ms(1000));
        // Failing at once: each session waits, longer each time.
        let t = std::time::Instant::now();
        assert!(b.after_session(ms(1), &safety));
        assert!(b.after_session(ms(1), &safety));
        assert!(t.elapsed() >= ms(60), "{:?}", t.elapsed());
        assert_eq!(b.next_wait(), ms(80));
        // A session longer than the shortest wait starts over.
        assert!(b.after_session(ms(25), &safety));
        assert_eq!(b.next_wait(), ms(20));
    }

    #[test]
    fn a_missing_port_is_an_error_not_a_panic() {
        assert!(open_port("/nonexistent/botlab-port", 115_200).is_err());
    }
}
