//! Control: the rotate-translate-rotate waypoint controller (`Control` stage).

pub mod plugin;
pub mod rtr;
pub mod task;
pub mod teleop;

pub use rtr::{RtrConfig, RtrController, RtrPhase, Waypoint};
