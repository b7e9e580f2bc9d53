//! The odometry plausibility gate: one plain algorithm, used by the board link on the
//! robot (`hardware::board_link`, board odometry and encoder odometry) and by the replay
//! stream (`replay::stream`), so that a sample which passed the board's two 8-bit
//! checksums by chance cannot reach the filter.
//!
//! A sample is rejected, in this order, when
//! 1. its stamp or pose is not finite ([`Rejection::NonFinite`]);
//! 2. its heading is outside (-π, π] ([`Rejection::ThetaRange`]), or its position is
//!    farther than [`PlausibilityConfig::max_abs_position_m`] from the odometry origin
//!    ([`Rejection::PositionRange`]);
//! 3. a host clock is given (the robot) and the stamp is more than
//!    [`PlausibilityConfig::max_host_offset_s`] from it ([`Rejection::HostClock`]);
//! 4. against the last accepted sample: the stamp goes back in time
//!    ([`Rejection::StampBackwards`]), or jumps more than
//!    [`PlausibilityConfig::max_gap_s`] ahead ([`Rejection::StampGap`]), or the pose moved
//!    farther (or turned more) than the speed limit allows over the interval plus a margin
//!    ([`Rejection::Jump`]).
//!
//! A genuine discontinuity (a board rebooted with a new clock, a log resumed after a long
//! pause) would otherwise be rejected for ever: once [`PlausibilityConfig::resync_after`]
//! rejected samples in a row pass checks 1-3 and are plausible against each other (as in
//! 4), the last of them is accepted and becomes the new reference (a resync, counted).
//! A single absurd packet between good ones never forms such a run: the good sample after
//! it is accepted against the reference.

use std::collections::BTreeMap;
use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::Odometry;

/// Thresholds of the gate. The defaults are derived from the MBot Classic's limits
/// (top speed 0.5 m/s, top turn rate 2.5 rad/s) and its odometry rate (25-50 Hz).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlausibilityConfig {
    /// Fastest believable odometry speed, m/s. Default 1.0: twice the MBot's top speed
    /// (dead reckoning jitters: the course's drive-square log shows 0.59 m/s over 41 ms).
    pub max_speed_mps: f64,
    /// Fastest believable turn rate, rad/s. Default 5.0: twice the MBot's 2.5 rad/s.
    pub max_turn_rate_radps: f64,
    /// Movement allowed on top of speed x interval, m. Default 0.05: more than one
    /// period of the slowest board (25 Hz) at `max_speed_mps`, so duplicate stamps and
    /// stamp jitter pass.
    pub jump_margin_m: f64,
    /// Turn allowed on top of turn rate x interval, rad. Default 0.25 (one 25 Hz period
    /// at `max_turn_rate_radps`, and some).
    pub turn_margin_rad: f64,
    /// Farthest believable distance from the odometry origin along x or y, m. Default
    /// 1000 (a course arena is 10 m; an f32 pose this far has lost its centimetres).
    pub max_abs_position_m: f64,
    /// Longest believable interval between consecutive samples, s. Default 5 (125
    /// periods of a 25 Hz board; an unplugged board that comes back later resyncs).
    pub max_gap_s: f64,
    /// Largest believable distance between a stamp and the host clock, s (the robot
    /// only: the board stamps from the Pi's timesync, sent at 10 Hz). Default 2.
    pub max_host_offset_s: f64,
    /// Rejected samples in a row, plausible among themselves, after which the gate
    /// follows them (a resync). Default 3.
    pub resync_after: u32,
}

impl Default for PlausibilityConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: 1.0,
            max_turn_rate_radps: 5.0,
            jump_margin_m: 0.05,
            turn_margin_rad: 0.25,
            max_abs_position_m: 1000.0,
            max_gap_s: 5.0,
            max_host_offset_s: 2.0,
            resync_after: 3,
        }
    }
}

impl PlausibilityConfig {
    /// Checks the values; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("max_speed_mps", self.max_speed_mps),
            ("max_turn_rate_radps", self.max_turn_rate_radps),
            ("jump_margin_m", self.jump_margin_m),
            ("turn_margin_rad", self.turn_margin_rad),
            ("max_abs_position_m", self.max_abs_position_m),
            ("max_gap_s", self.max_gap_s),
            ("max_host_offset_s", self.max_host_offset_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0 (got {v})"));
            }
        }
        if self.resync_after == 0 {
            return Err("resync_after must be at least 1".into());
        }
        Ok(())
    }
}

/// Why a sample was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Rejection {
    /// NaN or infinite stamp, x, y or theta.
    NonFinite,
    /// Heading outside (-π, π].
    ThetaRange,
    /// Position beyond `max_abs_position_m`.
    PositionRange,
    /// Stamp far from the host clock.
    HostClock,
    /// Stamp before the last accepted one.
    StampBackwards,
    /// Stamp too far after the last accepted one.
    StampGap,
    /// Moved or turned faster than the limits allow.
    Jump,
}

impl Rejection {
    /// A short name (the key in counts and `metrics.json`).
    pub fn name(self) -> &'static str {
        match self {
            Rejection::NonFinite => "non_finite",
            Rejection::ThetaRange => "theta_range",
            Rejection::PositionRange => "position_range",
            Rejection::HostClock => "host_clock",
            Rejection::StampBackwards => "stamp_backwards",
            Rejection::StampGap => "stamp_gap",
            Rejection::Jump => "jump",
        }
    }
}

/// What the gate has seen.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct GateCounts {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples rejected, by reason name.
    pub rejected: BTreeMap<String, u64>,
    /// Times the gate followed a run of samples away from its reference.
    pub resyncs: u64,
}

impl GateCounts {
    /// All rejections.
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().sum()
    }
}

/// Slack on the heading range: an f32 π read as f64 is 8.7e-8 above `PI`.
const THETA_SLACK_RAD: f64 = 1e-6;

/// The gate's state: the last accepted sample and the run of rejected ones.
#[derive(Clone, Debug, Default)]
pub struct PlausibilityGate {
    cfg: PlausibilityConfig,
    last: Option<Odometry>,
    run: Option<(Odometry, u32)>,
    counts: GateCounts,
}

impl PlausibilityGate {
    /// A gate with no reference yet.
    pub fn new(cfg: PlausibilityConfig) -> Self {
        Self {
            cfg,
            ..Default::default()
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> &GateCounts {
        &self.counts
    }

    /// The last accepted sample.
    pub fn last(&self) -> Option<&Odometry> {
        self.last.as_ref()
    }

    /// Checks `o` (with the host clock `host_s` on the robot, `None` in replay); accepted
    /// samples become the reference. Counts either way.
    pub fn check(&mut self, o: &Odometry, host_s: Option<f64>) -> Result<(), Rejection> {
        let r = self.judge(o, host_s);
        match r {
            Ok(()) => self.counts.accepted += 1,
            Err(why) => *self.counts.rejected.entry(why.name().into()).or_default() += 1,
        }
        r
    }

    /// Checks `o` on its own values only (checks 1-2: finite, heading and position in
    /// range), counted like [`Self::check`]: for logs of other robots, whose speeds the
    /// MBot's limits do not bound.
    pub fn check_values(&mut self, o: &Odometry) -> Result<(), Rejection> {
        let r = self.absolute(o, None);
        match r {
            Ok(()) => self.counts.accepted += 1,
            Err(why) => *self.counts.rejected.entry(why.name().into()).or_default() += 1,
        }
        r
    }

    fn judge(&mut self, o: &Odometry, host_s: Option<f64>) -> Result<(), Rejection> {
        self.absolute(o, host_s)?;
        let Some(last) = self.last else {
            self.last = Some(*o);
            return Ok(());
        };
        let why = match self.relative(&last, o) {
            Ok(()) => {
                self.last = Some(*o);
                self.run = None;
                return Ok(());
            }
            Err(why) => why,
        };
        // A run of samples plausible among themselves, away from the reference.
        let n = match self.run {
            Some((prev, n)) if self.relative(&prev, o).is_ok() => n + 1,
            _ => 1,
        };
        if n >= self.cfg.resync_after {
            self.last = Some(*o);
            self.run = None;
            self.counts.resyncs += 1;
            return Ok(());
        }
        self.run = Some((*o, n));
        Err(why)
    }

    /// The checks of a sample on its own.
    fn absolute(&self, o: &Odometry, host_s: Option<f64>) -> Result<(), Rejection> {
        let p = &o.pose;
        if ![o.time_s, p.x, p.y, p.theta].iter().all(|v| v.is_finite()) {
            return Err(Rejection::NonFinite);
        }
        if !(p.theta > -PI - THETA_SLACK_RAD && p.theta <= PI + THETA_SLACK_RAD) {
            return Err(Rejection::ThetaRange);
        }
        let m = self.cfg.max_abs_position_m;
        if p.x.abs() > m || p.y.abs() > m {
            return Err(Rejection::PositionRange);
        }
        if let Some(h) = host_s
            && !((o.time_s - h).abs() <= self.cfg.max_host_offset_s)
        {
            return Err(Rejection::HostClock);
        }
        Ok(())
    }

    /// The checks of `o` against an earlier sample `prev`.
    fn relative(&self, prev: &Odometry, o: &Odometry) -> Result<(), Rejection> {
        let c = &self.cfg;
        let dt = o.time_s - prev.time_s;
        if dt < 0.0 {
            return Err(Rejection::StampBackwards);
        }
        if dt > c.max_gap_s {
            return Err(Rejection::StampGap);
        }
        let moved = prev.pose.distance(&o.pose);
        let turned = crate::geometry::wrap_angle(o.pose.theta - prev.pose.theta).abs();
        if moved > c.max_speed_mps * dt + c.jump_margin_m
            || turned > c.max_turn_rate_radps * dt + c.turn_margin_rad
        {
            return Err(Rejection::Jump);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    fn o(t: f64, x: f64, theta: f64) -> Odometry {
        Odometry {
            time_s: t,
            pose: Pose2::new(x, 0.0, theta),
        }
    }

    /// A robot driving at 0.25 m/s, sampled at 50 Hz.
    fn drive(n: usize, t0: f64) -> Vec<Odometry> {
        (0..n)
            .map(|i| {
                let t = t0 + i as f64 * 0.02;
                o(t, 0.25 * (t - t0), 0.0)
            })
            .collect()
    }

    fn verdicts(seq: &[Odometry], host: bool) -> (Vec<Result<(), Rejection>>, GateCounts) {
        let mut g = PlausibilityGate::new(PlausibilityConfig::default());
        let v = seq
            .iter()
            .map(|s| g.check(s, host.then_some(s.time_s.min(1e9))))
            .collect();
        (v, g.counts().clone())
    }

    #[test]
    fn a_smooth_drive_passes_whole() {
        let (v, c) = verdicts(&drive(500, 100.0), true);
        assert!(v.iter().all(Result::is_ok));
        assert_eq!((c.accepted, c.rejected_total(), c.resyncs), (500, 0, 0));
    }

    #[test]
    fn each_kind_of_absurd_sample_is_rejected_and_the_next_good_one_accepted() {
        let good = drive(20, 10.0);
        let at = good[10];
        let absurd = [
            (o(at.time_s, at.pose.x, f64::NAN), Rejection::NonFinite),
            (o(at.time_s, f64::INFINITY, 0.0), Rejection::NonFinite),
            (o(at.time_s, at.pose.x, -2.41e38), Rejection::ThetaRange),
            (o(at.time_s, at.pose.x, 3.2), Rejection::ThetaRange),
            (o(at.time_s, -4_066_405.0, 0.0), Rejection::PositionRange),
            (o(at.time_s, at.pose.x + 1.1, 0.0), Rejection::Jump),
            (o(at.time_s, at.pose.x, 2.76), Rejection::Jump),
            (
                o(at.time_s + 5.0 * 365.25 * 86400.0, at.pose.x, 0.0),
                Rejection::StampGap,
            ),
            (
                o(at.time_s - 60.0, at.pose.x, 0.0),
                Rejection::StampBackwards,
            ),
        ];
        for (bad, why) in absurd {
            let mut seq = good[..10].to_vec();
            seq.push(bad);
            seq.extend_from_slice(&good[10..]);
            let (v, c) = verdicts(&seq, false);
            assert_eq!(v[10], Err(why), "{bad:?}");
            assert!(
                v.iter().enumerate().all(|(i, r)| i == 10 || r.is_ok()),
                "{bad:?}: {v:?}"
            );
            assert_eq!((c.accepted, c.rejected_total(), c.resyncs), (20, 1, 0));
            assert_eq!(c.rejected[why.name()], 1);
        }
    }

    #[test]
    fn the_host_clock_rejects_a_stamp_years_ahead_even_first() {
        let mut g = PlausibilityGate::new(PlausibilityConfig::default());
        let years = 5.0 * 365.25 * 86400.0;
        assert_eq!(
            g.check(&o(1000.0 + years, 0.0, 0.0), Some(1000.0)),
            Err(Rejection::HostClock)
        );
        assert_eq!(g.check(&o(1000.0, 0.0, 0.0), Some(1000.01)), Ok(()));
        // Without a host clock the first sample is the reference.
        let mut g = PlausibilityGate::new(PlausibilityConfig::default());
        assert_eq!(g.check(&o(1.0, 0.0, 0.0), None), Ok(()));
    }

    #[test]
    fn a_genuine_discontinuity_resyncs_after_three_samples() {
        // The log resumes 60 s later, 2 m away: two samples rejected, the third followed.
        let mut seq = drive(10, 0.0);
        seq.extend(drive(10, 60.0).into_iter().map(|mut s| {
            s.pose.x += 2.0;
            s
        }));
        let (v, c) = verdicts(&seq, false);
        assert_eq!(v[10], Err(Rejection::StampGap));
        assert_eq!(v[11], Err(Rejection::StampGap));
        assert!(v[12..].iter().all(Result::is_ok), "{v:?}");
        assert_eq!((c.accepted, c.rejected_total(), c.resyncs), (18, 2, 1));
    }

    #[test]
    fn alternating_absurd_samples_never_resync() {
        // Every other sample absurd (each kind in turn): no run of three forms.
        let good = drive(40, 0.0);
        let mut seq = Vec::new();
        for (i, s) in good.iter().enumerate() {
            seq.push(*s);
            let bad = match i % 3 {
                0 => o(s.time_s + 1e8, s.pose.x, 0.0),
                1 => o(s.time_s, s.pose.x + 3.0, 0.0),
                _ => o(s.time_s, s.pose.x, -2.5),
            };
            seq.push(bad);
        }
        let (v, c) = verdicts(&seq, false);
        assert!(v.iter().step_by(2).all(Result::is_ok));
        assert!(v.iter().skip(1).step_by(2).all(Result::is_err));
        assert_eq!((c.accepted, c.rejected_total(), c.resyncs), (40, 40, 0));
    }

    #[test]
    fn duplicate_stamps_within_the_margin_pass() {
        let a = o(1.0, 0.0, 0.0);
        let (v, _) = verdicts(&[a, a, o(1.0, 0.01, 0.01), o(1.02, 0.015, 0.0)], false);
        assert!(v.iter().all(Result::is_ok), "{v:?}");
    }

    #[test]
    fn defaults_validate() {
        assert_eq!(PlausibilityConfig::default().validate(), Ok(()));
        let bad = PlausibilityConfig {
            resync_after: 0,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }
}
