//! Every file parser of botlab behind one signature, for the property tests
//! (`tests/parsers_never_panic.rs`) and the fuzz targets (`fuzz/fuzz_targets/`), which
//! include this file by path so that both run exactly the same checks.
//!
//! A parser here takes the bytes of a file and a file name, runs the library's
//! in-memory entry point and what the stack then does with a parsed file (convert it to
//! scans, grids, waypoints), and round-trips it through the writer where one exists.
//! [`check`] panics, which is a crash to the fuzzer and a failure to a test, when an
//! error does not start with the file name and a place (line, byte offset, record or
//! field), or when a round trip changes the data. A single allocation over
//! [`ALLOCATION_LIMIT`] aborts the process ([`AllocationGuard`]): a length field must
//! never make a parser allocate gigabytes.
#![allow(dead_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};

use botlab::config::StackConfig;
use botlab::eval::relations::parse_relations;
use botlab::eval::{course_suite, movingai};
use botlab::lcm::channels::CourseMessage;
use botlab::lcm::codec::LcmMessage;
use botlab::lcm::lidar::LidarMsg;
use botlab::lcm::log::{LogReader, ReadMode};
use botlab::lcm::log_io::{LogFile, LogWriter};
use botlab::lcm::slam_types::{OccupancyGridMsg, ParticlesMsg, RobotPathMsg};
use botlab::lcm::types::{EncoderMsg, ImuMsg, MotorCommandMsg, PoseMsg, TimestampMsg};
use botlab::mapping::map_file::{format_map, parse_map_bytes};
use botlab::mapping::ros_map::parse_pgm_yaml;
use botlab::replay::carmen::parse_carmen;
use botlab::replay::carmen_stream::{carmen_stream, sorted_laser_poses};
use botlab::replay::recording::{parse_recording, recording_to_string};
use botlab::replay::stream::{ScanTiming, SensorStream};
use botlab::run::scenario::{Scenario, WorldSource};

/// The largest single allocation a parser may make on the inputs fed here (all far
/// below 1 MiB, real files a few MB).
pub const ALLOCATION_LIMIT: usize = 256 << 20;

/// The system allocator, aborting with a message on any allocation over
/// [`ALLOCATION_LIMIT`] (an allocator must not unwind, so it cannot panic).
pub struct AllocationGuard;

// SAFETY: every call is forwarded unchanged to `System`, or the process aborts.
unsafe impl GlobalAlloc for AllocationGuard {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        refuse_huge(layout.size());
        // SAFETY: the caller's contract for `alloc` is passed on as is.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        refuse_huge(layout.size());
        // SAFETY: as for `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        refuse_huge(new_size);
        // SAFETY: as for `alloc`; `ptr` came from `System` with `layout`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

fn refuse_huge(size: usize) {
    if size > ALLOCATION_LIMIT {
        use std::io::Write;
        // No formatting: that could allocate inside the allocator.
        let _ = std::io::stderr()
            .write_all(b"parser_harness: a single allocation over 256 MiB; aborting\n");
        std::process::abort();
    }
}

#[global_allocator]
static GUARD: AllocationGuard = AllocationGuard;

/// One file format: its name, the file names its errors must start with, and the
/// parser (the error as text).
#[derive(Clone, Copy)]
pub struct Parser {
    /// Short name (also the fuzz seed folder's name).
    pub name: &'static str,
    /// The file name(s) given to the parser; an error starts with one of them.
    pub files: &'static [&'static str],
    /// Parses the bytes, uses the result as the stack would, checks round trips.
    pub parse: fn(&[u8]) -> Result<(), String>,
}

/// Runs `p` on `data`: returns `Ok` or the error text, and panics when the error does
/// not name the file and a place, or a round trip inside the parser failed.
pub fn check(p: &Parser, data: &[u8]) -> Result<(), String> {
    let result = (p.parse)(data);
    if let Err(e) = &result {
        let rest = p
            .files
            .iter()
            .find_map(|f| e.strip_prefix(f).and_then(|r| r.strip_prefix(':')))
            .unwrap_or_else(|| panic!("{}: error does not start with `file:`: {e}", p.name));
        assert!(
            names_place(rest),
            "{}: error names the file but no place: {e}",
            p.name
        );
    }
    result
}

/// The fuzz entry of a target covering several parsers: the first byte picks the
/// parser, the rest is the file.
pub fn fuzz_one_of(parsers: &[Parser], data: &[u8]) {
    if let Some((&pick, file)) = data.split_first() {
        let _ = check(&parsers[usize::from(pick) % parsers.len()], file);
    }
}

/// What may follow `file:` in an error: a line (`12:` or `12: `), a byte offset, a
/// record, a missing or named field (`stack: filter.particles ...`), a pixel, or the
/// one whole-file condition of a log with nothing to replay.
fn names_place(rest: &str) -> bool {
    let r = rest.trim_start();
    let starts_digit = r.starts_with(|c: char| c.is_ascii_digit());
    let field = r.split_once(": ").is_some_and(|(f, _)| {
        !f.is_empty()
            && f.chars()
                .all(|c| c.is_ascii_alphanumeric() || "_.".contains(c))
    });
    starts_digit
        || field
        || [
            "byte offset ",
            "line ",
            "record ",
            "missing field `",
            "no LIDAR scans",
            "magic ",
            "width ",
            "height ",
            "maxval ",
            "size ",
            "raster ends",
            "pixel ",
            "file ends before the ",
        ]
        .iter()
        .any(|p| r.starts_with(p))
}

/// The text of a file, or the error its reader gives for invalid UTF-8 (`file: line N,
/// byte offset B: ...`, from `botlab::core::text_file`).
fn text<'a>(data: &'a [u8], file: &str) -> Result<&'a str, String> {
    botlab::core::text_file::utf8(data).map_err(|e| format!("{file}: {e}"))
}

/// Shorthand: an error as text.
fn txt<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

pub const SCENARIO: Parser = Parser {
    name: "scenario",
    files: &["fuzz/scenario.ron"],
    parse: |data| {
        let t = text(data, "fuzz/scenario.ron")?;
        let s = Scenario::parse(t, "fuzz/scenario.ron", PathBuf::new()).map_err(txt)?;
        // What a run does next (a `MapFile` world would read another file: not here).
        if let WorldSource::Ascii(_) = s.world {
            s.world_grid()
                .map_err(|e| format!("fuzz/scenario.ron: {e}"))?;
        }
        let _ = s.task.waypoints(&s.start);
        Ok(())
    },
};

pub const STACK_CONFIG: Parser = Parser {
    name: "stack_config",
    files: &["fuzz/stack.ron"],
    parse: |data| {
        let t = text(data, "fuzz/stack.ron")?;
        StackConfig::parse(t, "fuzz/stack.ron")
            .map(drop)
            .map_err(txt)
    },
};

pub const RECORDING: Parser = Parser {
    name: "recording",
    files: &["fuzz/recording.ron"],
    parse: |data| {
        let t = text(data, "fuzz/recording.ron")?;
        let rec = parse_recording(t, "fuzz/recording.ron").map_err(txt)?;
        let _ = rec.to_sensor_stream();
        // The writer's text reads back to a recording that writes the same text
        // (bit-exact floats, NaN ranges included).
        let written = recording_to_string(&rec).expect("a read recording can be written");
        let back = parse_recording(&written, "rewritten.ron")
            .unwrap_or_else(|e| panic!("written recording does not read back: {e}\n{written}"));
        assert_eq!(recording_to_string(&back).unwrap(), written);
        Ok(())
    },
};

pub const MAP_FILE: Parser = Parser {
    name: "map_file",
    files: &["fuzz/grid.map"],
    parse: |data| {
        let g = parse_map_bytes(data, "fuzz/grid.map").map_err(txt)?;
        // The course writer's bytes read back to the same cells and sizes (the header's
        // doubles are rounded to 6 digits by design, so only they may move).
        let written = format_map(&g);
        let back = parse_map_bytes(written.as_bytes(), "rewritten.map")
            .unwrap_or_else(|e| panic!("written map does not read back: {e}"));
        assert_eq!(back.cells, g.cells);
        assert_eq!(
            (back.geometry.width, back.geometry.height),
            (g.geometry.width, g.geometry.height)
        );
        assert_eq!(format_map(&back), written);
        Ok(())
    },
};

pub const ROS_MAP: Parser = Parser {
    name: "ros_map",
    files: &["fuzz/map.yaml", "fuzz/map.pgm"],
    parse: |data| {
        // The YAML's text, a NUL byte, then the PGM's bytes.
        let (yaml, pgm) = match data.iter().position(|&b| b == 0) {
            Some(i) => (&data[..i], &data[i + 1..]),
            None => (data, &[][..]),
        };
        let yaml = text(yaml, "fuzz/map.yaml")?;
        parse_pgm_yaml(
            yaml,
            Path::new("fuzz/map.yaml"),
            pgm,
            Path::new("fuzz/map.pgm"),
        )
        .map(drop)
        .map_err(txt)
    },
};

/// A log's events, each decoded by its channel and used as the replay uses it; the
/// whole stream as `botlab replay` reads it; and the events written back with
/// [`LogWriter`] read back identical.
pub const LCM_LOG: Parser = Parser {
    name: "lcm_log",
    files: &["fuzz/events.log"],
    parse: |data| {
        let outcome = LogReader::read_all(data, ReadMode::Resync);
        let mut writer = LogWriter::new(Vec::new(), 0);
        for ev in &outcome.events {
            use_message(CourseMessage::decode(&ev.channel, ev.data));
            writer
                .write_event(ev.timestamp_us, &ev.channel, ev.data)
                .expect("an event read from a log can be written");
        }
        let rewritten = writer.into_inner();
        let back = LogReader::read_all(&rewritten, ReadMode::Strict);
        assert!(
            back.damage.is_empty(),
            "rewritten log is damaged: {:?}",
            back.damage
        );
        assert_eq!(back.events.len(), outcome.events.len());
        for (a, b) in back.events.iter().zip(&outcome.events) {
            assert_eq!(
                (&a.channel, a.data, a.timestamp_us),
                (&b.channel, b.data, b.timestamp_us)
            );
        }
        let file = LogFile {
            path: PathBuf::from("fuzz/events.log"),
            bytes: data.to_vec(),
        };
        let timing = ScanTiming {
            time_offset_s: 0.1,
            spread_period_s: 0.1,
        };
        SensorStream::from_log(&file, "TRUE_POSE", &timing)
            .map(drop)
            .map_err(txt)
    },
};

/// What the replay does with a decoded message: scans, poses, grids.
fn use_message(m: Option<Result<CourseMessage, botlab::lcm::codec::DecodeError>>) {
    match m {
        Some(Ok(CourseMessage::Lidar(l))) => drop(l.to_scan()),
        Some(Ok(
            CourseMessage::Odometry(p) | CourseMessage::TruePose(p) | CourseMessage::SlamPose(p),
        )) => {
            let _ = (p.to_stamped(), p.to_odometry());
        }
        Some(Ok(CourseMessage::SlamMap(g))) => drop(g.to_grid()),
        _ => {}
    }
}

/// Decodes the message as type number `data[0]` (the fingerprint is put in front, so
/// the fuzzer works on the members), uses it, and checks that encoding it gives the
/// same bytes (LCM's encoding is one-to-one).
pub const LCM_MESSAGE: Parser = Parser {
    name: "lcm_message",
    files: &["fuzz/message"],
    parse: |data| {
        let Some((&pick, members)) = data.split_first() else {
            return Ok(());
        };
        fn exact<T: LcmMessage>(members: &[u8], then: impl FnOnce(&T)) -> Result<(), String> {
            let mut msg = T::FINGERPRINT.to_be_bytes().to_vec();
            msg.extend_from_slice(members);
            let m = T::decode(&msg).map_err(|e| format!("fuzz/message: {e}"))?;
            then(&m);
            assert_eq!(
                m.encode(),
                msg,
                "{} does not re-encode to its bytes",
                T::TYPE_NAME
            );
            Ok(())
        }
        match pick % 9 {
            0 => exact::<LidarMsg>(members, |m| drop(m.to_scan())),
            1 => exact::<PoseMsg>(members, |m| {
                let _ = (m.to_stamped(), m.to_odometry());
            }),
            2 => exact::<OccupancyGridMsg>(members, |m| drop(m.to_grid())),
            3 => exact::<ParticlesMsg>(members, |_| {}),
            4 => exact::<RobotPathMsg>(members, |_| {}),
            5 => exact::<MotorCommandMsg>(members, |_| {}),
            6 => exact::<EncoderMsg>(members, |_| {}),
            7 => exact::<ImuMsg>(members, |_| {}),
            _ => exact::<TimestampMsg>(members, |_| {}),
        }
    },
};

pub const CARMEN: Parser = Parser {
    name: "carmen",
    files: &["fuzz/intel.log"],
    parse: |data| {
        let t = text(data, "fuzz/intel.log")?;
        let log = parse_carmen(t, "fuzz/intel.log").map_err(txt)?;
        // What `botlab replay-carmen` does: a stream on its own odometry, and one on the
        // laser poses.
        let poses = sorted_laser_poses(&log);
        drop(carmen_stream(&log, None).into_sensor_stream());
        drop(carmen_stream(&log, Some(&poses)));
        Ok(())
    },
};

pub const RELATIONS: Parser = Parser {
    name: "relations",
    files: &["fuzz/intel.relations"],
    parse: |data| {
        let t = text(data, "fuzz/intel.relations")?;
        parse_relations(t, "fuzz/intel.relations")
            .map(drop)
            .map_err(txt)
    },
};

pub const TUM: Parser = Parser {
    name: "tum",
    files: &["fuzz/trajectory.tum"],
    parse: |data| {
        let t = text(data, "fuzz/trajectory.tum")?;
        let track = botlab::output::tum::parse_tum(t, "fuzz/trajectory.tum")?;
        // The writer's text reads back to as many poses.
        let written = botlab::output::tum::format_tum(&track);
        let back = botlab::output::tum::parse_tum(&written, "rewritten.tum")
            .unwrap_or_else(|e| panic!("written trajectory does not read back: {e}"));
        assert_eq!(back.len(), track.len());
        Ok(())
    },
};

pub const MOVINGAI_MAP: Parser = Parser {
    name: "movingai_map",
    files: &["fuzz/bench.map"],
    parse: |data| {
        let t = text(data, "fuzz/bench.map")?;
        let m = movingai::parse_map(t, "fuzz/bench.map").map_err(txt)?;
        drop(m.passability());
        Ok(())
    },
};

pub const MOVINGAI_SCEN: Parser = Parser {
    name: "movingai_scen",
    files: &["fuzz/bench.map.scen"],
    parse: |data| {
        let t = text(data, "fuzz/bench.map.scen")?;
        movingai::parse_scen(t, "fuzz/bench.map.scen")
            .map(drop)
            .map_err(txt)
    },
};

pub const COURSE_POSES: Parser = Parser {
    name: "course_poses",
    files: &["fuzz/maze_poses.txt"],
    parse: |data| {
        let t = text(data, "fuzz/maze_poses.txt")?;
        course_suite::parse_poses(t, "fuzz/maze_poses.txt")
            .map(drop)
            .map_err(txt)
    },
};

/// Every parser, for the property tests.
pub const ALL: &[Parser] = &[
    SCENARIO,
    STACK_CONFIG,
    RECORDING,
    MAP_FILE,
    ROS_MAP,
    LCM_LOG,
    LCM_MESSAGE,
    CARMEN,
    RELATIONS,
    TUM,
    MOVINGAI_MAP,
    MOVINGAI_SCEN,
    COURSE_POSES,
];

/// The fuzz targets' groups (first byte picks the parser): RON files.
pub const RON_FILES: &[Parser] = &[SCENARIO, STACK_CONFIG, RECORDING];
/// CARMEN logs and what scores them.
pub const CARMEN_FILES: &[Parser] = &[CARMEN, RELATIONS, TUM];
/// Planning benchmarks.
pub const PLANNING_FILES: &[Parser] = &[MOVINGAI_MAP, MOVINGAI_SCEN, COURSE_POSES];
