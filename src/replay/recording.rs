//! A recorded sensor stream as a RON file, so a simulated run can be replayed through
//! the same schedule as a log.
//!
//! A [`Recording`] is the run's name, start pose, seed and its events (scans, odometry,
//! true poses) in time order (non-decreasing `time_s`; checked on write and on read).
//!
//! File layout, plain RON, one event a line so that error positions point at the event:
//! ```text
//! (
//!     name: "square",
//!     start: (x:0.0,y:0.0,theta:0.0),
//!     seed: 7,
//!     events: [
//!         Odometry((time_s:0.1,pose:(x:0.01,y:0.0,theta:0.0))),
//!         Scan((time_s:0.1,ranges:[1.5,2.25],angles:[0.0,0.5],dts:[0.0,0.001])),
//!         Truth((t:0.1,pose:(x:0.01,y:0.0,theta:0.0))),
//!     ],
//! )
//! ```
//! A scan's beams are three parallel arrays (`ranges`, `angles`, `dts`, beam `i` is
//! `(ranges[i], angles[i], dts[i])`), `dts` omitted when every beam's `dt_s` is +0.0:
//! about 17 bytes a beam (measured) instead of about 50 for a list of beam structs.
//!
//! Exactness: ron 0.12 prints `f32`/`f64` with `Debug`, Rust's shortest representation
//! that parses back to the same value, and parses each float straight into its own type
//! (no `f64` → `f32` double rounding), so every value, `-0.0` included, round-trips
//! bit for bit (tested). Errors name the file, and for parse errors line and column.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::geometry::{Pose2, StampedPose};
use crate::replay::stream::SensorStream;
use crate::sensor::{Beam, Odometry, Scan};

/// A recorded run: where and how it started, and its sensor events in time order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Recording {
    /// Name of the run (world, scenario).
    pub name: String,
    /// The robot's start pose, world frame.
    pub start: Pose2,
    /// The seed the run was made with.
    pub seed: u64,
    /// The stack configuration of the run, so a replay repeats it (optional).
    #[serde(default)]
    pub stack: Option<crate::config::StackConfig>,
    /// The events, `time_s` non-decreasing.
    #[serde(deserialize_with = "ordered_events")]
    pub events: Vec<RecordedEvent>,
}

/// One recorded sensor event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum RecordedEvent {
    /// A lidar turn (stored as parallel arrays, see the module header).
    Scan(#[serde(with = "compact_scan")] Scan),
    /// An odometry sample.
    Odometry(#[serde(with = "OdometryDef")] Odometry),
    /// The true pose.
    Truth(#[serde(with = "StampedPoseDef")] StampedPose),
}

impl RecordedEvent {
    /// The event's time, s.
    pub fn time_s(&self) -> f64 {
        match self {
            RecordedEvent::Scan(s) => s.time_s,
            RecordedEvent::Odometry(o) => o.time_s,
            RecordedEvent::Truth(p) => p.t,
        }
    }
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// The file could not be read or written (or is not UTF-8).
    #[error("{file}: {err}")]
    Io {
        /// The file.
        file: String,
        /// The cause.
        err: std::io::Error,
    },
    /// The text is not a valid recording.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// The recording cannot be written: events out of order, or serialisation failed.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
}

impl Recording {
    /// A recording of the given streams, each sorted by time, merged into one
    /// time-ordered event list (stable: at equal times odometry, then truth, then scans).
    pub fn from_streams(
        name: impl Into<String>,
        start: Pose2,
        seed: u64,
        scans: Vec<Scan>,
        odometry: Vec<Odometry>,
        truth: Vec<StampedPose>,
    ) -> Self {
        let mut events: Vec<RecordedEvent> = (odometry.into_iter().map(RecordedEvent::Odometry))
            .chain(truth.into_iter().map(RecordedEvent::Truth))
            .chain(scans.into_iter().map(RecordedEvent::Scan))
            .collect();
        events.sort_by(|a, b| a.time_s().total_cmp(&b.time_s()));
        Self {
            name: name.into(),
            start,
            seed,
            stack: None,
            events,
        }
    }

    /// Times of the first and last events, s; `None` when there are none.
    pub fn time_span(&self) -> Option<(f64, f64)> {
        Some((self.events.first()?.time_s(), self.events.last()?.time_s()))
    }

    /// The events split by kind into a replayable stream, each channel in time order
    /// (`known` is left empty).
    pub fn to_sensor_stream(&self) -> SensorStream {
        let mut s = SensorStream::default();
        for e in &self.events {
            match e {
                RecordedEvent::Scan(x) => s.scans.push(x.clone()),
                RecordedEvent::Odometry(x) => s.odometry.push(*x),
                RecordedEvent::Truth(x) => s.truth.push(*x),
            }
        }
        s.sort();
        s
    }

    /// The index of the first event earlier than the one before it (or with a NaN time).
    fn first_out_of_order(&self) -> Option<usize> {
        let mut prev = f64::NEG_INFINITY;
        for (i, e) in self.events.iter().enumerate() {
            let t = e.time_s();
            if !follows(t, prev) {
                return Some(i);
            }
            prev = t;
        }
        None
    }
}

/// Writes a recording as RON, one event a line.
///
/// # Errors
/// Events out of time order (or with a NaN time), or the file cannot be written.
pub fn write_recording(path: impl AsRef<Path>, rec: &Recording) -> Result<(), RecordingError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let text = recording_to_string(rec).map_err(|message| RecordingError::Invalid {
        file: file.clone(),
        message,
    })?;
    std::fs::write(path, text).map_err(|source| RecordingError::Io { file, err: source })
}

/// A recording's RON text (the layout of the module header).
///
/// # Errors
/// Events out of time order, or ron refuses a value.
pub fn recording_to_string(rec: &Recording) -> Result<String, String> {
    if let Some(i) = rec.first_out_of_order() {
        return Err(format!(
            "event {i} at {} s is earlier than the one before it",
            rec.events[i].time_s()
        ));
    }
    fn ron<T: Serialize + ?Sized>(v: &T) -> Result<String, String> {
        ron::to_string(v).map_err(|e| e.to_string())
    }
    let mut out = String::with_capacity(64 + rec.events.len() * 64);
    // Writing into a String cannot fail.
    let _ = write!(
        out,
        "(\n    name: {},\n    start: {},\n    seed: {},\n",
        ron(&rec.name)?,
        ron(&rec.start)?,
        rec.seed
    );
    if let Some(stack) = &rec.stack {
        let _ = writeln!(out, "    stack: Some({}),", ron(stack)?);
    }
    out.push_str("    events: [\n");
    for e in &rec.events {
        out.push_str("        ");
        out.push_str(&ron(e)?);
        out.push_str(",\n");
    }
    out.push_str("    ],\n)\n");
    Ok(out)
}

/// Reads a recording written by [`write_recording`] (or any RON of the same shape).
///
/// # Errors
/// The file cannot be read, or its text is not a recording: the error names file, line
/// and column.
pub fn read_recording(path: impl AsRef<Path>) -> Result<Recording, RecordingError> {
    let path = path.as_ref();
    let file = path.display().to_string();
    let text =
        crate::core::text_file::read_to_string(path).map_err(|source| RecordingError::Io {
            file: file.clone(),
            err: source,
        })?;
    parse_recording(&text, &file)
}

/// Parses recording text; `file` names it in errors.
///
/// # Errors
/// The text is not a recording (line and column of the fault), or its stack
/// configuration has a bad value (the field is named).
pub fn parse_recording(text: &str, file: &str) -> Result<Recording, RecordingError> {
    let rec: Recording =
        ron::from_str(text).map_err(|e: ron::error::SpannedError| RecordingError::Parse {
            file: file.to_string(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })?;
    // The replay runs with this configuration: checked as a scenario's is.
    if let Some(stack) = &rec.stack {
        stack.validate().map_err(|m| RecordingError::Invalid {
            file: file.to_string(),
            message: format!("stack: {m}"),
        })?;
    }
    Ok(rec)
}

/// True when an event at `t` may follow one at `prev` (false for a NaN time).
fn follows(t: f64, prev: f64) -> bool {
    t >= prev
}

/// Deserialises the event list, rejecting an event earlier than the one before it.
fn ordered_events<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<RecordedEvent>, D::Error> {
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = Vec<RecordedEvent>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a list of events in time order")
        }
        fn visit_seq<A: serde::de::SeqAccess<'de>>(
            self,
            mut seq: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0));
            let mut prev = f64::NEG_INFINITY;
            while let Some(e) = seq.next_element::<RecordedEvent>()? {
                let t = e.time_s();
                if !follows(t, prev) {
                    return Err(serde::de::Error::custom(format!(
                        "event {} at {t} s is earlier than the one before it at {prev} s",
                        out.len()
                    )));
                }
                prev = t;
                out.push(e);
            }
            Ok(out)
        }
    }
    d.deserialize_seq(V)
}

/// [`Odometry`] with unknown fields refused.
#[derive(Serialize, Deserialize)]
#[serde(remote = "Odometry", deny_unknown_fields)]
struct OdometryDef {
    time_s: f64,
    pose: Pose2,
}

/// [`StampedPose`] with unknown fields refused.
#[derive(Serialize, Deserialize)]
#[serde(remote = "StampedPose", deny_unknown_fields)]
struct StampedPoseDef {
    t: f64,
    pose: Pose2,
}

/// A [`Scan`] as parallel arrays.
mod compact_scan {
    use super::*;

    /// The stored form.
    #[derive(Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct ScanRecord {
        time_s: f64,
        ranges: Vec<f32>,
        angles: Vec<f32>,
        /// Empty when every `dt_s` is +0.0.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        dts: Vec<f32>,
    }

    pub fn serialize<S: Serializer>(scan: &Scan, s: S) -> Result<S::Ok, S::Error> {
        let b = &scan.beams;
        let all_zero = b.iter().all(|x| x.dt_s.to_bits() == 0);
        ScanRecord {
            time_s: scan.time_s,
            ranges: b.iter().map(|x| x.range_m).collect(),
            angles: b.iter().map(|x| x.angle_rad).collect(),
            dts: if all_zero {
                Vec::new()
            } else {
                b.iter().map(|x| x.dt_s).collect()
            },
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Scan, D::Error> {
        let r = ScanRecord::deserialize(d)?;
        let n = r.ranges.len();
        if r.angles.len() != n || !(r.dts.is_empty() || r.dts.len() == n) {
            return Err(serde::de::Error::custom(format!(
                "scan at {} s: {n} ranges, {} angles and {} dts (dts may be omitted)",
                r.time_s,
                r.angles.len(),
                r.dts.len()
            )));
        }
        let beams = (0..n)
            .map(|i| Beam {
                range_m: r.ranges[i],
                angle_rad: r.angles[i],
                dt_s: r.dts.get(i).copied().unwrap_or(0.0),
            })
            .collect();
        Ok(Scan {
            time_s: r.time_s,
            beams,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::seeded;
    use rand::RngExt;

    fn beam(range_m: f32, angle_rad: f32, dt_s: f32) -> Beam {
        Beam {
            range_m,
            angle_rad,
            dt_s,
        }
    }

    fn awkward() -> Recording {
        let pose = Pose2::new(0.1, -0.0, 0.123_456_789_012_345_68);
        Recording {
            name: "awk\"ward\n".to_string(),
            start: Pose2::new(1.0 / 3.0, -2.0 / 7.0, std::f64::consts::PI),
            seed: u64::MAX,
            stack: Some(crate::config::StackConfig::default()),
            events: vec![
                RecordedEvent::Odometry(Odometry { time_s: 0.1, pose }),
                RecordedEvent::Scan(Scan {
                    time_s: 0.1,
                    beams: vec![
                        beam(0.1, 1e-7, -0.0),
                        beam(f32::MAX, f32::MIN_POSITIVE, 1e-45),
                        beam(3.4028e38, -0.0, 0.3),
                    ],
                }),
                RecordedEvent::Scan(Scan {
                    time_s: 1.0 + f64::EPSILON,
                    beams: vec![beam(1.0 / 3.0, -std::f32::consts::PI, 0.0)],
                }),
                RecordedEvent::Truth(StampedPose {
                    t: 2.000_000_000_000_000_4,
                    pose: Pose2::new(5e-324, 1e300, -1.0 / 3.0),
                }),
            ],
        }
    }

    /// Every float of a recording as bits, in order.
    fn bits(r: &Recording) -> Vec<u64> {
        let p = |p: &Pose2| [p.x.to_bits(), p.y.to_bits(), p.theta.to_bits()];
        let mut out = p(&r.start).to_vec();
        for e in &r.events {
            out.push(e.time_s().to_bits());
            match e {
                RecordedEvent::Scan(s) => out.extend(s.beams.iter().flat_map(|b| {
                    [b.range_m, b.angle_rad, b.dt_s].map(|v| u64::from(v.to_bits()))
                })),
                RecordedEvent::Odometry(o) => out.extend(p(&o.pose)),
                RecordedEvent::Truth(t) => out.extend(p(&t.pose)),
            }
        }
        out
    }

    #[test]
    fn awkward_floats_round_trip_bit_exactly() {
        let rec = awkward();
        let dir = std::env::temp_dir().join(format!("botlab-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("awkward.ron");
        write_recording(&path, &rec).unwrap();
        let back = read_recording(&path).unwrap();
        assert_eq!(back.name, rec.name);
        assert_eq!(back.seed, u64::MAX);
        assert_eq!(bits(&back), bits(&rec));
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("dts:[-0.0,1e-45,0.3]"), "{text}");
        // The all-zero scan omits its dts.
        assert_eq!(text.matches("dts:").count(), 1, "{text}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn time_span_and_stream_split() {
        let rec = awkward();
        assert_eq!(rec.time_span(), Some((0.1, 2.000_000_000_000_000_4)));
        assert_eq!(Recording::default().time_span(), None);
        let s = rec.to_sensor_stream();
        assert_eq!((s.scans.len(), s.odometry.len(), s.truth.len()), (2, 1, 1));
        let merged = Recording::from_streams(
            rec.name.clone(),
            rec.start,
            rec.seed,
            s.scans.clone(),
            s.odometry.clone(),
            s.truth.clone(),
        );
        assert_eq!(
            Recording {
                stack: rec.stack.clone(),
                ..merged
            },
            rec
        );
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let text = "(\n    name: \"x\",\n    start: (x: 0.0, y: 0.0, theta: 0.0),\n    seed: 1,\n    events: [\n        Truth((t: 1.0, pose: (x: 0.0, y: 0.0, theta: 0.0), extra: 1)),\n    ],\n)\n";
        let e = parse_recording(text, "bad.ron").unwrap_err().to_string();
        assert!(e.starts_with("bad.ron:6:"), "{e}");
        let unordered = "(name: \"x\", start: (x: 0.0, y: 0.0, theta: 0.0), seed: 1, events: [\n\
            Odometry((time_s: 2.0, pose: (x: 0.0, y: 0.0, theta: 0.0))),\n\
            Odometry((time_s: 1.0, pose: (x: 0.0, y: 0.0, theta: 0.0))),\n])";
        let e = parse_recording(unordered, "u.ron").unwrap_err().to_string();
        assert!(e.starts_with("u.ron:3:") && e.contains("earlier"), "{e}");
        let ragged = "(name: \"x\", start: (x: 0.0, y: 0.0, theta: 0.0), seed: 1, events: [\n\
            Scan((time_s: 2.0, ranges: [1.0, 2.0], angles: [0.0])),\n])";
        let e = parse_recording(ragged, "r.ron").unwrap_err().to_string();
        assert!(
            e.starts_with("r.ron:2:") && e.contains("2 ranges, 1 angles"),
            "{e}"
        );
        let missing = read_recording("/nonexistent/rec.ron")
            .unwrap_err()
            .to_string();
        assert!(missing.starts_with("/nonexistent/rec.ron: "), "{missing}");
        let mut rec = awkward();
        rec.events.swap(0, 3);
        let e = write_recording("/tmp/never-written.ron", &rec)
            .unwrap_err()
            .to_string();
        assert!(e.contains("event 1 at 0.1 s is earlier"), "{e}");
    }

    #[test]
    fn a_bad_stack_in_a_recording_is_refused_with_its_field() {
        // The stack of a recording was not validated: 0 particles reached the replay.
        let text = "(name: \"x\", start: (x: 0.0, y: 0.0, theta: 0.0), seed: 1,\n\
            stack: Some((filter: (particles: 0))), events: [])";
        let e = parse_recording(text, "s.ron").unwrap_err().to_string();
        assert_eq!(e, "s.ron: stack: filter.particles must be > 0");
        let ok = text.replace("particles: 0", "particles: 5");
        assert_eq!(
            parse_recording(&ok, "s.ron")
                .unwrap()
                .stack
                .unwrap()
                .filter
                .particles,
            5
        );
    }

    #[test]
    fn many_beams_round_trip_compactly_and_their_times_are_printed() {
        let (n_scans, n_beams) = (400, 300);
        let mut rng = seeded(3);
        let scans: Vec<Scan> = (0..n_scans)
            .map(|i| Scan {
                time_s: i as f64 * 0.1,
                beams: (0..n_beams)
                    .map(|j| {
                        let r: f32 = rng.random();
                        beam(10.0 * r, j as f32 * 0.021, 0.0)
                    })
                    .collect(),
            })
            .collect();
        let odometry = (0..n_scans)
            .map(|i| Odometry {
                time_s: i as f64 * 0.1,
                pose: Pose2::new(rng.random(), rng.random(), rng.random()),
            })
            .collect();
        let rec = Recording::from_streams("speed", Pose2::default(), 1, scans, odometry, vec![]);
        let path =
            std::env::temp_dir().join(format!("botlab-rec-speed-{}.ron", std::process::id()));
        let t0 = std::time::Instant::now();
        write_recording(&path, &rec).unwrap();
        let t_write = t0.elapsed().as_secs_f64();
        let bytes = std::fs::metadata(&path).unwrap().len();
        let t1 = std::time::Instant::now();
        let back = read_recording(&path).unwrap();
        let t_read = t1.elapsed().as_secs_f64();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(bits(&back), bits(&rec));
        let beams = (n_scans * n_beams) as f64;
        let scale = 1.2e6 / beams;
        println!(
            "{beams} beams: write {t_write:.3} s, read {t_read:.3} s, {:.1} bytes/beam; \
             1.2 M beams ≈ write {:.2} s, read {:.2} s, {:.0} MB",
            bytes as f64 / beams,
            t_write * scale,
            t_read * scale,
            bytes as f64 * scale / 1e6
        );
        // The times are printed, not asserted (a loaded machine is not a slow
        // writer); the size is deterministic: a beam's range, angle and time offset in
        // RON text, under 25 bytes (16.7 here).
        assert!(
            bytes as f64 / beams < 25.0,
            "{bytes} bytes for {beams} beams"
        );
    }
}
