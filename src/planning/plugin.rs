//! Adapts planning to the tick: `Distances` keeps the obstacle distance grid in step
//! with the map; `Plan` plans to the current goal when it is new, and again when the
//! map changed under the remaining path, and hands the simplified path to the mission.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::astar::AstarConfig;
use super::astar::{AstarPlanner, NoPath, NoPathReason, Path};
use super::obstacle_distance::{ObstacleDistanceGrid, START_SEARCH_M};
use super::simplify::{path_is_clear, simplify};
use crate::control::Waypoint;
use crate::control::plugin::Mission;
use crate::core::PoseEstimate;
use crate::core::schedule::{RobotSystems, Tick};
use crate::mapping::OccupancyGrid;
use crate::mapping::plugin::OccupancyMap;

/// The obstacle distance grid of the current map.
#[derive(Resource, Clone, Debug)]
pub struct ObstacleDistances {
    /// The grid.
    pub grid: ObstacleDistanceGrid,
    /// Map version it was last brought up to date with.
    pub map_version: u64,
    /// True when the distances changed this tick.
    pub changed: bool,
}

/// A*'s parameters, as the planning and exploration systems read them.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct PlannerConfig(pub AstarConfig);

/// Where a plan stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlanStatus {
    /// No goal.
    #[default]
    Idle,
    /// A goal was set and waits for the next `Plan` stage.
    Pending,
    /// A path to the goal is in the mission.
    Planned,
    /// The last attempt found no path, for this reason.
    Failed(NoPathReason),
}

/// The goal to plan to and the plan made for it. The explorer (or a task) sets the
/// goal; the `Plan` stage fills in the rest.
#[derive(Resource, Debug, Default)]
pub struct PathPlan {
    /// Goal position and optional final heading.
    pub goal: Option<Waypoint>,
    /// The simplified path last planned (start first, goal last).
    pub path: Vec<(f64, f64)>,
    /// Where the plan stands.
    pub status: PlanStatus,
    /// Plans made so far (first plans and replans).
    pub plans: u64,
    /// Keep the distance grid up to date even without a goal (the explorer needs it to
    /// choose goals); set by whoever needs it.
    pub distances_wanted: bool,
    planner: AstarPlanner,
}

impl PathPlan {
    /// Sets a new goal; it is planned in the next `Plan` stage.
    pub fn set_goal(&mut self, goal: Waypoint) {
        self.goal = Some(goal);
        self.status = PlanStatus::Pending;
    }

    /// Drops the goal and the path.
    pub fn clear(&mut self) {
        self.goal = None;
        self.path.clear();
        self.status = PlanStatus::Idle;
    }
}

/// Brushfire: brings the obstacle distance grid up to date with the map (recomputing
/// only when some cell changed between obstacle and free).
fn brushfire(
    map: Res<OccupancyMap>,
    plan: Res<PathPlan>,
    mut distances: ResMut<ObstacleDistances>,
) {
    distances.changed = false;
    // Nobody plans (a replay, a plain localization run): the transform would be wasted.
    let wanted = plan.goal.is_some() || plan.distances_wanted;
    if wanted && distances.map_version != map.version {
        distances.map_version = map.version;
        distances.changed = distances.grid.update(&map.grid);
    }
}

/// A*: plans to the goal when it is new, or when the map changed under the path ahead.
fn plan_astar(
    estimate: Res<PoseEstimate>,
    distances: Res<ObstacleDistances>,
    config: Res<PlannerConfig>,
    mut plan: ResMut<PathPlan>,
    mut mission: ResMut<Mission>,
) {
    let Some(goal) = plan.goal else { return };
    let radius = config.0.robot_radius_m;
    let replan = match plan.status {
        PlanStatus::Pending => true,
        PlanStatus::Planned if distances.changed => {
            let ahead = &plan.path[mission.index.saturating_sub(1).min(plan.path.len())..];
            !path_is_clear(&distances.grid, radius, ahead)
        }
        _ => false,
    };
    if !replan {
        return;
    }
    let plan = &mut *plan;
    let robot = (estimate.pose_now.x, estimate.pose_now.y);
    plan.plans += 1;
    let goal_xy = (goal.x, goal.y);
    let mut found = plan_from(
        &mut plan.planner,
        &distances.grid,
        robot,
        goal_xy,
        &config.0,
    );
    // No path at the clearance: the jambs of a doorway just mapped may have shut the
    // robot in; plan again with the escape clearance (see `AstarConfig::escape_radius_m`).
    if let (Err(e), Some(escape)) = (&found, config.0.escape())
        && matches!(
            e.reason,
            NoPathReason::StartBlocked | NoPathReason::Unreachable
        )
    {
        let again = plan_from(&mut plan.planner, &distances.grid, robot, goal_xy, &escape);
        if again.is_ok() {
            found = again;
        }
    }
    match found {
        Ok((path, start, radius)) => {
            plan.path = simplify(&distances.grid, radius, &path);
            if start != robot {
                plan.path.insert(0, robot);
            }
            let n = plan.path.len();
            // The first point is where the robot stands: drive to the rest.
            let waypoints = plan.path[1.min(n)..]
                .iter()
                .enumerate()
                .map(|(i, &(x, y))| Waypoint {
                    x,
                    y,
                    theta: if i + 2 == n { goal.theta } else { None },
                })
                .collect();
            mission.replace(waypoints);
            plan.status = PlanStatus::Planned;
        }
        Err(e) => {
            plan.path.clear();
            mission.replace(Vec::new());
            plan.status = PlanStatus::Failed(e.reason);
        }
    }
}

/// Plans from the robot at `robot` to `goal` under `cfg`; a robot whose cell a newly
/// mapped wall made too tight starts from the nearest clear cell (and drives there
/// first). Gives the path, the start used and the clearance.
fn plan_from(
    planner: &mut AstarPlanner,
    grid: &ObstacleDistanceGrid,
    robot: (f64, f64),
    goal: (f64, f64),
    cfg: &AstarConfig,
) -> Result<(Path, (f64, f64), f64), NoPath> {
    let radius = cfg.robot_radius_m;
    let g = *grid.geometry();
    let start = match grid.nearest_traversable(robot, radius, START_SEARCH_M) {
        Some(c) if c != g.cell_of(robot.0, robot.1) => g.center_of(c),
        _ => robot,
    };
    let path = planner.plan(grid, start, goal, cfg)?;
    Ok((path, start, radius))
}

/// The planning plugin.
pub struct PlanningPlugin {
    distances: ObstacleDistanceGrid,
    config: AstarConfig,
}

impl PlanningPlugin {
    /// Plans with `config`, starting from the distances of the run's first map.
    pub fn new(first_map: &OccupancyGrid, config: AstarConfig) -> Self {
        Self {
            distances: ObstacleDistanceGrid::with_reach(first_map, config.distance_reach_m()),
            config,
        }
    }
}

impl Plugin for PlanningPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(ObstacleDistances {
            grid: self.distances.clone(),
            map_version: 0,
            changed: true,
        })
        .insert_resource(PlannerConfig(self.config))
        .init_resource::<PathPlan>()
        .add_systems(Tick, brushfire.in_set(RobotSystems::Distances))
        .add_systems(Tick, plan_astar.in_set(RobotSystems::Plan));
    }
}
