//! A channel's latest LCM message as the stock bridge shows it in JSON (section 5.3 of
//! `../shared/docs/mbot-stack-2024.md`): every field in `.lcm` order, length fields
//! included, nested structs as objects, float32 as its double expansion; lidar
//! `ranges`/`thetas` rounded to 4 decimals with `times` and `intensities` removed; a
//! requested map's cells as base64, a pushed map's as a list.

use serde::Serialize;

use crate::lcm::codec::LcmMessage;
use crate::lcm::lidar::LidarMsg;
use crate::lcm::mbot2024::{
    ExplorationStatusMsg, MessageReceivedMsg, PlannerRequestMsg, SlamResetMsg, SlamStatusMsg,
    TwistMsg,
};
use crate::lcm::slam_types::{OccupancyGridMsg, ParticlesMsg, RobotPathMsg};
use crate::lcm::types::{PoseMsg, TimestampMsg};

/// How a map's cells are written: base64 in a reply to a request, a list in a push.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// A reply to `request`.
    Request,
    /// A push to a subscriber.
    Push,
}

#[derive(Serialize)]
struct Pose {
    utime: i64,
    x: f64,
    y: f64,
    theta: f64,
}

impl From<&PoseMsg> for Pose {
    fn from(p: &PoseMsg) -> Self {
        Self {
            utime: p.utime,
            x: p.x.into(),
            y: p.y.into(),
            theta: p.theta.into(),
        }
    }
}

#[derive(Serialize)]
struct Twist {
    utime: i64,
    vx: f64,
    vy: f64,
    wz: f64,
}

#[derive(Serialize)]
struct Path {
    utime: i64,
    path_length: usize,
    path: Vec<Pose>,
}

#[derive(Serialize)]
struct Lidar {
    utime: i64,
    num_ranges: usize,
    ranges: Vec<f64>,
    thetas: Vec<f64>,
}

#[derive(Serialize)]
struct Grid<C> {
    utime: i64,
    origin_x: f64,
    origin_y: f64,
    meters_per_cell: f64,
    width: i32,
    height: i32,
    num_cells: usize,
    cells: C,
}

#[derive(Serialize)]
struct Particle {
    pose: Pose,
    parent_pose: Pose,
    weight: f64,
}

#[derive(Serialize)]
struct Particles {
    utime: i64,
    num_particles: usize,
    particles: Vec<Particle>,
}

#[derive(Serialize)]
struct SlamStatus<'a> {
    utime: i64,
    slam_mode: i32,
    map_path: &'a str,
}

#[derive(Serialize)]
struct SlamReset<'a> {
    utime: i64,
    slam_mode: i32,
    slam_map_location: &'a str,
    retain_pose: bool,
}

#[derive(Serialize)]
struct PlannerRequest {
    utime: i64,
    goal: Pose,
    require_plan: bool,
}

#[derive(Serialize)]
struct MessageReceived<'a> {
    utime: i64,
    creation_time: i64,
    channel: &'a str,
}

#[derive(Serialize)]
struct ExplorationStatus {
    utime: i64,
    state: i8,
    status: i8,
}

#[derive(Serialize)]
struct Timestamp {
    utime: i64,
}

/// Python's `round(v, 4)`, near enough for a display.
fn round4(v: f32) -> f64 {
    let v = f64::from(v);
    (v * 1e4).round() / 1e4
}

fn text(v: &impl Serialize) -> Result<String, String> {
    serde_json::to_string(v).map_err(|e| e.to_string())
}

/// The JSON `data` of an encoded `dtype` message (`Err`: it does not decode).
pub fn data_json(dtype: &str, bytes: &[u8], form: Form) -> Result<String, String> {
    let e = |e: crate::lcm::codec::DecodeError| e.to_string();
    match dtype {
        "pose2D_t" => text(&Pose::from(&PoseMsg::decode(bytes).map_err(e)?)),
        "twist2D_t" => {
            let t = TwistMsg::decode(bytes).map_err(e)?;
            text(&Twist {
                utime: t.utime,
                vx: t.vx.into(),
                vy: t.vy.into(),
                wz: t.wz.into(),
            })
        }
        "path2D_t" => {
            let p = RobotPathMsg::decode(bytes).map_err(e)?;
            text(&Path {
                utime: p.utime,
                path_length: p.path.len(),
                path: p.path.iter().map(Pose::from).collect(),
            })
        }
        "lidar_t" => {
            let l = LidarMsg::decode(bytes).map_err(e)?;
            text(&Lidar {
                utime: l.utime,
                num_ranges: l.rays.len(),
                ranges: l.rays.iter().map(|r| round4(r.range)).collect(),
                thetas: l.rays.iter().map(|r| round4(r.theta)).collect(),
            })
        }
        "occupancy_grid_t" => {
            let g = OccupancyGridMsg::decode(bytes).map_err(e)?;
            fn grid<C>(g: &OccupancyGridMsg, cells: C) -> Grid<C> {
                Grid {
                    utime: g.utime,
                    origin_x: g.origin_x.into(),
                    origin_y: g.origin_y.into(),
                    meters_per_cell: g.meters_per_cell.into(),
                    width: g.width,
                    height: g.height,
                    num_cells: g.cells.len(),
                    cells,
                }
            }
            match form {
                Form::Request => {
                    let raw: Vec<u8> = g.cells.iter().map(|&c| c as u8).collect();
                    text(&grid(&g, data_encoding::BASE64.encode(&raw)))
                }
                Form::Push => text(&grid(&g, &g.cells)),
            }
        }
        "particles_t" => {
            let p = ParticlesMsg::decode(bytes).map_err(e)?;
            text(&Particles {
                utime: p.utime,
                num_particles: p.particles.len(),
                particles: p
                    .particles
                    .iter()
                    .map(|q| Particle {
                        pose: Pose::from(&q.pose),
                        parent_pose: Pose::from(&q.parent_pose),
                        weight: q.weight,
                    })
                    .collect(),
            })
        }
        "slam_status_t" => {
            let s = SlamStatusMsg::decode(bytes).map_err(e)?;
            text(&SlamStatus {
                utime: s.utime,
                slam_mode: s.slam_mode,
                map_path: &s.map_path,
            })
        }
        "mbot_slam_reset_t" => {
            let s = SlamResetMsg::decode(bytes).map_err(e)?;
            text(&SlamReset {
                utime: s.utime,
                slam_mode: s.slam_mode,
                slam_map_location: &s.slam_map_location,
                retain_pose: s.retain_pose,
            })
        }
        "planner_request_t" => {
            let p = PlannerRequestMsg::decode(bytes).map_err(e)?;
            text(&PlannerRequest {
                utime: p.utime,
                goal: Pose::from(&p.goal),
                require_plan: p.require_plan,
            })
        }
        "mbot_message_received_t" => {
            let m = MessageReceivedMsg::decode(bytes).map_err(e)?;
            text(&MessageReceived {
                utime: m.utime,
                creation_time: m.creation_time,
                channel: &m.channel,
            })
        }
        "exploration_status_t" => {
            let m = ExplorationStatusMsg::decode(bytes).map_err(e)?;
            text(&ExplorationStatus {
                utime: m.utime,
                state: m.state,
                status: m.status,
            })
        }
        "timestamp_t" => text(&Timestamp {
            utime: TimestampMsg::decode(bytes).map_err(e)?.utime,
        }),
        other => Err(format!("no JSON form for {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::lidar::LidarRay;

    #[test]
    fn poses_print_float32_as_its_double() {
        let p = PoseMsg {
            utime: 5,
            x: 0.1,
            y: -2.0,
            theta: 0.0,
        };
        assert_eq!(
            data_json("pose2D_t", &p.encode(), Form::Request).unwrap(),
            r#"{"utime":5,"x":0.10000000149011612,"y":-2.0,"theta":0.0}"#
        );
        assert!(data_json("twist2D_t", &p.encode(), Form::Request).is_err());
    }

    #[test]
    fn lidar_is_trimmed_and_maps_are_base64_on_request() {
        let ray = |range, theta| LidarRay {
            range,
            theta,
            time: 9,
            intensity: 3.0,
        };
        let l = LidarMsg {
            utime: 1,
            rays: vec![ray(1.23456, 0.1), ray(0.0, std::f32::consts::PI)],
        };
        assert_eq!(
            data_json("lidar_t", &l.encode(), Form::Push).unwrap(),
            r#"{"utime":1,"num_ranges":2,"ranges":[1.2346,0.0],"thetas":[0.1,3.1416]}"#
        );
        let g = OccupancyGridMsg {
            utime: 2,
            origin_x: -1.0,
            origin_y: -1.0,
            meters_per_cell: 0.5,
            width: 2,
            height: 2,
            cells: vec![-127, 0, 5, 127],
        };
        let req = data_json("occupancy_grid_t", &g.encode(), Form::Request).unwrap();
        assert!(
            req.ends_with(r#""num_cells":4,"cells":"gQAFfw=="}"#),
            "{req}"
        );
        assert!(req.starts_with(r#"{"utime":2,"origin_x":-1.0,"origin_y":-1.0,"meters_per_cell":0.5,"width":2,"height":2"#));
        let push = data_json("occupancy_grid_t", &g.encode(), Form::Push).unwrap();
        assert!(push.ends_with(r#""cells":[-127,0,5,127]}"#), "{push}");
    }

    #[test]
    fn statuses_and_paths_keep_their_fields_in_order() {
        let s = SlamStatusMsg {
            utime: 3,
            slam_mode: 99,
            map_path: "current.map".into(),
        };
        assert_eq!(
            data_json("slam_status_t", &s.encode(), Form::Request).unwrap(),
            r#"{"utime":3,"slam_mode":99,"map_path":"current.map"}"#
        );
        let p = RobotPathMsg {
            utime: 4,
            path: vec![PoseMsg::default()],
        };
        assert_eq!(
            data_json("path2D_t", &p.encode(), Form::Request).unwrap(),
            r#"{"utime":4,"path_length":1,"path":[{"utime":0,"x":0.0,"y":0.0,"theta":0.0}]}"#
        );
    }
}
