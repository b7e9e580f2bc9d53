//! The flags that watch and pace a stepped run (`--speed`, `--lcm`), turned into the
//! run's [`Hooks`]: each watcher is one observer added here.

use anyhow::Result;

use super::args::LiveArgs;
use crate::run::hooks::{Hooks, Speed};
use crate::run::lcm_live::LcmLive;

/// The hooks of `run`, `replay` and `robot` for `live`: paced when `--speed` is given (as fast
/// as possible otherwise), published live with `--lcm`.
pub fn live_hooks(live: &LiveArgs) -> Result<Hooks> {
    let speed = live.speed.filter(|s| *s != Speed::Max);
    let mut hooks = Hooks::at_speed(speed);
    if let Some(url) = &live.lcm {
        hooks.observers.push(Box::new(LcmLive::open(url)?));
    }
    Ok(hooks)
}
