//! The server's picture of the run: every frame folded in, so that a viewer who joins
//! late (or lost frames) gets it whole; and the JSON messages of both kinds.
//!
//! Messages: `{"kind": "full", ...}` replaces everything the page holds; `{"kind":
//! "delta", ...}` carries only the fields that changed (map cells as `[index, value,
//! ...]`, new trace points as `[t, x, y, ...]`).

use data_encoding::BASE64;
use serde_json::{Map, Value, json};

use super::snapshot::{Frame, MapUpdate, TRACES};
use super::status::Status;
use crate::mapping::{GridGeometry, OccupancyGrid};

/// Everything a viewer is shown.
#[derive(Clone, Debug, Default)]
pub struct ViewState {
    /// The frames folded in so far (the picture is the last frame over the earlier).
    pub picture: Frame,
    /// A finished run's files rather than a live run (the page shows a time slider).
    pub recorded: bool,
    /// `localization.csv`'s rows (recorded runs): t, state, particles, neff, fit.
    pub quality: Vec<Value>,
}

impl ViewState {
    /// Folds a frame in.
    pub fn apply(&mut self, f: &Frame) {
        let p = &mut self.picture;
        if f.status.is_some() {
            p.status.clone_from(&f.status);
        }
        match (&f.map, &mut p.map) {
            (Some(MapUpdate::Full(g, c)), _) => p.map = Some(MapUpdate::Full(*g, c.clone())),
            (Some(MapUpdate::Cells(changes)), Some(MapUpdate::Full(_, cells))) => {
                for &(i, v) in changes {
                    if let Some(c) = cells.get_mut(i as usize) {
                        *c = v;
                    }
                }
            }
            _ => {}
        }
        if f.rays.is_some() {
            p.rays.clone_from(&f.rays);
        }
        if f.particles.is_some() {
            p.particles.clone_from(&f.particles);
        }
        for k in 0..3 {
            p.traces[k].extend_from_slice(&f.traces[k]);
        }
        if f.path.is_some() {
            p.path.clone_from(&f.path);
        }
        if f.frontiers.is_some() {
            p.frontiers.clone_from(&f.frontiers);
        }
        if f.distances.is_some() {
            p.distances.clone_from(&f.distances);
        }
    }

    /// The message that gives a viewer the whole picture.
    pub fn full_message(&self) -> String {
        let mut m = frame_fields(&self.picture);
        m.insert("kind".into(), "full".into());
        m.insert("recorded".into(), self.recorded.into());
        if !self.quality.is_empty() {
            m.insert("quality".into(), Value::Array(self.quality.clone()));
        }
        Value::Object(m).to_string()
    }

    /// The map on show, when there is one (*Download map*: `.map`, PGM and YAML).
    pub fn map_grid(&self) -> Option<OccupancyGrid> {
        match &self.picture.map {
            Some(MapUpdate::Full(g, cells)) => Some(OccupancyGrid {
                geometry: *g,
                cells: cells.clone(),
            }),
            _ => None,
        }
    }

    /// The latest status.
    pub fn status(&self) -> Option<&Status> {
        self.picture.status.as_ref()
    }
}

/// The message of one frame's changes.
pub fn delta_message(f: &Frame) -> String {
    let mut m = frame_fields(f);
    m.insert("kind".into(), "delta".into());
    Value::Object(m).to_string()
}

fn geometry_json(g: &GridGeometry) -> Value {
    json!({
        "origin_x": g.origin_x, "origin_y": g.origin_y,
        "width": g.width, "height": g.height, "meters_per_cell": g.meters_per_cell,
    })
}

fn frame_fields(f: &Frame) -> Map<String, Value> {
    let mut m = Map::new();
    if let Some(s) = &f.status {
        m.insert(
            "status".into(),
            serde_json::to_value(s).unwrap_or(Value::Null),
        );
    }
    match &f.map {
        Some(MapUpdate::Full(g, cells)) => {
            let bytes: Vec<u8> = cells.iter().map(|&c| c as u8).collect();
            m.insert(
                "map".into(),
                json!({"geometry": geometry_json(g), "cells": BASE64.encode(&bytes)}),
            );
        }
        Some(MapUpdate::Cells(c)) if !c.is_empty() => {
            let flat: Vec<i64> = c
                .iter()
                .flat_map(|&(i, v)| [i64::from(i), i64::from(v)])
                .collect();
            m.insert("map_cells".into(), flat.into());
        }
        _ => {}
    }
    if let Some((o, ends)) = &f.rays {
        let flat: Vec<f64> = ends
            .iter()
            .flat_map(|&(x, y, h)| [x, y, f64::from(u8::from(h))])
            .collect();
        m.insert("rays".into(), json!({"origin": [o.0, o.1], "ends": flat}));
    }
    if let Some(ps) = &f.particles {
        let flat: Vec<f64> = ps.iter().flat_map(|&(x, y, t)| [x, y, t]).collect();
        m.insert("particles".into(), flat.into());
    }
    let mut traces = Map::new();
    for (k, name) in TRACES.iter().enumerate() {
        if !f.traces[k].is_empty() {
            let flat: Vec<f64> = f.traces[k]
                .iter()
                .flat_map(|&(t, x, y)| [t, x, y])
                .collect();
            traces.insert((*name).into(), flat.into());
        }
    }
    if !traces.is_empty() {
        m.insert("traces".into(), Value::Object(traces));
    }
    if let Some(p) = &f.path {
        let flat: Vec<f64> = p.iter().flat_map(|&(x, y)| [x, y]).collect();
        m.insert("path".into(), flat.into());
    }
    if let Some(fr) = &f.frontiers {
        m.insert("frontiers".into(), fr.clone().into());
    }
    if let Some(d) = &f.distances {
        m.insert("distances".into(), BASE64.encode(d).into());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom() -> GridGeometry {
        GridGeometry {
            origin_x: -1.0,
            origin_y: -1.0,
            width: 4,
            height: 2,
            meters_per_cell: 0.5,
        }
    }

    #[test]
    fn deltas_fold_into_the_full_picture() {
        let mut s = ViewState::default();
        s.apply(&Frame {
            map: Some(MapUpdate::Full(geom(), vec![0; 8])),
            traces: [vec![(0.1, 1.0, 2.0)], vec![], vec![]],
            ..Default::default()
        });
        s.apply(&Frame {
            map: Some(MapUpdate::Cells(vec![(3, 100), (99, 5)])),
            traces: [vec![(0.2, 1.5, 2.0)], vec![], vec![]],
            ..Default::default()
        });
        let Some(MapUpdate::Full(_, cells)) = &s.picture.map else {
            panic!("no map")
        };
        assert_eq!(cells, &vec![0, 0, 0, 100, 0, 0, 0, 0]);
        let v: Value = serde_json::from_str(&s.full_message()).unwrap();
        assert_eq!(v["kind"], "full");
        assert_eq!(v["traces"]["truth"], json!([0.1, 1.0, 2.0, 0.2, 1.5, 2.0]));
        assert_eq!(v["map"]["geometry"]["width"], 4);
        let bytes = BASE64
            .decode(v["map"]["cells"].as_str().unwrap().as_bytes())
            .unwrap();
        assert_eq!(bytes[3], 100);
    }

    #[test]
    fn a_delta_carries_only_what_changed() {
        let d = delta_message(&Frame {
            map: Some(MapUpdate::Cells(vec![(2, -7)])),
            ..Default::default()
        });
        let v: Value = serde_json::from_str(&d).unwrap();
        assert_eq!(v["map_cells"], json!([2, -7]));
        assert!(v.get("particles").is_none() && v.get("map").is_none());
    }
}
