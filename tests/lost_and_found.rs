//! Issue 7, "Lost and found": global localization from an unknown start, the lost state
//! and recovery after a kidnapping, faults a frozen map does not know about, and the
//! adaptive particle count. Scored from the written `metrics.json` figures and the
//! per-scan `localization.csv`.

mod common;

use botlab::output::report::Metrics;
use botlab::run::scenario::Scenario;
use botlab::run::sim::{RunOptions, run_scenario};

/// One row of `localization.csv`.
#[derive(Debug)]
struct Row {
    t: f64,
    state: String,
    particles: usize,
    injected: usize,
    error_m: f64,
}

fn read_rows(dir: &std::path::Path) -> Vec<Row> {
    let text = std::fs::read_to_string(dir.join("localization.csv")).expect("localization.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (t, s, p, i, e) = (
        col("time_s"),
        col("state"),
        col("particles"),
        col("injected"),
        col("error_m"),
    );
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Row {
                t: f[t].parse().unwrap(),
                state: f[s].to_string(),
                particles: f[p].parse().unwrap(),
                injected: f[i].parse().unwrap(),
                error_m: f[e].parse().unwrap_or(f64::NAN),
            }
        })
        .collect()
}

fn run(scenario: &Scenario, seed: u64, tag: &str) -> (Metrics, Vec<Row>) {
    let out = common::scratch(&format!("lost_{tag}_{seed}"));
    let m = run_scenario(
        scenario,
        &RunOptions {
            out_dir: Some(out.clone()),
            seed: Some(seed),
            ..Default::default()
        },
    )
    .expect("run");
    assert!(out.join("map.png").exists());
    (m, read_rows(&out))
}

fn load(rel: &str) -> Scenario {
    Scenario::load(&common::root().join(rel)).expect("scenario loads")
}

/// The first time at or after `from` from which every row is Tracking with an error of
/// at most `tol` until the end of the run.
fn settled_at(rows: &[Row], from: f64, tol: f64) -> Option<f64> {
    let bad = rows
        .iter()
        .rposition(|r| r.t >= from && !(r.state == "Tracking" && r.error_m <= tol));
    match bad {
        Some(i) => rows.get(i + 1).map(|r| r.t),
        None => rows.iter().find(|r| r.t >= from).map(|r| r.t),
    }
}

/// From an unknown start: converged (the filter says Tracking) within 10 s, within
/// 0.05 m of the truth from then on, the task done without touching a wall.
fn global_start_converges(rel: &str, tag: &str) {
    let scenario = load(rel);
    assert!(!scenario.start_known);
    for seed in 1..=5 {
        let (m, rows) = run(&scenario, seed, tag);
        let l = &m.localization;
        let first = rows.first().expect("rows");
        let converged = *l.converged_at_s.first().expect("never converged");
        let after: Vec<f64> = rows
            .iter()
            .filter(|r| r.t >= converged - 1e-3)
            .map(|r| r.error_m)
            .collect();
        // A row without truth reads NaN, which the max below would skip.
        assert!(
            !after.is_empty() && after.iter().all(|e| e.is_finite()),
            "{tag} seed {seed}: rows after convergence lack an error"
        );
        let settled = after.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "{tag} seed {seed}: {} particles spread, converged at {converged:.2} s, error then at most {settled:.4} m, mean {:.4} m, {:?} in {:.1} s (wall {:.1} s)",
            scenario.stack.filter.recovery.initial_particles,
            m.pose_error_mean_m.unwrap(),
            m.mission_status,
            m.sim_time_s,
            m.wall_time_s
        );
        assert_eq!(first.state, "Searching", "the start is unknown");
        assert!(converged <= 10.0, "seed {seed}: converged at {converged} s");
        assert!(
            settled <= 0.05,
            "seed {seed}: error {settled} m after convergence"
        );
        assert!(
            l.lost_at_s.is_empty(),
            "seed {seed}: lost at {:?}",
            l.lost_at_s
        );
        assert_eq!(format!("{:?}", m.mission_status), "Completed");
        assert_eq!(m.collisions, Some(0));
    }
}

#[test]
fn global_localization_converges_on_the_staff_convex_map_over_five_seeds() {
    common::shared_data("botlab/maps/sweep_convex_10mx10m_5cm_offcenter.map");
    global_start_converges("scenarios/global_convex.ron", "global_convex");
}

#[test]
fn global_localization_converges_in_the_dungeon_over_five_seeds() {
    global_start_converges("scenarios/global_dungeon.ron", "global_dungeon");
}

#[test]
fn kidnapped_robot_is_lost_within_2_s_recovers_within_10_s_and_finishes_over_five_seeds() {
    let scenario = load("scenarios/kidnap.ron");
    for seed in 1..=5 {
        let (m, rows) = run(&scenario, seed, "kidnap");
        let f = m.faults.as_ref().expect("fault figures");
        assert_eq!(f.kidnaps.len(), 1, "seed {seed}: the kidnap happened");
        let (t_kidnap, from, to) = f.kidnaps[0];
        let turn = botlab::geometry::wrap_angle(to.theta - from.theta);
        assert!((from.distance(&to) - 2.0).abs() < 1e-9);
        assert!((turn.abs() - 90f64.to_radians()).abs() < 1e-6);
        let l = &m.localization;
        let lost = *l.lost_at_s.first().expect("never lost");
        let recovered = settled_at(&rows, t_kidnap, 0.05).expect("never recovered");
        let before: Vec<&Row> = rows.iter().filter(|r| r.t < t_kidnap).collect();
        eprintln!(
            "kidnap seed {seed}: kidnapped at {t_kidnap:.2} s, lost at {lost:.2} s (+{:.2}), converged at {:?}, within 0.05 m for good from {recovered:.2} s (+{:.2}); {} particles injected; {:?} in {:.1} s",
            lost - t_kidnap,
            l.converged_at_s,
            recovered - t_kidnap,
            l.injected_particles,
            m.mission_status,
            m.sim_time_s
        );
        // Normal tracking before the kidnap: never lost, nothing injected.
        assert!(
            before
                .iter()
                .all(|r| r.state == "Tracking" && r.injected == 0)
        );
        assert!(
            lost >= t_kidnap && lost <= t_kidnap + 2.0,
            "seed {seed}: lost at {lost}"
        );
        assert_eq!(l.lost_at_s.len(), 1, "seed {seed}: one lost episode");
        assert!(
            recovered <= t_kidnap + 10.0,
            "seed {seed}: recovered at {recovered}"
        );
        assert_eq!(format!("{:?}", m.mission_status), "Completed");
        assert_eq!(m.collisions, Some(0));
    }
}

#[test]
fn looper_with_lidar_dropout_spurious_ranges_and_new_obstacles_completes_on_track() {
    let scenario = load("scenarios/faults_looper.ron");
    let (m, rows) = run(&scenario, scenario.seed, "faults_looper");
    let f = m.faults.as_ref().expect("fault figures");
    eprintln!(
        "faults looper: {:?} {}/{} waypoints, {} collisions, pose error mean {:.4} m max {:.4} m (odometry {:.4} m); dropped {} scans, {} spurious beams, world changed at {:?}; lost {:?}, {} injected, fit min {:.3}",
        m.mission_status,
        m.waypoints_reached,
        m.waypoints_total,
        m.collisions.unwrap(),
        m.pose_error_mean_m.unwrap(),
        m.pose_error_max_m.unwrap(),
        m.odometry_error_mean_m.unwrap(),
        f.dropped_scans,
        f.spurious_beams,
        f.world_changes_s,
        m.localization.lost_at_s,
        m.localization.injected_particles,
        m.localization.fit_min
    );
    // The faults took place: 2 s without scans (20 turns), beams replaced, two boxes.
    assert_eq!(f.dropped_scans, 20);
    assert!(f.spurious_beams > 10_000);
    assert_eq!(f.world_changes_s.len(), 2);
    assert!(
        !rows.iter().any(|r| r.t > 5.0 && r.t < 7.0),
        "no scan weighed in the dropout"
    );
    assert_eq!(format!("{:?}", m.mission_status), "Completed");
    assert_eq!(m.waypoints_reached, 8);
    assert_eq!(m.collisions, Some(0));
    assert!(
        m.pose_error_mean_m.unwrap() < 0.05,
        "{}",
        m.pose_error_mean_m.unwrap()
    );
    // The stack kept tracking: the faults are not mistaken for being lost.
    assert!(m.localization.lost_at_s.is_empty());
    assert_eq!(m.localization.injected_particles, 0);
}

#[test]
fn wheel_slips_are_absorbed_and_the_looper_completes() {
    let scenario = load("scenarios/slip_looper.ron");
    let (m, rows) = run(&scenario, scenario.seed, "slip_looper");
    let f = m.faults.as_ref().expect("fault figures");
    let slips: Vec<f64> = scenario.faults.wheel_slips.iter().map(|s| s.at_s).collect();
    let settled: Vec<Option<f64>> = slips.iter().map(|&t| settled_at(&rows, t, 0.05)).collect();
    eprintln!(
        "slip looper: {} slips at {slips:?}, within 0.05 m for good from {settled:?}; lost at {:?}, converged at {:?}; pose error mean {:.4} m max {:.4} m; {:?}, {} collisions",
        f.wheel_slips,
        m.localization.lost_at_s,
        m.localization.converged_at_s,
        m.pose_error_mean_m.unwrap(),
        m.pose_error_max_m.unwrap(),
        m.mission_status,
        m.collisions.unwrap()
    );
    assert_eq!(f.wheel_slips as usize, slips.len());
    let last = *slips.last().unwrap();
    assert!(settled.last().unwrap().is_some_and(|t| t <= last + 5.0));
    assert_eq!(format!("{:?}", m.mission_status), "Completed");
    assert_eq!(m.collisions, Some(0));
}

/// KLD sampling on a global start: the count after each resampling stays within the
/// bounds, and is at the minimum once the filter tracks.
fn kld_run(scenario: &Scenario, tag: &str) -> (Vec<Row>, usize, usize) {
    let kld = scenario.stack.filter.kld;
    assert!(kld.enabled);
    let (m, rows) = run(scenario, 1, tag);
    let l = &m.localization;
    let converged = *l.converged_at_s.first().expect("converged");
    let tracking: Vec<usize> = rows
        .iter()
        .filter(|r| r.t > converged)
        .map(|r| r.particles)
        .collect();
    eprintln!(
        "{tag}: particles at the first scans {:?}, converged at {converged:.2} s, then {}..{}; error after convergence mean {:?} m",
        rows.iter().take(5).map(|r| r.particles).collect::<Vec<_>>(),
        tracking.iter().min().unwrap(),
        tracking.iter().max().unwrap(),
        l.tracking_error_mean_m
    );
    let bounds = kld.min_particles..=kld.max_particles;
    assert!(rows.iter().all(|r| bounds.contains(&r.particles)));
    assert!(tracking.iter().all(|&n| n == kld.min_particles));
    assert!(l.tracking_error_mean_m.unwrap() < 0.05);
    assert_eq!(format!("{:?}", m.mission_status), "Completed");
    (rows, kld.min_particles, kld.max_particles)
}

#[test]
fn kld_sampling_follows_the_spread_of_the_posterior_within_its_bounds() {
    // Default sensor model: one scan gathers the posterior, the count is the minimum.
    let mut sharp = load("scenarios/global_dungeon.ron");
    sharp.stack.filter.kld.enabled = true;
    let (rows, lo, _) = kld_run(&sharp, "kld_sharp");
    assert_eq!(rows[0].particles, lo);
    // Tempered: the first posterior is spread, the count starts at the maximum and falls.
    let (rows, lo, hi) = kld_run(&load("scenarios/global_dungeon_kld.ron"), "kld_tempered");
    assert_eq!(rows[0].particles, hi);
    assert!(
        rows[1].particles < hi && rows[1].particles > lo,
        "{:?}",
        rows[1]
    );
}
