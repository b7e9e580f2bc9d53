//! A recorded sensor stream, whatever file it came from: scans, odometry, reference
//! poses and known poses, each sorted by time, ready for the replay source.
//!
//! From a course LCM log (`from_lcm`): LIDAR becomes scans in the stack's convention
//! (robot-frame counter-clockwise angles, `angle = -theta`, so both the RPLidar's
//! increasing and the Sweep's decreasing `thetas` come out right), ODOMETRY the
//! odometry; a 2024 log (MBOT_ODOMETRY, thetas counter-clockwise, `angle = theta`) is
//! read the same way, its own IMU, encoder and motor types skipped, TRUE_POSE the reference, and the `poses` channel (TRUE_POSE by default) the
//! known poses of mapping mode. Scans with 100 beams or fewer are skipped, as the course
//! code skips them (beams at or under 0.15 m are dropped later, by the scan
//! preparation). Messages are matched by their `utime`, never by the logger's time.
//!
//! ODOMETRY goes through the plausibility gate the robot uses (`sensor::plausibility`),
//! in the log's order: a sample with a non-finite or out-of-range value, a jump beyond
//! the speed limit, or a stamp far from its neighbours is counted in `odometry_gate`
//! and dropped, so it neither reaches the filter nor stretches the replay.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::retime::retime_backward;
use crate::geometry::StampedPose;
use crate::lcm::channels::CourseMessage;
use crate::lcm::log::ReadMode;
use crate::lcm::log_io::{LogError, LogFile};
use crate::lcm::profile::LcmProfile;
use crate::sensor::plausibility::{GateCounts, PlausibilityConfig, PlausibilityGate};
use crate::sensor::{Odometry, Scan};

/// How a log's scans are timed, for logs whose beams carry one stamp per turn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScanTiming {
    /// Added to every scan's time, s: the lidar's stamp may lag or lead the odometry.
    /// Default 0.
    pub time_offset_s: f64,
    /// When the log stamps all beams of a turn at (nearly) one time, spread them over
    /// this period, in the order measured, the turn ending at the stamp (0: keep the
    /// stamps; [`ScanTiming::AUTO`]: the median interval between consecutive scans,
    /// for drivers that stamp a turn when it ends, as the course's does). Default 0:
    /// on the drive-square log, de-skewing over the scan period measured slightly worse
    /// (0.0259 / 0.126 m against 0.0254 / 0.119 m over seeds 1-3, re-timed reference).
    pub spread_period_s: f64,
}

impl Default for ScanTiming {
    fn default() -> Self {
        Self {
            time_offset_s: 0.0,
            spread_period_s: 0.0,
        }
    }
}

/// A sensor stream, each channel sorted by time (seconds on the recording's clock).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorStream {
    /// Lidar turns.
    pub scans: Vec<Scan>,
    /// Odometry samples.
    pub odometry: Vec<Odometry>,
    /// Reference poses (motion capture), for scoring.
    pub truth: Vec<StampedPose>,
    /// Known poses for mapping mode.
    pub known: Vec<StampedPose>,
    /// Events of channels with no course type, or not used, by channel.
    pub skipped_channels: BTreeMap<String, usize>,
    /// Scans skipped for having 100 beams or fewer.
    pub short_scans: usize,
    /// Damaged regions of the file, one line each (file and byte offset).
    pub damage: Vec<String>,
    /// What the odometry plausibility gate accepted and rejected (LCM logs).
    pub odometry_gate: GateCounts,
    /// The MBot software generation of an LCM log (`None`: another kind of file).
    pub generation: Option<LcmProfile>,
}

/// A stream that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    /// The log could not be read at all.
    #[error(transparent)]
    Log(#[from] LogError),
    /// A message failed to decode.
    #[error("{file}: byte offset {offset}: channel {channel}: {message}")]
    Decode {
        /// The file.
        file: String,
        /// Byte offset of the event.
        offset: usize,
        /// Its channel.
        channel: String,
        /// What was wrong.
        message: String,
    },
    /// Nothing to replay.
    #[error(
        "{0}: no LIDAR scans with more than 100 beams and ODOMETRY (or MBOT_ODOMETRY) to replay"
    )]
    Empty(String),
}

impl SensorStream {
    /// Reads a course LCM log. Damage (a truncated or corrupt stretch) is skipped and
    /// reported in `damage`; every whole event is kept. `poses` names the channel of
    /// known poses (mapping mode).
    ///
    /// # Errors
    /// The file cannot be read, a message of a known channel does not decode (wrong
    /// fingerprint or layout), or there is nothing to replay.
    pub fn from_lcm(path: &Path, poses: &str, timing: &ScanTiming) -> Result<Self, StreamError> {
        Self::from_log(&LogFile::open(path)?, poses, timing)
    }

    /// [`SensorStream::from_lcm`] on a log already in memory (`file.path` names it in
    /// errors).
    pub fn from_log(file: &LogFile, poses: &str, timing: &ScanTiming) -> Result<Self, StreamError> {
        let path = &file.path;
        let outcome = file.read(ReadMode::Resync);
        let mut s = Self {
            damage: file.describe_damage(&outcome),
            ..Default::default()
        };
        let mut gate = PlausibilityGate::new(PlausibilityConfig::default());
        let generation = LcmProfile::of_log(outcome.events.iter().map(|e| e.channel.as_str()));
        s.generation = Some(generation);
        for ev in &outcome.events {
            let decoded = generation
                .course_channel(&ev.channel)
                .and_then(|c| CourseMessage::decode(c, ev.data));
            let msg = match decoded {
                None => {
                    *s.skipped_channels.entry(ev.channel.clone()).or_default() += 1;
                    continue;
                }
                Some(Err(e)) => {
                    return Err(StreamError::Decode {
                        file: path.display().to_string(),
                        offset: ev.offset,
                        channel: ev.channel.clone(),
                        message: e.to_string(),
                    });
                }
                Some(Ok(m)) => m,
            };
            if ev.channel == poses
                && let CourseMessage::TruePose(p)
                | CourseMessage::Odometry(p)
                | CourseMessage::SlamPose(p) = &msg
            {
                s.known.push(p.to_stamped());
            }
            match msg {
                CourseMessage::Lidar(l) if l.rays.len() > 100 => {
                    s.scans.push(match generation.thetas_counter_clockwise() {
                        true => l.to_scan_counter_clockwise(),
                        false => l.to_scan(),
                    })
                }
                CourseMessage::Lidar(_) => s.short_scans += 1,
                CourseMessage::Odometry(p) => {
                    if gate.check(&p.to_odometry_raw(), None).is_ok() {
                        s.odometry.push(p.to_odometry());
                    }
                }
                CourseMessage::TruePose(p) => s.truth.push(p.to_stamped()),
                _ if ev.channel == poses => {}
                _ => *s.skipped_channels.entry(ev.channel.clone()).or_default() += 1,
            }
        }
        s.odometry_gate = gate.counts().clone();
        // Scans stamped before one logged earlier stay in the log's order, re-timed.
        let mut times: Vec<f64> = s.scans.iter().map(|x| x.time_s).collect();
        let (back, step_s) = retime_backward(&mut times);
        if back > 0 {
            s.damage.push(format!(
                "{}: {back} scans are stamped earlier than a scan before them (by up to {step_s:.3} s): kept in the log's order, their times derived between their neighbours",
                path.display()
            ));
            s.scans
                .iter_mut()
                .zip(times)
                .for_each(|(x, t)| x.time_s = t);
        }
        let timing = timing.resolved(&s.scans);
        s.scans = s.scans.into_iter().map(|x| timing.apply(x)).collect();
        s.sort();
        if s.scans.is_empty() || s.odometry.is_empty() {
            return Err(StreamError::Empty(path.display().to_string()));
        }
        Ok(s)
    }

    /// Passes the odometry through the plausibility gate (`values_only`: the checks of
    /// each sample on its own, for other robots' logs), keeping what it accepts and its
    /// counts in `odometry_gate`: for streams read without the gate (CARMEN logs, RON
    /// recordings).
    pub fn gate_odometry(&mut self, cfg: PlausibilityConfig, values_only: bool) {
        let mut gate = PlausibilityGate::new(cfg);
        self.odometry.retain(|o| match values_only {
            true => gate.check_values(o).is_ok(),
            false => gate.check(o, None).is_ok(),
        });
        self.odometry_gate = gate.counts().clone();
    }

    /// Sorts every channel by time (stable: equal times keep the log's order).
    pub fn sort(&mut self) {
        self.scans.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        self.odometry.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        self.truth.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.known.sort_by(|a, b| a.t.total_cmp(&b.t));
    }

    /// The earliest time of any scan or odometry sample.
    pub fn start_time(&self) -> f64 {
        let s = self.scans.first().map_or(f64::INFINITY, |s| s.time_s);
        let o = self.odometry.first().map_or(f64::INFINITY, |o| o.time_s);
        s.min(o)
    }

    /// The latest time of any scan or odometry sample.
    pub fn end_time(&self) -> f64 {
        let s = self.scans.last().map_or(f64::NEG_INFINITY, |s| s.time_s);
        let o = self.odometry.last().map_or(f64::NEG_INFINITY, |o| o.time_s);
        s.max(o)
    }
}

impl ScanTiming {
    /// `spread_period_s` value asking for the scans' own median interval.
    pub const AUTO: f64 = -1.0;

    /// This timing with [`Self::AUTO`] replaced by the median interval between the
    /// consecutive stamps of `scans` (0 with fewer than two scans).
    pub fn resolved(&self, scans: &[Scan]) -> Self {
        if self.spread_period_s >= 0.0 {
            return *self;
        }
        let mut times: Vec<f64> = scans.iter().map(|s| s.time_s).collect();
        times.sort_by(f64::total_cmp);
        let mut gaps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        gaps.sort_by(f64::total_cmp);
        Self {
            time_offset_s: self.time_offset_s,
            spread_period_s: gaps.get(gaps.len() / 2).copied().unwrap_or(0.0).max(0.0),
        }
    }

    /// Applies the offset and, when asked and the beams share one stamp, the spread.
    pub fn apply(&self, mut scan: Scan) -> Scan {
        scan.time_s += self.time_offset_s;
        let n = scan.beams.len();
        // Stamps within 5 ms of each other count as one stamp per turn.
        let stamped = scan.beams.iter().any(|b| b.dt_s.abs() > 5e-3);
        if self.spread_period_s > 0.0 && n > 1 && !stamped {
            // The turn ends at the stamp: beam i was taken (n-1-i)/n of a period before.
            let p = self.spread_period_s;
            scan.time_s -= p * (n - 1) as f64 / n as f64;
            for (i, b) in scan.beams.iter_mut().enumerate() {
                b.dt_s = (p * i as f64 / n as f64) as f32;
            }
        }
        scan
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::Beam;

    #[test]
    fn timing_offsets_and_spreads_single_stamp_scans() {
        let beams = (0..4)
            .map(|i| Beam {
                range_m: 1.0,
                angle_rad: i as f32,
                dt_s: 0.0,
            })
            .collect();
        let scan = Scan {
            time_s: 10.0,
            beams,
        };
        let t = ScanTiming {
            time_offset_s: 0.1,
            spread_period_s: 0.2,
        };
        let s = t.apply(scan.clone());
        // The last beam is at the (offset) stamp, the first 3/4 of a period earlier.
        assert!((s.time_s - (10.1 - 0.15)).abs() < 1e-12);
        assert!((s.time_s + s.beams[3].dt_s as f64 - 10.1).abs() < 1e-6);
        assert_eq!(s.beams[0].dt_s, 0.0);
        // Without a spread only the offset applies.
        let s = ScanTiming {
            time_offset_s: -0.05,
            spread_period_s: 0.0,
        }
        .apply(scan);
        assert!((s.time_s - 9.95).abs() < 1e-12 && s.beams.iter().all(|b| b.dt_s == 0.0));
    }

    #[test]
    fn auto_period_is_the_median_scan_interval() {
        let scan = |t: f64| Scan {
            time_s: t,
            beams: vec![],
        };
        let scans: Vec<Scan> = [0.0, 0.07, 0.15, 0.22].map(scan).to_vec();
        let auto = ScanTiming {
            time_offset_s: 0.0,
            spread_period_s: ScanTiming::AUTO,
        };
        let t = auto.resolved(&scans);
        assert!((t.spread_period_s - 0.07).abs() < 1e-9, "{t:?}");
        // A given period is kept; one scan has no interval.
        let fixed = ScanTiming {
            time_offset_s: 0.0,
            spread_period_s: 0.0,
        };
        assert_eq!(fixed.resolved(&scans), fixed);
        assert_eq!(
            ScanTiming::default().resolved(&scans[..1]).spread_period_s,
            0.0
        );
    }

    #[test]
    fn gating_a_stream_drops_absurd_odometry_and_counts_it() {
        use crate::geometry::Pose2;
        let at = |t: f64, x: f64, theta: f64| Odometry {
            time_s: t,
            pose: Pose2::new(x, 0.0, theta),
        };
        let odometry = vec![
            at(0.0, 0.0, 0.0),
            at(0.1, f64::NAN, 0.0),
            at(0.2, 0.01, -2.41e38),
            at(0.3, -4_066_405.0, 0.0),
            at(0.4, 0.02, 0.0),
            // A jump of 5 m in 0.1 s: only the robot's gate refuses it.
            at(0.5, 5.0, 0.0),
            at(0.6, 0.04, 0.0),
        ];
        let mut s = SensorStream {
            odometry: odometry.clone(),
            ..SensorStream::default()
        };
        s.gate_odometry(PlausibilityConfig::default(), true);
        assert_eq!(s.odometry.len(), 4);
        assert_eq!(s.odometry_gate.rejected_total(), 3);
        let mut s = SensorStream {
            odometry,
            ..SensorStream::default()
        };
        s.gate_odometry(PlausibilityConfig::default(), false);
        let xs: Vec<f64> = s.odometry.iter().map(|o| o.pose.x).collect();
        assert_eq!(xs, vec![0.0, 0.02, 0.04]);
        assert_eq!(s.odometry_gate.rejected_total(), 4);
    }
}
