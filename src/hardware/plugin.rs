//! The hardware as a source plugin: in `Sense` it moves what the serial threads
//! received (odometry, full lidar turns) from their channel into the inbox; in
//! `Actuate` it hands the controller's command and the estimate's freshness to the
//! board thread, whose watchdog decides what the board is told. The stack cannot tell
//! it from the simulator.

use bevy_app::{App, Plugin};
use bevy_ecs::prelude::*;
use crossbeam_channel::Receiver;

use super::ports::{Device, HwEvent, Shared};
use super::safety::now_us;
use crate::core::schedule::{RobotSystems, Tick};
use crate::core::{CommandOut, PoseEstimate, SensorInbox};

/// The link to the serial threads.
#[derive(Resource)]
pub struct HardwareLink {
    /// Events from the reader threads.
    pub events: Receiver<HwEvent>,
    /// Freshness, command and counters shared with them.
    pub shared: Shared,
}

/// Port states as the schedule last heard them, and the transitions, for reports.
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct HardwareStatus {
    /// The board port is open (`None`: not heard of yet).
    pub board_up: Option<bool>,
    /// The lidar port is open (`None`: not heard of yet).
    pub lidar_up: Option<bool>,
    /// Port changes not yet reported by the driver: device, up, message.
    pub changes: Vec<(Device, bool, String)>,
}

fn sense_hardware(
    link: Res<HardwareLink>,
    mut status: ResMut<HardwareStatus>,
    mut inbox: ResMut<SensorInbox>,
) {
    inbox.scans.clear();
    inbox.odometry.clear();
    for ev in link.events.try_iter() {
        match ev {
            HwEvent::Odometry(o) => inbox.odometry.push(o),
            HwEvent::Scan(s) => inbox.scans.push(s),
            HwEvent::PortUp(d) | HwEvent::PortDown(d, _) => {
                let (up, msg) = match &ev {
                    HwEvent::PortDown(_, m) => (false, m.clone()),
                    _ => (true, String::new()),
                };
                let state = match d {
                    Device::Board => &mut status.board_up,
                    Device::Lidar => &mut status.lidar_up,
                };
                // Reopen attempts repeat the same failure: report changes only.
                if *state != Some(up) {
                    *state = Some(up);
                    status.changes.push((d, up, msg));
                }
            }
        }
    }
    // Odometry may come from two frames of one board read out of order: keep time order.
    inbox.odometry.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
}

fn actuate_hardware(link: Res<HardwareLink>, out: Res<CommandOut>, estimate: Res<PoseEstimate>) {
    let t = now_us();
    if estimate.fresh {
        link.shared.safety.estimate_seen(t);
    }
    link.shared.safety.set_command(out.0, t);
}

/// The hardware source.
pub struct HardwarePlugin {
    events: Receiver<HwEvent>,
    shared: Shared,
}

impl HardwarePlugin {
    /// A source fed by `events`, sharing `shared` with the threads.
    pub fn new(events: Receiver<HwEvent>, shared: Shared) -> Self {
        Self { events, shared }
    }
}

impl Plugin for HardwarePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(HardwareLink {
            events: self.events.clone(),
            shared: self.shared.clone(),
        })
        .init_resource::<HardwareStatus>()
        .add_systems(Tick, sense_hardware.in_set(RobotSystems::Sense))
        .add_systems(Tick, actuate_hardware.in_set(RobotSystems::Actuate));
    }
}
