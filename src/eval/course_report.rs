//! The report of the course A* suite (`course_suite.rs`): per-pair verdicts, per-map
//! pass/fail, and call-time statistics, printed like the course's `astar_test`.
//!
//! Statistics over a map's calls, separately for calls that returned a path and calls
//! that did not, as the course reports them: min, mean `m = sum t / n`, max, median (the
//! middle value, or the mean of the middle two), and the population standard deviation
//! `sqrt(sum (t - m)^2 / n)` (boost's `variance` accumulator, which the course used).
//! `Display` prints the course's lines (`STARTING:`, `Correctly found path ...`,
//! `PASSED!`, the timing blocks, `COMPLETE!`), each pair followed by its median time and
//! either the expansions and waypoint count or the reason for no path.

use std::fmt;

use super::course_suite::PosePair;
use crate::mapping::map_file::format_cpp_double;
use crate::planning::astar::NoPathReason;

/// The outcome of one pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairOutcome {
    /// The pair.
    pub pair: PosePair,
    /// More than one pose and the last in the goal's cell.
    pub found: bool,
    /// Every pose clear of occupied cells within the judge radius (false when not found).
    pub valid: bool,
    /// The course's verdict.
    pub correct: bool,
    /// Why the planner gave no path, when it gave none.
    pub no_path: Option<NoPathReason>,
    /// Cells expanded (0 without a path).
    pub expanded: usize,
    /// Number of simplified waypoints (0 without a path).
    pub waypoints: usize,
    /// Duration of each timed call, µs.
    pub times_us: Vec<f64>,
}

/// The results of one map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapReport {
    /// The course's test name (`test_empty_grid`, ...).
    pub name: String,
    /// Every pair, in file order.
    pub pairs: Vec<PairOutcome>,
}

impl MapReport {
    /// True when every pair is correct.
    pub fn passed(&self) -> bool {
        self.pairs.iter().all(|p| p.correct)
    }

    /// Times of the calls that returned a path (`found == true`), or of those that did not.
    pub fn times_us(&self, found: bool) -> Vec<f64> {
        self.pairs
            .iter()
            .filter(|p| p.found == found)
            .flat_map(|p| p.times_us.iter().copied())
            .collect()
    }
}

/// Summary statistics of call times, µs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimingStats {
    /// Number of calls.
    pub count: usize,
    /// Fastest.
    pub min: f64,
    /// Mean.
    pub mean: f64,
    /// Slowest.
    pub max: f64,
    /// Median (mean of the middle two for an even count).
    pub median: f64,
    /// Population standard deviation.
    pub std: f64,
}

impl TimingStats {
    /// The statistics of `times`, `None` when empty.
    pub fn of(times: &[f64]) -> Option<Self> {
        if times.is_empty() {
            return None;
        }
        let mut s = times.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let mean = s.iter().sum::<f64>() / n as f64;
        let var = s.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n as f64;
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        Some(Self {
            count: n,
            min: s[0],
            mean,
            max: s[n - 1],
            median,
            std: var.sqrt(),
        })
    }
}

/// The whole suite's results; `Display` prints them like the course's `astar_test`.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteReport {
    /// One report per map, in suite order.
    pub maps: Vec<MapReport>,
}

impl SuiteReport {
    /// True when every map passed.
    pub fn passed(&self) -> bool {
        self.maps.iter().all(MapReport::passed)
    }

    /// The query with the largest median call time (ties: the first in suite order), and
    /// the slowest single call of the suite; `None` when no call was timed.
    pub fn slowest(&self) -> Option<SlowestQuery> {
        let mut best: Option<SlowestQuery> = None;
        let mut max_call_us = 0.0f64;
        for m in &self.maps {
            for o in &m.pairs {
                let Some(t) = TimingStats::of(&o.times_us) else {
                    continue;
                };
                max_call_us = max_call_us.max(t.max);
                if best.as_ref().is_none_or(|b| t.median > b.median_us) {
                    best = Some(SlowestQuery {
                        map: m.name.clone(),
                        pair: o.pair,
                        found: o.found,
                        median_us: t.median,
                        calls: t.count,
                        max_call_us: 0.0,
                    });
                }
            }
        }
        best.map(|b| SlowestQuery { max_call_us, ..b })
    }
}

/// The slowest query of a suite run ([`SuiteReport::slowest`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SlowestQuery {
    /// The map's test name.
    pub map: String,
    /// The pair.
    pub pair: PosePair,
    /// Whether it returned a path.
    pub found: bool,
    /// Its median call time, µs.
    pub median_us: f64,
    /// Its number of timed calls.
    pub calls: usize,
    /// The slowest single call of the whole suite (any query), µs: with few repeats one
    /// preempted call shows here, not in the medians.
    pub max_call_us: f64,
}

impl fmt::Display for SlowestQuery {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Slowest query: {} {} -> {} ({}): median {:.1} us over {} calls; slowest single call of the suite {:.1} us",
            self.map,
            CoursePose(self.pair.start),
            CoursePose(self.pair.goal),
            if self.found { "path" } else { "no path" },
            self.median_us,
            self.calls,
            self.max_call_us
        )
    }
}

/// A pose as the course prints it: `(x,y,0)`.
struct CoursePose((f64, f64));

impl fmt::Display for CoursePose {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "({},{},0)",
            format_cpp_double(self.0.0),
            format_cpp_double(self.0.1)
        )
    }
}

impl fmt::Display for SuiteReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for m in &self.maps {
            writeln!(f, "\nSTARTING: {}", m.name)?;
            for o in &m.pairs {
                let verdict = match (o.found, o.valid, o.pair.should_exist) {
                    (true, true, true) => "Correctly found path",
                    (true, true, false) => "Incorrectly found valid path",
                    (true, false, _) => "Incorrectly found unsafe path",
                    (false, _, true) => "Incorrectly found no path",
                    (false, _, false) => "Correctly found no path",
                };
                let (s, g) = (CoursePose(o.pair.start), CoursePose(o.pair.goal));
                write!(f, "{verdict} between start and goal: {s} -> {g}")?;
                if o.found && !o.valid && o.pair.should_exist {
                    write!(f, " Too close to obstacle!")?;
                }
                let t = TimingStats::of(&o.times_us).map_or(0.0, |t| t.median);
                match o.no_path {
                    Some(r) => writeln!(f, "  [{t:.1} us; {r}]")?,
                    None => writeln!(
                        f,
                        "  [{t:.1} us; {} expanded, {} waypoints]",
                        o.expanded, o.waypoints
                    )?,
                }
            }
            writeln!(
                f,
                "{} {}",
                if m.passed() { "PASSED!" } else { "FAILED!" },
                m.name
            )?;
        }
        for (found, title) in [(true, "successful"), (false, "failed")] {
            writeln!(f, "\nTiming information for {title} planning attempts:")?;
            for m in &self.maps {
                if let Some(t) = TimingStats::of(&m.times_us(found)) {
                    writeln!(f, "{} :: (us)", m.name)?;
                    writeln!(
                        f,
                        "\tMin :    {:.1}\n\tMean:    {:.1}\n\tMax:     {:.1}",
                        t.min, t.mean, t.max
                    )?;
                    writeln!(f, "\tMedian:  {:.1}\n\tStd dev: {:.1}", t.median, t.std)?;
                }
            }
        }
        if let Some(s) = self.slowest() {
            writeln!(f, "\n{s}")?;
        }
        let passed = self.maps.iter().filter(|m| m.passed()).count();
        let total = self.maps.len();
        if passed == total {
            writeln!(f, "\n\nCOMPLETE! All {total} were passed! Good job!")
        } else {
            writeln!(
                f,
                "\n\nINCOMPLETE: Passed {passed} of {total} tests. Keep debugging and testing!"
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_stats_are_exact() {
        let t = TimingStats::of(&[4.0, 1.0, 3.0, 2.0]).unwrap();
        assert_eq!(
            (t.count, t.min, t.max, t.mean, t.median),
            (4, 1.0, 4.0, 2.5, 2.5)
        );
        assert_eq!(t.std, 1.25f64.sqrt());
        assert_eq!(TimingStats::of(&[]), None);
    }

    #[test]
    fn slowest_is_by_median_and_max_is_of_any_call() {
        let pair = |x| PosePair {
            start: (x, 0.0),
            goal: (0.0, 1.0),
            should_exist: true,
        };
        let outcome = |x, times_us: Vec<f64>| PairOutcome {
            pair: pair(x),
            found: true,
            valid: true,
            correct: true,
            no_path: None,
            expanded: 1,
            waypoints: 2,
            times_us,
        };
        let report = SuiteReport {
            maps: vec![
                MapReport {
                    name: "a".into(),
                    // One preempted call: the largest max, but not the largest median.
                    pairs: vec![outcome(1.0, vec![5.0, 900.0, 5.0])],
                },
                MapReport {
                    name: "b".into(),
                    pairs: vec![outcome(2.0, vec![40.0, 50.0, 60.0]), outcome(3.0, vec![])],
                },
            ],
        };
        let s = report.slowest().unwrap();
        assert_eq!(
            (s.map.as_str(), s.pair, s.median_us),
            ("b", pair(2.0), 50.0)
        );
        assert_eq!((s.calls, s.max_call_us), (3, 900.0));
        assert!(report.to_string().contains(
            "Slowest query: b (2,0,0) -> (0,1,0) (path): median 50.0 us over 3 calls; \
             slowest single call of the suite 900.0 us"
        ));
        assert_eq!(SuiteReport { maps: vec![] }.slowest(), None);
    }
}
