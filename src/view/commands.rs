//! What a browser (or a script, through `/api/`) may ask of a run, parsed and
//! validated. Every message is checked here, before anything acts on it: a malformed
//! one is an error (counted and ignored by the server), never a panic.

use serde::Deserialize;

use crate::core::Mode;
use crate::run::hooks::Speed;

/// The longest message accepted, bytes (a goal or a drive command is far shorter).
pub const MAX_MESSAGE_BYTES: usize = 4096;

/// Coordinates beyond this are refused before they reach the map, m.
const MAX_COORDINATE_M: f64 = 1e6;

/// A validated request from a viewer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Plan to this point (and heading, if given) and drive there.
    Goal {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// Heading on arrival, rad.
        theta: Option<f64>,
    },
    /// Drop the goal and stop.
    Cancel,
    /// Drive Mode: fractions of the speed limits, each in [-1, 1]; held until the next
    /// drive message or 0.5 s after the last one.
    Drive {
        /// Forward, fraction of the linear limit.
        linear: f64,
        /// Counter-clockwise, fraction of the angular limit.
        angular: f64,
    },
    /// Pause (true) or resume (false) a stepped run.
    Pause(bool),
    /// One tick while paused.
    Step,
    /// The pace of a stepped run.
    Speed(Speed),
    /// Forget the map built so far (SLAM and mapping; the page asks first).
    ResetMap,
    /// Switch the stack's mode between ticks: *Localization Mode* (localize on the map
    /// as it is, which stops changing) or *Mapping Mode* (SLAM: the map is updated
    /// again; the page asks first). Refused where it cannot be done (observer.rs).
    SetMode(Mode),
    /// Write the current map (`.map`, PGM/YAML) into the run's output folder.
    SaveMap,
}

/// The wire form (`{"type": "goal", "x": 1.0, "y": 2.0}`, ...), before validation.
#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum Wire {
    Goal {
        x: f64,
        y: f64,
        #[serde(default)]
        theta: Option<f64>,
    },
    Cancel {},
    Drive {
        linear: f64,
        angular: f64,
    },
    Pause {
        paused: bool,
    },
    Step {},
    Speed {
        speed: SpeedWire,
    },
    ResetMap {},
    SetMode {
        mode: ModeWire,
    },
    SaveMap {},
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum ModeWire {
    Slam,
    Localization,
    Mapping,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum SpeedWire {
    Factor(f64),
    Word(String),
}

/// Parses and validates one message.
pub fn parse_request(text: &str) -> Result<Request, String> {
    if text.len() > MAX_MESSAGE_BYTES {
        return Err(format!(
            "message of {} bytes (at most {MAX_MESSAGE_BYTES})",
            text.len()
        ));
    }
    let wire: Wire = serde_json::from_str(text).map_err(|e| format!("bad message: {e}"))?;
    Ok(match wire {
        Wire::Goal { x, y, theta } => goal(x, y, theta)?,
        Wire::Cancel {} => Request::Cancel,
        Wire::Drive { linear, angular } => Request::Drive {
            linear: finite("linear", linear, 1.0)?,
            angular: finite("angular", angular, 1.0)?,
        },
        Wire::Pause { paused } => Request::Pause(paused),
        Wire::Step {} => Request::Step,
        Wire::ResetMap {} => Request::ResetMap,
        Wire::SetMode { mode } => Request::SetMode(match mode {
            ModeWire::Slam => Mode::Slam,
            ModeWire::Localization => Mode::Localization,
            ModeWire::Mapping => Mode::Mapping,
        }),
        Wire::SaveMap {} => Request::SaveMap,
        Wire::Speed { speed } => Request::Speed(match speed {
            SpeedWire::Factor(f) if f.is_finite() && f > 0.0 && f <= 1000.0 => Speed::Times(f),
            SpeedWire::Factor(f) => {
                return Err(format!("speed {f}: expected (0, 1000] or \"max\""));
            }
            SpeedWire::Word(w) => Speed::parse(&w)?,
        }),
    })
}

/// The body of `POST /api/goal`: `{"x": .., "y": .., "theta"?: .., "token"?: ..}`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GoalBody {
    x: f64,
    y: f64,
    #[serde(default)]
    theta: Option<f64>,
    #[serde(default)]
    token: Option<String>,
}

/// Parses `POST /api/goal`'s body: the goal, and the token if the body carries it.
pub fn parse_goal_body(text: &str) -> Result<(Request, Option<String>), String> {
    if text.len() > MAX_MESSAGE_BYTES {
        return Err(format!(
            "body of {} bytes (at most {MAX_MESSAGE_BYTES})",
            text.len()
        ));
    }
    let b: GoalBody = serde_json::from_str(text).map_err(|e| format!("bad goal: {e}"))?;
    Ok((goal(b.x, b.y, b.theta)?, b.token))
}

fn finite(name: &str, v: f64, max: f64) -> Result<f64, String> {
    if v.is_finite() && v.abs() <= max {
        Ok(v)
    } else {
        Err(format!("{name} = {v}: expected a number within ±{max}"))
    }
}

fn goal(x: f64, y: f64, theta: Option<f64>) -> Result<Request, String> {
    Ok(Request::Goal {
        x: finite("x", x, MAX_COORDINATE_M)?,
        y: finite("y", y, MAX_COORDINATE_M)?,
        theta: theta
            .map(|t| finite("theta", t, std::f64::consts::TAU))
            .transpose()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_messages_parse() {
        assert_eq!(
            parse_request(r#"{"type":"goal","x":1.5,"y":-2}"#),
            Ok(Request::Goal {
                x: 1.5,
                y: -2.0,
                theta: None
            })
        );
        assert_eq!(
            parse_request(r#"{"type":"drive","linear":1,"angular":-0.5}"#),
            Ok(Request::Drive {
                linear: 1.0,
                angular: -0.5
            })
        );
        assert_eq!(
            parse_request(r#"{"type":"speed","speed":"max"}"#),
            Ok(Request::Speed(Speed::Max))
        );
        assert_eq!(
            parse_request(r#"{"type":"speed","speed":10}"#),
            Ok(Request::Speed(Speed::Times(10.0)))
        );
        assert_eq!(parse_request(r#"{"type":"step"}"#), Ok(Request::Step));
        assert_eq!(
            parse_request(r#"{"type":"reset_map"}"#),
            Ok(Request::ResetMap)
        );
        assert!(parse_request(r#"{"type":"reset_map","all":true}"#).is_err());
        assert_eq!(
            parse_request(r#"{"type":"set_mode","mode":"localization"}"#),
            Ok(Request::SetMode(Mode::Localization))
        );
        assert_eq!(
            parse_request(r#"{"type":"set_mode","mode":"slam"}"#),
            Ok(Request::SetMode(Mode::Slam))
        );
        assert_eq!(
            parse_request(r#"{"type":"save_map"}"#),
            Ok(Request::SaveMap)
        );
        assert_eq!(
            parse_request(r#"{"type":"pause","paused":true}"#),
            Ok(Request::Pause(true))
        );
    }

    #[test]
    fn malformed_messages_are_errors() {
        for bad in [
            "",
            "{",
            "null",
            "[]",
            r#"{"type":"goal","x":1}"#,
            r#"{"type":"goal","x":"1","y":2}"#,
            r#"{"type":"goal","x":1e400,"y":2}"#,
            r#"{"type":"drive","linear":2,"angular":0}"#,
            r#"{"type":"drive","linear":0,"angular":0,"extra":1}"#,
            r#"{"type":"speed","speed":0}"#,
            r#"{"type":"speed","speed":"fast"}"#,
            r#"{"type":"launch"}"#,
            r#"{"type":"set_mode"}"#,
            r#"{"type":"set_mode","mode":"Localization"}"#,
            r#"{"type":"set_mode","mode":"explore"}"#,
            r#"{"type":"set_mode","mode":1}"#,
            r#"{"type":"set_mode","mode":"slam","force":true}"#,
            r#"{"type":"save_map","path":"/etc/passwd"}"#,
        ] {
            assert!(parse_request(bad).is_err(), "{bad}");
        }
        let long = format!(r#"{{"type":"step","pad":"{}"}}"#, "x".repeat(5000));
        assert!(parse_request(&long).unwrap_err().contains("bytes"));
    }

    #[test]
    fn goal_bodies_carry_an_optional_token() {
        let (g, t) = parse_goal_body(r#"{"x":1,"y":2,"token":"abc"}"#).unwrap();
        assert_eq!(
            g,
            Request::Goal {
                x: 1.0,
                y: 2.0,
                theta: None
            }
        );
        assert_eq!(t.as_deref(), Some("abc"));
        assert_eq!(parse_goal_body(r#"{"x":1,"y":2}"#).unwrap().1, None);
        assert!(parse_goal_body("garbage").is_err());
        assert!(parse_goal_body(r#"{"x":1,"y":2,"z":3}"#).is_err());
    }
}
