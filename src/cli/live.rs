//! The flags that watch and pace a stepped run (`--speed`, `--view`, `--bridge`, `--lcm`), turned
//! into the run's [`Hooks`]: each watcher is one observer added here.

use std::path::Path;
use std::sync::Arc;

use anyhow::Result;

use super::args::LiveArgs;
use crate::bridge::lcm_live::LcmLive;
use crate::foxglove::run_mcap::RunMcap;
use crate::run::hooks::{Hooks, Pace, Speed};
use crate::view::status::SourceKind;

/// The hooks of `run`, `replay` and `robot` (`source` says which) for `live`: paced when
/// `--speed` is given (as fast as possible otherwise; real time with `--view`), watched
/// in a browser with `--view` (whose *Save* writes under `out`), published live with
/// `--lcm`; writing `run.mcap` in `out` unless `--no-mcap`.
pub fn live_hooks(live: &LiveArgs, source: SourceKind, out: &Path) -> Result<Hooks> {
    let speed = live
        .speed
        .or(live
            .view
            .or(live.bridge)
            .or(live.foxglove)
            .map(|_| Speed::Times(1.0)))
        .filter(|s| *s != Speed::Max);
    if source == SourceKind::Robot && live.speed.is_some() {
        anyhow::bail!("--speed: the robot runs on the wall clock, in real time");
    }
    let mut hooks = Hooks::at_speed(speed);
    if live.no_mcap {
        // An earlier run's file would pass for this run's.
        let _ = std::fs::remove_file(out.join(crate::foxglove::run_mcap::RUN_MCAP));
    } else {
        hooks
            .observers
            .push(Box::new(RunMcap::create(out, source)?));
    }
    if let Some(addr) = live.view {
        // The view changes the pace (pause, speed) even of a run started at `max`; the
        // robot has none (it is real time) and ends when its task does.
        let pace = (source != SourceKind::Robot).then(|| {
            hooks
                .pace
                .get_or_insert_with(|| Arc::new(Pace::new(Speed::Max)))
                .clone()
        });
        let (observer, server) = crate::view::start_live(addr, source, pace)?;
        eprintln!("view: {}", server.url());
        hooks
            .observers
            .push(Box::new(observer.with_out_dir(out.to_path_buf())));
        hooks.keep_running = source == SourceKind::Sim;
    }
    if let Some(addr) = live.bridge {
        let map_path = std::path::absolute(out.join("map.map")).unwrap_or(out.join("map.map"));
        let (observer, bound) = crate::bridge::start(addr, source, map_path.display().to_string())?;
        eprintln!("bridge: ws://{bound} (mbot_bridge protocol)");
        hooks.observers.push(Box::new(observer));
        hooks.keep_running |= source == SourceKind::Sim;
    }
    if let Some(addr) = live.foxglove {
        let (observer, bound) = crate::foxglove::observer::start(addr, source)?;
        eprintln!("foxglove: ws://{bound} (Foxglove WebSocket protocol)");
        hooks.observers.push(Box::new(observer));
        hooks.keep_running |= source == SourceKind::Sim;
    }
    if let Some(url) = &live.lcm {
        let map_path = std::path::absolute(out.join("map.map")).unwrap_or(out.join("map.map"));
        let lcm = LcmLive::open(
            url,
            live.lcm_profile,
            source,
            map_path.display().to_string(),
        )?;
        eprintln!(
            "lcm: {url}, {:?} profile: publishing, and listening to {}",
            live.lcm_profile,
            live.lcm_profile.listened().join(", ")
        );
        hooks.observers.push(Box::new(lcm));
    }
    Ok(hooks)
}
