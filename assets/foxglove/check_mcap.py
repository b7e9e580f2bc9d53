"""Reads a run's run.mcap with the `mcap` Python package (issue 24) and checks it
against the run's other outputs: every channel present with its Foxglove schema, every
message valid JSON with its type's fields, one /scan message per scan the run used
(metrics.json `scans`), and the /pose/estimate messages equal to slam.tum, row for row.

Usage: python check_mcap.py RUN_DIR [RUN_DIR ...]   (exit 1 on any failure)
"""

import collections
import json
import os
import sys

from mcap.reader import make_reader

# Each topic's schema and the fields every message of it must have.
EXPECTED = {
    "/map": ("foxglove.Grid", ["timestamp", "frame_id", "pose", "column_count", "cell_size",
                               "row_stride", "cell_stride", "fields", "data"]),
    "/scan": ("foxglove.LaserScan", ["timestamp", "frame_id", "pose", "start_angle",
                                     "end_angle", "ranges"]),
    "/pose/estimate": ("foxglove.PoseInFrame", ["timestamp", "frame_id", "pose"]),
    "/pose/truth": ("foxglove.PoseInFrame", ["timestamp", "frame_id", "pose"]),
    "/pose/odometry": ("foxglove.PoseInFrame", ["timestamp", "frame_id", "pose"]),
    "/tf": ("foxglove.FrameTransforms", ["transforms"]),
    "/particles": ("foxglove.PosesInFrame", ["timestamp", "frame_id", "poses"]),
    "/plan": ("foxglove.SceneUpdate", ["deletions", "entities"]),
    "/status": ("botlab.Status", ["time_s", "mode", "neff"]),
    "/metrics": ("botlab.Metrics", ["name", "scans"]),
}


def seconds(stamp):
    return stamp["sec"] + stamp["nsec"] * 1e-9


def check(run_dir):
    failures = []
    counts = collections.Counter()
    poses = []
    last_log_time = -1
    with open(os.path.join(run_dir, "run.mcap"), "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            topic = channel.topic
            counts[topic] += 1
            want = EXPECTED.get(topic)
            if want is None:
                failures.append(f"unexpected topic {topic}")
                continue
            if schema.name != want[0] or schema.encoding != "jsonschema":
                failures.append(f"{topic}: schema {schema.name} ({schema.encoding})")
            if channel.message_encoding != "json":
                failures.append(f"{topic}: encoding {channel.message_encoding}")
            if message.log_time < last_log_time:
                failures.append(f"{topic}: log time goes back")
            last_log_time = message.log_time
            msg = json.loads(message.data)
            missing = [k for k in want[1] if k not in msg]
            if missing:
                failures.append(f"{topic}: missing {missing}")
                continue
            if topic == "/pose/estimate":
                p = msg["pose"]["position"]
                poses.append((seconds(msg["timestamp"]), p["x"], p["y"]))
            if topic == "/scan" and len(msg["ranges"]) < 10:
                failures.append(f"/scan: {len(msg['ranges'])} ranges")
    metrics = json.load(open(os.path.join(run_dir, "metrics.json")))
    for topic in EXPECTED:
        if counts[topic] == 0:
            failures.append(f"{topic}: no message")
    if counts["/scan"] != metrics["scans"]:
        failures.append(f"/scan: {counts['/scan']} messages for {metrics['scans']} scans")
    if summary is None or summary.statistics is None:
        failures.append("no summary statistics")
    elif summary.statistics.message_count != sum(counts.values()):
        failures.append("the summary's message count differs from the messages read")
    rows = [list(map(float, line.split()[:3]))
            for line in open(os.path.join(run_dir, "slam.tum")) if line.strip()]
    if len(rows) != len(poses):
        failures.append(f"{len(poses)} estimates in run.mcap, {len(rows)} rows in slam.tum")
    worst = max((max(abs(a - b) for a, b in zip(p, r)) for p, r in zip(poses, rows)),
                default=float("inf"))
    if worst > 1e-3:
        failures.append(f"/pose/estimate differs from slam.tum by up to {worst}")
    size_mb = os.path.getsize(os.path.join(run_dir, "run.mcap")) / 1e6
    minutes = metrics["sim_time_s"] / 60.0
    print(f"{run_dir}: {sum(counts.values())} messages on {len(counts)} channels, "
          f"{counts['/scan']} scans, {len(poses)} estimates equal to slam.tum (within {worst:.1e}); "
          f"{size_mb:.1f} MB, {size_mb / max(minutes, 1e-9):.2f} MB per minute of run")
    for line in failures:
        print(f"FAIL {run_dir}: {line}", file=sys.stderr)
    return not failures


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    ok = all([check(d) for d in argv[1:]])
    print("run.mcap check: OK" if ok else "run.mcap check: FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
