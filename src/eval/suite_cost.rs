//! The suite's cost table: what exploring costs as the world grows, per size class.

use super::suite_table::{SuiteRecord, SuiteTable, max, mean};

/// The stage groups of the cost table: (column, stages of the 10 Hz order).
const COST_GROUPS: [(&str, &[&str]); 5] = [
    (
        "filter",
        &["Predict", "Weigh", "Resample", "Confidence", "Estimate"],
    ),
    ("map", &["Map"]),
    ("distances", &["Distances"]),
    ("astar", &["Plan"]),
    ("frontiers", &["Explore"]),
];

impl SuiteTable {
    /// The cost as the world grows: per size class (the nearest of 6, 10, 15 and 20 m),
    /// the mean sim time to explore, the mean wall time per tick of each stage group and
    /// of the whole tick, the largest map and the peak memory. Wall times differ
    /// between machines; the table is for comparing sizes within one run.
    pub fn cost_table(&self) -> String {
        let classes = [6.0, 10.0, 15.0, 20.0];
        let class_of = |size: f64| {
            (classes.iter().copied())
                .min_by(|a, b| (a - size).abs().total_cmp(&(b - size).abs()))
                .unwrap_or(size)
        };
        let mut out = String::from(
            "size_m  worlds  sim_s    tick_ms  filter_ms  map_ms  distances_ms  astar_ms  frontiers_ms  map_cells  peak_rss_MiB\n",
        );
        for c in classes {
            let rows: Vec<&SuiteRecord> = (self.rows.iter())
                .filter(|r| class_of(r.size_m) == c && !r.stage_ms.is_empty())
                .collect();
            if rows.is_empty() {
                continue;
            }
            let group = |stages: &[&str]| {
                mean(rows.iter().map(|r| {
                    (r.stage_ms.iter())
                        .filter(|s| stages.contains(&s.stage.as_str()))
                        .map(|s| s.mean_ms)
                        .sum::<f64>()
                }))
            };
            let tick = mean(
                rows.iter()
                    .map(|r| r.stage_ms.iter().map(|s| s.mean_ms).sum::<f64>()),
            );
            let cells = rows
                .iter()
                .filter_map(|r| r.map_size.map(|m| m.cells))
                .max()
                .unwrap_or(0);
            let rss = max(rows.iter().filter_map(|r| r.peak_rss_mib));
            out += &format!(
                "{c:<6.0}  {:<6}  {:<7.1}  {tick:<7.2}  {:<9.2}  {:<6.2}  {:<12.2}  {:<8.2}  {:<12.2}  {cells:<9}  {rss:.1}\n",
                rows.len(),
                mean(rows.iter().map(|r| r.sim_time_s)),
                group(COST_GROUPS[0].1),
                group(COST_GROUPS[1].1),
                group(COST_GROUPS[2].1),
                group(COST_GROUPS[3].1),
                group(COST_GROUPS[4].1),
            );
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::stage_times::StageCost;
    use crate::exploration::ExplorationState;
    use crate::output::report::MapSize;
    use crate::sim::arena_gen::ArenaKind;

    fn row(size_m: f64, distances_ms: f64, cells: usize) -> SuiteRecord {
        let stage = |name: &str, mean_ms| StageCost {
            stage: name.into(),
            mean_ms,
            max_ms: 2.0 * mean_ms,
        };
        SuiteRecord {
            index: 0,
            arena_seed: 1,
            kind: ArenaKind::Building,
            size_m,
            rooms: 3,
            exploration_state: Some(ExplorationState::Completed),
            explored_fraction: Some(1.0),
            home_error_m: Some(0.01),
            collisions: Some(0),
            sim_time_s: 100.0 * size_m,
            wall_time_s: 1.0,
            pose_error_mean_m: Some(0.01),
            pose_error_max_m: Some(0.02),
            heading_error_mean_deg: Some(0.1),
            wrong_cell_fraction: Some(0.0),
            stage_ms: vec![stage("Weigh", 3.0), stage("Distances", distances_ms)],
            map_size: Some(MapSize {
                width_m: 1.0,
                height_m: 1.0,
                cells,
            }),
            peak_rss_mib: Some(cells as f64 / 1000.0),
        }
    }

    #[test]
    fn the_cost_table_groups_worlds_by_the_nearest_size_class() {
        let table = SuiteTable {
            rows: vec![
                row(6.4, 0.5, 4000),
                row(19.0, 8.0, 90_000),
                row(21.0, 10.0, 100_000),
            ],
            wall_time_s: 1.0,
            jobs: 1,
            shards: 1,
        };
        let lines: Vec<String> = table.cost_table().lines().map(str::to_owned).collect();
        assert_eq!(lines.len(), 3, "{lines:?}");
        let cols = |l: &str| l.split_whitespace().map(str::to_owned).collect::<Vec<_>>();
        // size, worlds, sim s, tick, filter, map, distances, astar, frontiers, cells, rss
        assert_eq!(cols(&lines[1])[..2], ["6", "1"]);
        assert_eq!(cols(&lines[1])[6], "0.50");
        let big = cols(&lines[2]);
        assert_eq!(big[..3], ["20", "2", "2000.0"]);
        assert_eq!(big[3], "12.00");
        assert_eq!(big[6], "9.00");
        assert_eq!(big[9], "100000");
        assert_eq!(big[10], "100.0");
    }
}
