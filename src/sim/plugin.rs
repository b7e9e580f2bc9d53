//! The simulator as a source plugin: in `Sense` it advances the simulated robot by one
//! tick under the last command and delivers odometry, scans and the truth; in `Actuate`
//! it takes the new command. Nothing else of the stack knows it is simulated.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;

use super::simulator::Simulator;
use crate::core::schedule::{RobotSystems, TICK_PERIOD_S, Tick};
use crate::core::{CommandOut, SensorInbox};
use crate::sensor::VelocityCommand;

/// The simulated robot and the command it is executing.
#[derive(Resource, Clone, Debug)]
pub struct SimState {
    /// The simulator.
    pub sim: Simulator,
    /// The command held until the next `Actuate`.
    pub command: VelocityCommand,
}

/// Advances the simulation one tick and fills the inbox.
fn sense_sim(mut state: ResMut<SimState>, mut inbox: ResMut<SensorInbox>) {
    let cmd = state.command;
    let out = state.sim.step(cmd, TICK_PERIOD_S);
    inbox.odometry = out.odometry;
    inbox.known_poses.clone_from(&out.true_poses);
    inbox.truth = out.true_poses;
    inbox.scans = out.scans;
}

/// Takes the controller's command.
fn actuate_sim(out: Res<CommandOut>, mut state: ResMut<SimState>) {
    state.command = out.0;
}

/// The simulator source.
pub struct SimPlugin {
    sim: Simulator,
}

impl SimPlugin {
    /// A source driven by `sim`.
    pub fn new(sim: Simulator) -> Self {
        Self { sim }
    }
}

impl Plugin for SimPlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(SimState {
            sim: self.sim.clone(),
            command: VelocityCommand::default(),
        })
        .add_systems(Tick, sense_sim.in_set(RobotSystems::Sense))
        .add_systems(Tick, actuate_sim.in_set(RobotSystems::Actuate));
    }
}
