//! What the commands print when a run ends: the figures of [`Metrics`], the same way
//! for a simulated run and a replay, and the robot's link report.

use crate::core::Mode;
use crate::output::report::{Metrics, Source};
use crate::run::robot::RobotReport;

/// Prints the summary of a simulated run or a replay: what ran, the pose errors and
/// what they are scored against, the filter's states, the exploration.
pub fn print_metrics(m: &Metrics) {
    if m.partial {
        println!(
            "PARTIAL: stopped by a signal after {} ticks; the figures and files are those so far",
            m.steps
        );
    }
    let task = match m.exploration_state {
        Some(state) => format!("exploration {state:?}"),
        None => format!(
            "task {:?} ({}/{} waypoints)",
            m.mission_status, m.waypoints_reached, m.waypoints_total
        ),
    };
    match m.source {
        Source::Replay => println!(
            "{}: {:?}, {} scans in {:.1} s of log, replayed in {:.2} s ({:.1}x real time; {} skipped, {} short)",
            m.name,
            m.mode,
            m.scans,
            m.log_time_s.unwrap_or(m.sim_time_s),
            m.wall_time_s,
            m.speed_x_real_time,
            m.scans_skipped,
            m.short_scans.unwrap_or(0)
        ),
        _ => println!(
            "{}: {} steps ({:.1} s simulated) in {:.2} s; {task}, {} collisions",
            m.name,
            m.steps,
            m.sim_time_s,
            m.wall_time_s,
            m.collisions.unwrap_or(0)
        ),
    }
    match (&m.scored_against, m.pose_error_mean_m, m.pose_error_max_m) {
        (Some(against), Some(mean), Some(max)) => {
            let std = m.pose_error_std_m.unwrap_or(f64::NAN);
            let heading = m.heading_error_mean_deg.unwrap_or(f64::NAN);
            println!(
                "pose error against {against}: mean {mean:.4} m, max {max:.4} m, std {std:.4} m, heading {heading:.2} deg; odometry: mean {:.4} m, max {:.4} m",
                m.odometry_error_mean_m.unwrap_or(f64::NAN),
                m.odometry_error_max_m.unwrap_or(f64::NAN)
            );
            if let Some(a) = &m.aligned_first_pose {
                println!(
                    "the estimate starts in its own frame ({:.3} m, {:.1} deg from {against} at its first time); after aligning the first pose: mean {:.4} m, max {:.4} m; odometry: mean {:.4} m, max {:.4} m",
                    a.first_pose_offset_m,
                    a.first_pose_offset_deg,
                    a.pose_error_mean_m,
                    a.pose_error_max_m,
                    a.odometry_error_mean_m,
                    a.odometry_error_max_m
                );
            }
            if let Some(r) = &m.retimed_reference {
                println!(
                    "against {against} re-timed to its even rate: mean {:.4} m, max {:.4} m; odometry: mean {:.4} m, max {:.4} m",
                    r.pose_error_mean_m,
                    r.pose_error_max_m,
                    r.odometry_error_mean_m,
                    r.odometry_error_max_m
                );
            }
        }
        _ => println!(
            "pose error: not scored ({})",
            m.not_scored.as_deref().unwrap_or("no reference")
        ),
    }
    if let Some(g) = &m.odometry_gate
        && (g.rejected_total() > 0 || g.resyncs > 0)
    {
        println!(
            "odometry: {} samples rejected as implausible {:?}, {} resyncs",
            g.rejected_total(),
            g.rejected,
            g.resyncs
        );
    }
    if let Some(n) = m.gaps_skipped.filter(|&n| n > 0) {
        println!(
            "replay skipped {n} gaps in the stamps ({:.1} s of recording time)",
            m.gaps_skipped_s.unwrap_or(0.0)
        );
    }
    if let Some(last) = m.map_growth.last() {
        println!(
            "map: grew {} times with the world, to {:.1} m x {:.1} m ({} cells)",
            m.map_growth.len(),
            last.width_m,
            last.height_m,
            m.map_size.cells
        );
    }
    if m.map_scans_cut > 0 {
        eprintln!(
            "warning: the world is larger than the map can grow (map.grow.max_size_m): {} scans reached its edge at {:.1} m x {:.1} m",
            m.map_scans_cut, m.map_size.width_m, m.map_size.height_m
        );
    }
    if m.mode == Mode::Localization {
        let l = &m.localization;
        let share = |n: usize| 100.0 * n as f64 / l.scans_weighed.max(1) as f64;
        println!(
            "localization: Lost on {} of {} scans ({:.1} %), Searching on {} ({:.1} %); converged at {:?} s, lost at {:?} s; {} particles injected, particles {}..{}, fit mean {:.3}",
            l.scans_lost,
            l.scans_weighed,
            share(l.scans_lost),
            l.scans_searching,
            share(l.scans_searching),
            l.converged_at_s,
            l.lost_at_s,
            l.injected_particles,
            l.particles_min,
            l.particles_max,
            l.fit_mean
        );
    }
    if let (Some(state), Some(explored), Some(home)) =
        (m.exploration_state, m.explored_fraction, m.home_error_m)
    {
        println!(
            "exploration: {state:?}, explored {:.1} % of the reachable area, home error {home:.4} m, wrong map cells {:.2} %",
            100.0 * explored,
            100.0 * m.wrong_cell_fraction.unwrap_or(0.0)
        );
        let left = m.frontiers_left.as_deref().unwrap_or_default();
        if let Some(why) = &m.home_failure {
            println!("  not home: {why}");
        }
        for f in left {
            println!(
                "  frontier left at ({:.2}, {:.2}), {} cells: {}",
                f.centroid.0,
                f.centroid.1,
                f.cells,
                f.why()
            );
        }
        if !state.is_final() && !m.partial {
            println!("  the time limit ended the run while {state:?}");
        }
    }
}

/// Prints the robot's run: ticks, the links' counters, the recording.
pub fn print_robot(report: &RobotReport, log: &std::path::Path) {
    let c = &report.counters;
    println!(
        "{} ticks in {:.1} s ({} overran, longest {:.0} ms); task {:?}",
        report.ticks,
        report.wall_time_s,
        report.overruns,
        report.longest_tick_s * 1e3,
        report.mission_status
    );
    println!(
        "board: {} packets, {} bad headers, {} bad checksums, {} bad messages; {} timesyncs and {} commands sent; watchdog held the robot {} times",
        c.board_frames,
        c.board_bad_headers,
        c.board_bad_checksums,
        c.board_bad_messages,
        c.timesyncs_sent,
        c.commands_sent,
        c.holds
    );
    println!(
        "odometry: {} samples to the stack, {} rejected as implausible {:?}, {} resyncs",
        c.odometry, c.odometry_rejected, c.odometry_rejected_by, c.odometry_resyncs
    );
    println!(
        "lidar: {} samples, {} failed the check bits, {} implausible; {} turns ({} dropped), {} restarts",
        c.lidar_samples,
        c.lidar_bad_samples,
        c.lidar_implausible_samples,
        c.scans,
        c.dropped_turns,
        c.lidar_restarts
    );
    let events: u64 = report.record.counts.values().sum();
    println!("recorded {events} messages to {}", log.display());
    if let Some(e) = &report.record.error {
        eprintln!("warning: recording stopped: {e}");
    }
}
