#!/usr/bin/env python3
"""Subscribes with the reference LCM (the `lcm` PyPI package) to what `botlab ... --lcm
URL` publishes, decodes every message of the course channels with the Python classes
lcm-gen made from assets/lcmtypes/*.lcm, and checks what issue 14 asks of a real-time
replay: SLAM_POSE at 9 Hz or more, and a SLAM_MAP that decodes.

Usage: check_live.py URL GENERATED_PYTHON_DIR READY_FILE DONE_FILE [MIN_HZ [PARTICLES]]

Subscribes, then creates READY_FILE (the caller starts botlab after it exists), and
listens until DONE_FILE exists (botlab has exited), then reads for one more second.
The SLAM_POSE rate is the count received over the time from the first to the last one
received: the whole replay, so a single slow tick (a busy machine) does not decide it.
A SLAM_MAP passes when it decodes and its num_cells is width * height. Every received
message of a course channel must decode. With PARTICLES, a SLAM_PARTICLES of that many
particles must decode too: past 1364 particles (65 kB) it travels as LC03 fragments, so
this checks botlab's fragments against the reference reassembly. MIN_HZ defaults to 9.
Prints the counts; exits 1 on a failed check, 2 on bad usage. Gives up after 600 s.
"""

import collections
import os
import select
import sys
import time


def main(argv):
    if len(argv) not in (5, 6, 7):
        print(__doc__, file=sys.stderr)
        return 2
    url, gen_dir, ready_file, done_file = argv[1:5]
    min_hz = float(argv[5]) if len(argv) >= 6 else 9.0
    want_particles = int(argv[6]) if len(argv) == 7 else None
    import lcm  # the `lcm` PyPI package

    from check_log import course_types  # beside this script

    types = course_types(gen_dir)
    counts = collections.Counter()
    failures = []
    pose_times = []
    maps = []
    particle_sets = collections.Counter()

    def handle(channel, data):
        now = time.monotonic()
        msg_type = types.get(channel)
        if msg_type is None:
            return
        try:
            msg = msg_type.decode(data)
        except Exception as err:  # lcm raises ValueError on a fingerprint mismatch
            failures.append(f"{channel}: {msg_type.__name__}.decode failed: {err}")
            return
        counts[channel] += 1
        if channel == "SLAM_POSE":
            pose_times.append(now)
        elif channel == "SLAM_MAP":
            maps.append((msg.width, msg.height, msg.num_cells, msg.meters_per_cell))
        elif channel == "SLAM_PARTICLES":
            particle_sets[msg.num_particles] += 1

    lc = lcm.LCM(url)
    sub = lc.subscribe(".*", handle)
    # LCM drops a message when its subscription already queues 30 (its default); the
    # motion capture arrives in bursts of more, so queue more.
    sub.set_queue_capacity(1000)
    open(ready_file, "w").close()
    give_up = time.monotonic() + 600
    done_at = None
    while time.monotonic() < give_up:
        if done_at is None and os.path.exists(done_file):
            done_at = time.monotonic()
        if done_at is not None and time.monotonic() > done_at + 1.0:
            break
        readable, _, _ = select.select([lc.fileno()], [], [], 0.1)
        if readable:
            lc.handle()

    for channel in sorted(counts):
        print(f"received {channel} {counts[channel]}")
    ok = True
    for f in failures[:10]:
        print(f"FAIL {f}", file=sys.stderr)
    if failures:
        ok = False
    if len(pose_times) >= 2:
        span = pose_times[-1] - pose_times[0]
        hz = (len(pose_times) - 1) / span if span > 0 else float("inf")
        print(f"SLAM_POSE {len(pose_times)} over {span:.1f} s: {hz:.2f} Hz (need {min_hz})")
        if hz < min_hz:
            print(f"FAIL SLAM_POSE at {hz:.2f} Hz < {min_hz} Hz", file=sys.stderr)
            ok = False
    else:
        print(f"FAIL only {len(pose_times)} SLAM_POSE received", file=sys.stderr)
        ok = False
    good_maps = [m for m in maps if m[0] * m[1] == m[2] and m[2] > 0 and m[3] > 0]
    if maps:
        w, h, n, res = maps[-1]
        print(f"SLAM_MAP {len(maps)} decoded, {len(good_maps)} consistent; "
              f"last {w} x {h} cells of {res} m")
    if not good_maps:
        print("FAIL no SLAM_MAP with num_cells == width * height decoded", file=sys.stderr)
        ok = False
    if want_particles is not None:
        got = particle_sets[want_particles]
        print(f"SLAM_PARTICLES of {want_particles} particles decoded: {got}")
        if got == 0:
            print(f"FAIL no SLAM_PARTICLES of {want_particles} particles decoded",
                  file=sys.stderr)
            ok = False
    print("live LCM check:", "OK" if ok else "FAILED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
