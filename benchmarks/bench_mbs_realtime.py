#!/usr/bin/env python3
"""mbs_sim real-time factor with ROS I/O: the node alone, fed a start pose and an untouched
wrench by this process (no control loop competing for the 2 cores), for `--duration` s.

The node reports, at shutdown, the simulated time over the CPU (and wall) time of its sample
callbacks — Exudyn stepping plus effort filter, frame mapping, message building and publishing
of ReferenceSample and MbsState. Also measured here without ROS: the raw Exudyn stepping rate of
the same model in the same chunks, back to back (wall) and paced like the node, one chunk per
period with the thread asleep between (CPU). Writes benchmarks/results/mbs_realtime.json.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped, WrenchStamped

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_bridge.model import InteractiveModel

sys.path.insert(0, str(Path(__file__).parent))
from bench_common import machine_info, write_result

ROOT = Path(__file__).resolve().parent.parent
LINE = re.compile(r"simulated ([\d.]+) s in ([\d.]+) s of callback CPU time, ([\d.]+) s wall")


def raw_exudyn_factor(model: str, chunk_s: float, sim_s: float = 10.0) -> float:
    m = InteractiveModel.load(model)
    t0 = time.perf_counter()
    t = 0.0
    while t < sim_s:
        t += chunk_s
        m.advance_to(t)
    factor = sim_s / (time.perf_counter() - t0)
    m.close()
    return factor


def paced_exudyn_factor(model: str, chunk_s: float, sim_s: float = 5.0) -> float:
    """Raw Exudyn stepped as the node steps it: one chunk per period, the thread asleep between
    chunks (the node's timer), simulated time over the stepping's CPU time (thread_time). A
    thread that sleeps between chunks meets cold caches at each one: what the node's factor is
    bounded by, whatever its own code costs."""
    m = InteractiveModel.load(model)
    t, cpu_ns = 0.0, 0
    while t < sim_s:
        t += chunk_s
        c0 = time.thread_time_ns()
        m.advance_to(t)
        cpu_ns += time.thread_time_ns() - c0
        time.sleep(chunk_s)
    m.close()
    return sim_s / (cpu_ns * 1e-9)


def node_factor(model: str, rate_hz: float, duration_s: float) -> dict[str, float | str]:
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    obs = Observer({})
    pose_pub = obs.node.create_publisher(PoseStamped, "/franka/ee_pose", 10)
    wrench_pub = obs.node.create_publisher(WrenchStamped, "/franka/external_wrench", 10)
    logs = ROOT / "runs" / f"bench-mbs-{model}"
    logs.mkdir(parents=True, exist_ok=True)
    sim = start_node("mbs_sim", logs, "-p", f"model:={model}",
                     "-p", f"sample_rate_hz:={rate_hz}")
    pose, wrench = PoseStamped(), WrenchStamped()
    pose.header.frame_id = wrench.header.frame_id = "panda_link0"
    pose.pose.position.x, pose.pose.position.z, pose.pose.orientation.w = 0.307, 0.53, 1.0
    end = time.monotonic() + duration_s + 3.0
    while time.monotonic() < end:  # a resting robot at 250 Hz
        now = time.time_ns()
        for msg in (pose, wrench):
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
        pose_pub.publish(pose)
        wrench_pub.publish(wrench)
        time.sleep(0.004)
    sim.stop()
    obs.close()
    match = LINE.search(sim.log())
    if not match:
        raise RuntimeError(f"mbs_sim reported no real-time factor:\n{sim.log()}")
    simulated, cpu, wall = map(float, match.groups())
    return {"simulated_s": simulated, "callback_cpu_s": cpu, "callback_wall_s": wall,
            "realtime_factor_cpu": simulated / cpu, "realtime_factor_wall": simulated / wall,
            "log_line": match.group(0)}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=10.0)
    args = parser.parse_args()
    results: dict[str, object] = {}
    for model in ("pendulum", "mass_spring_damper"):
        for rate in (30.0, 200.0):
            r = node_factor(model, rate, args.duration)
            r["raw_exudyn_factor_same_chunks"] = raw_exudyn_factor(model, 1.0 / rate)
            r["raw_exudyn_factor_paced_cpu"] = paced_exudyn_factor(model, 1.0 / rate)
            results[f"{model}_{rate:.0f}hz"] = r
            print(f"{model} at {rate:.0f} Hz: node {r['realtime_factor_cpu']:.1f}x (CPU), "
                  f"{r['realtime_factor_wall']:.1f}x (wall); raw Exudyn "
                  f"{r['raw_exudyn_factor_same_chunks']:.0f}x, paced like the node "
                  f"{r['raw_exudyn_factor_paced_cpu']:.0f}x (CPU)", flush=True)
    write_result("mbs_realtime", {
        "description": __doc__.strip().splitlines()[0],
        "units": {"realtime_factor_*": "simulated s per s", "*_s": "s"},
        "duration_s": args.duration, "machine": machine_info(), "results": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
