//! CARMEN logs whose stamps step back: each stream's records keep their file order,
//! the records stamped before one logged earlier re-timed between their neighbours.

use super::carmen::CarmenLog;
use super::retime::retime_backward;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replay::carmen::parse_carmen;

    fn flaser(t: &str) -> String {
        format!("FLASER 3 1.0 1.0 1.0 0 0 0 0 0 0 {t} pippo {t}\n")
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
