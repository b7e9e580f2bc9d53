#!/usr/bin/env python3
"""`botlab run --lcm` both ways, against the reference LCM (the `lcm` PyPI package) and
Python classes lcm-gen made from the definitions (issue 22):

2024 profile: every message botlab publishes on a 2024 channel decodes with the
mbot_lcm_msgs classes from assets/lcmtypes/mbot2024/ (lcm's decode checks each
fingerprint); a CONTROLLER_PATH is confirmed on MSG_CONFIRM and followed, a
PATH_REQUEST is planned and reached, MBOT_SYSTEM_RESET 2 shows on SLAM_STATUS, a burst
of MBOT_VEL_CMD moves the robot and it stands still 0.6 s after the last command.
2021 profile (the Dungeon Explorer): every message on a 2021 channel decodes with the
2021 classes, ODOMETRY and the 2021 EXPLORATION_STATUS arrive.

Usage: check_both_ways.py BOTLAB SCENARIO_2024 SCENARIO_2021 OUT_DIR GEN_2024 GEN_2021 PORT
Prints what it received and checked; exits 1 on a failed check, 2 on bad usage.
"""

import collections
import math
import os
import select
import subprocess
import sys
import time


def pump(lc, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        readable, _, _ = select.select([lc.fileno()], [], [], 0.05)
        if readable:
            lc.handle()


class Ear:
    """Every message of the channels in `types`, decoded; failures kept."""

    def __init__(self, lc, types):
        self.types = types
        self.latest = {}
        self.counts = collections.Counter()
        self.failures = []
        self.lc = lc
        sub = lc.subscribe(".*", self.handle)
        sub.set_queue_capacity(1000)

    def handle(self, channel, data):
        t = self.types.get(channel)
        if t is None:
            return
        try:
            msg = t.decode(data)
        except Exception as err:  # ValueError on a fingerprint mismatch
            self.failures.append(f"{channel}: {t.__name__}.decode failed: {err}")
            return
        self.counts[channel] += 1
        self.latest[channel] = msg

    def until(self, what, seconds, done):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pump(self.lc, 0.1)
            if done(self):
                print(f"ok {what}")
                return True
        print(f"FAIL {what} (waited {seconds} s; received {dict(self.counts)})", file=sys.stderr)
        return False


def start(botlab, scenario, out, url, profile, speed):
    return subprocess.Popen(
        [botlab, "run", scenario, "--quiet", "--out", out, "--speed", speed,
         "--lcm-profile", profile, f"--lcm={url}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def check_2024(lcm, botlab, scenario, out, gen, url):
    sys.path.insert(0, gen)
    import mbot_lcm_msgs as m

    types = {
        "SLAM_POSE": m.pose2D_t, "MBOT_ODOMETRY": m.pose2D_t, "TRUE_POSE": m.pose2D_t,
        "MBOT_ODOMETRY_RESET": m.pose2D_t,
        "LIDAR": m.lidar_t, "SLAM_PARTICLES": m.particles_t, "SLAM_MAP": m.occupancy_grid_t,
        "CONTROLLER_PATH": m.path2D_t, "SLAM_STATUS": m.slam_status_t,
        "MSG_CONFIRM": m.mbot_message_received_t, "EXPLORATION_STATUS": m.exploration_status_t,
    }
    lc = lcm.LCM(url)
    ear = Ear(lc, types)
    proc = start(botlab, scenario, out, url, "2024", "1")
    ok = ear.until("SLAM_POSE, MBOT_ODOMETRY, SLAM_STATUS, SLAM_MAP and LIDAR", 30, lambda e: all(
        c in e.latest for c in ("SLAM_POSE", "MBOT_ODOMETRY", "SLAM_STATUS", "SLAM_MAP", "LIDAR")))
    if not ok:
        proc.kill()
        return False
    reset = ear.counts["MBOT_ODOMETRY_RESET"] == 1
    print(f"{'ok' if reset else 'FAIL'} one MBOT_ODOMETRY_RESET at the start")
    ok &= reset
    pose = ear.latest["SLAM_POSE"]
    ok &= abs(time.time() * 1e6 - pose.utime) < 5e6
    print(f"{'ok' if ok else 'FAIL'} SLAM_POSE utime is the wall clock ({pose.utime})")
    thetas = list(ear.latest["LIDAR"].thetas)
    ccw = all(0 < t <= 2 * math.pi + 1e-6 for t in thetas) and thetas == sorted(thetas)
    print(f"{'ok' if ccw else 'FAIL'} LIDAR thetas ascending in (0, 2pi]")
    ok &= ccw
    # A path: [start, goal], confirmed and followed.
    goal = (pose.x - 0.4, pose.y + 0.3)
    path = m.path2D_t()
    path.utime = 4242
    start_pose, end_pose = m.pose2D_t(), m.pose2D_t()
    start_pose.x, start_pose.y = pose.x, pose.y
    end_pose.x, end_pose.y = goal
    path.path = [start_pose, end_pose]
    path.path_length = 2
    lc.publish("CONTROLLER_PATH", path.encode())
    ok &= ear.until("MSG_CONFIRM echoes the path's utime", 10, lambda e: (
        "MSG_CONFIRM" in e.latest and e.latest["MSG_CONFIRM"].creation_time == 4242
        and e.latest["MSG_CONFIRM"].channel == "CONTROLLER_PATH"))
    near = lambda e, x, y, r: math.hypot(e.latest["SLAM_POSE"].x - x, e.latest["SLAM_POSE"].y - y) < r
    ok &= ear.until("the path's end reached", 40, lambda e: near(e, goal[0], goal[1], 0.08))
    # A goal, in metres, as mbot_gui sends it.
    req = m.planner_request_t()
    req.goal = m.pose2D_t()
    req.require_plan = True
    lc.publish("PATH_REQUEST", req.encode())
    ok &= ear.until("the requested goal (0, 0) reached", 60, lambda e: near(e, 0.0, 0.0, 0.1))
    reset = m.mbot_slam_reset_t()
    reset.slam_mode, reset.retain_pose, reset.slam_map_location = 2, True, "current.map"
    lc.publish("MBOT_SYSTEM_RESET", reset.encode())
    ok &= ear.until("mode 2 on SLAM_STATUS", 10, lambda e: e.latest["SLAM_STATUS"].slam_mode == 2)
    before = ear.latest["MBOT_ODOMETRY"]
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        cmd = m.twist2D_t()
        cmd.utime, cmd.vx = int(time.time() * 1e6), 0.2
        lc.publish("MBOT_VEL_CMD", cmd.encode())
        pump(lc, 0.1)
    pump(lc, 0.6)
    stopped = ear.latest["MBOT_ODOMETRY"]
    pump(lc, 0.5)
    later = ear.latest["MBOT_ODOMETRY"]
    moved = math.hypot(stopped.x - before.x, stopped.y - before.y)
    crept = math.hypot(later.x - stopped.x, later.y - stopped.y)
    teleop = moved > 0.2 and crept < 0.01
    print(f"{'ok' if teleop else 'FAIL'} teleop: drove {moved:.3f} m, then {crept:.4f} m "
          "from 0.6 s after the last command")
    ok &= teleop
    proc.kill()
    proc.wait()
    for f in ear.failures[:10]:
        print(f"FAIL {f}", file=sys.stderr)
    print("2024 decoded:", dict(sorted(ear.counts.items())))
    return ok and not ear.failures


def check_2021(lcm, botlab, scenario, out, gen, url):
    sys.path.insert(0, gen)
    from check_log import course_types
    from botlab_lcm import exploration_status_t, message_received_t

    types = dict(course_types(gen))
    types["EXPLORATION_STATUS"] = exploration_status_t
    types["MSG_CONFIRM"] = message_received_t
    lc = lcm.LCM(url)
    ear = Ear(lc, types)
    proc = start(botlab, scenario, out, url, "2021", "5")
    ok = ear.until("ODOMETRY, SLAM_POSE, LIDAR, SLAM_MAP and EXPLORATION_STATUS", 60, lambda e: all(
        c in e.latest for c in ("ODOMETRY", "SLAM_POSE", "LIDAR", "SLAM_MAP", "EXPLORATION_STATUS")))
    pump(lc, 2.0)
    proc.kill()
    proc.wait()
    for f in ear.failures[:10]:
        print(f"FAIL {f}", file=sys.stderr)
    print("2021 decoded:", dict(sorted(ear.counts.items())))
    return ok and not ear.failures


def main(argv):
    if len(argv) != 8:
        print(__doc__, file=sys.stderr)
        return 2
    botlab, s2024, s2021, out, gen2024, gen2021, port = argv[1:]
    import lcm

    url = f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=4194304"
    ok = check_2024(lcm, botlab, s2024, os.path.join(out, "2024"), gen2024, url)
    ok &= check_2021(lcm, botlab, s2021, os.path.join(out, "2021"), gen2021, url)
    print("LCM both ways:", "OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
