//! A run's channels in Foxglove's schemas, after each tick, for the live server and
//! for `run.mcap`: the map (`foxglove.Grid`, log odds as int8, when it changed, at most
//! once a second), the scan (`foxglove.LaserScan` in the map frame at the estimate),
//! the estimate, the truth and the odometry (`foxglove.PoseInFrame`, each record of
//! the run), the frame tree map → odom → base_link → laser (`foxglove.FrameTransforms`),
//! the particles (`foxglove.PosesInFrame`, subsampled), the path, the goal and the
//! frontiers (`foxglove.SceneUpdate`, when they changed), and the status (JSON). Reading
//! only: a tick copies what it shows ([`TickCapture`], cheap) and the JSON is made from
//! it off the tick's thread ([`encode`]).

use bevy_app::App;
use serde_json::{Value, json};

use super::schemas::schema;
use crate::core::{PoseEstimate, SensorInbox, TickClock};
use crate::exploration::plugin::Exploration;
use crate::geometry::{Pose2, StampedPose};
use crate::localization::plugin::ParticleSet;
use crate::mapping::GridGeometry;
use crate::mapping::plugin::OccupancyMap;
use crate::output::record::RunRecord;
use crate::planning::plugin::PathPlan;
use crate::run::tick_loop::TickInfo;
use crate::view::status::{SourceKind, Status, read_status};

/// The channels: topic and schema name, in channel-id order.
pub const TOPICS: [(&str, &str); 10] = [
    ("/map", "foxglove.Grid"),
    ("/scan", "foxglove.LaserScan"),
    ("/pose/estimate", "foxglove.PoseInFrame"),
    ("/pose/truth", "foxglove.PoseInFrame"),
    ("/pose/odometry", "foxglove.PoseInFrame"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/particles", "foxglove.PosesInFrame"),
    ("/plan", "foxglove.SceneUpdate"),
    ("/status", "botlab.Status"),
    ("/metrics", "botlab.Metrics"),
];

/// The id of `topic` in [`TOPICS`].
pub fn topic_id(topic: &str) -> Option<u16> {
    TOPICS.iter().position(|t| t.0 == topic).map(|i| i as u16)
}

/// The JSON Schema text of channel `id`.
pub fn schema_text(id: u16) -> String {
    schema(TOPICS[id as usize].1).to_string()
}

/// How often the heavier channels go out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rates {
    /// Particles every this many ticks.
    pub particles_every: u64,
    /// At most this many particles (evenly subsampled).
    pub max_particles: usize,
    /// The map at most every this many ticks (and only when it changed).
    pub map_every: u64,
}

impl Default for Rates {
    /// Particles once a second, at most 100; the map at most every 5 s (a 10 m map
    /// at 5 cm is 53 kB of JSON).
    fn default() -> Self {
        Self {
            particles_every: 10,
            max_particles: 100,
            map_every: 50,
        }
    }
}

/// One message: channel id, log time (ns, the run's clock), JSON.
pub type FoxMessage = (u16, u64, String);

/// The path, the goal and the frontier centroids, as they are.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanCapture {
    /// The planned path's points.
    pub path: Vec<(f64, f64)>,
    /// The goal.
    pub goal: Option<(f64, f64)>,
    /// Each frontier's centroid.
    pub frontiers: Vec<(f64, f64)>,
}

/// What one tick shows, copied out of the app (cheap); [`encode`] turns it into JSON
/// off the tick's thread.
#[derive(Clone, Debug, Default)]
pub struct TickCapture {
    /// The tick's time on the run's clock, ns.
    pub log_ns: u64,
    /// The estimate's time, s (the stamp of the frames, particles, map and plan).
    pub estimate_s: f64,
    /// New estimates.
    pub estimates: Vec<StampedPose>,
    /// The latest reference pose, when a new one came.
    pub truth: Option<StampedPose>,
    /// The latest odometry, when a new one came.
    pub odometry: Option<StampedPose>,
    /// The pose scans are drawn from.
    pub pose_now: Pose2,
    /// This tick's scans: time and (angle, range) of each beam, by angle.
    pub scans: Vec<(f64, Vec<(f32, f32)>)>,
    /// map → odom and odom → base_link.
    pub frames: Option<(Pose2, Pose2)>,
    /// The particles (subsampled), when due.
    pub particles: Option<Vec<Pose2>>,
    /// The map, when due and changed.
    pub map: Option<(GridGeometry, Vec<i8>)>,
    /// The plan, when it changed.
    pub plan: Option<PlanCapture>,
    /// The status, with the pose error against the reference when there is one.
    pub status: Option<Status>,
    /// The estimate's distance to the latest reference pose, m.
    pub pose_error_m: Option<f64>,
}

/// What was captured before, so each record goes out once.
#[derive(Debug, Default)]
pub struct FoxgloveMessages {
    sent: [usize; 3],
    map_version: Option<u64>,
    map_tick: u64,
    plan: Option<PlanCapture>,
}

fn stamp(t: f64) -> Value {
    let t = t.max(0.0);
    let sec = t.floor();
    json!({"sec": sec as u64, "nsec": ((t - sec) * 1e9).round().min(999_999_999.0) as u64})
}

/// `v` to `1/scale` (a millimetre for metres at 1000): shorter JSON, nothing a
/// viewer could show lost.
fn round(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale
}

/// The rotation by `theta` about z as a quaternion's (z, w), to 1e-6.
fn yaw(theta: f64) -> (f64, f64) {
    let h = theta / 2.0;
    (round(h.sin(), 1e6), round(h.cos(), 1e6))
}

fn pose_json(p: Pose2) -> Value {
    let (z, w) = yaw(p.theta);
    json!({"position": {"x": round(p.x, 1e4), "y": round(p.y, 1e4), "z": 0.0},
           "orientation": {"x": 0.0, "y": 0.0, "z": z, "w": w}})
}

fn transform(t: f64, parent: &str, child: &str, p: Pose2) -> Value {
    let (z, w) = yaw(p.theta);
    json!({"timestamp": stamp(t), "parent_frame_id": parent, "child_frame_id": child,
           "translation": {"x": round(p.x, 1e4), "y": round(p.y, 1e4), "z": 0.0},
           "rotation": {"x": 0.0, "y": 0.0, "z": z, "w": w}})
}

/// `foxglove.PoseInFrame` of a stamped pose in `frame`.
pub fn pose_in_frame(p: &StampedPose, frame: &str) -> Value {
    json!({"timestamp": stamp(p.t), "frame_id": frame, "pose": pose_json(p.pose)})
}

impl FoxgloveMessages {
    /// What this tick shows (`info`: the tick's timing, for the status).
    pub fn capture(
        &mut self,
        app: &App,
        source: SourceKind,
        info: &TickInfo,
        rates: Rates,
    ) -> TickCapture {
        let w = app.world();
        let clock = w.resource::<TickClock>();
        let record = w.resource::<RunRecord>();
        let estimate = w.resource::<PoseEstimate>();
        let mut c = TickCapture {
            log_ns: (clock.time_s.max(0.0) * 1e9) as u64,
            estimate_s: estimate.time_s,
            pose_now: estimate.pose_now,
            ..Default::default()
        };
        // Every estimate (one per scan); the truth and the odometry as they were at
        // the end of the tick (a 100 Hz motion capture would outweigh the rest).
        let estimates = &record.estimates;
        c.estimates = estimates[self.sent[0].min(estimates.len())..].to_vec();
        if record.truth.len() > self.sent[1] {
            c.truth = record.truth.last().copied();
        }
        if record.odometry.len() > self.sent[2] {
            c.odometry = record.odometry.last().copied();
        }
        self.sent = [
            record.estimates.len(),
            record.truth.len(),
            record.odometry.len(),
        ];
        for s in &w.resource::<SensorInbox>().scans {
            let mut beams: Vec<(f32, f32)> =
                s.beams.iter().map(|b| (b.angle_rad, b.range_m)).collect();
            beams.sort_by(|a, b| a.0.total_cmp(&b.0));
            c.scans.push((s.time_s, beams));
        }
        if let Some(odom) = record.odometry.last() {
            let map_to_odom = estimate
                .pose_now
                .compose(&odom.pose.relative(&Pose2::default()));
            c.frames = Some((map_to_odom, odom.pose));
        }
        let every = rates.particles_every.max(1);
        if clock.tick % every == 1 % every
            && let Some(set) = w.get_resource::<ParticleSet>()
        {
            let ps = &set.0;
            let stride = ps.len().div_ceil(rates.max_particles.max(1)).max(1);
            c.particles = Some((0..ps.len()).step_by(stride).map(|i| ps.pose(i)).collect());
        }
        let map = w.resource::<OccupancyMap>();
        let due = self.map_tick == 0 || clock.tick >= self.map_tick + rates.map_every;
        if self.map_version != Some(map.version) && due {
            self.map_version = Some(map.version);
            self.map_tick = clock.tick;
            c.map = Some((map.grid.geometry, map.grid.cells.clone()));
        }
        let plan = plan_capture(app);
        if self.plan.as_ref() != Some(&plan) {
            self.plan = Some(plan.clone());
            c.plan = Some(plan);
        }
        c.status = Some(read_status(app, source, Some(info)));
        if let Some(truth) = record.truth.last() {
            let e = estimate.pose_now;
            c.pose_error_m = Some((e.x - truth.pose.x).hypot(e.y - truth.pose.y));
        }
        c
    }

    /// The map as it is now, when it changed since it last went out (the run's end).
    pub fn final_map(&mut self, app: &App) -> Option<TickCapture> {
        let w = app.world();
        let map = w.resource::<OccupancyMap>();
        (self.map_version != Some(map.version)).then(|| {
            self.map_version = Some(map.version);
            TickCapture {
                log_ns: (w.resource::<TickClock>().time_s.max(0.0) * 1e9) as u64,
                estimate_s: w.resource::<PoseEstimate>().time_s,
                map: Some((map.grid.geometry, map.grid.cells.clone())),
                ..Default::default()
            }
        })
    }
}

/// A tick's messages, encoded.
pub fn encode(c: &TickCapture) -> Vec<FoxMessage> {
    let mut out = Vec::new();
    let mut put = |id: u16, v: Value| out.push((id, c.log_ns, v.to_string()));
    let t = c.estimate_s;
    if let Some((g, cells)) = &c.map {
        put(0, grid(t, g, cells));
    }
    for (time_s, beams) in &c.scans {
        if let (Some(first), Some(last)) = (beams.first(), beams.last()) {
            put(
                1,
                json!({"timestamp": stamp(*time_s), "frame_id": "map",
                       "pose": pose_json(c.pose_now),
                       "start_angle": round(first.0.into(), 1e5),
                       "end_angle": round(last.0.into(), 1e5),
                       "ranges": beams.iter().map(|b| round(b.1.into(), 1e3)).collect::<Vec<_>>(),
                       "intensities": []}),
            );
        }
    }
    for p in &c.estimates {
        put(2, pose_in_frame(p, "map"));
    }
    if let Some(p) = &c.truth {
        put(3, pose_in_frame(p, "map"));
    }
    if let Some(p) = &c.odometry {
        put(4, pose_in_frame(p, "odom"));
    }
    if let Some((map_to_odom, odom)) = c.frames {
        put(
            5,
            json!({"transforms": [
                transform(t, "map", "odom", map_to_odom),
                transform(t, "odom", "base_link", odom),
                transform(t, "base_link", "laser", Pose2::default()),
            ]}),
        );
    }
    if let Some(ps) = &c.particles {
        let poses: Vec<Value> = ps.iter().map(|&p| pose_json(p)).collect();
        put(
            6,
            json!({"timestamp": stamp(t), "frame_id": "map", "poses": poses}),
        );
    }
    if let Some(plan) = &c.plan {
        put(7, plan_scene(t, plan));
    }
    if let Some(status) = &c.status {
        let mut v = serde_json::to_value(status).unwrap_or(Value::Null);
        if let (Some(err), Value::Object(o)) = (c.pose_error_m, &mut v) {
            o.insert("pose_error_m".into(), json!(err));
        }
        put(8, v);
    }
    out
}

/// `foxglove.Grid` of a map: one int8 field, the log odds, row 0 at the origin.
fn grid(t: f64, g: &GridGeometry, cells: &[i8]) -> Value {
    let bytes: Vec<u8> = cells.iter().map(|&c| c as u8).collect();
    json!({"timestamp": stamp(t), "frame_id": "map",
           "pose": pose_json(Pose2::new(g.origin_x, g.origin_y, 0.0)),
           "column_count": g.width,
           "cell_size": {"x": g.meters_per_cell, "y": g.meters_per_cell},
           "row_stride": g.width, "cell_stride": 1,
           "fields": [{"name": "log_odds", "offset": 0, "type": 2}],
           "data": data_encoding::BASE64.encode(&bytes)})
}

fn plan_capture(app: &App) -> PlanCapture {
    let w = app.world();
    let plan = w.resource::<PathPlan>();
    PlanCapture {
        path: plan.path.clone(),
        goal: plan.goal.map(|g| (g.x, g.y)),
        frontiers: w
            .resource::<Exploration>()
            .0
            .as_ref()
            .map(|e| e.frontiers.iter().map(|f| f.centroid).collect())
            .unwrap_or_default(),
    }
}

/// The path (a green line), the goal (a red sphere) and the frontiers (blue spheres).
fn plan_scene(t: f64, plan: &PlanCapture) -> Value {
    let point = |(x, y): (f64, f64)| json!({"x": x, "y": y, "z": 0.02});
    let colour = |r: f64, g: f64, b: f64| json!({"r": r, "g": g, "b": b, "a": 1.0});
    let sphere = |(x, y): (f64, f64), size: f64, c: Value| {
        json!({"pose": pose_json(Pose2::new(x, y, 0.0)),
               "size": {"x": size, "y": size, "z": size}, "color": c})
    };
    let entity = |id: &str, lines: Vec<Value>, spheres: Vec<Value>| {
        json!({"timestamp": stamp(t), "frame_id": "map", "id": id, "frame_locked": false,
               "lifetime": {"sec": 0, "nsec": 0}, "lines": lines, "spheres": spheres})
    };
    let path = json!({"type": 0, "pose": pose_json(Pose2::default()), "thickness": 0.03,
        "scale_invariant": false, "points": plan.path.iter().map(|&p| point(p)).collect::<Vec<_>>(),
        "color": colour(0.0, 0.6, 0.0), "colors": [], "indices": []});
    let goal = plan
        .goal
        .iter()
        .map(|&g| sphere(g, 0.12, colour(0.9, 0.1, 0.1)));
    let frontiers = plan
        .frontiers
        .iter()
        .map(|&f| sphere(f, 0.08, colour(0.0, 0.7, 0.9)));
    json!({"deletions": [], "entities": [
        entity("path", vec![path], vec![]),
        entity("goal", vec![], goal.collect()),
        entity("frontiers", vec![], frontiers.collect()),
    ]})
}
