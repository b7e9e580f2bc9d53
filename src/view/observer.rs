//! The view's tick observer: after each tick it applies the viewers' requests (goals,
//! Drive Mode, cancel, Reset Map, the mode toggles, Save) and hands the hub a frame of
//! what changed, never waiting.

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use bevy_app::App;
use crossbeam_channel::{Receiver, Sender};

use super::commands::Request;
use super::map_requests::{save_map, saved_dir, switch_mode};
use super::shared::{Envelope, Reply, Shared};
use super::snapshot::{Baseline, Frame};
use super::status::{plan_words, read_status};
use crate::control::Waypoint;
use crate::control::plugin::{ControllerConfig, Mission};
use crate::control::teleop::Teleop;
use crate::core::{Mode, PoseEstimate};
use crate::exploration::ExplorationState;
use crate::exploration::plugin::Exploration;
use crate::mapping::plugin::OccupancyMap;
use crate::planning::plugin::{PathPlan, PlanStatus};
use crate::run::hooks::TickObserver;
use crate::run::tick_loop::{LoopReport, TickInfo};
use crate::sensor::VelocityCommand;

/// A Drive Mode command stops this long after the last one arrived (the browser
/// repeats it while a key is held).
pub const DRIVE_EXPIRY: Duration = Duration::from_millis(500);

/// Watches a run for the view's server, and steers it with the viewers' requests.
pub struct ViewObserver {
    frames: Sender<Frame>,
    requests: Receiver<Envelope>,
    shared: Arc<Shared>,
    baseline: Baseline,
    /// Goals waiting for their plan: the answer's queue and the plan count when set.
    pending: Vec<(Option<Sender<Reply>>, u64)>,
    /// When the held Drive Mode command arrived (wall clock: it is the viewer's key).
    drive_at: Option<Instant>,
    /// The run's output folder (*Save* writes under it; none: Save is refused).
    out_dir: Option<PathBuf>,
}

impl ViewObserver {
    /// An observer feeding `frames`, taking `requests`.
    pub fn new(frames: Sender<Frame>, requests: Receiver<Envelope>, shared: Arc<Shared>) -> Self {
        Self {
            frames,
            requests,
            shared,
            baseline: Baseline::default(),
            pending: Vec::new(),
            drive_at: None,
            out_dir: None,
        }
    }

    /// *Save* writes into `out_dir`'s [`SAVED_DIR`](super::map_requests::SAVED_DIR)
    /// (the status names the folder).
    pub fn with_out_dir(mut self, out_dir: PathBuf) -> Self {
        let _ = self.shared.save_dir.set(saved_dir(&out_dir));
        self.out_dir = Some(out_dir);
        self
    }

    fn apply(&mut self, app: &mut App, env: Envelope) {
        let source = self.shared.source;
        let answer = |reply: &Option<Sender<Reply>>, r: Reply| {
            if let Some(tx) = reply {
                let _ = tx.try_send(r);
            }
        };
        let steers = !matches!(env.request, Request::SetMode(_) | Request::SaveMap);
        if steers && !source.drivable() {
            self.shared.refused.fetch_add(1, Ordering::Relaxed);
            return answer(
                &env.reply,
                Err(format!("a {source:?} source cannot be steered")),
            );
        }
        let w = app.world_mut();
        match env.request {
            Request::SetMode(to) => {
                let from = *w.resource::<Mode>();
                let state = w.resource::<PoseEstimate>().state;
                let r = switch_mode(from, to, state);
                match &r {
                    Ok(_) => *w.resource_mut::<Mode>() = to,
                    Err(_) => {
                        self.shared.refused.fetch_add(1, Ordering::Relaxed);
                    }
                }
                answer(&env.reply, r);
            }
            Request::SaveMap => {
                let r = match &self.out_dir {
                    Some(d) => save_map(&w.resource::<OccupancyMap>().grid, d),
                    None => Err("this run has no output folder to save into".into()),
                };
                answer(&env.reply, r);
            }
            Request::Goal { x, y, theta } => {
                let exploring = w.resource::<Exploration>().state().is_some_and(|s| {
                    !matches!(s, ExplorationState::Completed | ExplorationState::Failed)
                });
                let g = w.resource::<OccupancyMap>().grid.geometry;
                let refusal = if exploring {
                    Some("exploring: the explorer chooses the goals".to_string())
                } else if !g.contains(g.cell_of(x, y)) {
                    Some(format!("({x:.2}, {y:.2}) is off the map"))
                } else {
                    None
                };
                if let Some(r) = refusal {
                    self.shared.refused.fetch_add(1, Ordering::Relaxed);
                    return answer(&env.reply, Err(r));
                }
                w.resource_mut::<Teleop>().command = None;
                self.drive_at = None;
                let mut plan = w.resource_mut::<PathPlan>();
                plan.set_goal(Waypoint { x, y, theta });
                self.pending.push((env.reply, plan.plans));
            }
            Request::Cancel => {
                w.resource_mut::<PathPlan>().clear();
                w.resource_mut::<Mission>().replace(Vec::new());
                w.resource_mut::<Teleop>().command = None;
                answer(&env.reply, Ok("goal dropped".into()));
            }
            Request::Drive { linear, angular } => {
                let cfg = w.resource::<ControllerConfig>().0;
                w.resource_mut::<Teleop>().command = Some(VelocityCommand {
                    linear_mps: linear * cfg.max_linear_mps,
                    angular_radps: angular * cfg.max_angular_radps,
                });
                self.drive_at = Some(Instant::now());
            }
            Request::ResetMap => {
                if *w.resource::<Mode>() == Mode::Localization {
                    self.shared.refused.fetch_add(1, Ordering::Relaxed);
                    return answer(
                        &env.reply,
                        Err("localization: the map is the one given, and stays".into()),
                    );
                }
                let mut map = w.resource_mut::<OccupancyMap>();
                map.grid.cells.fill(0);
                map.version += 1;
                let cells = map.grid.cells.len();
                answer(&env.reply, Ok(format!("map reset: {cells} cells unknown")));
            }
            // The server applies the pace itself; nothing reaches here.
            Request::Pause(_) | Request::Step | Request::Speed(_) => {}
        }
    }

    /// Answers the goals whose plan was made.
    fn answer_goals(&mut self, app: &App) {
        let plan = app.world().resource::<PathPlan>();
        self.pending.retain(|(reply, before)| {
            if plan.plans <= *before {
                return true;
            }
            let r = match plan.status {
                PlanStatus::Planned => {
                    let len: f64 = plan
                        .path
                        .windows(2)
                        .map(|p| (p[1].0 - p[0].0).hypot(p[1].1 - p[0].1))
                        .sum();
                    Ok(format!("planned: {:.2} m", len))
                }
                s => Err(plan_words(s)),
            };
            if let Some(tx) = reply {
                let _ = tx.try_send(r);
            }
            false
        });
    }
}

impl TickObserver for ViewObserver {
    fn after_tick(&mut self, app: &mut App, info: &TickInfo) -> ControlFlow<()> {
        self.answer_goals(app);
        while let Ok(env) = self.requests.try_recv() {
            self.apply(app, env);
        }
        if self.drive_at.is_some_and(|t| t.elapsed() > DRIVE_EXPIRY) {
            app.world_mut().resource_mut::<Teleop>().command = None;
            self.drive_at = None;
        }
        // The only sender: room now means the send below succeeds. No room: the frame
        // is not even built, and its changes go with the next one.
        if self.frames.is_full() {
            self.shared.observer_drops.fetch_add(1, Ordering::Relaxed);
            return ControlFlow::Continue(());
        }
        let frame = self
            .baseline
            .frame(app, read_status(app, self.shared.source, Some(info)));
        self.baseline.commit(&frame);
        let _ = self.frames.try_send(frame);
        ControlFlow::Continue(())
    }

    fn finished(&mut self, app: &mut App, _report: &LoopReport) {
        // The last picture (outputs written): viewers keep it after the run.
        if !self.frames.is_full() {
            let frame = self
                .baseline
                .frame(app, read_status(app, self.shared.source, None));
            self.baseline.commit(&frame);
            let _ = self.frames.try_send(frame);
        }
    }
}
