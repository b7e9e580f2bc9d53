#!/usr/bin/env python3
"""Decodes every event of the known MBot channels of an LCM event log with the Python
classes lcm-gen made from assets/lcmtypes/*.lcm, and prints the count per channel.

Usage: check_log.py LOG GENERATED_PYTHON_DIR

GENERATED_PYTHON_DIR is lcm-gen's --ppath, holding the package botlab_lcm.

The log is read with lcm.EventLog (the LCM event-log format: sync word 0xEDA1DA01,
event number, timestamp, channel and data lengths, big-endian). Each message is decoded
with Type.decode(event.data), which checks the type's 8-byte fingerprint, so a
definition whose fingerprint differs from the recorded one fails here.
Exits 1 on any decode failure, 2 on bad usage, 0 otherwise.
"""

import collections
import sys


def course_types(gen_dir):
    """Channel -> generated class, as the course code publishes them (check_live.py
    uses it too). GENERATED_PYTHON_DIR (lcm-gen's --ppath) goes on sys.path."""
    sys.path.insert(0, gen_dir)
    # check_log.sh generates with `--package-prefix botlab_lcm`: the .lcm files are
    # package-less like the course's, and lcm-gen's Python output for package-less
    # nested types (particles_t, robot_path_t) imports the module where it needs the
    # class, so a package is added at generation time only (it is not hashed).
    from botlab_lcm import (lidar_t, mbot_encoder_t, mbot_imu_t, mbot_motor_command_t,
                            occupancy_grid_t, odometry_t, particles_t, pose_xyt_t,
                            robot_path_t, timestamp_t)

    return {
        "LIDAR": lidar_t,
        "ODOMETRY": odometry_t,
        "TRUE_POSE": pose_xyt_t,
        "SLAM_POSE": pose_xyt_t,
        "SLAM_PARTICLES": particles_t,
        "SLAM_MAP": occupancy_grid_t,
        "CONTROLLER_PATH": robot_path_t,
        "MBOT_MOTOR_COMMAND": mbot_motor_command_t,
        "MBOT_ENCODERS": mbot_encoder_t,
        "MBOT_IMU": mbot_imu_t,
        "MBOT_TIMESYNC": timestamp_t,
    }


def main(argv):
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    log_path, gen_dir = argv[1], argv[2]
    import lcm  # the `lcm` PyPI package

    types = course_types(gen_dir)
    decoded = collections.Counter()
    skipped = collections.Counter()
    failures = 0
    log = lcm.EventLog(log_path, "r")
    for event in log:
        msg_type = types.get(event.channel)
        if msg_type is None:
            skipped[event.channel] += 1
            continue
        try:
            msg_type.decode(event.data)
        except Exception as err:  # lcm raises ValueError on a fingerprint mismatch
            failures += 1
            if failures <= 10:
                print(f"{log_path}: event {event.eventnum} on {event.channel}: "
                      f"{msg_type.__name__}.decode failed: {err}", file=sys.stderr)
            continue
        decoded[event.channel] += 1
    log.close()

    for channel in sorted(decoded):
        print(f"decoded {channel} {types[channel].__name__} {decoded[channel]}")
    for channel in sorted(skipped):
        print(f"skipped {channel} (no course type) {skipped[channel]}")
    print(f"total decoded {sum(decoded.values())}, failures {failures}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
