//! `slam.log`, the run's estimate in the course's LCM types, written as the run goes:
//! SLAM_POSE at every estimate and SLAM_MAP on the ticks [`map_due`] names (the first,
//! then once a second), then at the end the final SLAM_PARTICLES and SLAM_MAP. The
//! course's tools (and `lcm-logplayer`) read it; events are in time order.
//!
//! Written while the run goes, not kept until the end: a map a second of a long run
//! would otherwise all be held in memory.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use bevy_app::App;

use super::course_lcm::{app_particles_msg, latest_estimate_s, map_due, map_msg, particles_msg};
use super::record::RunRecord;
use crate::core::TickClock;
use crate::lcm::codec::{LcmMessage, seconds_to_utime as micros};
use crate::lcm::log_io::{LogError, LogWriter};
use crate::lcm::types::PoseMsg;
use crate::localization::particles::Particles;

/// A `slam.log` being written.
#[derive(Debug)]
pub struct SlamLog {
    path: PathBuf,
    log: LogWriter<BufWriter<std::fs::File>>,
    /// Estimates of the run record already written.
    poses_written: usize,
    /// The first write error, reported by [`Self::finish`] (a tick is never failed
    /// for a log).
    error: Option<LogError>,
}

impl SlamLog {
    /// Creates (or truncates) the log at `path`, and its folder.
    pub fn create(path: &Path) -> Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let log =
            LogWriter::create(path).with_context(|| format!("creating {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            log,
            poses_written: 0,
            error: None,
        })
    }

    /// After a tick: the new estimates, and the map when it is due.
    pub fn after_tick(&mut self, app: &App) {
        if self.error.is_some() {
            return;
        }
        let result = self.write_poses(app).and_then(|()| {
            if map_due(app.world().resource::<TickClock>().tick) {
                self.write_map(app)
            } else {
                Ok(())
            }
        });
        if let Err(e) = result {
            self.error = Some(e);
        }
    }

    fn write_poses(&mut self, app: &App) -> Result<(), LogError> {
        let estimates = &app.world().resource::<RunRecord>().estimates;
        for p in estimates.iter().skip(self.poses_written) {
            self.log
                .write_event(micros(p.t), "SLAM_POSE", &PoseMsg::from_stamped(p).encode())?;
        }
        self.poses_written = estimates.len();
        Ok(())
    }

    fn write_map(&mut self, app: &App) -> Result<(), LogError> {
        let t = latest_estimate_s(app);
        self.log
            .write_event(micros(t), "SLAM_MAP", &map_msg(app, t).encode())?;
        Ok(())
    }

    /// Ends the log: the estimates not yet written, the final SLAM_PARTICLES (empty in
    /// mapping mode: there is no filter) and SLAM_MAP; reports the first error.
    pub fn finish(mut self, app: &App) -> Result<()> {
        let path = self.path.display().to_string();
        if let Some(e) = self.error.take() {
            return Err(e).with_context(|| format!("writing {path}"));
        }
        let t = latest_estimate_s(app);
        self.write_poses(app)
            .and_then(|()| {
                let m = app_particles_msg(app, t)
                    .unwrap_or_else(|| particles_msg(&Particles::default(), t));
                self.log
                    .write_event(micros(t), "SLAM_PARTICLES", &m.encode())
                    .map(drop)
            })
            .and_then(|()| self.write_map(app))
            .and_then(|()| self.log.flush())
            .with_context(|| format!("writing {path}"))
    }
}
