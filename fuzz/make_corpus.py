#!/usr/bin/env python3
"""Builds the fuzz seed corpora in fuzz/corpus/<target>/ from small cuts of the real data
in ../shared/data (never copied into the repository), the repository's assets/ and
scenarios/, and a few hand-written files. Seeds of targets that cover several parsers
start with the byte that picks the parser (see tests/parser_harness/mod.rs).

Usage: python3 fuzz/make_corpus.py   (from the repository root or from fuzz/)
"""

import pathlib
import struct
import sys

FUZZ = pathlib.Path(__file__).resolve().parent
ROOT = FUZZ.parent
DATA = ROOT.parent / "shared" / "data"
CORPUS = FUZZ / "corpus"
MAX_SEED = 8192  # bytes: libFuzzer's -max_len used in the README's commands


def seed(target, name, data):
    if isinstance(data, str):
        data = data.encode()
    if len(data) > MAX_SEED:
        data = data[:MAX_SEED]
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def lines(path, n):
    with open(path, "rb") as f:
        return b"".join(f.readline() for _ in range(n))


def crop_map(path, w, h):
    """The lower-left w x h cells of a course .map, with its header rewritten."""
    with open(path) as f:
        head = f.readline().split()
        rows = [f.readline().split()[:w] for _ in range(h)]
    out = f"{head[0]} {head[1]} {w} {h} {head[4]}\n"
    return out + "".join(" ".join(r) + " \n" for r in rows)


def lcm_events(path):
    """(channel, timestamp, number, data) of every event of an LCM log."""
    b = pathlib.Path(path).read_bytes()
    p = 0
    while p + 28 <= len(b):
        _, number, t, cl, dl = struct.unpack(">IqqII", b[p : p + 28])
        ch = b[p + 28 : p + 28 + cl]
        yield ch.decode(), t, number, b[p + 28 + cl : p + 28 + cl + dl]
        p += 28 + cl + dl


def lcm_event(number, t, channel, data):
    ch = channel.encode()
    return struct.pack(">IqqII", 0xEDA1DA01, number, t, len(ch), len(data)) + ch + data


def main():
    if not DATA.is_dir():
        sys.exit(f"reference data missing: {DATA} not found (see ../shared/data/README.md)")

    # RON files: 0 scenario, 1 stack configuration, 2 recording.
    for p in sorted((ROOT / "scenarios").glob("*.ron")):
        seed("ron_files", f"scenario_{p.stem}", b"\x00" + p.read_bytes())
    for p in sorted((ROOT / "assets" / "stacks").glob("*.ron")):
        seed("ron_files", f"stack_{p.stem}", b"\x01" + p.read_bytes())
    seed("ron_files", "stack_empty", b"\x01()")
    seed(
        "ron_files",
        "recording",
        b"\x02(\n    name: \"square\",\n    start: (x:0.0,y:0.0,theta:0.0),\n    seed: 7,\n"
        b"    stack: Some((mode: Localization)),\n    events: [\n"
        b"        Odometry((time_s:0.1,pose:(x:0.01,y:0.0,theta:0.0))),\n"
        b"        Scan((time_s:0.1,ranges:[1.5,2.25],angles:[0.0,0.5],dts:[0.0,0.001])),\n"
        b"        Truth((t:0.1,pose:(x:0.01,y:0.0,theta:0.0))),\n    ],\n)\n",
    )

    # Course .map files: crops of real maps and the assets.
    maps = sorted((DATA / "botlab" / "maps").glob("*.map"))
    for p in maps[:3]:
        seed("map_file", f"{p.stem}_crop", crop_map(p, 24, 12))
    seed("map_file", "maze_crop", crop_map(DATA / "botlab" / "astar" / "maze.map", 30, 8))
    seed("map_file", "hex_arena_crop", crop_map(ROOT / "assets" / "hex_arena.map", 16, 16))

    # ROS maps: YAML, NUL, PGM (binary and ASCII, 8 and 16 bit).
    yaml = (
        b"image: m.pgm\nresolution: 0.05\norigin: [-5.0, 2.5, 0.0]\nnegate: 0\n"
        b"occupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
    )
    seed("ros_map", "p5", yaml + b"\x00P5\n3 2\n255\n" + bytes([205, 254, 0, 254, 205, 0]))
    seed("ros_map", "p2", yaml + b"\x00P2\n# comment\n3 2\n255\n205 254 0\n254 205 0\n")
    seed("ros_map", "p5_16bit", yaml + b"\x00P5 2 1 65535\n" + bytes([0, 0, 255, 255]))

    # LCM logs: the first events of each channel of the two course logs, a scan with
    # the odometry after it (a log that replays), and messages by type.
    picks = {"LIDAR": 0, "ODOMETRY": 1, "TRUE_POSE": 1, "SLAM_POSE": 1, "SLAM_MAP": 2,
             "SLAM_PARTICLES": 3, "CONTROLLER_PATH": 4, "MBOT_MOTOR_COMMAND": 5,
             "MBOT_ENCODERS": 6, "MBOT_IMU": 7, "MBOT_TIMESYNC": 8}
    for log in sorted((DATA / "botlab" / "logs").glob("*.log")):
        first, lidar, odom = {}, None, None
        for ch, t, n, data in lcm_events(log):
            first.setdefault(ch, (t, n, data))
            lidar = lidar or (ch == "LIDAR" and (t, n, data))
            odom = odom or (ch == "ODOMETRY" and (t, n, data))
        small = b"".join(lcm_event(n, t, ch, d) for ch, (t, n, d) in first.items() if ch != "LIDAR")
        seed("lcm_log", f"{log.stem}_channels", small)
        replayable = lcm_event(lidar[1], lidar[0], "LIDAR", lidar[2]) + lcm_event(
            odom[1], odom[0], "ODOMETRY", odom[2])
        seed("lcm_log", f"{log.stem}_scan_odometry", replayable)
        for ch, (t, n, data) in first.items():
            if ch in picks:
                seed("lcm_message", f"{log.stem}_{ch}", bytes([picks[ch]]) + data[8:])
    for name, pick in [("grid", 2), ("particles", 3), ("path", 4)]:
        seed("lcm_message", f"zeros_{name}", bytes([pick]) + bytes(48))

    # CARMEN: 0 log, 1 relations, 2 TUM.
    carmen = DATA / "carmen"
    kinds = {}
    with open(carmen / "intel.gfs.log", "rb") as f:
        for line in f:
            kind = line.split(maxsplit=1)[0] if line.strip() else b""
            if len(kinds.setdefault(kind, [])) < 2:
                kinds[kind].append(line)
    seed("carmen_files", "intel_gfs_kinds", b"\x00" + b"".join(sum(kinds.values(), [])))
    seed("carmen_files", "intel_relations_head", b"\x01" + lines(carmen / "intel.relations", 12))
    seed(
        "carmen_files",
        "tum",
        b"\x02# t x y z qx qy qz qw\n0.100000 1.000000 2.000000 0.000000 0.000000 0.000000 "
        b"0.247404 0.968912\n0.200000 1.100000 2.000000 0 0 0 0 1\n",
    )

    # Planning: 0 Moving AI map, 1 Moving AI scenario, 2 course A* poses.
    mai = DATA / "movingai"
    seed("planning_files", "arena_map", b"\x00" + (mai / "arena.map").read_bytes())
    for p in sorted(mai.glob("*.scen")):
        seed("planning_files", f"{p.stem}_scen", b"\x01" + lines(p, 10))
    for p in sorted((DATA / "botlab" / "astar").glob("*_poses*.txt")):
        seed("planning_files", p.stem, b"\x02" + p.read_bytes())

    for d in sorted(CORPUS.iterdir()):
        print(f"{d.name}: {len(list(d.iterdir()))} seeds")


if __name__ == "__main__":
    main()
