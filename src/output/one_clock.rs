//! The records a viewer is shown each tick, on one clock with the scans: a replay whose
//! lidar is faster than the tick delivers odometry and reference poses ahead of the
//! scan it is on (`SensorInbox::shown_until_s`); they are held here and shown on the
//! tick that reaches their time, so at `--speed 1` the truth, the odometry, the scan
//! and the estimate go out together, each at its own recording time.

use std::collections::VecDeque;

use crate::core::SensorInbox;
use crate::geometry::StampedPose;
use crate::sensor::Odometry;

/// This tick's odometry and reference poses, oldest first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shown {
    /// Odometry samples.
    pub odometry: Vec<Odometry>,
    /// Reference poses.
    pub truth: Vec<StampedPose>,
}

/// Records delivered but not yet shown.
#[derive(Debug, Default)]
pub struct OneClock {
    odometry: VecDeque<Odometry>,
    truth: VecDeque<StampedPose>,
}

impl OneClock {
    /// Takes this tick's deliveries from `inbox` and returns what is shown now.
    pub fn take(&mut self, inbox: &SensorInbox) -> Shown {
        self.odometry.extend(inbox.odometry.iter().cloned());
        self.truth.extend(inbox.truth.iter().copied());
        let until = inbox.shown_until_s.unwrap_or(f64::INFINITY);
        Shown {
            odometry: drain_until(&mut self.odometry, until, |o| o.time_s),
            truth: drain_until(&mut self.truth, until, |p| p.t),
        }
    }
}

fn drain_until<T>(q: &mut VecDeque<T>, until: f64, time: impl Fn(&T) -> f64) -> Vec<T> {
    let n = q.iter().take_while(|x| time(x) <= until).count();
    q.drain(..n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    fn pose(t: f64) -> StampedPose {
        StampedPose {
            t,
            pose: Pose2::new(t, 0.0, 0.0),
        }
    }

    #[test]
    fn records_past_the_scan_wait_for_the_tick_that_reaches_them() {
        let mut c = OneClock::default();
        let mut inbox = SensorInbox {
            truth: vec![pose(0.1), pose(0.2), pose(0.3)],
            shown_until_s: Some(0.2),
            ..Default::default()
        };
        let times = |s: Shown| s.truth.iter().map(|p| p.t).collect::<Vec<_>>();
        assert_eq!(times(c.take(&inbox)), [0.1, 0.2]);
        inbox.truth = vec![pose(0.4)];
        inbox.shown_until_s = Some(0.35);
        assert_eq!(times(c.take(&inbox)), [0.3]);
        inbox.truth.clear();
        inbox.shown_until_s = None;
        assert_eq!(times(c.take(&inbox)), [0.4]);
    }
}
