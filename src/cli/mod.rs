//! The command line: its arguments ([`args`]), what each command does with them
//! ([`commands`]: a setup or options for a driver, the driver, the summary), and the
//! summaries printed ([`summary`]); [`live`] turns the flags that watch and pace a run
//! into its [`crate::run::hooks::Hooks`]; [`suite`] runs and merges `explore-suite`;
//! [`signals`] tells a stop signal from a call to exit at once.

pub mod args;
pub mod commands;
pub mod live;
pub mod signals;
pub mod suite;
pub mod summary;
