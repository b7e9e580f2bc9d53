//! RPLidar samples to the stack's [`Scan`]: one scan per full turn, in the robot frame.
//!
//! Angle convention: the RPLidar reports a **clockwise** angle `α` seen from above, the
//! stack's [`crate::sensor::Beam::angle_rad`] is **counter-clockwise** in the robot
//! frame, so `angle_rad = wrap(mount_theta_rad − α)` (the MBot LCM driver's
//! `2π − α`, plus the mounting yaw). Range = `distance_q2 / 4000` m, 0 for no return.
//! The mount offset in x/y is not applied, as in the simulator (the beams are taken as
//! seen from the robot origin).
//!
//! Turns: a turn starts where the angle wraps (from near 360° to near 0°). The S flag
//! is not trusted: it has only the two check bits behind it, and one corrupt byte
//! would cut a turn in two. A sample whose angle is more than [`MAX_STEP_DEG`] ahead
//! of the previous one is implausible (corrupt) and dropped; one a little behind it
//! shows that the previous one was corrupt (a little ahead), and replaces it; after
//! [`RESYNC_AFTER`] such in a row the lidar really jumped (a restart), and the
//! assembler starts over from there.
//!
//! Timing: samples carry no time. A turn ends when the next turn's first sample
//! arrives; it is stamped from the previous turn's end `t0` to its own end `t1`, beam
//! `i` of `n` at `t0 + (t1 − t0)·i/n` (the MBot LCM driver spreads its rays the same
//! way). The first, partial turn has no start and is dropped, as is a turn shorter than
//! `min_beams` or longer than `max_turn_s` (the lidar stalled: its times are unknown).

use crate::geometry::wrap_angle;
use crate::hardware::rplidar::Sample;
use crate::sensor::{Beam, Scan};

/// Largest plausible angle step between consecutive samples, degrees (the A1 steps
/// about 1-2° at 5.5-10 Hz; a few lost samples stay well below this).
pub const MAX_STEP_DEG: f64 = 20.0;
/// Implausible samples in a row after which the new angles are believed.
pub const RESYNC_AFTER: u32 = 3;

/// Assembles samples into turns.
#[derive(Clone, Debug)]
pub struct TurnAssembler {
    mount_theta_rad: f64,
    min_beams: usize,
    max_turn_s: f64,
    /// End of the previous turn (arrival time of the current turn's first sample).
    turn_start_s: Option<f64>,
    samples: Vec<Sample>,
    prev_angle_deg: Option<f64>,
    implausible_run: u32,
    implausible_last: Option<f64>,
    /// Turns dropped (too short or too long).
    pub dropped_turns: u64,
    /// Samples dropped for an implausible angle step.
    pub implausible_samples: u64,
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
            prev_angle_deg: None,
            implausible_run: 0,
            implausible_last: None,
            dropped_turns: 0,
            implausible_samples: 0,
        }
    }

    /// Forgets the turn in progress (after a restart of the scan).
    pub fn reset(&mut self) {
        self.turn_start_s = None;
        self.samples.clear();
        self.prev_angle_deg = None;
        self.implausible_run = 0;
        self.implausible_last = None;
    }

    /// Adds a sample that arrived at `arrival_s`; returns the turn it completes.
    pub fn push(&mut self, s: Sample, arrival_s: f64) -> Option<Scan> {
        let angle = s.angle_deg();
        let mut wrapped = false;
        if let Some(prev) = self.prev_angle_deg {
            let step = (angle - prev).rem_euclid(360.0);
            if 360.0 - step <= MAX_STEP_DEG {
                // A small step back: the previous sample was the corrupt one (slightly
                // ahead); it is replaced by this one.
                self.implausible_samples += 1;
                self.samples.pop();
            } else if step > MAX_STEP_DEG {
                self.implausible_samples += 1;
                // A run counts only samples that follow each other plausibly: random
                // garbage (a misaligned read) does not look like a jump.
                let follows = self
                    .implausible_last
                    .is_some_and(|a| (angle - a).rem_euclid(360.0) <= MAX_STEP_DEG);
                self.implausible_run = if follows { self.implausible_run + 1 } else { 1 };
                self.implausible_last = Some(angle);
                if self.implausible_run < RESYNC_AFTER {
                    return None;
                }
                // The lidar jumped for real: the turn in progress is lost.
                if self.turn_start_s.take().is_some() {
                    self.dropped_turns += 1;
                }
                self.samples.clear();
            } else {
                wrapped = angle < prev;
            }
        }
        self.implausible_run = 0;
        self.implausible_last = None;
        self.prev_angle_deg = Some(angle);
        let mut done = None;
        if wrapped {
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

    fn sample(deg: f64, mm: f64) -> Sample {
        Sample {
            start: false,
            quality: 40,
            angle_q6: (deg * 64.0) as u16,
            distance_q2: (mm * 4.0) as u16,
        }
    }

    /// Pushes a turn of `n` samples 360/n degrees apart, from `t` over `period`.
    fn turn(a: &mut TurnAssembler, n: usize, t: f64, period: f64) -> Vec<Scan> {
        (0..n)
            .filter_map(|i| {
                let deg = 360.0 * i as f64 / n as f64;
                a.push(sample(deg, 1000.0 + deg), t + period * i as f64 / n as f64)
            })
            .collect()
    }

    #[test]
    fn turns_are_cut_where_the_angle_wraps_and_angles_become_ccw() {
        let mut a = TurnAssembler::new(0.0, 30, 1.0);
        // A partial turn first: dropped silently (it has no start time).
        assert!(a.push(sample(350.0, 500.0), 0.95).is_none());
        assert!(turn(&mut a, 36, 1.0, 0.1).is_empty());
        let scans = turn(&mut a, 36, 1.1, 0.1);
        assert_eq!(scans.len(), 1, "the first turn ends at the next wrap");
        let scan = &scans[0];
        assert_eq!(scan.time_s, 1.0);
        assert_eq!(scan.beams.len(), 36);
        // 90° clockwise is the robot's right: -π/2 counter-clockwise.
        assert!((scan.beams[9].angle_rad as f64 + FRAC_PI_2).abs() < 1e-6);
        assert_eq!(scan.beams[9].range_m, 1.09);
        assert!((scan.beams[27].angle_rad as f64 - FRAC_PI_2).abs() < 1e-6);
        assert!(
            (scan.beams[18].dt_s - 0.05).abs() < 1e-6,
            "spread over the turn"
        );
        assert_eq!((a.dropped_turns, a.implausible_samples), (0, 0));
    }

    #[test]
    fn corrupt_angles_are_dropped_and_do_not_cut_the_turn() {
        let mut a = TurnAssembler::new(0.0, 30, 1.0);
        turn(&mut a, 36, 0.0, 0.1);
        // Mid-turn, a corrupt sample claims 3° with the start flag set: dropped.
        for i in 0..18 {
            a.push(sample(10.0 * i as f64, 1000.0), 0.1 + 0.003 * i as f64);
        }
        let bogus = Sample {
            start: true,
            ..sample(3.0, 1000.0)
        };
        assert!(a.push(bogus, 0.16).is_none());
        let rest: Vec<Scan> = (18..36)
            .filter_map(|i| a.push(sample(10.0 * i as f64, 1000.0), 0.16 + 0.003 * i as f64))
            .collect();
        assert!(rest.is_empty());
        let scan = a.push(sample(0.0, 1000.0), 0.2).expect("one whole turn");
        assert_eq!(scan.beams.len(), 36);
        assert_eq!(a.implausible_samples, 1);
        // A corrupt sample a little ahead (25° among 10° steps) is replaced by the next.
        a.push(sample(10.0, 1000.0), 0.203);
        a.push(sample(35.0, 1000.0), 0.206);
        a.push(sample(20.0, 1000.0), 0.209);
        for i in 3..36 {
            a.push(sample(10.0 * i as f64, 1000.0), 0.2 + 0.003 * i as f64);
        }
        let scan = a.push(sample(0.0, 1000.0), 0.3).expect("the turn goes on");
        assert_eq!(scan.beams.len(), 36);
        assert_eq!(scan.beams[2].angle_rad, (-20f64).to_radians() as f32);
        assert_eq!(a.implausible_samples, 2);
        // A real jump (three implausible samples in a row) restarts the assembly.
        for k in 0..3 {
            a.push(sample(200.0 + k as f64, 1000.0), 0.21);
        }
        assert_eq!(a.implausible_samples, 5);
        assert_eq!(a.dropped_turns, 1, "the turn in progress was lost");
        assert!(a.push(sample(205.0, 1000.0), 0.22).is_none());
        // Scattered garbage angles never add up to a jump.
        for (k, deg) in [100.0, 300.0, 20.0, 250.0, 150.0].into_iter().enumerate() {
            assert!(
                a.push(sample(deg, 1000.0), 0.23 + 0.001 * k as f64)
                    .is_none()
            );
        }
        assert_eq!(a.dropped_turns, 1);
        assert!(
            a.push(sample(207.0, 1000.0), 0.24).is_none(),
            "205 still the reference"
        );
        assert_eq!(a.implausible_samples, 10);
    }

    #[test]
    fn mount_yaw_and_bad_turns() {
        let mut a = TurnAssembler::new(FRAC_PI_2, 30, 0.5);
        turn(&mut a, 36, 0.0, 0.1);
        turn(&mut a, 36, 0.1, 0.1);
        // The next turn is short (the lidar skipped most of it): its wrap ends the last.
        let scan = turn(&mut a, 18, 0.2, 0.1).pop().expect("the turn from 0.1");
        assert!((scan.beams[0].angle_rad as f64 - FRAC_PI_2).abs() < 1e-6);
        assert!(scan.beams[9].angle_rad.abs() < 1e-6);
        assert!(
            a.push(sample(0.0, 1.0), 0.3).is_none(),
            "18 beams: too short"
        );
        // Then a turn that stalls for 2 s.
        for i in 1..36 {
            assert!(
                a.push(sample(10.0 * i as f64, 1.0), 0.3 + 0.002 * i as f64)
                    .is_none()
            );
        }
        assert!(a.push(sample(0.0, 1.0), 2.3).is_none(), "2 s: too long");
        assert_eq!(a.dropped_turns, 2);
    }
}
