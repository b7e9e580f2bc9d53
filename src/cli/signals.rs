//! Stop signals (Ctrl-C, SIGTERM) told apart by when they arrive: the first stops the
//! run (after the tick in progress, every output written); another within
//! [`SAME_STOP_S`] of it is the same stop, delivered twice (GNU `timeout` signals the
//! child and then its process group, a service manager may signal every process of a
//! unit); one later means the user wants out at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};

/// A signal within this long of the first, s, is the same stop, not a call to exit at
/// once (half a second: more than any double delivery, less than a person's second
/// press after seeing nothing happen).
pub const SAME_STOP_S: f64 = 0.5;

/// What a stop signal asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopRequest {
    /// The first: stop after the tick in progress and write the outputs.
    Stop,
    /// Within [`SAME_STOP_S`] of the first: the same stop again (nothing more to do).
    Same,
    /// Later than that: exit at once.
    ExitNow,
}

/// The signals heard so far: when the first came.
#[derive(Clone, Copy, Debug, Default)]
pub struct StopSignals {
    first_s: Option<f64>,
}

impl StopSignals {
    /// Judges a signal arriving at `now_s` (seconds on any clock that does not go back).
    pub fn on_signal(&mut self, now_s: f64) -> StopRequest {
        match self.first_s {
            None => {
                self.first_s = Some(now_s);
                StopRequest::Stop
            }
            Some(first) if now_s - first <= SAME_STOP_S => StopRequest::Same,
            Some(_) => StopRequest::ExitNow,
        }
    }
}

/// Installs the Ctrl-C / SIGTERM handler: `on_stop` runs on the first signal (and
/// returns the message to print), a signal more than [`SAME_STOP_S`] after it exits at
/// once with `exit_code`; one sooner is said and otherwise ignored.
pub fn install(
    exit_code: u8,
    mut on_stop: impl FnMut() -> &'static str + Send + 'static,
) -> Result<()> {
    let started = Instant::now();
    let mut signals = StopSignals::default();
    ctrlc::set_handler(
        move || match signals.on_signal(started.elapsed().as_secs_f64()) {
            StopRequest::Stop => eprintln!("{}", on_stop()),
            StopRequest::Same => eprintln!(
                "stop signal again within {SAME_STOP_S} s: the same stop (one later exits at once)"
            ),
            StopRequest::ExitNow => {
                eprintln!("second stop signal: exiting at once");
                std::process::exit(i32::from(exit_code));
            }
        },
    )
    .context("installing the Ctrl-C / SIGTERM handler")
}

/// [`install`]ed with a flag that the first signal raises; returns the flag.
pub fn stop_flag(exit_code: u8) -> Result<&'static AtomicBool> {
    static STOP: AtomicBool = AtomicBool::new(false);
    install(exit_code, || {
        STOP.store(true, Ordering::Release);
        "stop signal: ending after this tick and writing the outputs so far"
    })?;
    Ok(&STOP)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_signal_exits_only_when_it_comes_after_the_first_had_time_to_act() {
        // Two signals a millisecond apart (timeout's double delivery), then one later.
        let mut s = StopSignals::default();
        assert_eq!(s.on_signal(10.0), StopRequest::Stop);
        assert_eq!(s.on_signal(10.001), StopRequest::Same);
        assert_eq!(s.on_signal(10.0 + SAME_STOP_S), StopRequest::Same);
        assert_eq!(s.on_signal(12.0), StopRequest::ExitNow);
        // A second signal 2 s after the first.
        let mut s = StopSignals::default();
        assert_eq!(s.on_signal(0.0), StopRequest::Stop);
        assert_eq!(s.on_signal(2.0), StopRequest::ExitNow);
    }
}
