//! Adapts the RTR controller to the tick (`Control` stage): follow the mission's
//! waypoints in order from the pose estimate, and write the velocity command.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use serde::Serialize;

use super::rtr::{RtrController, RtrPhase, Waypoint};
use crate::app::{CommandOut, LocalizationState, PoseEstimate, StackSetup};
use crate::config::StackConfig;
use crate::schedule::{RobotSystems, Tick};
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

/// Drives toward the current waypoint; moves on when the controller is done with it.
fn follow_waypoints(
    estimate: Res<PoseEstimate>,
    config: Res<StackConfig>,
    mut mission: ResMut<Mission>,
    mut out: ResMut<CommandOut>,
) {
    out.0 = VelocityCommand::default();
    if !estimate.valid {
        // No pose to steer by: turn in place while the filter searches (safe for a
        // disc, and it shows the lidar the room from changing headings).
        if estimate.state != LocalizationState::Tracking {
            out.0.angular_radps = config.controller.search_turn_radps;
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
            .command(&estimate.pose_now, &target, &config.controller);
        if mission.controller.phase != RtrPhase::Done {
            break;
        }
        mission.index += 1;
        mission.controller.reset();
    }
}

/// The control plugin.
pub struct ControlPlugin;

impl ControlPlugin {
    /// The controller for `setup` (its gains are read from the stack config).
    pub fn new(_setup: &StackSetup) -> Self {
        Self
    }
}

impl Plugin for ControlPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Mission>()
            .add_systems(Tick, follow_waypoints.in_set(RobotSystems::Control));
    }
}
