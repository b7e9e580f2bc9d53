//! CARMEN logs whose timestamps were written with too few digits: published corrected
//! logs print `%g` (6 significant digits), so an absolute stamp such as `1.13486e+09`
//! steps by 10,000 s and hundreds of scans share one stamp. Sorting or interpolating by
//! such stamps loses the scans; here every record keeps its place in file order and
//! gets a derived time.
//!
//! Detection: in file order (lasers and ODOM lines together), at least
//! [`QUANTISED_SHARE`] of the records repeat the stamp of the record before them, and
//! the stamps are coarse: the median step between distinct stamps is at most twice the
//! stamps' median quantum (the largest power of ten dividing each). A laser line and
//! the ODOM line logged with it share a stamp in fine logs too (a fifth of the Intel
//! lab's records do), but there distinct stamps are 0.1-0.2 s apart on a 1 µs quantum.
//! Derived
//! times: the records of a run of equal stamps `t_k` are spread evenly over `[t_k,
//! t_{k+1})`, up to the next distinct stamp; the last run is spread at the mean spacing
//! of the runs before it, or, when it is the only one, over the stamp's own quantum
//! (the largest power of ten that divides it: `1.13486e+09` stands for 10,000 s).

use super::carmen::CarmenLog;
use super::retime::retime_backward;

/// Share of records repeating the stamp before them from which a log counts as
/// quantised (a real 10-40 Hz log stamped to the microsecond repeats almost none).
pub const QUANTISED_SHARE: f64 = 0.1;

/// What [`derive_quantised_times`] found and did.
#[derive(Clone, Debug, PartialEq)]
pub struct QuantisedTimes {
    /// Records (laser and ODOM lines) in the log.
    pub records: usize,
    /// Records that repeated the stamp before them.
    pub repeated: usize,
    /// Distinct stamps.
    pub distinct: usize,
}

impl std::fmt::Display for QuantisedTimes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "timestamps quantised ({} of {} records repeat the stamp before them, {} distinct stamps): record times derived from the file order between stamps",
            self.repeated, self.records, self.distinct
        )
    }
}

/// Detects quantised stamps and, when found, replaces every record's time by a
/// derived one (file order kept); `None` when the stamps are fine (nothing changed).
pub fn derive_quantised_times(log: &mut CarmenLog) -> Option<QuantisedTimes> {
    // (line, time) of every record in file order.
    let mut order: Vec<(usize, f64)> = (log.lasers.iter().map(|l| (l.line, l.time_s)))
        .chain(log.odometry.iter().map(|o| (o.line, o.time_s)))
        .collect();
    order.sort_by_key(|&(line, _)| line);
    let records = order.len();
    let repeated = order.windows(2).filter(|w| w[1].1 == w[0].1).count();
    if records < 2 || (repeated as f64) < QUANTISED_SHARE * (records - 1) as f64 {
        return None;
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied()
    };
    let mut distinct: Vec<f64> = order.iter().map(|&(_, t)| t).collect();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    let gap = median(distinct.windows(2).map(|w| w[1] - w[0]).collect());
    let quantum = median(order.iter().map(|&(_, t)| quantum_of(t)).collect()).unwrap_or(0.0);
    if gap.is_some_and(|g| g > 2.0 * quantum) {
        return None;
    }
    // Runs of equal stamps: (first index, length, stamp).
    let mut runs: Vec<(usize, usize, f64)> = Vec::new();
    for (i, &(_, t)) in order.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == t => r.1 += 1,
            _ => runs.push((i, 1, t)),
        }
    }
    let mut derived = vec![0.0; records];
    let (mut spacing_sum, mut spaced) = (0.0, 0usize);
    for k in 0..runs.len() {
        let (first, n, t) = runs[k];
        let step = match runs.get(k + 1) {
            Some(&(_, _, next)) if next > t => {
                let s = (next - t) / n as f64;
                spacing_sum += s * n as f64;
                spaced += n;
                s
            }
            // The last run, or a stamp going backwards: the mean spacing so far.
            _ if spaced > 0 => spacing_sum / spaced as f64,
            _ => quantum_of(t) / n as f64,
        };
        for j in 0..n {
            derived[first + j] = t + j as f64 * step;
        }
    }
    let time_of_line: std::collections::BTreeMap<usize, f64> = order
        .iter()
        .zip(&derived)
        .map(|(&(line, _), &t)| (line, t))
        .collect();
    for l in &mut log.lasers {
        l.time_s = time_of_line[&l.line];
    }
    for o in &mut log.odometry {
        o.time_s = time_of_line[&o.line];
    }
    Some(QuantisedTimes {
        records,
        repeated,
        distinct: runs.len(),
    })
}

/// Records stamped earlier than a record before them in the same stream (laser lines,
/// ODOM lines), found and re-timed by [`derive_backward_times`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BackwardStamps {
    /// Laser lines re-timed.
    pub lasers: usize,
    /// ODOM lines re-timed.
    pub odometry: usize,
    /// The largest step back, s.
    pub largest_step_s: f64,
}

impl std::fmt::Display for BackwardStamps {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} laser and {} ODOM lines are stamped earlier than a line before them (by up to {:.3} s): kept in file order, their times derived between their neighbours",
            self.lasers, self.odometry, self.largest_step_s
        )
    }
}

/// Keeps each stream's records in file order when stamps go backwards (the Intel lab
/// log's laser stamps step back four times, by 0.05-0.9 s, while its poses show the file
/// order is the driven one): a run of `n` records stamped before the latest stamp so far,
/// `t_a`, gets the times `t_a + j (t_b - t_a) / (n + 1)`, `j = 1..n`, up to the next
/// record at or after `t_a`, stamped `t_b` (1 ms apart when there is no room). Equal
/// stamps are left alone (a laser and its ODOM line share one). `None` when no stamp
/// goes back.
pub fn derive_backward_times(log: &mut CarmenLog) -> Option<BackwardStamps> {
    let mut lasers: Vec<f64> = log.lasers.iter().map(|l| l.time_s).collect();
    let mut odometry: Vec<f64> = log.odometry.iter().map(|o| o.time_s).collect();
    let (nl, step_l) = retime_backward(&mut lasers);
    let (no, step_o) = retime_backward(&mut odometry);
    if nl + no == 0 {
        return None;
    }
    for (l, t) in log.lasers.iter_mut().zip(lasers) {
        l.time_s = t;
    }
    for (o, t) in log.odometry.iter_mut().zip(odometry) {
        o.time_s = t;
    }
    Some(BackwardStamps {
        lasers: nl,
        odometry: no,
        largest_step_s: step_l.max(step_o),
    })
}

/// The largest power of ten (from 1 µs to 1e12 s) that divides `t`: the step of a
/// stamp printed with few significant digits.
fn quantum_of(t: f64) -> f64 {
    let mut q = 1e-6;
    for k in -5..=12 {
        let next = 10f64.powi(k);
        let r = (t / next).round() * next;
        if (r - t).abs() > 1e-9 * t.abs().max(1.0) {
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

    #[test]
    fn quantised_stamps_get_increasing_times_in_file_order() {
        // Four scans and an odometry line on one stamp, two on the next.
        let mut text = String::new();
        for _ in 0..4 {
            text += &flaser("1.13486e+09");
        }
        text += "ODOM 0 0 0 0 0 0 1.13486e+09 pippo 1.13486e+09\n";
        text += &flaser("1.13487e+09");
        text += &flaser("1.13487e+09");
        let mut log = parse_carmen(&text, "q.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert_eq!((q.records, q.repeated, q.distinct), (7, 5, 2));
        let t: Vec<f64> = log.lasers.iter().map(|l| l.time_s - 1.13486e9).collect();
        // Five records share [0, 10000): 2000 s apart; the last run keeps that spacing.
        assert_eq!(t, vec![0.0, 2000.0, 4000.0, 6000.0, 10000.0, 12000.0]);
        assert_eq!(log.odometry[0].time_s - 1.13486e9, 8000.0);
    }

    #[test]
    fn a_single_quantised_stamp_is_spread_over_its_quantum() {
        let text: String = (0..4).map(|_| flaser("1.13486e+09")).collect();
        let mut log = parse_carmen(&text, "one.log").unwrap();
        let q = derive_quantised_times(&mut log).expect("quantised");
        assert_eq!(q.distinct, 1);
        let t: Vec<f64> = log.lasers.iter().map(|l| l.time_s - 1.13486e9).collect();
        assert_eq!(t, vec![0.0, 2500.0, 5000.0, 7500.0]);
        assert_eq!(quantum_of(0.25), 0.01);
        assert_eq!(quantum_of(7.0), 1.0);
    }

    #[test]
    fn a_laser_and_its_odometry_sharing_fine_stamps_are_left_alone() {
        // As in the Intel lab log: each FLASER has an ODOM line of the same stamp.
        let mut text = String::new();
        for i in 0..10 {
            let t = format!("{:.6}", 0.2 * i as f64 + 0.000246);
            text += &flaser(&t);
            text += &format!("ODOM 0 0 0 0 0 0 {t} pippo {t}\n");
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
    }

    #[test]
    fn stamps_going_back_keep_file_order_with_times_between_neighbours() {
        let text: String = ["1.0", "2.0", "1.5", "1.2", "3.0", "2.5"]
            .iter()
            .map(|t| flaser(t))
            .collect();
        let mut log = parse_carmen(&text, "back.log").unwrap();
        let b = derive_backward_times(&mut log).expect("stamps go back");
        assert_eq!((b.lasers, b.odometry), (3, 0));
        assert!((b.largest_step_s - 0.8).abs() < 1e-12);
        let t: Vec<f64> = log.lasers.iter().map(|l| l.time_s).collect();
        // 1.5 and 1.2 share (2, 3) in thirds; the last, with nothing after, is 1 ms on.
        let want = [1.0, 2.0, 2.0 + 1.0 / 3.0, 2.0 + 2.0 / 3.0, 3.0, 3.001];
        for (got, want) in t.iter().zip(want) {
            assert!((got - want).abs() < 1e-9, "{t:?}");
        }
        assert!(t.windows(2).all(|w| w[1] > w[0]));
        // Increasing (and equal) stamps are left alone.
        let text: String = ["1.0", "1.0", "2.0"].iter().map(|t| flaser(t)).collect();
        let mut log = parse_carmen(&text, "fine.log").unwrap();
        assert!(derive_backward_times(&mut log).is_none());
    }
}
