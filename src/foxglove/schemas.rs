//! The Foxglove schemas botlab's channels use, as JSON Schema (`jsonschema`, the
//! encoding Foxglove's JSON channels carry), written from the field lists Foxglove
//! documents for each type (<https://docs.foxglove.dev/docs/visualization/message-schemas>).
//! Foxglove's panels pick a channel up by its schema's name; byte fields are base64
//! strings (`contentEncoding`), as Foxglove reads them from JSON.

use serde_json::{Value, json};

fn time() -> Value {
    json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}})
}

fn vector3() -> Value {
    json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
}

fn quaternion() -> Value {
    json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}})
}

fn pose() -> Value {
    json!({"type": "object", "properties": {"position": vector3(), "orientation": quaternion()}})
}

fn color() -> Value {
    json!({"type": "object", "properties": {
        "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}})
}

fn object(title: &str, properties: Value) -> Value {
    json!({"title": title, "type": "object", "properties": properties})
}

/// The JSON Schema of the Foxglove type `name`, or of botlab's own JSON channels
/// (`botlab.Status`, `botlab.Metrics`: any object).
pub fn schema(name: &str) -> Value {
    match name {
        "foxglove.PoseInFrame" => object(
            name,
            json!({"timestamp": time(), "frame_id": {"type": "string"}, "pose": pose()}),
        ),
        "foxglove.PosesInFrame" => object(
            name,
            json!({"timestamp": time(), "frame_id": {"type": "string"},
                   "poses": {"type": "array", "items": pose()}}),
        ),
        "foxglove.FrameTransform" => object(
            name,
            json!({"timestamp": time(), "parent_frame_id": {"type": "string"},
                   "child_frame_id": {"type": "string"}, "translation": vector3(),
                   "rotation": quaternion()}),
        ),
        "foxglove.FrameTransforms" => object(
            name,
            json!({"transforms": {"type": "array", "items": schema("foxglove.FrameTransform")}}),
        ),
        "foxglove.LaserScan" => object(
            name,
            json!({"timestamp": time(), "frame_id": {"type": "string"}, "pose": pose(),
                   "start_angle": {"type": "number"}, "end_angle": {"type": "number"},
                   "ranges": {"type": "array", "items": {"type": "number"}},
                   "intensities": {"type": "array", "items": {"type": "number"}}}),
        ),
        "foxglove.Grid" => object(
            name,
            json!({"timestamp": time(), "frame_id": {"type": "string"}, "pose": pose(),
                   "column_count": {"type": "integer"}, "cell_size": {"type": "object",
                   "properties": {"x": {"type": "number"}, "y": {"type": "number"}}},
                   "row_stride": {"type": "integer"}, "cell_stride": {"type": "integer"},
                   "fields": {"type": "array", "items": {"type": "object", "properties": {
                       "name": {"type": "string"}, "offset": {"type": "integer"},
                       "type": {"type": "integer"}}}},
                   "data": {"type": "string", "contentEncoding": "base64"}}),
        ),
        "foxglove.SceneUpdate" => {
            let point = json!({"type": "object", "properties": {
                "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
            let line = json!({"type": "object", "properties": {
                "type": {"type": "integer"}, "pose": pose(), "thickness": {"type": "number"},
                "scale_invariant": {"type": "boolean"},
                "points": {"type": "array", "items": point}, "color": color(),
                "colors": {"type": "array", "items": color()},
                "indices": {"type": "array", "items": {"type": "integer"}}}});
            let sphere = json!({"type": "object", "properties": {
                "pose": pose(), "size": vector3(), "color": color()}});
            let entity = json!({"type": "object", "properties": {
                "timestamp": time(), "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": {"type": "object", "properties": {
                    "sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
                "frame_locked": {"type": "boolean"},
                "lines": {"type": "array", "items": line},
                "spheres": {"type": "array", "items": sphere}}});
            object(
                name,
                json!({"deletions": {"type": "array", "items": {"type": "object"}},
                       "entities": {"type": "array", "items": entity}}),
            )
        }
        _ => json!({"title": name, "type": "object"}),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_schema_names_its_type_and_byte_fields_are_base64() {
        for name in [
            "foxglove.PoseInFrame",
            "foxglove.PosesInFrame",
            "foxglove.FrameTransforms",
            "foxglove.LaserScan",
            "foxglove.Grid",
            "foxglove.SceneUpdate",
            "botlab.Status",
        ] {
            let s = schema(name);
            assert_eq!(s["title"], name);
            assert_eq!(s["type"], "object");
        }
        let grid = schema("foxglove.Grid");
        assert_eq!(grid["properties"]["data"]["contentEncoding"], "base64");
    }
}
