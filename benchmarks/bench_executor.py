#!/usr/bin/env python3
"""Executor benchmark: each node's real workload spun by `single_threaded` and by `events`
(`nodes/executors.py`), side by side in one run, sessions interleaved.

A session is the real system: mbs_sim at 200 Hz, franka_bridge (mock Panda) asked for its pose
and joint states at 1 kHz, effort_replay looping the bundled push into /franka/user_wrench, and
the recorder recording every topic (single_threaded in both: the events executor cannot give it
each message's info). The nodes under test run on the executor of the session. Measured in the
steady part of each session (from 1 s after the first reference sample to 0.5 s before the
last):
- CPU of each node's process (utime + stime from /proc, sampled every 0.25 s; the bridge's
  1 kHz control loop runs in a process of its own and is not counted), as a fraction of a core,
  and per message the node handled (published + taken);
- what was delivered: the recorder's count of pose, joint state and reference messages per s,
  and messages lost (received minus written, the recorder's summary);
- callback latency: the transit of user wrenches from effort_replay's send stamp to the
  bridge's callback, p50/p99 (the bridge's summary line);
- mbs_sim's real-time factor (simulated over callback CPU time, its summary line).
Then the bridge alone (no session) asked for its pose at 1 kHz, with each executor: the rate
this process's subscriber (events executor) receives, in the last 8 s of 14.
Writes benchmarks/results/executor.json.
"""

from __future__ import annotations

import argparse
import itertools
import os
import re
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failure_reason, machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.processes import BIN  # noqa: E402
from exucobot_bridge.harness.session import SessionSpec, run_session  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402
from exucobot_bridge.nodes.executors import ALL_EXECUTORS  # noqa: E402
from exucobot_bridge.recording.session_reader import iter_recording  # noqa: E402

PUSH = ROOT / "exucobot_bridge" / "data" / "user_push.mcap"
NODES = {"mbs_sim": "mbs_sim", "bridge": "mock_panda", "effort_replay": "effort_replay",
         "recorder": "recorder"}
TRANSIT = re.compile(r"user wrenches: (\d+) received.*transit p50 ([\d.]+) ms, p99 ([\d.]+) ms")
RTF = re.compile(r"simulated ([\d.]+) s in ([\d.]+) s of callback CPU time")
LOST = re.compile(r"recorded (\d+) messages on \d+ topics .*; lost (-?\d+)")
POSE_HZ = JOINT_HZ = 1000.0
SAMPLE_HZ = 200.0


class CpuSampler:
    """The CPU time of each node's main process over wall time, from /proc, every period_s."""

    def __init__(self, period_s: float = 0.25) -> None:
        self.period_s = period_s
        self.series: dict[str, list[tuple[float, float]]] = {name: [] for name in NODES}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._tick = os.sysconf("SC_CLK_TCK")

    def __enter__(self) -> CpuSampler:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        paths = {str(BIN / exe): name for name, exe in NODES.items()}
        while not self._stop.is_set():
            now = time.time()
            for pid in filter(str.isdigit, os.listdir("/proc")):
                try:
                    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                    stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                # the node is started as `python BIN/exe ...`; its children (the control loop)
                # run other code
                exe = next((a.decode() for a in argv[:2] if a.decode() in paths), None)
                if exe is None or "multiprocessing" in b" ".join(argv).decode(errors="replace"):
                    continue
                cpu = (int(stat[11]) + int(stat[12])) / self._tick
                self.series[paths[exe]].append((now, cpu))
            self._stop.wait(self.period_s)

    def rate(self, name: str, start: float, end: float) -> float:
        """CPU s per wall s of `name` between start and end (linear between samples)."""
        samples = self.series[name]
        if len(samples) < 2 or samples[0][0] > start or samples[-1][0] < end:
            raise RuntimeError(f"{name}: its CPU was not sampled over the whole window "
                               f"({len(samples)} samples)")

        def at(t: float) -> float:
            for (t0, c0), (t1, c1) in itertools.pairwise(samples):
                if t0 <= t <= t1:
                    return c0 + (c1 - c0) * (t - t0) / (t1 - t0) if t1 > t0 else c0
            raise AssertionError(t)
        return (at(end) - at(start)) / (end - start)


def one_session(kind: str, duration_s: float, run_dir: Path) -> dict[str, object]:
    run_dir.mkdir(parents=True)
    session = run_dir / "session.mcap"
    executor = ("-p", f"executor:={kind}")
    spec = SessionSpec(
        duration_s=duration_s, push_duration_s=0.0, record_to=session, observed_topics=(),
        replay_file=PUSH, replay_delay_s=1.0, replay_args=("-p", "loop:=true", *executor),
        bridge_args=("-p", f"pose_rate_hz:={POSE_HZ}", "-p", f"joint_state_rate_hz:={JOINT_HZ}",
                     *executor),
        sim_args=("-p", f"sample_rate_hz:={SAMPLE_HZ}", *executor))
    with CpuSampler() as cpu:
        result = run_session(spec, run_dir)
    times: dict[str, list[float]] = {}
    for m in iter_recording(session):
        times.setdefault(m.topic, []).append(m.log_time_ns * 1e-9)
    refs = times["/exucobot/reference"]
    start, end = refs[0] + 1.0, refs[-1] - 0.5
    window = end - start

    def rate(topic: str) -> float:
        return sum(start <= t < end for t in times.get(topic, [])) / window

    bridge_log, sim_log = result.bridge.log(), result.sim.log()
    transit, rtf = TRANSIT.search(bridge_log), RTF.search(sim_log)
    lost = LOST.search(result.recorder.log() if result.recorder else "")
    if transit is None or rtf is None or lost is None:
        raise RuntimeError(f"{kind}: a summary line is missing (bridge transit: {bool(transit)}, "
                           f"mbs_sim real-time factor: {bool(rtf)}, recorder: {bool(lost)})")
    out_topics = {"bridge": ("/franka/ee_pose", "/franka/joint_states", "/franka/external_wrench",
                             "/franka/commanded_twist", "/franka/status"),
                  "mbs_sim": ("/exucobot/reference", "/exucobot/mbs_state")}
    in_topics = {"bridge": ("/exucobot/reference", "/franka/user_wrench"),
                 "mbs_sim": ("/franka/ee_pose", "/franka/external_wrench")}
    nodes: dict[str, dict[str, float]] = {}
    for name in NODES:
        fraction = cpu.rate(name, start, end)
        entry = {"cpu_fraction_of_a_core": fraction}
        if name in out_topics:
            handled = sum(rate(t) for t in out_topics[name] + in_topics[name])
            entry["messages_handled_per_s"] = handled
            entry["cpu_us_per_message"] = fraction / handled * 1e6
        nodes[name] = entry
    return {
        "executor": kind, "window_s": window, "nodes": nodes,
        "delivered_per_s": {"ee_pose": rate("/franka/ee_pose"),
                            "joint_states": rate("/franka/joint_states"),
                            "reference": rate("/exucobot/reference"),
                            "user_wrench": rate("/franka/user_wrench")},
        "recorder_lost": int(lost[2]),
        "bridge_user_wrench_transit_ms": {"received": int(transit[1]), "p50": float(transit[2]),
                                          "p99": float(transit[3])},
        "mbs_sim_realtime_factor_cpu": float(rtf[1]) / float(rtf[2]),
    }


def bridge_alone_pose_hz(kind: str, run_dir: Path) -> float:
    """Poses per s received from a lone bridge asked for 1 kHz, over the last 8 s of 14."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile

    from exucobot_bridge.harness.dds_domain import fresh_domain
    from exucobot_bridge.harness.processes import start_node
    run_dir.mkdir(parents=True)
    os.environ["ROS_DOMAIN_ID"] = str(fresh_domain())
    bridge = start_node("mock_panda", run_dir, "-p", f"pose_rate_hz:={POSE_HZ}",
                        "-p", f"executor:={kind}")
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("bench_pose_counter", context=context)
        arrivals: list[float] = []
        node.create_subscription(PoseStamped, "/franka/ee_pose",
                                 lambda _m: arrivals.append(time.monotonic()),
                                 QoSProfile(depth=1000))
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        end = time.monotonic() + 14.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown(timeout_sec=1.0)
    finally:
        bridge.stop()
        context.try_shutdown()
    return sum(t > end - 8.0 for t in arrivals) / 8.0


def mean(sessions: list[dict[str, Any]], *path: str) -> float:
    """The mean over `sessions` of the figure at `path` (keys into each session's dict)."""
    values = []
    for session in sessions:
        value: Any = session
        for key in path:
            value = value[key]
        values.append(float(value))
    return sum(values) / len(values)


def table_rows(kind: str, mine: list[dict[str, Any]], n_failed: int,
               alone_hz: float | None) -> list[list[str]]:
    """BENCHMARKS.md rows of one executor: means over its sessions."""
    rows = [[f"{kind}: bridge alone, pose delivered (1 kHz asked)",
             "failed" if alone_hz is None else f"{alone_hz:.0f} Hz", "≥ 990 Hz"]]
    if not mine:
        return [*rows, [f"{kind}: every session failed", "failed", ""]]
    note = f" ({n_failed} of {n_failed + len(mine)} sessions failed)" if n_failed else ""
    cpu = " / ".join(f"{mean(mine, 'nodes', n, 'cpu_fraction_of_a_core') * 100:.0f} %"
                     for n in ("bridge", "mbs_sim", "effort_replay", "recorder"))
    per_msg = " / ".join(f"{mean(mine, 'nodes', n, 'cpu_us_per_message'):.0f} µs"
                         for n in ("bridge", "mbs_sim"))
    return [
        *rows,
        [f"{kind}: CPU, fraction of a core — bridge / mbs_sim / effort_replay / recorder{note}",
         cpu, "recorder ≤ 20 %"],
        [f"{kind}: CPU per message handled — bridge / mbs_sim", per_msg, ""],
        [f"{kind}: in a session, pose / joint states the recorder received (1 kHz asked)",
         f"{mean(mine, 'delivered_per_s', 'ee_pose'):.0f} / "
         f"{mean(mine, 'delivered_per_s', 'joint_states'):.0f} Hz", ""],
        [f"{kind}: user wrench send → bridge callback p50 / p99",
         f"{mean(mine, 'bridge_user_wrench_transit_ms', 'p50'):.1f} / "
         f"{mean(mine, 'bridge_user_wrench_transit_ms', 'p99'):.1f} ms", ""],
        [f"{kind}: mbs_sim real-time factor (callback CPU); recorder lost",
         f"{mean(mine, 'mbs_sim_realtime_factor_cpu'):.1f}×; "
         f"{sum(int(s['recorder_lost']) for s in mine)}", "0 lost"],
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=12.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    use_project_transport()
    load_before = os.getloadavg()
    sessions: list[dict[str, object]] = []
    failed: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(args.repeats):
            for kind in ALL_EXECUTORS if repeat % 2 == 0 else ALL_EXECUTORS[::-1]:
                try:
                    sessions.append(one_session(kind, args.duration,
                                                Path(tmp) / f"{kind}-{repeat}"))
                    print(f"{kind}: {sessions[-1]}", flush=True)
                except Exception as exc:
                    failed.append(f"{kind}: {failure_reason(exc)}")
                    print(f"{kind} session failed: {failed[-1]}", file=sys.stderr, flush=True)
        alone: dict[str, float] = {}
        for kind in ALL_EXECUTORS:
            try:
                alone[kind] = bridge_alone_pose_hz(kind, Path(tmp) / f"alone-{kind}")
                print(f"{kind}: bridge alone, pose {alone[kind]:.0f} Hz", flush=True)
            except Exception as exc:
                failed.append(f"{kind}: bridge alone: {failure_reason(exc)}")
    table = []
    for kind in ALL_EXECUTORS:
        table += table_rows(kind, [s for s in sessions if s["executor"] == kind],
                            sum(f.startswith(f"{kind}:") for f in failed), alone.get(kind))
    write_result("executor", {
        "description": __doc__.strip().splitlines()[0],
        "machine": machine_info(),
        "load_average_1_5_15_before_after": [list(load_before), list(os.getloadavg())],
        "configuration": {"duration_s": args.duration, "repeats": args.repeats,
                          "pose_rate_hz": POSE_HZ, "joint_state_rate_hz": JOINT_HZ,
                          "sample_rate_hz": SAMPLE_HZ,
                          "user_wrench": "bundled user_push.mcap looped by effort_replay",
                          "recorder": "every topic, single_threaded"},
        "units": {"cpu_fraction_of_a_core": "1", "cpu_us_per_message": "µs",
                  "*_per_s": "1/s", "*_ms": "ms", "mbs_sim_realtime_factor_cpu": "1"},
        "failed_sessions": failed, "sessions": sessions, "bridge_alone_pose_hz": alone,
        "table": table})
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
