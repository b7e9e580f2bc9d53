//! The command line: its arguments ([`args`]), what each command does with them
//! ([`commands`]: a setup or options for a driver, the driver, the summary), and the
//! summaries printed ([`summary`]).

pub mod args;
pub mod commands;
pub mod summary;
