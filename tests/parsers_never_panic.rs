//! Property tests of every file parser (issue 7, item 5): on random byte strings and on
//! random mutations of valid files (bit flips, byte changes, truncations, deletions,
//! duplications, splices of two files, awkward numbers written into text) no parser
//! panics, every error starts with the file name and a place, and no single allocation
//! exceeds 256 MiB (all checked by `parser_harness::check`, shared with the fuzz targets
//! in `fuzz/`). Valid files, cut from `../shared/data` and `assets/`, must still parse,
//! also after going through the writers where botlab has one.
//!
//! Randomness: one seeded xoshiro stream per parser, so a failure repeats; the failing
//! input is printed (escaped) with the parser's name.

mod common;
mod parser_harness;

use std::path::PathBuf;

use botlab::geometry::{Pose2, StampedPose};
use botlab::lcm::log::{LogReader, ReadMode};
use botlab::lcm::log_io::LogWriter;
use botlab::mapping::map_file::{format_map, parse_map_bytes, read_map};
use botlab::mapping::ros_map::{parse_pgm_yaml, read_pgm_yaml, write_pgm_yaml};
use botlab::mapping::{GridGeometry, OccupancyGrid};
use botlab::replay::recording::{Recording, recording_to_string};
use botlab::sensor::{Beam, Odometry, Scan};
use parser_harness::{ALL, Parser, check};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Mutations of each valid file, per parser.
const MUTATIONS_PER_SEED: usize = 10_000;
/// Random byte strings per parser.
const RANDOM_INPUTS: usize = 10_000;

/// Text written into mutated files: numbers that break naive parsers.
const AWKWARD: &[&str] = &[
    "-1",
    "0",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "4294967296",
    "2147483648",
    "18446744073709551615",
    "99999999999999999999",
    "\n",
    "\r\n",
    " ",
    "#",
    "(",
    ")",
    "[",
    "]",
    ":",
    ",",
    "\"",
    "\u{e9}",
    "\0",
];

fn data(rel: &str) -> Vec<u8> {
    std::fs::read(common::shared_data(rel)).expect("read reference data")
}

fn first_lines(bytes: &[u8], n: usize) -> Vec<u8> {
    bytes
        .split_inclusive(|&b| b == b'\n')
        .take(n)
        .flatten()
        .copied()
        .collect()
}

/// The lower-left `w` x `h` cells of a course map, written by the course writer.
fn crop(grid: &OccupancyGrid, w: usize, h: usize) -> Vec<u8> {
    let g = &grid.geometry;
    let cells = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| grid.cells[y * g.width + x])
        .collect();
    let small = OccupancyGrid {
        geometry: GridGeometry {
            width: w,
            height: h,
            ..*g
        },
        cells,
    };
    format_map(&small).into_bytes()
}

/// A small recording with awkward floats (-0.0, NaN ranges, tiny dts), as the writer
/// writes it.
fn recording_seed() -> Vec<u8> {
    let scan = Scan {
        time_s: 0.1,
        beams: vec![
            Beam {
                range_m: f32::NAN,
                angle_rad: -0.0,
                dt_s: 1e-7,
            },
            Beam {
                range_m: 2.25,
                angle_rad: 0.5,
                dt_s: 0.001,
            },
        ],
    };
    let odo = Odometry {
        time_s: 0.05,
        pose: Pose2::new(0.01, -0.0, 3.0),
    };
    let truth = StampedPose {
        t: 0.2,
        pose: Pose2::new(1.0, 2.0, -3.1),
    };
    let mut rec = Recording::from_streams(
        "seed",
        Pose2::default(),
        7,
        vec![scan],
        vec![odo],
        vec![truth],
    );
    rec.stack = Some(Default::default());
    recording_to_string(&rec).unwrap().into_bytes()
}

const YAML: &[u8] = b"image: m.pgm\nresolution: 0.05\norigin: [-5.0, 2.5, 0.0]\nnegate: 0\n\
occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n";

/// Two logs that replay: the first event of each channel of a course log, and its
/// first scan with the odometry after it; and the messages by type (`lcm_message`'s type byte first).
fn lcm_seeds(log: &[u8]) -> (Vec<Vec<u8>>, Vec<Vec<u8>>) {
    let events = LogReader::read_all(log, ReadMode::Strict).events;
    let mut firsts: Vec<_> = Vec::new();
    for e in &events {
        if !firsts
            .iter()
            .any(|f: &&botlab::lcm::log::Event| f.channel == e.channel)
        {
            firsts.push(e);
        }
    }
    let write = |evs: &[&botlab::lcm::log::Event]| {
        let mut w = LogWriter::new(Vec::new(), 0);
        for e in evs {
            w.write_event(e.timestamp_us, &e.channel, e.data).unwrap();
        }
        w.into_inner()
    };
    let lidar = firsts.iter().find(|e| e.channel == "LIDAR").unwrap();
    let odom = firsts.iter().find(|e| e.channel == "ODOMETRY").unwrap();
    let logs = vec![write(&[lidar, odom]), write(&firsts)];
    let pick = |c: &str| match c {
        "LIDAR" => Some(0),
        "ODOMETRY" | "TRUE_POSE" | "SLAM_POSE" => Some(1),
        "MBOT_MOTOR_COMMAND" => Some(5),
        "MBOT_ENCODERS" => Some(6),
        "MBOT_IMU" => Some(7),
        "MBOT_TIMESYNC" => Some(8),
        _ => None,
    };
    let messages = firsts
        .iter()
        .filter_map(|e| pick(&e.channel).map(|p| [&[p][..], &e.data[8..]].concat()))
        .collect();
    (logs, messages)
}

/// Valid files for a parser (each must parse).
fn seeds(p: &Parser) -> Vec<Vec<u8>> {
    let root = common::root();
    let dir_files = |dir: PathBuf, ext: &str| -> Vec<Vec<u8>> {
        let mut v: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == ext))
            .collect();
        v.sort();
        v.iter().map(|p| std::fs::read(p).unwrap()).collect()
    };
    match p.name {
        "scenario" => dir_files(root.join("scenarios"), "ron"),
        "stack_config" => {
            let mut v = dir_files(root.join("assets/stacks"), "ron");
            v.push(b"()".to_vec());
            v.push(b"(mode: Localization, filter: (particles: 50))".to_vec());
            v
        }
        "recording" => vec![recording_seed()],
        "map_file" => {
            let maze = read_map(&common::shared_data("botlab/astar/maze.map")).unwrap();
            let convex =
                read_map(&common::shared_data("botlab/maps/convex_10mx10m_5cm.map")).unwrap();
            let hex = read_map(&root.join("assets/hex_arena.map")).unwrap();
            vec![
                crop(&maze, 30, 8),
                crop(&convex, 24, 12),
                crop(&hex, 16, 16),
            ]
        }
        "ros_map" => vec![
            [YAML, b"\0P5\n3 2\n255\n", &[205, 254, 0, 254, 205, 0]].concat(),
            [YAML, b"\0P2\n# comment\n3 2\n255\n205 254 0\n254 205 0\n"].concat(),
            [YAML, b"\0P5 2 1 65535\n", &[0, 0, 255, 255]].concat(),
        ],
        "lcm_log" => {
            let (mut a, _) = lcm_seeds(&data("botlab/logs/drive_square_10mx10m_5cm.log"));
            a.extend(lcm_seeds(&data("botlab/logs/sweep_convex_10mx10m_5cm_offcenter.log")).0);
            a
        }
        "lcm_message" => lcm_seeds(&data("botlab/logs/drive_square_10mx10m_5cm.log")).1,
        "carmen" => {
            let log = data("carmen/intel.gfs.log");
            let mut kinds: Vec<(&[u8], usize)> = Vec::new();
            let mut out = Vec::new();
            for line in log.split_inclusive(|&b| b == b'\n') {
                let kind = line.split(|&b| b == b' ').next().unwrap_or_default();
                match kinds.iter_mut().find(|(k, _)| *k == kind) {
                    Some((_, n)) if *n >= 2 => continue,
                    Some((_, n)) => *n += 1,
                    None => kinds.push((kind, 1)),
                }
                out.extend_from_slice(line);
            }
            vec![out]
        }
        "relations" => vec![first_lines(&data("carmen/intel.relations"), 12)],
        "tum" => {
            let track: Vec<_> = (0..5)
                .map(|i| StampedPose {
                    t: f64::from(i) * 0.1,
                    pose: Pose2::new(f64::from(i), -1.5, 0.4 * f64::from(i) - 1.0),
                })
                .collect();
            vec![botlab::output::tum::format_tum(&track).into_bytes()]
        }
        "movingai_map" => vec![data("movingai/arena.map")],
        "movingai_scen" => vec![
            first_lines(&data("movingai/arena.map.scen"), 10),
            first_lines(&data("movingai/lak303d.map.scen"), 10),
        ],
        "course_poses" => ["empty", "filled", "narrow", "wide", "maze"]
            .iter()
            .map(|m| data(&format!("botlab/astar/{m}_poses.txt")))
            .chain([data("botlab/astar/convex_poses_fixed.txt")])
            .collect(),
        other => panic!("no seeds for parser {other}"),
    }
}

/// One random change of `v`; `other` is another valid file to splice from.
fn mutate(rng: &mut Xoshiro256PlusPlus, v: &mut Vec<u8>, other: &[u8]) {
    let at = |rng: &mut Xoshiro256PlusPlus, len: usize| rng.random_range(0..=len);
    match rng.random_range(0..8) {
        0 if !v.is_empty() => {
            let i = rng.random_range(0..v.len());
            v[i] ^= 1 << rng.random_range(0..8);
        }
        1 if !v.is_empty() => {
            let i = rng.random_range(0..v.len());
            v[i] = rng.random();
        }
        2 => {
            let n = at(rng, v.len());
            v.truncate(n);
        }
        3 => {
            let a = at(rng, v.len());
            let b = at(rng, v.len());
            v.drain(a.min(b)..a.max(b));
        }
        4 => {
            let a = at(rng, v.len());
            let b = at(rng, v.len());
            let piece = v[a.min(b)..a.max(b)].to_vec();
            let i = at(rng, v.len());
            v.splice(i..i, piece);
        }
        5 => {
            // Splice: the head of this file and the tail of the other.
            let i = at(rng, v.len());
            let j = at(rng, other.len());
            v.truncate(i);
            v.extend_from_slice(&other[j..]);
        }
        6 => {
            // Replace a whole token (picked uniformly, so the few header numbers of a
            // long file are hit too), or insert at the end.
            let sep = |b: u8| b.is_ascii_whitespace() || b",:()[]".contains(&b);
            let starts: Vec<usize> = (0..v.len())
                .filter(|&k| !sep(v[k]) && (k == 0 || sep(v[k - 1])))
                .collect();
            let i = match starts.len() {
                0 => v.len(),
                n => starts[rng.random_range(0..n)],
            };
            let end = (i..v.len()).find(|&k| sep(v[k])).unwrap_or(v.len());
            let s = AWKWARD[rng.random_range(0..AWKWARD.len())].as_bytes();
            v.splice(i..end, s.iter().copied());
        }
        _ => {
            let n = rng.random_range(1..16);
            let i = at(rng, v.len());
            let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            v.splice(i..i, bytes);
        }
    }
}

fn show(input: &[u8]) -> String {
    let s = input.escape_ascii().to_string();
    if s.len() > 2000 {
        format!("{}...", &s[..2000])
    } else {
        s
    }
}

/// Runs `p` on `input`, turning a panic into a report of the parser and the input.
fn run(p: &Parser, input: &[u8]) -> Result<(), String> {
    std::panic::catch_unwind(|| check(p, input)).unwrap_or_else(|e| {
        let msg = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        panic!("{} panicked on input b\"{}\": {msg}", p.name, show(input))
    })
}

#[test]
fn valid_files_parse_and_mutations_never_panic_and_errors_name_file_and_place() {
    for (k, p) in ALL.iter().enumerate() {
        let seeds = seeds(p);
        assert!(!seeds.is_empty());
        for s in &seeds {
            if let Err(e) = run(p, s) {
                panic!(
                    "{}: a valid file does not parse: {e}\ninput b\"{}\"",
                    p.name,
                    show(s)
                );
            }
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x7_0005 + k as u64);
        let (mut ok, mut err) = (0, 0);
        for i in 0..seeds.len() * MUTATIONS_PER_SEED {
            let mut v = seeds[i % seeds.len()].clone();
            let other = &seeds[rng.random_range(0..seeds.len())];
            for _ in 0..rng.random_range(1..5) {
                mutate(&mut rng, &mut v, other);
            }
            match run(p, &v) {
                Ok(()) => ok += 1,
                Err(_) => err += 1,
            }
        }
        for _ in 0..RANDOM_INPUTS {
            let n = rng.random_range(0..600);
            let mut v = vec![0u8; n];
            rng.fill_bytes(&mut v);
            let _ = run(p, &v);
        }
        // Not vacuous: mutations of valid files must be refused (with a place) as well
        // as accepted.
        assert!(err > 0, "{}: no mutation was refused ({ok} parsed)", p.name);
        eprintln!("{}: {ok} mutations parsed, {err} refused", p.name);
    }
}

#[test]
fn real_files_parse_whole() {
    let whole = [
        ("map_file", "botlab/astar/maze.map"),
        ("lcm_log", "botlab/logs/drive_square_10mx10m_5cm.log"),
        ("carmen", "carmen/intel.gfs.log"),
        ("relations", "carmen/intel.relations"),
        ("movingai_map", "movingai/hrt201d.map"),
        ("movingai_scen", "movingai/hrt201d.map.scen"),
    ];
    for (name, rel) in whole {
        let p = ALL.iter().find(|p| p.name == name).unwrap();
        if let Err(e) = run(p, &data(rel)) {
            panic!("{name}: {rel} does not parse: {e}");
        }
    }
    // The template's convex poses file has a 4-field record: refused, at that record.
    let p = ALL.iter().find(|p| p.name == "course_poses").unwrap();
    let e = run(p, &data("botlab/astar/convex_poses.txt")).unwrap_err();
    assert!(
        e.starts_with("fuzz/maze_poses.txt: record 3 (line 4)"),
        "{e}"
    );
}

#[test]
fn ros_maps_round_trip_through_the_writer() {
    let dir = common::scratch("ros_map_round_trip");
    let maze = read_map(&common::shared_data("botlab/astar/maze.map")).unwrap();
    let grid = parse_map_bytes(&crop(&maze, 30, 8), "crop").unwrap();
    let (pgm, yaml) = (dir.join("m.pgm"), dir.join("m.yaml"));
    write_pgm_yaml(&grid, &pgm, &yaml).unwrap();
    let back = read_pgm_yaml(&yaml).unwrap();
    // Trinary: each cell keeps its class.
    let class = |l: i8| l.signum();
    assert_eq!(
        back.cells.iter().map(|&l| class(l)).collect::<Vec<_>>(),
        grid.cells.iter().map(|&l| class(l)).collect::<Vec<_>>()
    );
    // The in-memory entry reads the same files the same way.
    let mem = parse_pgm_yaml(
        &std::fs::read_to_string(&yaml).unwrap(),
        &yaml,
        &std::fs::read(&pgm).unwrap(),
        &pgm,
    )
    .unwrap();
    assert_eq!(mem, back);
}
