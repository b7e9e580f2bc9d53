//! `botlab view DIR`: a finished run's or replay's files (map, trajectories,
//! `localization.csv`) as the view's picture, for the page's time slider.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};

use super::snapshot::{Frame, MapUpdate};
use super::state::ViewState;
use super::status::{PoseJson, SourceKind, Status};
use crate::mapping::map_io::read_any_map;
use crate::output::tum::read_tum;

/// The picture of the run whose outputs are in `dir` (at least `map.map` or one
/// trajectory must be there).
pub fn load_recorded(dir: &Path) -> Result<ViewState> {
    if !dir.is_dir() {
        bail!("{} is not a folder of a run's outputs", dir.display());
    }
    let mut f = Frame::default();
    let map_path = dir.join("map.map");
    if map_path.exists() {
        let grid = read_any_map(&map_path).map_err(anyhow::Error::msg)?;
        f.map = Some(MapUpdate::Full(grid.geometry, grid.cells));
    }
    let mut found = f.map.is_some();
    for (k, name) in ["truth.tum", "odometry.tum", "slam.tum"].iter().enumerate() {
        let p = dir.join(name);
        if !p.exists() {
            continue;
        }
        found = true;
        let track = read_tum(&p).map_err(anyhow::Error::msg)?;
        f.traces[k] = track.iter().map(|s| (s.t, s.pose.x, s.pose.y)).collect();
    }
    if !found {
        bail!(
            "{}: no map.map, slam.tum, odometry.tum or truth.tum (is it a run's output folder?)",
            dir.display()
        );
    }
    let quality = match std::fs::read_to_string(dir.join("localization.csv")) {
        Ok(text) => {
            parse_quality(&text).with_context(|| format!("{}/localization.csv", dir.display()))?
        }
        Err(_) => Vec::new(),
    };
    let last = f.traces[2].last().or(f.traces[1].last()).copied();
    f.status = Some(Status {
        source: SourceKind::Recorded,
        time_s: last.map_or(0.0, |p| p.0),
        tick: 0,
        pose: last.map_or(PoseJson::default(), |p| PoseJson {
            x: p.1,
            y: p.2,
            theta: 0.0,
        }),
        true_pose: None,
        state: "-".into(),
        mode: "recorded".into(),
        map_version: 0,
        particles: 0,
        neff: 0.0,
        fit: 0.0,
        tick_ms: 0.0,
        overruns: 0,
        exploration: None,
        mission: "-".into(),
        waypoints_left: 0,
        plan: "-".into(),
        goal: None,
        teleop: false,
        collisions: None,
        links: None,
    });
    let mut state = ViewState {
        recorded: true,
        quality,
        ..Default::default()
    };
    state.apply(&f);
    Ok(state)
}

/// `localization.csv`'s rows as `{t, state, particles, neff, fit}`; a malformed row is
/// an error naming its line.
fn parse_quality(text: &str) -> Result<Vec<Value>> {
    let mut lines = text.lines().enumerate();
    let Some((_, header)) = lines.next() else {
        return Ok(Vec::new());
    };
    let cols: Vec<&str> = header.split(',').collect();
    let col = |name: &str| cols.iter().position(|c| *c == name);
    let (Some(t), Some(s), Some(p), Some(n), Some(fit)) = (
        col("time_s"),
        col("state"),
        col("particles"),
        col("neff"),
        col("fit"),
    ) else {
        bail!("header lacks time_s, state, particles, neff or fit");
    };
    let mut rows = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<&str> = line.split(',').collect();
        let num = |k: usize| -> Result<f64> {
            v.get(k)
                .and_then(|x| x.trim().parse::<f64>().ok())
                .with_context(|| format!("line {}: column {} is not a number", i + 1, k + 1))
        };
        rows.push(json!({
            "t": num(t)?, "state": v.get(s).copied().unwrap_or(""),
            "particles": num(p)?, "neff": num(n)?, "fit": num(fit)?,
        }));
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quality_rows_parse_and_bad_ones_name_their_line() {
        let ok = "time_s,state,particles,neff,fit\n0.1,Tracking,100,50.5,0.9\n";
        let rows = parse_quality(ok).unwrap();
        assert_eq!(rows[0]["state"], "Tracking");
        assert_eq!(rows[0]["neff"], 50.5);
        let bad = "time_s,state,particles,neff,fit\n0.1,Tracking,x,1,1\n";
        assert!(format!("{:#}", parse_quality(bad).unwrap_err()).contains("line 2"));
        assert!(parse_quality("a,b\n1,2\n").is_err());
    }

    #[test]
    fn a_folder_without_outputs_is_an_error() {
        let dir = std::env::temp_dir().join(format!("botlab-view-empty-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = load_recorded(&dir).unwrap_err().to_string();
        assert!(e.contains("no map.map"), "{e}");
        assert!(load_recorded(&dir.join("missing")).is_err());
    }
}
