//! Adapts the explorer to the tick (`Explore` stage): reads the map, the distances, the
//! pose and how the last plan and mission went; sets the next goal for `Plan`.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::explorer::{Decision, ExplorationState, Explorer, Progress};
use crate::app::{PoseEstimate, StackSetup, TickClock};
use crate::config::StackConfig;
use crate::control::Waypoint;
use crate::control::plugin::{Mission, MissionStatus};
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::{ObstacleDistances, PathPlan, PlanStatus};
use crate::schedule::{RobotSystems, Tick};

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

/// One explorer decision per tick.
#[allow(clippy::too_many_arguments)]
fn explore(
    clock: Res<TickClock>,
    estimate: Res<PoseEstimate>,
    map: Res<OccupancyMap>,
    distances: Res<ObstacleDistances>,
    config: Res<StackConfig>,
    mut plan: ResMut<PathPlan>,
    mut mission: ResMut<Mission>,
    mut exploration: ResMut<Exploration>,
) {
    let Some(explorer) = exploration.0.as_mut() else {
        return;
    };
    plan.distances_wanted = true;
    let progress = Progress {
        time_s: clock.time_s,
        pose: estimate.pose_now,
        arrived: plan.status == PlanStatus::Planned && mission.status == MissionStatus::Completed,
        plan_failure: match plan.status {
            PlanStatus::Failed(r) => Some(r),
            _ => None,
        },
    };
    let decision = explorer.step(
        &map.grid,
        &distances.grid,
        &progress,
        &config.planning,
        &config.exploration,
    );
    match decision {
        Decision::Continue => {}
        Decision::GoTo((x, y), theta) => plan.set_goal(Waypoint { x, y, theta }),
        Decision::Stop => {
            plan.clear();
            mission.replace(Vec::new());
        }
    }
}

/// The exploration plugin.
pub struct ExplorationPlugin;

impl ExplorationPlugin {
    /// The plugin (the explorer itself is inserted by the task).
    pub fn new(_setup: &StackSetup) -> Self {
        Self
    }
}

impl Plugin for ExplorationPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Exploration>()
            .add_systems(Tick, explore.in_set(RobotSystems::Explore));
    }
}
