//! The flags that watch and pace a stepped run (`--speed`), turned into the run's
//! [`Hooks`]: each watcher is one observer added here.

use anyhow::Result;

use super::args::LiveArgs;
use crate::run::hooks::{Hooks, Speed};

/// The hooks of `run` and `replay` for `live`: paced when `--speed` is given (as fast
/// as possible otherwise).
pub fn live_hooks(live: &LiveArgs) -> Result<Hooks> {
    let speed = live.speed.filter(|s| *s != Speed::Max);
    Ok(Hooks::at_speed(speed))
}
