//! Adapts the explorer to the tick (`Explore` stage, frontier selection): reads the
//! map, the distances, the pose and how the last plan and mission went; sets the next
//! goal for `Plan`.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::explorer::{Decision, ExplorationConfig, ExplorationState, Explorer, Progress};
use super::progress::path_progress;
use crate::control::Waypoint;
use crate::control::plugin::{Mission, MissionStatus};
use crate::control::rtr::RtrPhase;
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{PoseEstimate, TickClock};
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::{ObstacleDistances, PathPlan, PlanStatus, PlannerConfig};

/// The explorer, when the task is exploration (`None` otherwise: the plugin is part of
/// every app, idle unless asked).
#[derive(Resource, Debug, Default)]
pub struct Exploration(pub Option<Explorer>);

impl Exploration {
    /// The state, when exploring.
    pub fn state(&self) -> Option<ExplorationState> {
        self.0.as_ref().map(|e| e.state)
    }
}

/// The explorer's parameters.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct ExplorerConfig(pub ExplorationConfig);

/// One explorer decision per tick.
#[allow(clippy::too_many_arguments)]
fn select_frontier(
    clock: Res<TickClock>,
    estimate: Res<PoseEstimate>,
    map: Res<OccupancyMap>,
    distances: Res<ObstacleDistances>,
    planner: Res<PlannerConfig>,
    config: Res<ExplorerConfig>,
    mut plan: ResMut<PathPlan>,
    mut mission: ResMut<Mission>,
    mut exploration: ResMut<Exploration>,
) {
    let Some(explorer) = exploration.0.as_mut() else {
        return;
    };
    plan.distances_wanted = true;
    let following = plan.status == PlanStatus::Planned && mission.status == MissionStatus::Running;
    let path = following
        .then(|| {
            path_progress(
                plan.plans,
                &estimate.pose_now,
                &mission.waypoints,
                mission.index,
                mission.controller.phase == RtrPhase::RotateToHeading,
            )
        })
        .flatten();
    let progress = Progress {
        time_s: clock.time_s,
        pose: estimate.pose_now,
        path,
        arrived: plan.status == PlanStatus::Planned && mission.status == MissionStatus::Completed,
        plan_failure: match plan.status {
            PlanStatus::Failed(r) => Some(r),
            _ => None,
        },
    };
    let decision = explorer.step(&map.grid, &distances.grid, &progress, &planner.0, &config.0);
    match decision {
        Decision::Continue => {}
        Decision::GoTo((x, y), theta) => plan.set_goal(Waypoint { x, y, theta }),
        Decision::Stop | Decision::Hold => {
            plan.clear();
            mission.replace(Vec::new());
        }
    }
}

/// The exploration plugin: explores from `start` when given (the Dungeon Explorer),
/// idle otherwise.
pub struct ExplorationPlugin {
    config: ExplorationConfig,
    explore_from: Option<crate::geometry::Pose2>,
}

impl ExplorationPlugin {
    /// The plugin with `config`; it explores (then returns to `explore_from`) when given.
    pub fn new(config: ExplorationConfig, explore_from: Option<crate::geometry::Pose2>) -> Self {
        Self {
            config,
            explore_from,
        }
    }
}

impl Plugin for ExplorationPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Exploration(self.explore_from.map(Explorer::new)))
            .insert_resource(ExplorerConfig(self.config))
            .add_systems(Tick, select_frontier.in_set(RobotSystems::Explore));
    }
}
