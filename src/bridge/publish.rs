//! A client's `publish`, as the stock bridge applies it (section 5.2): each key of
//! `data` set on a fresh message of `dtype` (missing keys keep 0, "", false, []), then
//! `utime` overwritten with the bridge's wall clock; an unknown key or a value of the
//! wrong type closes the connection (code 1011) and publishes nothing. What botlab then
//! does with it depends on the channel ([`Act`]).

use serde_json::{Map, Value};

use super::wire::{errors, py_repr};
use crate::lcm::codec::LcmMessage;
use crate::lcm::mbot2024::{
    ExplorationStatusMsg, MessageReceivedMsg, PlannerRequestMsg, SlamResetMsg, SlamStatusMsg,
    TwistMsg,
};
use crate::lcm::slam_types::RobotPathMsg;
use crate::lcm::types::{PoseMsg, TimestampMsg};

/// What a published message asks of the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Act {
    /// MBOT_VEL_CMD: drive at (vx m/s, wz rad/s) until commands stop.
    Drive {
        /// Forward, m/s.
        vx: f64,
        /// Counter-clockwise, rad/s.
        wz: f64,
    },
    /// CONTROLLER_PATH: every pose (x, y, theta) as sent; the first is the start.
    FollowPath(Vec<(f64, f64, f64)>),
    /// MBOT_SYSTEM_RESET: switch to `slam_mode`.
    Reset {
        /// The mode asked for.
        slam_mode: i32,
        /// Keep the pose.
        retain_pose: bool,
    },
    /// MBOT_ODOMETRY_RESET: odometry restarts at this pose.
    OdometryReset(f64, f64, f64),
    /// PATH_REQUEST: plan to (x, y) in metres and drive there.
    PlanTo {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// A* (true) or the straight line (false).
        require_plan: bool,
    },
}

/// A publish, applied: the message to keep on its channel and what it asks.
#[derive(Clone, Debug, PartialEq)]
pub struct Published {
    /// Its type (without the package).
    pub dtype: &'static str,
    /// The LCM payload, fingerprint first.
    pub bytes: Vec<u8>,
    /// What the run should do (none: the message is only kept).
    pub act: Option<Act>,
}

/// Why a publish was not applied.
#[derive(Clone, Debug, PartialEq)]
pub enum Refused {
    /// The stock server's error reply (an unknown dtype).
    Reply(String),
    /// A bad field: the stock server drops the connection (close code 1011).
    Close(String),
}

/// Applies a publish of `data` as `dtype` on `channel`, stamped `utime`.
pub fn apply(
    channel: &str,
    dtype: &str,
    data: &Map<String, Value>,
    utime: i64,
) -> Result<Published, Refused> {
    let name = dtype.strip_prefix("mbot_lcm_msgs.").unwrap_or(dtype);
    let mut f = Fields::new(data);
    let (dtype, bytes, act): (&'static str, Vec<u8>, Option<Act>) = match name {
        "pose2D_t" => {
            let mut p = pose(&mut f)?;
            p.utime = utime;
            let act = (channel == "MBOT_ODOMETRY_RESET")
                .then(|| Act::OdometryReset(p.x.into(), p.y.into(), p.theta.into()));
            ("pose2D_t", p.encode(), act)
        }
        "twist2D_t" => {
            let t = TwistMsg {
                utime,
                vx: f.float("vx")?,
                vy: f.float("vy")?,
                wz: f.float("wz")?,
            };
            f.int("utime", i64::MIN, i64::MAX)?;
            let act = (channel == "MBOT_VEL_CMD").then(|| Act::Drive {
                vx: t.vx.into(),
                wz: t.wz.into(),
            });
            ("twist2D_t", t.encode(), act)
        }
        "path2D_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let n = f.int("path_length", 0, i64::from(i32::MAX))? as usize;
            let items = f.list("path")?;
            if n > items.len() {
                return Err(Refused::Close(format!(
                    "path_length {n} but {} poses",
                    items.len()
                )));
            }
            let mut path = Vec::with_capacity(n);
            for item in &items[..n] {
                let Value::Object(o) = item else {
                    return Err(Refused::Close("a path item is not an object".into()));
                };
                let mut g = Fields::new(o);
                path.push(pose(&mut g)?);
                g.finish()?;
            }
            let act = (channel == "CONTROLLER_PATH").then(|| {
                Act::FollowPath(
                    path.iter()
                        .map(|p| (p.x.into(), p.y.into(), p.theta.into()))
                        .collect(),
                )
            });
            ("path2D_t", RobotPathMsg { utime, path }.encode(), act)
        }
        "mbot_slam_reset_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let m = SlamResetMsg {
                utime,
                slam_mode: f.int("slam_mode", i64::from(i32::MIN), i64::from(i32::MAX))? as i32,
                slam_map_location: f.string("slam_map_location")?,
                retain_pose: f.boolean("retain_pose")?,
            };
            let act = (channel == "MBOT_SYSTEM_RESET").then_some(Act::Reset {
                slam_mode: m.slam_mode,
                retain_pose: m.retain_pose,
            });
            ("mbot_slam_reset_t", m.encode(), act)
        }
        "planner_request_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let goal = match f.take("goal") {
                None => PoseMsg::default(),
                Some(Value::Object(o)) => {
                    let mut g = Fields::new(o);
                    let p = pose(&mut g)?;
                    g.finish()?;
                    p
                }
                Some(_) => return Err(Refused::Close("goal is not an object".into())),
            };
            let m = PlannerRequestMsg {
                utime,
                goal,
                require_plan: f.boolean("require_plan")?,
            };
            let act = (channel == "PATH_REQUEST").then(|| Act::PlanTo {
                x: goal.x.into(),
                y: goal.y.into(),
                require_plan: m.require_plan,
            });
            ("planner_request_t", m.encode(), act)
        }
        "slam_status_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let m = SlamStatusMsg {
                utime,
                slam_mode: f.int("slam_mode", i64::from(i32::MIN), i64::from(i32::MAX))? as i32,
                map_path: f.string("map_path")?,
            };
            ("slam_status_t", m.encode(), None)
        }
        "mbot_message_received_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let m = MessageReceivedMsg {
                utime,
                creation_time: f.int("creation_time", i64::MIN, i64::MAX)?,
                channel: f.string("channel")?,
            };
            ("mbot_message_received_t", m.encode(), None)
        }
        "exploration_status_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            let m = ExplorationStatusMsg {
                utime,
                state: f.int("state", -128, 127)? as i8,
                status: f.int("status", -128, 127)? as i8,
            };
            ("exploration_status_t", m.encode(), None)
        }
        "timestamp_t" => {
            f.int("utime", i64::MIN, i64::MAX)?;
            ("timestamp_t", TimestampMsg { utime }.encode(), None)
        }
        _ => {
            let why = if matches!(
                name,
                "lidar_t" | "occupancy_grid_t" | "particles_t" | "particle_t"
            ) {
                format!("botlab's bridge does not take {name} from clients")
            } else {
                format!("module 'mbot_lcm_msgs' has no attribute '{name}'")
            };
            return Err(Refused::Reply(errors::bad_dtype(
                dtype,
                &py_repr(&Value::Object(data.clone())),
                &why,
            )));
        }
    };
    f.finish()?;
    Ok(Published { dtype, bytes, act })
}

fn pose(f: &mut Fields<'_>) -> Result<PoseMsg, Refused> {
    Ok(PoseMsg {
        utime: f.int("utime", i64::MIN, i64::MAX)?,
        x: f.float("x")?,
        y: f.float("y")?,
        theta: f.float("theta")?,
    })
}

/// The keys of one object, each taken at most once; what is left is unknown.
struct Fields<'a> {
    map: &'a Map<String, Value>,
    taken: Vec<&'static str>,
}

impl<'a> Fields<'a> {
    fn new(map: &'a Map<String, Value>) -> Self {
        Self {
            map,
            taken: Vec::new(),
        }
    }

    fn take(&mut self, key: &'static str) -> Option<&'a Value> {
        self.taken.push(key);
        self.map.get(key)
    }

    fn bad(key: &str, v: &Value, what: &str) -> Refused {
        Refused::Close(format!("{key} = {v}: expected {what}"))
    }

    /// A float field: any JSON number (LCM packs it as float32).
    fn float(&mut self, key: &'static str) -> Result<f32, Refused> {
        match self.take(key) {
            None => Ok(0.0),
            Some(Value::Number(n)) => Ok(n.as_f64().unwrap_or(0.0) as f32),
            Some(v) => Err(Self::bad(key, v, "a number")),
        }
    }

    /// An integer field within [lo, hi].
    fn int(&mut self, key: &'static str, lo: i64, hi: i64) -> Result<i64, Refused> {
        match self.take(key) {
            None => Ok(0),
            Some(v) => match v.as_i64() {
                Some(i) if (lo..=hi).contains(&i) => Ok(i),
                _ => Err(Self::bad(key, v, &format!("an integer in [{lo}, {hi}]"))),
            },
        }
    }

    /// A boolean field: true, false, or an integer (Python packs either).
    fn boolean(&mut self, key: &'static str) -> Result<bool, Refused> {
        match self.take(key) {
            None => Ok(false),
            Some(Value::Bool(b)) => Ok(*b),
            Some(v) => match v.as_i64() {
                Some(i) if (-128..=127).contains(&i) => Ok(i != 0),
                _ => Err(Self::bad(key, v, "a boolean")),
            },
        }
    }

    fn string(&mut self, key: &'static str) -> Result<String, Refused> {
        match self.take(key) {
            None => Ok(String::new()),
            Some(Value::String(s)) => Ok(s.clone()),
            Some(v) => Err(Self::bad(key, v, "a string")),
        }
    }

    fn list(&mut self, key: &'static str) -> Result<&'a [Value], Refused> {
        match self.take(key) {
            None => Ok(&[]),
            Some(Value::Array(a)) => Ok(a),
            Some(v) => Err(Self::bad(key, v, "a list")),
        }
    }

    /// Fails on a key no field took (Python's `setattr` on a slot that is not there).
    fn finish(self) -> Result<(), Refused> {
        match self.map.keys().find(|k| !self.taken.contains(&k.as_str())) {
            Some(k) => Err(Refused::Close(format!("no field {k}"))),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::mbot2024::TwistMsg;

    fn data(text: &str) -> Map<String, Value> {
        serde_json::from_str(text).unwrap()
    }

    #[test]
    fn a_drive_is_stamped_and_acts() {
        let p = apply(
            "MBOT_VEL_CMD",
            "twist2D_t",
            &data(r#"{"vx":0.5,"vy":0,"wz":-1}"#),
            42,
        )
        .unwrap();
        assert_eq!(p.act, Some(Act::Drive { vx: 0.5, wz: -1.0 }));
        let t = TwistMsg::decode(&p.bytes).unwrap();
        assert_eq!((t.utime, t.vx, t.wz), (42, 0.5, -1.0));
        // The same type on another channel is kept, not acted on.
        let q = apply(
            "MY_TWIST",
            "mbot_lcm_msgs.twist2D_t",
            &data(r#"{"vx":1}"#),
            1,
        )
        .unwrap();
        assert_eq!(q.act, None);
    }

    #[test]
    fn paths_follow_path_length_and_resets_carry_their_mode() {
        let p = apply(
            "CONTROLLER_PATH",
            "path2D_t",
            &data(
                r#"{"path_length":2,"path":[{"x":0,"y":0,"theta":0},{"x":1,"y":2,"theta":0.5}]}"#,
            ),
            7,
        )
        .unwrap();
        assert_eq!(
            p.act,
            Some(Act::FollowPath(vec![(0.0, 0.0, 0.0), (1.0, 2.0, 0.5)]))
        );
        // The JS stop(): an empty path.
        let stop = apply(
            "CONTROLLER_PATH",
            "path2D_t",
            &data(r#"{"path_length":0,"path":[]}"#),
            7,
        )
        .unwrap();
        assert_eq!(stop.act, Some(Act::FollowPath(vec![])));
        let r = apply(
            "MBOT_SYSTEM_RESET",
            "mbot_slam_reset_t",
            &data(r#"{"slam_mode":3,"retain_pose":false,"slam_map_location":"current.map"}"#),
            1,
        )
        .unwrap();
        assert_eq!(
            r.act,
            Some(Act::Reset {
                slam_mode: 3,
                retain_pose: false
            })
        );
    }

    #[test]
    fn bad_fields_close_and_bad_types_reply() {
        let close = |ch, dt, d| matches!(apply(ch, dt, &data(d), 0), Err(Refused::Close(_)));
        assert!(close("MBOT_VEL_CMD", "twist2D_t", r#"{"speed":1}"#));
        assert!(close("MBOT_VEL_CMD", "twist2D_t", r#"{"vx":"fast"}"#));
        assert!(close(
            "CONTROLLER_PATH",
            "path2D_t",
            r#"{"path_length":3,"path":[]}"#
        ));
        assert!(close(
            "CONTROLLER_PATH",
            "path2D_t",
            r#"{"path_length":1,"path":[{"x":1,"z":2}]}"#
        ));
        assert!(close(
            "CONTROLLER_PATH",
            "path2D_t",
            r#"{"path_length":1,"path":[5]}"#
        ));
        assert!(close(
            "MBOT_SYSTEM_RESET",
            "mbot_slam_reset_t",
            r#"{"slam_mode":1.5}"#
        ));
        let Err(Refused::Reply(e)) = apply("X", "banana_t", &data(r#"{"a":1}"#), 0) else {
            panic!()
        };
        assert_eq!(
            e,
            "Bad MBot publish. Bad message type (banana_t) or data (\"{'a': 1}\"). \
             AttributeError: Could not parse dtype banana_t: module 'mbot_lcm_msgs' has no attribute 'banana_t'"
        );
    }
}
