//! Re-timing: a fixed-rate sensor whose messages were stamped on arrival, in bursts
//! ([`retime_bursts`]), records stamped before one logged earlier
//! ([`retime_backward`]), and stamps written with too few digits ([`spread_quantised`],
//! [`place_between`]).
//!
//! Bursts.//!
//! The drive-square log's motion capture runs at 100 Hz, but its TRUE_POSE messages
//! arrive in bursts: gaps of 150-370 ms, then a dozen samples 1.5 ms apart (the robot
//! would be moving at 2.6 m/s between their stamps). Interpolating such a reference at
//! an estimate's time compares the estimate with a pose up to a few tenths of a second
//! old. Olson's passive synchronisation ("A passive solution to the sensor
//! synchronization problem", IROS 2010) bounds a measurement's time by what arrived
//! after it: with samples taken at least `Δ` apart and stamped on arrival at `aⱼ`,
//! sample `i` was taken no later than its own arrival, nor later than `Δ` before the
//! next sample was taken:
//!
//! `tᵢ = min(aᵢ, tᵢ₊₁ - Δ)`, from the last sample backwards (`t_last = a_last`),
//!
//! with `Δ` 1 % under the rate between the least-delayed arrivals of the first and
//! last `window` samples. A dropped sample only widens a gap, which the bound allows. The
//! result keeps the smallest delay of each burst (a constant latency stays), so the
//! stamps become evenly spaced where the arrivals bunched up.

use crate::geometry::StampedPose;

/// Spacing of re-timed records with no room before the next stamp, s.
const NO_ROOM_STEP_S: f64 = 1e-3;

/// Keeps a stream's records in file order when stamps go back: a run of `n` times
/// before the latest so far, `t_a`, becomes `t_a + j (t_b - t_a) / (n + 1)`, `j = 1..n`,
/// up to the next time at or after `t_a`, `t_b` ([`NO_ROOM_STEP_S`] apart when there is
/// no room); equal times are left alone. Returns (times re-timed, largest step back, s).
pub fn retime_backward(times: &mut [f64]) -> (usize, f64) {
    let (mut count, mut largest) = (0usize, 0.0f64);
    let mut i = 1;
    while i < times.len() {
        let latest = times[i - 1];
        if times[i] >= latest || times[i].is_nan() {
            i += 1;
            continue;
        }
        // The run of records before `latest`, and the next one at or after it.
        let start = i;
        while i < times.len() && times[i] < latest {
            largest = largest.max(latest - times[i]);
            i += 1;
        }
        let n = i - start;
        let step = match times.get(i) {
            Some(&next) if next > latest => (next - latest) / (n + 1) as f64,
            _ => NO_ROOM_STEP_S,
        };
        for j in 0..n {
            times[start + j] = latest + (j + 1) as f64 * step;
        }
        count += n;
        // A record equal to `latest` right after the run now lies before the run's
        // last time; the next pass sees it as stamped back and moves it on.
    }
    (count, largest)
}

/// Re-stamps `track` (sorted by time) as described in the module doc; `window` samples
/// at each end give the rate. Tracks of fewer than 3 samples are left alone.
pub fn retime_bursts(track: &mut [StampedPose], window: usize) {
    let n = track.len();
    if n < 3 {
        return;
    }
    let arrivals: Vec<f64> = track.iter().map(|p| p.t).collect();
    let rough = (arrivals[n - 1] - arrivals[0]) / (n - 1) as f64;
    if !(rough > 0.0) {
        return;
    }
    // The first and last arrivals may be late by different amounts: take the period
    // between the least-delayed arrivals of the first and last windows instead.
    let least = |range: std::ops::Range<usize>| {
        range
            .min_by(|&a, &b| {
                (arrivals[a] - a as f64 * rough).total_cmp(&(arrivals[b] - b as f64 * rough))
            })
            .unwrap_or(0)
    };
    let w = window.clamp(1, n / 2);
    let (j1, j2) = (least(0..w), least(n - w..n));
    let period = if j2 > j1 {
        (arrivals[j2] - arrivals[j1]) / (j2 - j1) as f64
    } else {
        rough
    };
    // 1 % under: with a step longer than the sensor's true one the backward chain
    // would push every earlier sample back, a little more at each; shorter, it meets
    // the next least-delayed arrival and resets there.
    let period = 0.99 * period;
    if !(period > 0.0) {
        return;
    }
    // Backwards: each sample was taken at the latest time its own arrival and the next
    // sample's time allow.
    for i in (0..n - 1).rev() {
        track[i].t = arrivals[i].min(track[i + 1].t - period);
    }
}

/// Each stamp raised to the largest before it: a record stamped below one logged
/// earlier (CARMEN writes 0 for some) counts as on that one's stamp.
pub fn running_max(stamps: &[f64]) -> Vec<f64> {
    let mut level = f64::NEG_INFINITY;
    (stamps.iter())
        .map(|&t| {
            level = level.max(t);
            level
        })
        .collect()
}

/// The median of `v` (the upper one of an even count); `None` when empty.
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}

/// Times for quantised `stamps` in file order: a run of equal stamps (stamps below the
/// largest so far counting as it) that lies between two changes of stamp spans exactly
/// one step, so its records are spread evenly over it; the partial runs at either end
/// take the mean spacing of those. Returns the times and that mean spacing, s; with
/// fewer than two changes there is none to measure, and the records are `nominal_s`
/// apart (ending at the second stamp's start when there is one), `None`.
pub fn spread_quantised(stamps: &[f64], nominal_s: f64) -> (Vec<f64>, Option<f64>) {
    // Runs of equal levels: (first index, length, level).
    let mut runs: Vec<(usize, usize, f64)> = Vec::new();
    for (i, level) in running_max(stamps).into_iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == level => r.1 += 1,
            _ => runs.push((i, 1, level)),
        }
    }
    let mut times = vec![0.0; stamps.len()];
    if runs.len() < 3 {
        let base = match runs.as_slice() {
            [first, second] => second.2 - first.1 as f64 * nominal_s,
            [only] => only.2,
            _ => 0.0,
        };
        for (i, t) in times.iter_mut().enumerate() {
            *t = base + i as f64 * nominal_s;
        }
        return (times, None);
    }
    let last = runs.len() - 1;
    let inner: usize = runs[1..last].iter().map(|r| r.1).sum();
    let mean = (runs[last].2 - runs[1].2) / inner as f64;
    for (k, &(first, n, level)) in runs.iter().enumerate() {
        for j in 0..n {
            times[first + j] = match k {
                0 => runs[1].2 - (n - j) as f64 * mean,
                _ if k == last => level + j as f64 * mean,
                _ => level + j as f64 * (runs[k + 1].2 - level) / n as f64,
            };
        }
    }
    (times, Some(mean))
}

/// Times for the records at `lines` (file order) placed between a clock's records (at
/// `clock_lines`, times `clock_times` non-decreasing): the `n` records between two
/// clock records evenly, `1/(n+1)` of the way apart; those before the first or after the
/// last at the clock's median step (`fallback_s` with fewer than two clock records).
pub fn place_between(
    clock_lines: &[usize],
    clock_times: &[f64],
    lines: &[usize],
    fallback_s: f64,
) -> Vec<f64> {
    let step = median(
        (clock_times.windows(2))
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect(),
    )
    .unwrap_or(fallback_s);
    // The index of the clock record after each record.
    let after: Vec<usize> = (lines.iter())
        .map(|&l| clock_lines.partition_point(|&c| c < l))
        .collect();
    let mut times = Vec::with_capacity(lines.len());
    let mut i = 0;
    while i < after.len() {
        let b = after[i];
        let n = after[i..].iter().take_while(|&&x| x == b).count();
        for k in 1..=n {
            times.push(match (b.checked_sub(1), clock_times.get(b)) {
                (Some(a), Some(&tb)) => {
                    let ta = clock_times[a];
                    ta + k as f64 * (tb - ta) / (n + 1) as f64
                }
                (Some(a), None) => clock_times[a] + k as f64 * step,
                (None, Some(&tb)) => tb - (n + 1 - k) as f64 * step,
                (None, None) => k as f64 * fallback_s,
            });
        }
        i += n;
    }
    times
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose2;

    #[test]
    fn bursts_become_the_even_measurement_times() {
        // Taken every 10 ms from t = 1 s; delivered in bursts of 10 every 100 ms, each
        // burst 1 ms apart, the last of a burst 2 ms after it was taken.
        let taken: Vec<f64> = (0..100).map(|i| 1.0 + 0.01 * i as f64).collect();
        let mut track: Vec<StampedPose> = taken
            .iter()
            .enumerate()
            .map(|(i, _)| {
                let burst_end = (i / 10) * 10 + 9;
                let arrival = taken[burst_end] + 0.002 - 0.001 * (burst_end - i) as f64;
                StampedPose {
                    t: arrival,
                    pose: Pose2::new(i as f64, 0.0, 0.0),
                }
            })
            .collect();
        retime_bursts(&mut track, 50);
        for (p, &t) in track.iter().zip(&taken) {
            // Within 1 % of a period per sample back to the burst's end.
            assert!((p.t - (t + 0.002)).abs() < 1e-3, "{} vs {}", p.t, t + 0.002);
        }
    }

    #[test]
    fn even_stamps_are_kept_and_short_tracks_left_alone() {
        let mut track: Vec<StampedPose> = (0..20)
            .map(|i| StampedPose {
                t: 0.05 * i as f64,
                pose: Pose2::default(),
            })
            .collect();
        let before = track.clone();
        retime_bursts(&mut track, 5);
        for (a, b) in track.iter().zip(&before) {
            assert!((a.t - b.t).abs() < 1e-12);
        }
        let mut two = before[..2].to_vec();
        two[1].t = 5.0;
        retime_bursts(&mut two, 5);
        assert_eq!(two[1].t, 5.0);
    }

    #[test]
    fn a_step_back_onto_an_equal_stamp_still_ends_increasing() {
        let mut t = vec![1.0, 2.0, 1.0, 2.0, 2.0, 5.0];
        let (n, _) = retime_backward(&mut t);
        assert!(n >= 1);
        assert!(t.windows(2).all(|w| w[1] >= w[0]), "{t:?}");
        assert_eq!(t[0], 1.0);
        assert_eq!(t[5], 5.0);
    }
}
