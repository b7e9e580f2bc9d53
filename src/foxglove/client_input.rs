//! What a Foxglove client publishes, as an act on the run: a twist (the Teleop panel's
//! `geometry_msgs/Twist`, JSON `{linear: {x}, angular: {z}}`) drives as the cockpit's
//! Drive Mode does; a pose or a point (the 3D panel's "Publish pose" or "Publish
//! point": `PoseStamped`, `foxglove.PoseInFrame`, `Pose`, `PointStamped`, `Point`) is a
//! goal planned with A*, as the cockpit's click. The run's steering applies its rules
//! (refused on a replay, stopped when commands stop).

use serde_json::Value;

use crate::bridge::publish::Act;

/// The act a message of type `schema` with JSON `payload` asks for.
pub fn act_of(schema: &str, payload: &[u8]) -> Result<Act, String> {
    let v: Value =
        serde_json::from_slice(payload).map_err(|e| format!("{schema}: not JSON: {e}"))?;
    let number = |x: &Value, what: &str| {
        x.as_f64()
            .filter(|n| n.is_finite())
            .ok_or_else(|| format!("{schema}: {what} is not a number"))
    };
    if schema.ends_with("Twist") {
        return Ok(Act::Drive {
            vx: number(&v["linear"]["x"], "linear.x")?,
            wz: number(&v["angular"]["z"], "angular.z")?,
        });
    }
    let point = if schema.ends_with("PoseStamped") || schema.ends_with("PoseInFrame") {
        &v["pose"]["position"]
    } else if schema.ends_with("Pose") {
        &v["position"]
    } else if schema.ends_with("PointStamped") {
        &v["point"]
    } else if schema.ends_with("Point") {
        &v
    } else {
        return Err(format!(
            "{schema}: botlab takes twists (drive) and poses or points (goals)"
        ));
    };
    Ok(Act::PlanTo {
        x: number(&point["x"], "x")?,
        y: number(&point["y"], "y")?,
        require_plan: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twists_drive_poses_and_points_are_goals_and_the_rest_is_refused() {
        let twist = br#"{"linear":{"x":0.2,"y":0,"z":0},"angular":{"x":0,"y":0,"z":-0.5}}"#;
        assert_eq!(
            act_of("geometry_msgs/msg/Twist", twist),
            Ok(Act::Drive { vx: 0.2, wz: -0.5 })
        );
        let pose = br#"{"header":{},"pose":{"position":{"x":1.5,"y":-2,"z":0},"orientation":{}}}"#;
        let goal = Act::PlanTo {
            x: 1.5,
            y: -2.0,
            require_plan: true,
        };
        assert_eq!(
            act_of("geometry_msgs/msg/PoseStamped", pose),
            Ok(goal.clone())
        );
        assert_eq!(act_of("foxglove.PoseInFrame", pose), Ok(goal.clone()));
        assert_eq!(
            act_of(
                "geometry_msgs/PointStamped",
                br#"{"point":{"x":1.5,"y":-2}}"#
            ),
            Ok(goal)
        );
        assert!(act_of("foxglove.Grid", b"{}").is_err());
        assert!(act_of("geometry_msgs/msg/Twist", b"{\"linear\":{}}").is_err());
        assert!(act_of("geometry_msgs/msg/Twist", b"nope").is_err());
    }
}
