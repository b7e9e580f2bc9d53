//! CARMEN logs whose timestamps were written with too few digits: published corrected
//! logs print `%g` (6 significant digits), so an absolute stamp such as `1.13486e+09`
//! steps by 10,000 s and hundreds of records share one stamp. Sorting or interpolating
//! by such stamps loses the scans; here every record keeps its place in file order and
//! gets a derived time.
//!
//! Detection, stream by stream (laser lines, ODOM lines): a stream is quantised when
//! at least [`QUANTISED_SHARE`] of its records repeat the stamp of the record before
//! them in that stream and its stamps are coarse: the median step between its distinct
//! stamps is at most twice their median quantum (the largest power of ten dividing
//! each). Stamps below the largest before them (CARMEN writes 0 for some) count as
//! that largest, here and below. A real sensor stamped to the millisecond repeats a stamp when messages arrive
//! together (the Intel lab's ODOM lines: 16 %), but there distinct stamps are 0.1-0.2 s
//! apart on a 10 ms quantum.
//!
//! Derived times: one stream is the clock, the other's records are placed evenly, in
//! file order, between the clock records around them (beyond its ends, at the clock's
//! median step). The clock is a stream whose stamps are fine (kept, steps back placed
//! between their neighbours as [`retime_backward`] does); with both quantised it is the
//! ODOM lines (the robot's odometry between scans; the laser lines when there are
//! none), their times spread between the stamps: a run of equal stamps that lies
//! between two changes of stamp spans exactly one step, so its records are spread
//! evenly over it, and the partial runs at either end take the mean spacing of those.
//! A log that changes stamp fewer than twice gives no spacing to measure: its clock
//! records are then [`NOMINAL_ODOMETRY_PERIOD_S`] (or [`NOMINAL_LASER_PERIOD_S`])
//! apart.

use super::carmen::CarmenLog;
use super::retime::{median, place_between, retime_backward, running_max, spread_quantised};

/// Share of a stream's records repeating the stamp before them from which it counts as
/// quantised (with coarse stamps, see the module doc).
pub const QUANTISED_SHARE: f64 = 0.1;

/// The time between ODOM lines assumed when quantised stamps cannot measure it, s:
/// CARMEN's base drivers report odometry at 10 Hz (a Pioneer's 100 ms cycle).
pub const NOMINAL_ODOMETRY_PERIOD_S: f64 = 0.1;

/// The time between laser lines assumed when quantised stamps cannot measure it and
/// there are no ODOM lines, s: a SICK LMS on CARMEN's 38,400 baud link, 5 Hz.
pub const NOMINAL_LASER_PERIOD_S: f64 = 0.2;

/// One stream's stamps, as [`derive_quantised_times`] judged them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StreamStamps {
    /// Records in the stream.
    pub records: usize,
    /// Records repeating the stamp of the one before them in the stream.
    pub repeated: usize,
    /// Distinct stamps.
    pub distinct: usize,
    /// Whether the stream counts as quantised (its times were derived).
    pub quantised: bool,
}

/// How the clock stream's times were found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ClockTimes {
    /// Its own (fine) stamps; `steps_back` records stamped before one earlier in the
    /// file were placed between their neighbours: `zeros` stamped 0, the others by up
    /// to `largest_step_s`.
    Stamps {
        /// Records re-timed.
        steps_back: usize,
        /// Of those, the records stamped 0.
        zeros: usize,
        /// The largest step back of a record not stamped 0, s.
        largest_step_s: f64,
    },
    /// Spread between the changes of stamp, `mean_period_s` apart on average.
    Measured {
        /// The mean time between clock records, s.
        mean_period_s: f64,
    },
    /// The stamps change fewer than twice: the nominal rate.
    Nominal {
        /// The time between clock records, s.
        period_s: f64,
    },
}

/// What [`derive_quantised_times`] found and did.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantisedTimes {
    /// The laser lines' stamps.
    pub lasers: StreamStamps,
    /// The ODOM lines' stamps.
    pub odometry: StreamStamps,
    /// Whether the ODOM lines are the clock (else the laser lines).
    pub odometry_is_clock: bool,
    /// How the clock's times were found.
    pub clock: ClockTimes,
}

impl std::fmt::Display for QuantisedTimes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let judged = |s: &StreamStamps, what: &str| {
            format!(
                "{} of {} {what} repeat the stamp before them ({} distinct)",
                s.repeated, s.records, s.distinct
            )
        };
        let (clock, other) = match self.odometry_is_clock {
            true => ("ODOM lines", "laser lines"),
            false => ("laser lines", "ODOM lines"),
        };
        let how = match self.clock {
            ClockTimes::Stamps { steps_back: 0, .. } => format!("the {clock} keep their stamps"),
            ClockTimes::Stamps {
                steps_back,
                zeros,
                largest_step_s,
            } => format!(
                "the {clock} keep their stamps ({steps_back} stamped earlier than one before them, {zeros} of them stamped 0, the others by up to {largest_step_s:.3} s, placed between their neighbours)"
            ),
            ClockTimes::Measured { mean_period_s } => format!(
                "the {clock} spread between the changes of stamp ({mean_period_s:.3} s apart on average)"
            ),
            ClockTimes::Nominal { period_s } => format!(
                "the {clock} {period_s} s apart (the nominal rate: the stamps change fewer than twice, too coarse to measure one)"
            ),
        };
        write!(
            f,
            "timestamps quantised ({}; {}): every record kept in file order, {how}, the {other} placed between the {clock} around them",
            judged(&self.lasers, "laser lines"),
            judged(&self.odometry, "ODOM lines"),
        )
    }
}

/// How a stream's stamps look: counts, and whether they are quantised.
fn judge(stamps: &[f64]) -> StreamStamps {
    let records = stamps.len();
    let levels = running_max(stamps);
    let repeated = levels.windows(2).filter(|w| w[1] == w[0]).count();
    let mut distinct = levels;
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let gap = median(distinct.windows(2).map(|w| w[1] - w[0]).collect());
    let quantum = median(stamps.iter().map(|&t| quantum_of(t)).collect()).unwrap_or(0.0);
    let quantised = records >= 2
        && (repeated as f64) >= QUANTISED_SHARE * (records - 1) as f64
        && !gap.is_some_and(|g| g > 2.0 * quantum);
    StreamStamps {
        records,
        repeated,
        distinct: distinct.len(),
        quantised,
    }
}

/// Detects quantised stamps and, when found, replaces the times of the quantised
/// streams, and the clock's, by derived ones (file order kept; see the module doc);
/// `None` when the stamps are fine (nothing changed).
pub fn derive_quantised_times(log: &mut CarmenLog) -> Option<QuantisedTimes> {
    let laser_t: Vec<f64> = log.lasers.iter().map(|l| l.time_s).collect();
    let odom_t: Vec<f64> = log.odometry.iter().map(|o| o.time_s).collect();
    let (lasers, odometry) = (judge(&laser_t), judge(&odom_t));
    if !lasers.quantised && !odometry.quantised {
        return None;
    }
    // A fine stream is the clock; with both quantised, the robot's odometry.
    let odometry_is_clock = if !odometry.quantised && odometry.records >= 2 {
        true
    } else if !lasers.quantised && lasers.records >= 2 {
        false
    } else {
        odometry.records >= 2
    };
    let (clock_t, clock_lines, other_lines, nominal) = match odometry_is_clock {
        true => (
            odom_t,
            log.odometry.iter().map(|o| o.line).collect::<Vec<_>>(),
            log.lasers.iter().map(|l| l.line).collect::<Vec<_>>(),
            NOMINAL_ODOMETRY_PERIOD_S,
        ),
        false => (
            laser_t,
            log.lasers.iter().map(|l| l.line).collect(),
            log.odometry.iter().map(|o| o.line).collect(),
            NOMINAL_LASER_PERIOD_S,
        ),
    };
    let clock_fine = !(if odometry_is_clock {
        &odometry
    } else {
        &lasers
    })
    .quantised;
    let (clock_times, clock) = match clock_fine {
        true => {
            // A zero stamp is no time at all: said apart from the real steps back.
            let before = running_max(&clock_t);
            let stepped_back = (1..clock_t.len()).filter(|&i| clock_t[i] < before[i - 1]);
            let zeros = stepped_back.clone().filter(|&i| clock_t[i] == 0.0).count();
            let largest_step_s = (stepped_back.filter(|&i| clock_t[i] != 0.0))
                .map(|i| before[i - 1] - clock_t[i])
                .fold(0.0, f64::max);
            let mut t = clock_t;
            let (steps_back, _) = retime_backward(&mut t);
            let how = ClockTimes::Stamps {
                steps_back,
                zeros,
                largest_step_s,
            };
            (t, how)
        }
        false => match spread_quantised(&clock_t, nominal) {
            (t, Some(mean_period_s)) => (t, ClockTimes::Measured { mean_period_s }),
            (t, None) => (t, ClockTimes::Nominal { period_s: nominal }),
        },
    };
    let other_nominal = match odometry_is_clock {
        true => NOMINAL_LASER_PERIOD_S,
        false => NOMINAL_ODOMETRY_PERIOD_S,
    };
    let other_times = place_between(&clock_lines, &clock_times, &other_lines, other_nominal);
    let (laser_times, odom_times) = match odometry_is_clock {
        true => (other_times, clock_times),
        false => (clock_times, other_times),
    };
    for (l, t) in log.lasers.iter_mut().zip(laser_times) {
        l.time_s = t;
    }
    for (o, t) in log.odometry.iter_mut().zip(odom_times) {
        o.time_s = t;
    }
    Some(QuantisedTimes {
        lasers,
        odometry,
        odometry_is_clock,
        clock,
    })
}

/// The largest power of ten (from 1 µs to 1e12 s) that divides `t` (to 1e-12 of it,
/// the precision of a parsed stamp): the step of a stamp printed with few significant
/// digits.
fn quantum_of(t: f64) -> f64 {
    let mut q = 1e-6;
    for k in -5..=12 {
        let next = 10f64.powi(k);
        let r = (t / next).round() * next;
        if (r - t).abs() > 1e-12 * t.abs().max(1.0) {
            break;
        }
        q = next;
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::carmen::parse_carmen;

    fn flaser(t: &str) -> String {
        format!("FLASER 3 1.0 1.0 1.0 0 0 0 0 0 0 {t} pippo {t}\n")
    }

    fn odom(t: &str) -> String {
        format!("ODOM 0 0 0 0 0 0 {t} pippo {t}\n")
    }

    fn times(log: &CarmenLog) -> (Vec<f64>, Vec<f64>) {
        (
            log.lasers.iter().map(|l| l.time_s).collect(),
            log.odometry.iter().map(|o| o.time_s).collect(),
        )
    }

    fn close(got: &[f64], want: &[f64]) -> bool {
        got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() < 1e-4)
    }

    #[test]
    fn quantised_odometry_is_spread_between_changes_of_stamp_and_lasers_placed_between() {
        // ODOM lines on stamps 10, 20, 30 s (two of them a whole step), a zero stamp
        // among them, and a scan after every second ODOM line.
        let stamps = ["10", "10", "20", "20", "0", "20", "20", "30", "30", "30"];
        let mut text = String::new();
        for (i, t) in stamps.iter().enumerate() {
            text += &odom(t);
            if i % 2 == 1 {
                text += &flaser("10");
            }
        }
        let mut log = parse_carmen(&text, "q.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert!(q.lasers.quantised && q.odometry.quantised && q.odometry_is_clock);
        // The zero counts as on the stamp before it: three distinct stamps.
        assert_eq!((q.odometry.records, q.odometry.distinct), (10, 3));
        // The run on 20 s (the zero counts as 20) spans 20-30 s: 5 lines, 2 s apart;
        // the partial runs take that spacing, ending at 20 s and starting at 30 s.
        assert_eq!(q.clock, ClockTimes::Measured { mean_period_s: 2.0 });
        let (lasers, odometry) = times(&log);
        let want = [16.0, 18.0, 20.0, 22.0, 24.0, 26.0, 28.0, 30.0, 32.0, 34.0];
        assert!(close(&odometry, &want), "{odometry:?}");
        // A scan sits halfway between the ODOM lines before and after it; the last,
        // after every ODOM line, one clock step on.
        assert!(
            close(&lasers, &[19.0, 23.0, 27.0, 31.0, 36.0]),
            "{lasers:?}"
        );
        let shown = q.to_string();
        assert!(shown.contains("2.000 s apart on average"), "{shown}");
    }

    #[test]
    fn stamps_changing_fewer_than_twice_take_the_nominal_rate() {
        // Every stamp equal (as `%g` prints a 40 s log at 1.13486e+09).
        let mut text = String::new();
        for _ in 0..3 {
            text += &odom("1.13486e+09");
            text += &odom("1.13486e+09");
            text += &flaser("1.13486e+09");
        }
        let mut log = parse_carmen(&text, "equal.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert_eq!(
            q.clock,
            ClockTimes::Nominal {
                period_s: NOMINAL_ODOMETRY_PERIOD_S
            }
        );
        let (lasers, odometry) = times(&log);
        let p = NOMINAL_ODOMETRY_PERIOD_S;
        let rel: Vec<f64> = odometry.iter().map(|t| (t - 1.13486e9) / p).collect();
        assert!(close(&rel, &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]), "{rel:?}");
        let rel: Vec<f64> = lasers.iter().map(|t| (t - 1.13486e9) / p).collect();
        assert!(close(&rel, &[1.5, 3.5, 6.0]), "{rel:?}");
        // One change of stamp: the records after it start at the new stamp.
        let text: String = ["5", "5", "5", "6", "6"]
            .iter()
            .map(|t| flaser(t))
            .collect();
        let mut log = parse_carmen(&text, "one.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert!(!q.odometry_is_clock);
        let p = NOMINAL_LASER_PERIOD_S;
        let want: Vec<f64> = (0..5).map(|i| 6.0 + (i as f64 - 3.0) * p).collect();
        assert!(close(&times(&log).0, &want), "{:?}", times(&log).0);
    }

    #[test]
    fn quantised_lasers_take_their_times_from_fine_odometry() {
        // The laser lines' stamps rounded to 1e9, the ODOM lines' fine (to the
        // microsecond; one of them 0, as CARMEN writes after a scan).
        let mut text = String::new();
        for i in 0..8 {
            let t = format!("{:.6}", 0.2 * i as f64 + 3.000246);
            text += &odom(if i == 5 { "0" } else { &t });
            if i % 2 == 0 {
                text += &flaser("1e+09");
            }
        }
        let mut log = parse_carmen(&text, "lasers.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert!(q.lasers.quantised && !q.odometry.quantised && q.odometry_is_clock);
        assert!(
            q.clock
                == ClockTimes::Stamps {
                    steps_back: 1,
                    zeros: 1,
                    largest_step_s: 0.0
                },
            "{q:?}"
        );
        assert!(q.to_string().contains("1 of them stamped 0"), "{q}");
        let (lasers, odometry) = times(&log);
        // The zero-stamped line is placed between its neighbours.
        assert!((odometry[5] - 4.000246).abs() < 1e-9, "{odometry:?}");
        let want = [3.1, 3.5, 3.9, 4.3].map(|t| t + 0.000246);
        assert!(close(&lasers, &want), "{lasers:?}");
        assert!(derive_backward_times_is_a_no_op(&mut log));
    }

    fn derive_backward_times_is_a_no_op(log: &mut CarmenLog) -> bool {
        crate::replay::carmen_times::derive_backward_times(log).is_none()
    }

    #[test]
    fn a_laser_and_its_odometry_sharing_fine_stamps_are_left_alone() {
        // As in the Intel lab log: each FLASER has an ODOM line of the same stamp, and
        // ODOM lines arriving together share one.
        let mut text = String::new();
        for i in 0..10 {
            let t = format!("{:.6}", 0.2 * i as f64 + 0.000246);
            text += &flaser(&t);
            text += &odom(&t);
            text += &odom(&t);
        }
        let mut log = parse_carmen(&text, "pairs.log").unwrap();
        let before = log.clone();
        assert!(derive_quantised_times(&mut log).is_none());
        assert_eq!(log, before);
    }

    #[test]
    fn fine_stamps_are_left_alone() {
        let text: String = (0..10)
            .map(|i| flaser(&format!("{:.6}", 0.1 * i as f64)))
            .collect();
        let mut log = parse_carmen(&text, "f.log").unwrap();
        let before = log.clone();
        assert!(derive_quantised_times(&mut log).is_none());
        assert_eq!(log, before);
        assert_eq!(quantum_of(0.25), 0.01);
        assert_eq!(quantum_of(7.0), 1.0);
    }
}
