#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod bridge;
pub mod cli;
pub mod config;
pub mod control;
pub mod core;
pub mod eval;
pub mod exploration;
#[cfg(test)]
pub(crate) mod fixtures;
pub mod foxglove;
pub mod geometry;
pub mod hardware;
pub mod lcm;
pub mod localization;
pub mod mapping;
pub mod output;
pub mod planning;
pub mod replay;
pub mod run;
pub mod scan;
pub mod sensor;
pub mod sim;
pub mod view;
