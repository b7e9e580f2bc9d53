//! RPLidar samples to the stack's [`Scan`]: one scan per full turn, in the robot frame.
//!
//! Angle convention: the RPLidar reports a **clockwise** angle `α` seen from above, the
//! stack's [`crate::sensor::Beam::angle_rad`] is **counter-clockwise** in the robot
//! frame, so `angle_rad = wrap(mount_theta_rad − α)` (the MBot LCM driver's
//! `2π − α`, plus the mounting yaw). Range = `distance_q2 / 4000` m, 0 for no return.
//! The mount offset in x/y is not applied, as in the simulator (the beams are taken as
//! seen from the robot origin).
//!
//! Timing: samples carry no time. A turn ends when the next turn's first sample (the S
//! flag) arrives; it is stamped from the previous turn's end `t0` to its own end `t1`,
//! beam `i` of `n` at `t0 + (t1 − t0)·i/n` (the MBot LCM driver spreads its rays the
//! same way). The first, partial turn has no start and is dropped, as is a turn shorter
//! than `min_beams` or longer than `max_turn_s` (the lidar stalled: its times are
//! unknown).

use crate::geometry::wrap_angle;
use crate::hardware::rplidar::Sample;
use crate::sensor::{Beam, Scan};

/// Assembles samples into turns.
#[derive(Clone, Debug)]
pub struct TurnAssembler {
    mount_theta_rad: f64,
    min_beams: usize,
    max_turn_s: f64,
    /// End of the previous turn (arrival time of the current turn's first sample).
    turn_start_s: Option<f64>,
    samples: Vec<Sample>,
    /// Turns dropped (too short or too long).
    pub dropped_turns: u64,
}

impl TurnAssembler {
    /// An assembler for a lidar mounted at yaw `mount_theta_rad` (CCW from the robot's
    /// x axis to the lidar's zero), keeping turns of at least `min_beams` samples that
    /// took at most `max_turn_s`.
    pub fn new(mount_theta_rad: f64, min_beams: usize, max_turn_s: f64) -> Self {
        Self {
            mount_theta_rad,
            min_beams,
            max_turn_s,
            turn_start_s: None,
            samples: Vec::with_capacity(512),
            dropped_turns: 0,
        }
    }

    /// Forgets the turn in progress (after a restart of the scan).
    pub fn reset(&mut self) {
        self.turn_start_s = None;
        self.samples.clear();
    }

    /// Adds a sample that arrived at `arrival_s`; returns the turn it completes.
    pub fn push(&mut self, s: Sample, arrival_s: f64) -> Option<Scan> {
        let mut done = None;
        if s.start {
            if let Some(t0) = self.turn_start_s {
                let span = arrival_s - t0;
                if self.samples.len() >= self.min_beams && span > 0.0 && span <= self.max_turn_s {
                    done = Some(self.to_scan(t0, span));
                } else {
                    self.dropped_turns += 1;
                }
            }
            self.samples.clear();
            self.turn_start_s = Some(arrival_s);
        }
        if self.turn_start_s.is_some() {
            self.samples.push(s);
        }
        done
    }

    fn to_scan(&self, t0: f64, span: f64) -> Scan {
        let n = self.samples.len() as f64;
        let beams = self
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| Beam {
                range_m: s.range_m() as f32,
                angle_rad: wrap_angle(self.mount_theta_rad - s.angle_deg().to_radians()) as f32,
                dt_s: (span * i as f64 / n) as f32,
            })
            .collect();
        Scan { time_s: t0, beams }
    }
}

#[cfg(test)]
mod tests {
    use std::f64::consts::FRAC_PI_2;

    use super::*;

    fn sample(start: bool, deg: f64, mm: f64) -> Sample {
        Sample {
            start,
            quality: 40,
            angle_q6: (deg * 64.0) as u16,
            distance_q2: (mm * 4.0) as u16,
        }
    }

    #[test]
    fn turns_are_cut_at_the_start_flag_and_angles_become_ccw() {
        let mut a = TurnAssembler::new(0.0, 3, 1.0);
        // A partial turn first: dropped silently (it has no start time).
        assert!(a.push(sample(false, 300.0, 500.0), 0.0).is_none());
        assert!(a.push(sample(true, 0.0, 1000.0), 1.0).is_none());
        assert!(a.push(sample(false, 90.0, 2000.0), 1.05).is_none());
        assert!(a.push(sample(false, 180.0, 0.0), 1.1).is_none());
        assert!(a.push(sample(false, 270.0, 250.0), 1.15).is_none());
        let scan = a.push(sample(true, 1.0, 1000.0), 1.2).expect("a full turn");
        assert_eq!(scan.time_s, 1.0);
        assert_eq!(scan.beams.len(), 4);
        // 90° clockwise is the robot's right: -π/2 counter-clockwise.
        assert!((scan.beams[1].angle_rad as f64 + FRAC_PI_2).abs() < 1e-6);
        assert_eq!(scan.beams[1].range_m, 2.0);
        assert_eq!(scan.beams[2].range_m, 0.0, "no return stays 0");
        assert!((scan.beams[3].angle_rad as f64 - FRAC_PI_2).abs() < 1e-6);
        assert!(
            (scan.beams[2].dt_s - 0.1).abs() < 1e-6,
            "spread over the turn"
        );
        assert_eq!(a.dropped_turns, 0);
    }

    #[test]
    fn mount_yaw_and_bad_turns() {
        let mut a = TurnAssembler::new(FRAC_PI_2, 2, 0.5);
        a.push(sample(true, 0.0, 1000.0), 0.0);
        a.push(sample(false, 90.0, 1000.0), 0.05);
        let scan = a.push(sample(true, 0.0, 1000.0), 0.1).unwrap();
        assert!((scan.beams[0].angle_rad as f64 - FRAC_PI_2).abs() < 1e-6);
        assert!(scan.beams[1].angle_rad.abs() < 1e-6);
        // Too short (1 beam), then too long (stalled 2 s).
        assert!(a.push(sample(true, 0.0, 1000.0), 0.2).is_none());
        a.push(sample(false, 90.0, 1000.0), 0.3);
        assert!(a.push(sample(true, 0.0, 1000.0), 2.3).is_none());
        assert_eq!(a.dropped_turns, 2);
    }
}
