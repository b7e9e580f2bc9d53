//! The flags that watch and pace a stepped run (`--speed`, `--view`), turned into the
//! run's [`Hooks`]: each watcher is one observer added here.

use std::sync::Arc;

use anyhow::Result;

use super::args::LiveArgs;
use crate::run::hooks::{Hooks, Pace, Speed};
use crate::view::status::SourceKind;

/// The hooks of `run` and `replay` (`source` says which) for `live`: paced when
/// `--speed` is given (as fast as possible otherwise; real time with `--view`).
pub fn live_hooks(live: &LiveArgs, source: SourceKind) -> Result<Hooks> {
    let speed = live
        .speed
        .or(live.view.map(|_| Speed::Times(1.0)))
        .filter(|s| *s != Speed::Max);
    let mut hooks = Hooks::at_speed(speed);
    if let Some(addr) = live.view {
        // The view changes the pace (pause, speed) even of a run started at `max`.
        let pace = hooks
            .pace
            .get_or_insert_with(|| Arc::new(Pace::new(Speed::Max)))
            .clone();
        let (observer, server) = crate::view::start_live(addr, source, Some(pace))?;
        eprintln!("view: {}", server.url());
        hooks.observers.push(Box::new(observer));
        hooks.keep_running = true;
    }
    Ok(hooks)
}
