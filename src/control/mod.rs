//! Control: the rotate-translate-rotate waypoint controller (`Control` stage).

pub mod plugin;
pub mod rtr;
pub mod task;

pub use rtr::{RtrConfig, RtrController, RtrPhase, Waypoint};
