//! The CARMEN reader and the Kümmerle relation metric on the Intel Research Lab data
//! (`../shared/data/carmen`, see `../shared/data/README.md`, "carmen/"): the log's line
//! counts, its scan geometry, and the README's score of the log's own corrected poses
//! (0.129 ± 0.148 m and 3.1 deg on 195 relations); and the log with its stamps written
//! with too few digits, replayed scan for scan in file order.

mod common;

use botlab::eval::relations::{
    INTEL_TIME_OFFSET_S, MATCH_TOLERANCE_S, read_relations, score_relations,
};
use botlab::replay::carmen::{LaserSource, read_carmen};
use botlab::replay::open::{LogOptions, open_log};

#[test]
fn intel_log_has_the_readme_counts_and_geometry() {
    let log = read_carmen(common::shared_data("carmen/intel.gfs.log")).unwrap();
    assert_eq!(
        (log.lasers.len(), log.odometry.len(), log.comments),
        (910, 14541, 0)
    );
    assert_eq!(
        log.unknown
            .iter()
            .map(|(k, v)| (k.as_str(), *v))
            .collect::<Vec<_>>(),
        [("NEFF", 910)]
    );
    for l in &log.lasers {
        assert_eq!(
            (l.source, l.ranges.len(), l.max_range),
            (LaserSource::Flaser, 180, 80.0)
        );
        assert_eq!(
            (l.start_angle, l.angular_resolution),
            (-90f64.to_radians(), 1f64.to_radians())
        );
        assert_eq!(l.host.as_deref(), Some("pippo"));
    }
    let first = &log.lasers[0];
    assert_eq!((first.time_s, first.line), (32.9068, 171));
    let scan = first.to_scan();
    let last = scan.beams.last().unwrap();
    assert!((last.angle_rad - 89f32.to_radians()).abs() < 1e-6 && last.range_m == 1.23);
    // Readings >= 80 m are no return and are dropped.
    let no_return: usize = log
        .lasers
        .iter()
        .map(|l| l.ranges.iter().filter(|&&r| r >= 80.0).count())
        .sum();
    let kept: usize = log.lasers.iter().map(|l| l.to_scan().beams.len()).sum();
    assert_eq!(kept + no_return, 910 * 180);
    assert!(no_return > 0);
    // Real data: timestamps step back now and then (a consumer must not assume order).
    let steps_back = |t: &[f64]| t.windows(2).filter(|w| w[1] < w[0]).count();
    let odom: Vec<f64> = log.odometry.iter().map(|o| o.time_s).collect();
    let laser: Vec<f64> = log.lasers.iter().map(|l| l.time_s).collect();
    assert_eq!((steps_back(&odom), steps_back(&laser)), (1498, 4));
}

#[test]
fn intel_own_corrected_poses_score_as_the_readme_says() {
    let log = read_carmen(common::shared_data("carmen/intel.gfs.log")).unwrap();
    let relations = read_relations(common::shared_data("carmen/intel.relations")).unwrap();
    assert_eq!(relations.len(), 2984);
    let score = score_relations(
        &relations,
        &log.laser_poses(),
        INTEL_TIME_OFFSET_S,
        MATCH_TOLERANCE_S,
    );
    eprintln!("Intel, the log's own FLASER poses: {score}");
    assert_eq!((score.count, score.unmatched), (195, 2984 - 195));
    assert_eq!(
        format!("{:.3} {:.3}", score.trans_mean_m, score.trans_std_m),
        "0.129 0.148"
    );
    assert_eq!(format!("{:.1}", score.rot_mean_deg), "3.1");
}

/// `v` as C's `%g` prints it with `sig` significant digits (`9.76053e+08`, `2691.1`).
fn format_g(v: f64, sig: i32) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let strip = |s: String| match s.contains('.') {
        true => s.trim_end_matches('0').trim_end_matches('.').to_string(),
        false => s,
    };
    let sci = format!("{:.*e}", (sig - 1) as usize, v);
    let (mantissa, exp) = sci.split_once('e').unwrap();
    let exp: i32 = exp.parse().unwrap();
    if exp < -4 || exp >= sig {
        let sign = if exp < 0 { '-' } else { '+' };
        format!("{}e{sign}{:02}", strip(mantissa.into()), exp.abs())
    } else {
        strip(format!("{:.*}", (sig - 1 - exp) as usize, v))
    }
}

#[test]
fn format_g_prints_as_c_does() {
    assert_eq!(format_g(976_052_857.337, 6), "9.76053e+08");
    assert_eq!(format_g(976_052_857.337, 5), "9.7605e+08");
    assert_eq!(format_g(2691.09, 6), "2691.09");
    assert_eq!(format_g(0.000246, 6), "0.000246");
    assert_eq!(format_g(1.5, 6), "1.5");
}

/// The Intel log with each FLASER and ODOM line's two stamps (absolute: the README's
/// offset added; a 0 stays 0) rewritten by `laser` and `odom`.
fn restamped(src: &str, laser: impl Fn(f64) -> String, odom: impl Fn(f64) -> String) -> String {
    let mut out = String::with_capacity(src.len() + src.len() / 8);
    for line in src.lines() {
        let mut t: Vec<String> = line.split_whitespace().map(String::from).collect();
        let stamp: &dyn Fn(f64) -> String = match t.first().map(String::as_str) {
            Some("FLASER") => &laser,
            Some("ODOM") => &odom,
            _ => {
                out += line;
                out.push('\n');
                continue;
            }
        };
        let n = t.len();
        for i in [n - 3, n - 1] {
            let v: f64 = t[i].parse().unwrap();
            let abs = if v == 0.0 {
                0.0
            } else {
                v + INTEL_TIME_OFFSET_S
            };
            t[i] = stamp(abs);
        }
        out += &(t.join(" ") + "\n");
    }
    out
}

#[test]
fn intel_with_quantised_stamps_replays_every_scan_in_file_order() {
    // The Intel lab's own lines, their stamps written with too few digits as published
    // logs' `%g` writes them: 6 significant digits (the stamps step by 1000 s, three
    // changes in the run), 5 (by 10,000 s: one change), all one stamp, and the laser
    // lines' stamps only (the ODOM lines to the microsecond).
    let path = common::shared_data("carmen/intel.gfs.log");
    let src = std::fs::read_to_string(&path).unwrap();
    let file_order: Vec<[f64; 3]> = (read_carmen(&path).unwrap().lasers.iter())
        .map(|l| {
            let p = l.laser_pose.unwrap();
            [p.x, p.y, p.theta]
        })
        .collect();
    let fine = |t: f64| format!("{t:.6}");
    let equal = format_g(INTEL_TIME_OFFSET_S, 6);
    let variants: [(&str, String); 4] = [
        (
            "g6",
            restamped(&src, |t| format_g(t, 6), |t| format_g(t, 6)),
        ),
        (
            "g5",
            restamped(&src, |t| format_g(t, 5), |t| format_g(t, 5)),
        ),
        (
            "equal",
            restamped(&src, |_| equal.clone(), |_| equal.clone()),
        ),
        ("lasers_g6", restamped(&src, |t| format_g(t, 6), fine)),
    ];
    let opts = LogOptions {
        synthetic_odometry: Some(1),
        ..Default::default()
    };
    let own_dt = open_log(&path, &opts)
        .unwrap()
        .median_scan_interval_s()
        .unwrap();
    let dir = common::scratch("intel_quantised");
    for (name, text) in variants {
        let log_path = dir.join(format!("{name}.log"));
        std::fs::write(&log_path, text).unwrap();
        let log = open_log(&log_path, &opts).unwrap();
        assert_eq!(log.warnings.len(), 1, "{name}: {:?}", log.warnings);
        assert!(
            log.warnings[0].contains("timestamps quantised"),
            "{name}: {:?}",
            log.warnings
        );
        // Every scan, in file order (the reference is each scan's laser pose), at
        // increasing times: where the stamps change often enough to measure the ODOM
        // lines' rate, the lab's own interval (3 s); else the nominal rate of the ODOM
        // lines between scans.
        let order: Vec<[f64; 3]> = (log.stream.truth.iter())
            .map(|p| [p.pose.x, p.pose.y, p.pose.theta])
            .collect();
        assert!(order == file_order, "{name}: scans out of file order");
        let t: Vec<f64> = log.stream.scans.iter().map(|s| s.time_s).collect();
        assert!(t.windows(2).all(|w| w[1] > w[0]), "{name}: times increase");
        let dt = log.median_scan_interval_s().unwrap();
        eprintln!(
            "{name}: {}; scans {dt:.2} s apart (median)",
            log.warnings[0]
        );
        assert!((1.0..=4.0).contains(&dt), "{name}: scans {dt} s apart");
        if name == "g6" || name == "lasers_g6" {
            assert!(
                (dt / own_dt - 1.0).abs() < 0.15,
                "{name}: {dt} vs {own_dt} s"
            );
        }
        // Replayed as a user would, every scan is processed and one warning printed.
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_botlab"))
            .args(["replay", "--synthetic-odometry", "1", "--quiet", "--out"])
            .arg(dir.join(name))
            .arg(&log_path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{name}: {err}");
        assert_eq!(err.matches("warning:").count(), 1, "{name}: {err}");
        let m: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(name).join("metrics.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(
            m["scans"].as_u64(),
            Some(910),
            "{name}: every scan replayed"
        );
        assert_eq!(m["records"]["used"]["scans"].as_u64(), Some(910), "{name}");
        // Its slam.log holds the 60 m map once a second of log: gigabytes, four times.
        std::fs::remove_dir_all(dir.join(name)).unwrap();
    }
}
