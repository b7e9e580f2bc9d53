//! Wall time spent in each stage of the tick, for the cost figures of `metrics.json`
//! (`stage_ms`): a marker system runs at every stage boundary and charges the time
//! since the previous marker to the stage that just ended. Reporting only: no
//! algorithm reads it, so it cannot change a run's outputs.

use std::time::Instant;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use super::schedule::RobotSystems;

/// Time charged to one stage.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTime {
    /// Sum over the ticks, s.
    pub total_s: f64,
    /// The longest tick's share, s.
    pub max_s: f64,
    /// Ticks measured.
    pub ticks: u64,
}

/// Per-stage wall time of the ticks run so far, in [`RobotSystems::ALL`]'s order.
#[derive(Resource, Clone, Debug, Default)]
pub struct StageTimes {
    last: Option<Instant>,
    /// One entry per stage.
    pub stages: [StageTime; RobotSystems::ALL.len()],
}

/// One stage's cost in `metrics.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageCost {
    /// The stage (a [`RobotSystems`] name).
    pub stage: String,
    /// Mean wall time per tick, ms.
    pub mean_ms: f64,
    /// Longest, ms.
    pub max_ms: f64,
}

impl StageTimes {
    /// Marks boundary `k`: the end of stage `k - 1` (if any) and the start of stage `k`
    /// (if any).
    pub fn mark(&mut self, k: usize) {
        let now = Instant::now();
        if let (Some(last), Some(stage)) = (self.last, k.checked_sub(1)) {
            let s = &mut self.stages[stage];
            let took = now.duration_since(last).as_secs_f64();
            s.total_s += took;
            s.max_s = s.max_s.max(took);
            s.ticks += 1;
        }
        self.last = (k < self.stages.len()).then_some(now);
    }

    /// The stages' mean and longest times, in stage order.
    pub fn costs(&self) -> Vec<StageCost> {
        RobotSystems::ALL
            .iter()
            .zip(&self.stages)
            .map(|(set, s)| StageCost {
                stage: format!("{set:?}"),
                mean_ms: if s.ticks > 0 {
                    1e3 * s.total_s / s.ticks as f64
                } else {
                    0.0
                },
                max_ms: 1e3 * s.max_s,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_boundary_charges_the_stage_before_it() {
        let mut t = StageTimes::default();
        let n = t.stages.len();
        for _ in 0..3 {
            for k in 0..=n {
                t.mark(k);
            }
        }
        assert!(t.stages.iter().all(|s| s.ticks == 3));
        assert!(t.last.is_none(), "the last boundary closes the tick");
        let costs = t.costs();
        assert_eq!(costs.len(), n);
        assert_eq!(costs[0].stage, "Sense");
        assert!(
            costs
                .iter()
                .all(|c| c.max_ms >= c.mean_ms && c.mean_ms >= 0.0)
        );
    }
}
