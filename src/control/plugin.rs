//! Adapts the RTR controller to the tick (`Control` stage): follow the mission's
//! waypoints in order from the pose estimate, and write the velocity command.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use serde::Serialize;

use super::rtr::{RtrConfig, RtrController, RtrPhase, Waypoint};
use super::teleop::{Teleop, clamp_command};
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{CommandOut, LocalizationState, PoseEstimate};
use crate::sensor::VelocityCommand;

/// Where the mission stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum MissionStatus {
    /// Waypoints remain.
    #[default]
    Running,
    /// Every waypoint was reached.
    Completed,
    /// Nothing to do (no waypoints; the robot stays put).
    Idle,
}

/// The waypoints to drive through, in order, and the progress along them. Written by
/// the task (scenario) or the explorer; advanced by the controller.
#[derive(Resource, Clone, Debug, Default)]
pub struct Mission {
    /// The waypoints.
    pub waypoints: Vec<Waypoint>,
    /// Index of the waypoint being driven to.
    pub index: usize,
    /// The controller's state for it.
    pub controller: RtrController,
    /// Progress.
    pub status: MissionStatus,
}

impl Mission {
    /// A mission through `waypoints`.
    pub fn new(waypoints: Vec<Waypoint>) -> Self {
        let status = if waypoints.is_empty() {
            MissionStatus::Idle
        } else {
            MissionStatus::Running
        };
        Self {
            waypoints,
            index: 0,
            controller: RtrController::default(),
            status,
        }
    }

    /// Replaces the waypoints (a new plan) and starts on the first.
    pub fn replace(&mut self, waypoints: Vec<Waypoint>) {
        *self = Self::new(waypoints);
    }
}

/// The controller's gains and limits.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig(pub RtrConfig);

/// RTR control: drives toward the current waypoint; moves on when the controller is done
/// with it. A held manual command ([`Teleop`]) goes out instead, the mission waiting.
fn rtr_control(
    estimate: Res<PoseEstimate>,
    config: Res<ControllerConfig>,
    teleop: Res<Teleop>,
    mut mission: ResMut<Mission>,
    mut out: ResMut<CommandOut>,
) {
    out.0 = VelocityCommand::default();
    if let Some(cmd) = teleop.command {
        out.0 = clamp_command(cmd, &config.0);
        return;
    }
    if !estimate.valid {
        // No pose to steer by: turn in place while the filter searches (safe for a
        // disc, and it shows the lidar the room from changing headings).
        if estimate.state != LocalizationState::Tracking {
            out.0.angular_radps = config.0.search_turn_radps;
        }
        return;
    }
    let mission = &mut *mission;
    while mission.status == MissionStatus::Running {
        let Some(target) = mission.waypoints.get(mission.index).copied() else {
            mission.status = MissionStatus::Completed;
            break;
        };
        out.0 = mission
            .controller
            .command(&estimate.pose_now, &target, &config.0);
        if mission.controller.phase != RtrPhase::Done {
            break;
        }
        mission.index += 1;
        mission.controller.reset();
    }
}

/// The control plugin: follows `waypoints` (a task's; a planner replaces them).
pub struct ControlPlugin {
    config: RtrConfig,
    waypoints: Vec<Waypoint>,
}

impl ControlPlugin {
    /// The controller with `config`, starting on the mission through `waypoints`.
    pub fn new(config: RtrConfig, waypoints: Vec<Waypoint>) -> Self {
        Self { config, waypoints }
    }
}

impl Plugin for ControlPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Mission::new(self.waypoints.clone()))
            .insert_resource(ControllerConfig(self.config))
            .init_resource::<Teleop>()
            .add_systems(Tick, rtr_control.in_set(RobotSystems::Control));
    }
}
