#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod app;
pub mod bench;
pub mod config;
pub mod control;
pub mod exploration;
pub mod geometry;
pub mod hardware;
pub mod localization;
pub mod mapping;
pub mod output;
pub mod planning;
pub mod replay;
pub mod run;
pub mod run_replay;
pub mod run_robot;
pub mod scenario;
pub mod schedule;
pub mod sensor;
pub mod sim;
pub mod text_file;
