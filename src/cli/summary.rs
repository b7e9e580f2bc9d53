//! What the commands print when a run ends: the figures of [`Metrics`], the same way
//! for a simulated run and a replay, and the robot's link report.

use crate::output::report::{Metrics, Source};
use crate::run::robot::RobotReport;

/// Prints the summary of a simulated run or a replay.
pub fn print_metrics(m: &Metrics) {
    if m.partial {
        println!(
            "PARTIAL: stopped by a signal after {} ticks; the figures and files are those so far",
            m.steps
        );
    }
    match m.source {
        Source::Replay => println!(
            "{}: {:?}, {} scans in {:.1} s of log, replayed in {:.2} s ({} skipped, {} short)",
            m.name,
            m.mode,
            m.scans,
            m.sim_time_s,
            m.wall_time_s,
            m.scans_skipped,
            m.short_scans.unwrap_or(0)
        ),
        _ => println!(
            "{}: {} steps ({:.1} s simulated) in {:.2} s; task {:?} ({}/{} waypoints), {} collisions",
            m.name,
            m.steps,
            m.sim_time_s,
            m.wall_time_s,
            m.mission_status,
            m.waypoints_reached,
            m.waypoints_total,
            m.collisions.unwrap_or(0)
        ),
    }
    if let (Some(mean), Some(max), Some(om), Some(ox)) = (
        m.pose_error_mean_m,
        m.pose_error_max_m,
        m.odometry_error_mean_m,
        m.odometry_error_max_m,
    ) {
        match m.source {
            Source::Replay => println!(
                "pose error against TRUE_POSE: mean {mean:.4} m, max {max:.4} m; odometry: mean {om:.4} m, max {ox:.4} m"
            ),
            _ => println!(
                "pose error: mean {mean:.4} m, max {max:.4} m, std {:.4} m, heading {:.2} deg; odometry: mean {om:.4} m, max {ox:.4} m",
                m.pose_error_std_m.unwrap_or(f64::NAN),
                m.heading_error_mean_deg.unwrap_or(f64::NAN),
            ),
        }
    }
    if let Some(r) = &m.retimed_reference {
        println!(
            "against TRUE_POSE re-timed to its even rate: mean {:.4} m, max {:.4} m; odometry: mean {:.4} m, max {:.4} m",
            r.pose_error_mean_m,
            r.pose_error_max_m,
            r.odometry_error_mean_m,
            r.odometry_error_max_m
        );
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
    if m.source != Source::Replay {
        let l = &m.localization;
        println!(
            "localization: converged at {:?} s, lost at {:?} s, {} particles injected, particles {}..{}, fit mean {:.3}",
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
            "exploration: {state:?}, explored {:.1} % of the reachable area, home error {home:.4} m",
            100.0 * explored
        );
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
