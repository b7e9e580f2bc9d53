//! `botlab bench particles`: how many particles one 10 Hz step affords, on a fixed real
//! workload (the course's drive-square log; a simulated run when the log is absent).
//!
//! A step is everything a tick does with a scan in SLAM mode: action model, likelihood,
//! resampling, estimate and map update (the production path is the stack itself, timed
//! tick by tick). The faithful baseline is the report's Algorithm 2, single-threaded
//! (`eval::report_baseline`). For each count the median step time is kept; a
//! least-squares line `t = a + b N` (the report's Table V style) gives the count at
//! 100 ms. Wall-clock timing is right here: this is a benchmark, not an algorithm.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use bevy_ecs::schedule::LogLevel;

use crate::config::StackConfig;
use crate::core::PreparedScan;
use crate::eval::report_baseline::{BaselineFilter, Trig};
use crate::geometry::{Pose2, StampedPose, interpolate_track};
use crate::localization::config::FilterConfig;
use crate::localization::sensor_model::LikelihoodKernel;
use crate::mapping::plugin::OccupancyMap;
use crate::replay::stream::{ScanTiming, SensorStream};
use crate::run::replay::{ReplayOptions, build_replay_app};
use crate::run::tick_loop::{Clock, StopWhen, run_loop};
use crate::sensor::scan_points::ScanPoints;

/// Scans run before timing, so the map exists.
const WARM_UP_SCANS: usize = 20;

/// One measured count.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Particles.
    pub particles: usize,
    /// Median step time, ms.
    pub median_ms: f64,
}

/// A sweep of one path.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// What was measured.
    pub name: String,
    /// The samples.
    pub samples: Vec<Sample>,
    /// Beams per scan (mean).
    pub beams: f64,
    /// Threads used.
    pub threads: usize,
}

impl Sweep {
    /// Least-squares `t = a + b N` in ms.
    pub fn fit(&self) -> (f64, f64) {
        let n = self.samples.len() as f64;
        let (sx, sy) = self.samples.iter().fold((0.0, 0.0), |(a, b), s| {
            (a + s.particles as f64, b + s.median_ms)
        });
        let (mx, my) = (sx / n, sy / n);
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for s in &self.samples {
            let dx = s.particles as f64 - mx;
            sxx += dx * dx;
            sxy += dx * (s.median_ms - my);
        }
        let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        (my - b * mx, b)
    }

    /// The count whose step takes 100 ms by the fit.
    pub fn at_10hz(&self) -> usize {
        let (a, b) = self.fit();
        if b > 0.0 {
            ((100.0 - a) / b).max(0.0) as usize
        } else {
            0
        }
    }

    /// The largest measured count under 100 ms.
    pub fn largest_measured_under_100ms(&self) -> Option<usize> {
        self.samples
            .iter()
            .filter(|s| s.median_ms < 100.0)
            .map(|s| s.particles)
            .max()
    }

    /// Rays (beams × particles) per second per thread at the largest count.
    pub fn rays_per_s_per_core(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| {
            s.particles as f64 * self.beams / (s.median_ms / 1000.0) / self.threads as f64
        })
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The replay app of the benchmark: SLAM with `filter` and `n` particles, seed 1.
fn bench_app(stream: &SensorStream, filter: FilterConfig, n: usize) -> bevy_app::App {
    let stack = StackConfig {
        filter: FilterConfig {
            particles: n,
            ..filter
        },
        ..Default::default()
    };
    let opts = ReplayOptions {
        stack,
        map: None,
        seed: 1,
        out_dir: Default::default(),
        progress: false,
        start: None,
    };
    build_replay_app(stream.clone(), &opts, LogLevel::Ignore)
}

/// Median step time of the production path with `filter` and `n` particles over `scans`
/// timed scans.
fn time_production(
    stream: &SensorStream,
    filter: FilterConfig,
    n: usize,
    scans: usize,
) -> (f64, f64) {
    let mut app = bench_app(stream, filter, n);
    let (mut seen, mut times, mut beams) = (0, Vec::new(), 0usize);
    let stop = StopWhen {
        source_finished: true,
        ..Default::default()
    };
    run_loop(&mut app, Clock::Stepped, &stop, |app, t| {
        if let Some(p) = &app.world().resource::<PreparedScan>().points {
            seen += 1;
            if seen > WARM_UP_SCANS {
                times.push(t.took_s * 1000.0);
                beams += p.len();
            }
        }
        if seen < WARM_UP_SCANS + scans {
            std::ops::ControlFlow::Continue(())
        } else {
            std::ops::ControlFlow::Break(())
        }
    });
    (median(times), beams as f64 / scans.max(1) as f64)
}

/// Median step time of the report's baseline with `n` particles over `scans` scans of
/// the stream, on the map the production path built in its warm-up.
fn time_baseline(
    trig: Trig,
    stream: &SensorStream,
    map: &crate::mapping::OccupancyGrid,
    n: usize,
    scans: usize,
) -> f64 {
    let odom: Vec<StampedPose> = stream
        .odometry
        .iter()
        .map(|o| StampedPose {
            t: o.time_s,
            pose: o.pose,
        })
        .collect();
    let at = |t: f64| interpolate_track(&odom, t).unwrap_or_default();
    let start = at(stream.scans[WARM_UP_SCANS].time_s);
    let mut f = BaselineFilter::new(n, start);
    let mut rng = crate::core::rng::stream(1, 0, 9, 0);
    let mut times = Vec::new();
    let mut prev = start;
    for scan in stream.scans.iter().skip(WARM_UP_SCANS).take(scans) {
        let now = at(scan.time_s);
        let pts = ScanPoints::new(scan, 0.15, 5.0, 1, |_| Pose2::default());
        let t = Instant::now();
        f.step(trig, &prev, &now, &pts, map, 5.0, &mut rng);
        times.push(t.elapsed().as_secs_f64() * 1000.0);
        prev = now;
    }
    median(times)
}

/// Peak resident memory of the process, MiB (Linux `VmHWM`; `None` elsewhere).
pub fn peak_memory_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb / 1024.0)
}

/// Doubles the count from `first` until a step takes over 150 ms or `cap` is reached,
/// for `K` paths at once: count by count, path 0 first (`time(path, n)`), each path
/// stopping on its own, so that paths measured together share the machine's load.
fn sweep_paths<const K: usize>(
    names: [&str; K],
    first: usize,
    cap: usize,
    threads: usize,
    mut time: impl FnMut(usize, usize) -> (f64, f64),
) -> [Sweep; K] {
    let mut out = names.map(|name| Sweep {
        name: name.to_string(),
        samples: Vec::new(),
        beams: 0.0,
        threads,
    });
    let mut n = first;
    while n <= cap {
        let mut going = false;
        for (path, s) in out.iter_mut().enumerate() {
            if s.samples.last().is_some_and(|x| x.median_ms > 150.0) {
                continue;
            }
            let (ms, beams) = time(path, n);
            s.beams = beams;
            s.samples.push(Sample {
                particles: n,
                median_ms: ms,
            });
            eprintln!("  {}: {n} particles: median {ms:.2} ms", s.name);
            going = true;
        }
        if !going {
            break;
        }
        n *= 2;
    }
    out
}

/// [`sweep_paths`] of one path.
fn sweep(
    name: &str,
    first: usize,
    cap: usize,
    threads: usize,
    mut time: impl FnMut(usize) -> (f64, f64),
) -> Sweep {
    let [s] = sweep_paths([name], first, cap, threads, |_, n| time(n));
    s
}

/// The workload: the drive-square log when present, else a simulated smoke run.
pub fn workload(log: &Path) -> Result<(SensorStream, String)> {
    if log.exists() {
        // Replay's defaults, so the benchmark times what `botlab replay` runs.
        let stream = SensorStream::from_lcm(log, "TRUE_POSE", &ScanTiming::default())?;
        return Ok((stream, format!("real: {}", log.display())));
    }
    let rec = std::env::temp_dir().join(format!("botlab_bench_{}.ron", std::process::id()));
    let scenario = crate::run::scenario::Scenario::parse(
        include_str!("../../scenarios/smoke.ron"),
        "scenarios/smoke.ron",
        std::path::PathBuf::from("scenarios"),
    )?;
    let opts = crate::run::sim::RunOptions {
        out_dir: Some(std::env::temp_dir().join("botlab_bench_out")),
        record: Some(rec.clone()),
        ..Default::default()
    };
    crate::run::sim::run_scenario(&scenario, &opts)?;
    let stream = crate::replay::recording::read_recording(&rec)?.to_sensor_stream();
    let _ = std::fs::remove_file(&rec);
    Ok((
        stream,
        format!("SIMULATED (the log is missing at {})", log.display()),
    ))
}

/// Runs the benchmark and prints its figures (on the global thread pool: the caller
/// sets its size, `botlab bench --threads N`).
pub fn bench_particles(log: &Path, quick: bool) -> Result<()> {
    let (stream, what) = workload(log)?;
    let threads = rayon::current_num_threads();
    let scans = if quick { 8 } else { 25 };
    println!(
        "workload: {what}; {} scans timed per count after {WARM_UP_SCANS} warm-up scans; {threads} threads",
        scans
    );
    let cap = if quick { 64_000 } else { 512_000 };
    // Each path beside its scalar kernel, count by count in turn, so that the kernels'
    // ratio is measured under the same load.
    let scalar = |f: FilterConfig| FilterConfig {
        likelihood_kernel: LikelihoodKernel::Scalar,
        ..f
    };
    let [prod, scalar_prod] = sweep_paths(
        ["production", "production, scalar"],
        if quick { 4_000 } else { 1_000 },
        cap,
        threads,
        |path, n| {
            let f = [FilterConfig::default(), scalar(FilterConfig::default())][path].clone();
            time_production(&stream, f, n, scans)
        },
    );
    let [report_prod, report_scalar] = sweep_paths(
        ["report model, production path", "report model, scalar"],
        if quick { 1_000 } else { 500 },
        cap,
        threads,
        |path, n| {
            let f = [FilterConfig::report(), scalar(FilterConfig::report())][path].clone();
            time_production(&stream, f, n, scans)
        },
    );
    // The baseline's map: what the production path built by the end of the warm-up.
    let mut app = bench_app(
        &stream,
        FilterConfig::default(),
        FilterConfig::default().particles,
    );
    let mut seen = 0;
    let stop = StopWhen {
        source_finished: true,
        ..Default::default()
    };
    run_loop(&mut app, Clock::Stepped, &stop, |app, _| {
        seen += usize::from(app.world().resource::<PreparedScan>().points.is_some());
        if seen < WARM_UP_SCANS {
            std::ops::ControlFlow::Continue(())
        } else {
            std::ops::ControlFlow::Break(())
        }
    });
    let map = app.world().resource::<OccupancyMap>().grid.clone();
    let base = sweep("baseline", if quick { 100 } else { 50 }, cap, 1, |n| {
        (
            time_baseline(Trig::PerStep, &stream, &map, n, scans),
            prod.beams,
        )
    });
    let hoisted = sweep("hoisted", if quick { 100 } else { 50 }, cap, 1, |n| {
        (
            time_baseline(Trig::Hoisted, &stream, &map, n, scans),
            prod.beams,
        )
    });
    println!();
    for s in [
        &base,
        &hoisted,
        &report_scalar,
        &report_prod,
        &scalar_prod,
        &prod,
    ] {
        let (a, b) = s.fit();
        let label = match s.name.as_str() {
            "baseline" => {
                "baseline (report Algorithm 2, 0.025 m ray steps, trigonometry per step, 1 thread)"
            }
            "hoisted" => "baseline with the ray trigonometry hoisted (as LLVM compiles it plainly)",
            "production" => "production (likelihood field, SIMD kernel)",
            "production, scalar" => "production, scalar (likelihood field, scalar kernel)",
            "report model, scalar" => {
                "report ray-cast model on the production path, scalar march (4 rays in flight)"
            }
            _ => "report ray-cast model on the production path, 8-lane march",
        };
        println!("{label}:");
        for x in &s.samples {
            println!("    {:>8} particles: {:>9.2} ms", x.particles, x.median_ms);
        }
        println!(
            "    fit t = {a:.3} ms + {:.3} us x N; largest measured under 100 ms: {}; {:.2} M rays/s per core",
            b * 1000.0,
            s.largest_measured_under_100ms()
                .map_or("none".into(), |n| n.to_string()),
            s.rays_per_s_per_core() / 1e6
        );
    }
    println!();
    println!("baseline ... {} particles at 10 Hz", base.at_10hz());
    println!(
        "baseline, trigonometry hoisted ... {} particles at 10 Hz",
        hoisted.at_10hz()
    );
    println!(
        "report model, production path ... {} particles at 10 Hz",
        report_prod.at_10hz()
    );
    println!(
        "report model, scalar ... {} particles at 10 Hz",
        report_scalar.at_10hz()
    );
    println!(
        "ratio report model / report model, scalar: {:.2}",
        report_prod.at_10hz() as f64 / report_scalar.at_10hz().max(1) as f64
    );
    println!("production ... {} particles at 10 Hz", prod.at_10hz());
    println!(
        "production, scalar ... {} particles at 10 Hz",
        scalar_prod.at_10hz()
    );
    println!(
        "ratio production / production, scalar: {:.2}",
        prod.at_10hz() as f64 / scalar_prod.at_10hz().max(1) as f64
    );
    println!(
        "rays/s per core: production {:.1} M, production, scalar {:.1} M, report model {:.1} M, report model, scalar {:.1} M, baseline {:.2} M, hoisted baseline {:.2} M",
        prod.rays_per_s_per_core() / 1e6,
        scalar_prod.rays_per_s_per_core() / 1e6,
        report_prod.rays_per_s_per_core() / 1e6,
        report_scalar.rays_per_s_per_core() / 1e6,
        base.rays_per_s_per_core() / 1e6,
        hoisted.rays_per_s_per_core() / 1e6
    );
    println!(
        "ratio production / baseline: {:.1}; production, scalar / baseline: {:.1}; report model on the production path / baseline: {:.1}",
        prod.at_10hz() as f64 / base.at_10hz().max(1) as f64,
        scalar_prod.at_10hz() as f64 / base.at_10hz().max(1) as f64,
        report_prod.at_10hz() as f64 / base.at_10hz().max(1) as f64
    );
    println!(
        "against the hoisted baseline: production {:.1}; report model on the production path {:.1}",
        prod.at_10hz() as f64 / hoisted.at_10hz().max(1) as f64,
        report_prod.at_10hz() as f64 / hoisted.at_10hz().max(1) as f64
    );
    if let Some(m) = peak_memory_mib() {
        println!("peak memory: {m:.0} MiB");
    }
    Ok(())
}
