//! The drivers: each builds a [`crate::app::StackSetup`] and a source plugin, runs the
//! one tick loop ([`tick_loop::run_loop`]) and writes the outputs through
//! [`crate::output`]. They differ only in the source plugin and the clock:
//!
//! | driver | source | clock | ends |
//! |---|---|---|---|
//! | [`sim`] (`botlab run`) | simulator | stepped | task done, or the scenario's duration |
//! | [`replay`] (`botlab replay`) | a log | stepped | the log is used up |
//! | [`robot`] (`botlab robot`) | serial ports | wall | task done, `--duration`, Ctrl-C |
//! | `eval::particle_bench` | a log | stepped | enough scans timed |
//!
//! [`hooks`] lets observers (a viewer, a live publisher) watch and steer `run` and
//! `replay` between ticks, and paces their stepped time (`--speed`); `bridge::lcm_live`
//! is one such observer (`--lcm`).

pub mod hooks;
pub mod replay;
pub mod robot;
pub mod scenario;
pub mod sim;
pub mod tick_loop;
