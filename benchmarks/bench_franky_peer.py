#!/usr/bin/env python3
"""franky beside franka_bridge on franky-sim: the same references, streamed in real time by both.

Each row is one reference stream (positions relative to where the robot starts, each with the
wall-clock time it is due and the time it is handed over), played twice back to back, each
time on a franky-sim of its own (own process, loopback, 1 ms deadline pacing:
harness/franky_sim_server.py):

- franky: franky-control's `Robot` connected to the simulator, one asynchronous absolute
  `CartesianMotion` per sample as it is handed over (franky re-plans onto it with Ruckig); a
  sample handed over after a newer one was sent is not sent (it would move the robot back).
  The end effector is read from franky's robot state (franky-sim's `O_T_EE`) in a thread;
- franka_bridge: the node with `backend:=fr3` as `tools/demo.py --robot fr3` runs it (default
  config/haptic.yaml, `franka.realtime_config:=ignore`, `streamer.drift_policy:=measured`),
  fed `ReferenceSample` messages over Fast DDS by this process at the same times, stamped with
  their due time; the end effector is its `/franka/ee_pose` (franky-sim's `O_T_EE`, stamped by
  the loop at its tick).

Rows: a circle of 7 cm radius at 0.3 Hz (its angular velocity ramped in over 1 s) with targets
at 50 Hz and at 200 Hz, and the reference samples of a simulated-time run of the bundled
pendulum pushed 5 N (harness/system_sim, mbs_sim's 200 Hz), each as sent and with 10 % of the
samples (seeded) handed over 40 ms late. Delay = the lag of the measured end effector behind
the reference (due times) that minimises the 3-D error; RMS and largest error with that lag
removed, from 2 s after the start to the last sample. franky-control is installed for this
benchmark only (pyproject.toml, `[project.optional-dependencies] bench`).
Writes benchmarks/results/franky_peer.json.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import subprocess
import sys
import threading
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failure_reason, machine_info, write_result  # noqa: E402

Array = NDArray[np.float64]
FRANKY, BRIDGE = "franky", "franka_bridge"
BRIDGE_LED = "franka_bridge+lag_compensation"
"""the bridge with streamer.lag_compensation:=true (the robot's lag identified and led by)"""
RADIUS_M, CIRCLE_HZ, RAMP_S = 0.07, 0.3, 1.0
LATE_SHARE, LATE_S, LATE_SEED = 0.10, 0.040, 28
JUDGED_FROM_S = 2.0      # the start (ramp, the bridge's buffer filling) is not judged
MAX_LAG_S = 0.4
LEAD_S = 0.5             # from the start pose read to the first sample
TAIL_S = 1.0             # measured after the last sample
SAMPLE_PERIOD_S = 0.002  # how often the franky side reads the robot state
# franky's motions at the robot's full dynamic limits (franky-sim judges none)
FRANKY_DYNAMICS_FACTOR = 1.0


# --------------------------------------------------------------------------- franky-control
def franky_requirement() -> str:
    """franky-control's pin from pyproject.toml's `bench` extra, e.g. 'franky-control==2.0.0'."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = [p for p in project["optional-dependencies"]["bench"]
            if p.startswith("franky-control")]
    if len(pins) != 1:
        raise SystemExit("pyproject.toml: [project.optional-dependencies] bench must pin "
                         "franky-control exactly once")
    return str(pins[0])


def ensure_franky() -> str:
    """Install the pinned franky-control into this venv when it is missing (or another
    version); its version. Exits naming the command when the install fails."""
    requirement = franky_requirement()
    wanted = requirement.split("==", 1)[1]
    try:
        if importlib.metadata.version("franky-control") == wanted:
            return wanted
    except importlib.metadata.PackageNotFoundError:
        pass
    command = [sys.executable, "-m", "pip", "install", requirement]
    print(f"installing {requirement} for this benchmark: {' '.join(command)}", flush=True)
    if subprocess.call(command) != 0:
        raise SystemExit(f"bench_franky_peer needs {requirement}; install it with: "
                         f"{' '.join(command)}")
    return importlib.metadata.version("franky-control")


# --------------------------------------------------------------------------- the streams
@dataclass(frozen=True)
class Stream:
    """One row's reference: n samples. due_s (n,): when each is due, s after the stream's
    start; handed_s (n,): when it is handed over (due, or late). offset_m, velocity_m_s,
    acceleration_m_s2 (n, 3): base frame, position relative to the robot's start position.
    duration_s (n,): each sample's segment length, s."""

    name: str
    due_s: Array
    handed_s: Array
    offset_m: Array
    velocity_m_s: Array
    acceleration_m_s2: Array
    duration_s: Array

    def with_late_samples(self) -> Stream:
        """The same stream with LATE_SHARE of its samples (not the first; seeded) handed over
        LATE_S after they are due."""
        n = len(self.due_s)
        rng = np.random.default_rng(LATE_SEED)
        late = 1 + rng.choice(n - 1, size=round(LATE_SHARE * n), replace=False)
        handed = self.due_s.copy()
        handed[late] += LATE_S
        return Stream(f"{self.name}, 10 % of the samples 40 ms late", self.due_s, handed,
                      self.offset_m, self.velocity_m_s, self.acceleration_m_s2, self.duration_s)


def circle(rate_hz: float, duration_s: float) -> Stream:
    """A circle of RADIUS_M in the base x-y plane through the start position at CIRCLE_HZ,
    its angular velocity ramped from 0 over RAMP_S (smoothstep), sampled at `rate_hz`."""
    t = np.arange(1, round(duration_s * rate_hz) + 1) / rate_hz
    w = 2.0 * np.pi * CIRCLE_HZ
    u = np.clip(t / RAMP_S, 0.0, 1.0)
    phase = np.where(t < RAMP_S, w * RAMP_S * (u ** 3 - u ** 4 / 2.0),
                     w * RAMP_S / 2.0 + w * (t - RAMP_S))
    rate = w * (3.0 * u ** 2 - 2.0 * u ** 3)
    rate_dot = np.where(t < RAMP_S, w * (6.0 * u - 6.0 * u ** 2) / RAMP_S, 0.0)
    c, s, z = np.cos(phase), np.sin(phase), np.zeros_like(t)
    offset = RADIUS_M * np.stack([c - 1.0, s, z], axis=1)
    tangent, normal = np.stack([-s, c, z], axis=1), np.stack([c, s, z], axis=1)
    velocity = RADIUS_M * rate[:, None] * tangent
    acceleration = RADIUS_M * (rate_dot[:, None] * tangent - rate[:, None] ** 2 * normal)
    return Stream(f"circle {RADIUS_M * 100:.0f} cm / {CIRCLE_HZ} Hz, {rate_hz:.0f} Hz targets",
                  t, t.copy(), offset, velocity, acceleration, np.full_like(t, 1.0 / rate_hz))


def pendulum_stream(duration_s: float) -> Stream:
    """The reference samples mbs_sim sent in a simulated-time run of the bundled pendulum
    pushed 5 N along x for 0.3 s, 1 s after its first sample (harness/system_sim), at their
    simulation times: the first `duration_s` of them."""
    from exucobot_bridge.harness import system_sim
    from exucobot_bridge.harness.scenario import Scenario

    run = system_sim.run(Scenario(duration_s=duration_s + 3.0), keep_messages=True)
    samples = [s for s in run.samples if s.sim_time_s - run.samples[0].sim_time_s < duration_s]
    if len(samples) < 100:
        raise RuntimeError(f"the pendulum run sent {len(samples)} samples")
    t = np.array([s.sim_time_s for s in samples]) - samples[0].sim_time_s + samples[0].duration_s
    p = np.array([s.position_base_m for s in samples])
    return Stream(f"pendulum pushed 5 N (model-driven, {len(t) / t[-1]:.0f} Hz)", t, t.copy(),
                  p - p[0], np.array([s.velocity_base_m_s for s in samples]),
                  np.array([s.acceleration_base_m_s2 for s in samples]),
                  np.array([s.duration_s for s in samples]))


# --------------------------------------------------------------------------- one peer's run
@dataclass(frozen=True)
class PeerRun:
    """What one peer did with a stream. reference_t_s (n,), reference_m (n, 3): each sample's
    due wall-clock time and absolute position; measured_t_s (k,), measured_m (k, 3): the
    measured end effector (franky-sim's O_T_EE), wall clock. counts: peer-specific counters."""

    reference_t_s: Array
    reference_m: Array
    measured_t_s: Array
    measured_m: Array
    counts: dict[str, int]


def hand_over(stream: Stream, start_s: float, send: Callable[[int], None]) -> None:
    """Call `send(i)` for every sample at wall-clock time start_s + handed_s[i], in that order."""
    for i in np.argsort(stream.handed_s, kind="stable"):
        delay = start_s + stream.handed_s[i] - time.time()
        if delay > 0.0:
            time.sleep(delay)
        send(int(i))


class StateSampler:
    """Reads `read()` (a 3-vector) every SAMPLE_PERIOD_S in a thread, stamped by time.time()."""

    def __init__(self, read: Callable[[], object]) -> None:
        self._read = read
        self.t: list[float] = []
        self.p: list[object] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="state-sampler", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.p.append(self._read())
            self.t.append(time.time())
            time.sleep(SAMPLE_PERIOD_S)

    def stop(self) -> tuple[Array, Array]:
        self._stop.set()
        self._thread.join(2.0)
        return np.array(self.t), np.array(self.p, dtype=float).reshape(-1, 3)


def run_franky(stream: Stream, address: str, work: Path) -> PeerRun:
    import franky

    from exucobot_bridge.harness.franky_sim_server import FrankySim

    with FrankySim(address, work / "franky-sim.log", verbose=False):
        robot = franky.Robot(address, relative_dynamics_factor=FRANKY_DYNAMICS_FACTOR,
                             realtime_config=franky.RealtimeConfig.Ignore)
        start = robot.state.O_T_EE
        p0, q0 = np.array(start.translation, dtype=float), start.quaternion
        sampler = StateSampler(lambda: robot.state.O_T_EE.translation)
        counts = {"sent": 0, "not_sent_older_than_sent": 0}
        newest = [-1]

        def send(i: int) -> None:
            if i < newest[0]:
                counts["not_sent_older_than_sent"] += 1
                return
            newest[0] = i
            target = franky.Affine(p0 + stream.offset_m[i], q0)
            try:
                robot.move(franky.CartesianMotion(target, franky.ReferenceType.Absolute,
                                                  return_when_finished=False), asynchronous=True)
            except Exception as exc:  # franky raises a failed motion at the next move
                raise RuntimeError(f"franky, sample {i + 1} of {len(stream.due_s)} (due "
                                   f"{stream.due_s[i]:.2f} s, {counts['sent']} sent): "
                                   f"{exc}") from exc
            counts["sent"] += 1

        t0 = time.time() + LEAD_S
        try:
            hand_over(stream, t0, send)
            time.sleep(TAIL_S)
        finally:
            measured_t, measured = sampler.stop()
            robot.stop()
    return PeerRun(t0 + stream.due_s, p0 + stream.offset_m, measured_t, measured, counts)


BRIDGE_START_S = 180.0   # a starved machine only takes longer to start the bridge


def run_bridge(stream: Stream, address: str, work: Path,
               extra: tuple[str, ...] = ()) -> PeerRun:
    from geometry_msgs.msg import PoseStamped

    from exucobot_bridge.harness.franky_sim_server import FrankySim
    from exucobot_bridge.harness.processes import Observer, start_node
    from exucobot_bridge.nodes.conversions import reference_to_msg, stamp_ns
    from exucobot_bridge.nodes.session_topics import REFERENCE_QOS
    from exucobot_bridge.trajectory.reference_sample import ReferenceSample
    from exucobot_interfaces.msg import ReferenceSample as ReferenceSampleMsg
    from exucobot_interfaces.msg import StreamerStatus

    with FrankySim(address, work / "franky-sim.log", verbose=False) as sim:
        observer = Observer({"/franka/ee_pose": PoseStamped, "/franka/status": StreamerStatus})
        bridge = start_node("franka_bridge", work, "-p", "backend:=fr3",
                            "-p", f"franka.robot_ip:={sim.address}",
                            "-p", "franka.realtime_config:=ignore",
                            "-p", "franka.simulated_user_wrench:=true",
                            "-p", "streamer.drift_policy:=measured", *extra)
        try:
            publisher = observer.node.create_publisher(ReferenceSampleMsg, "/exucobot/reference",
                                                       REFERENCE_QOS)

            def ready() -> bool:
                if bridge.popen.poll() is not None:
                    raise RuntimeError(f"franka_bridge exited with {bridge.popen.returncode}; "
                                       f"its log ends: {bridge.log()[-400:]}")
                return (len(observer.get("/franka/ee_pose")) > 10
                        and publisher.get_subscription_count() > 0)

            observer.wait_for(ready, BRIDGE_START_S, "the bridge's EE pose and its subscription")
            pose = observer.get("/franka/ee_pose")[-1].msg
            frame = pose.header.frame_id
            p0 = np.array([pose.pose.position.x, pose.pose.position.y, pose.pose.position.z])
            stream_id = int(np.random.default_rng(LATE_SEED).integers(1, 2 ** 63))
            t0 = time.time() + LEAD_S

            def send(i: int) -> None:
                sample = ReferenceSample.from_arrays(
                    i + 1, float(stream.due_s[i]), float(stream.duration_s[i]),
                    round((t0 + stream.due_s[i]) * 1e9), p0 + stream.offset_m[i],
                    stream.velocity_m_s[i], stream.acceleration_m_s2[i])
                publisher.publish(reference_to_msg(sample, frame, stream_id))

            hand_over(stream, t0, send)
            time.sleep(TAIL_S)
        finally:
            code = bridge.stop()
            observer.close()
    log = bridge.log()
    if code != 0 or "Traceback" in log:
        raise RuntimeError(f"franka_bridge exited with {code}; its log ends: {log[-400:]}")
    poses = [r.msg for r in observer.get("/franka/ee_pose")]
    measured_t = np.array([stamp_ns(m.header.stamp) * 1e-9 for m in poses])
    measured = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                         for m in poses])
    status = [r.msg for r in observer.get("/franka/status")]
    last = status[-1] if status else None
    counts = {name: int(getattr(last, name)) if last is not None else -1
              for name in ("underruns", "late_samples", "dropped_samples", "skipped_samples",
                           "rejected_samples", "limit_clamps")}
    counts["robot_errors"] = log.count("robot error:")
    return PeerRun(t0 + stream.due_s, p0 + stream.offset_m, measured_t, measured, counts)


# --------------------------------------------------------------------------- the figures
def judge(run: PeerRun) -> dict[str, float]:
    """Delay (ms): the lag in [0, MAX_LAG_S] of the measured end effector behind the reference
    minimising the RMS of their 3-D distance, on a 1 ms grid from JUDGED_FROM_S after the
    first sample to the last; RMS and largest distance at that lag (mm)."""
    start = run.reference_t_s[0] + JUDGED_FROM_S
    stop = min(run.reference_t_s[-1], run.measured_t_s[-1])
    grid = np.arange(start, stop, 1e-3)
    if len(grid) < 1000 or run.measured_t_s[0] > start:
        raise RuntimeError(f"the measured end effector covers {run.measured_t_s[0] - start:+.2f}"
                           f" .. {run.measured_t_s[-1] - stop:+.2f} s around the judged window")

    def at(t: Array, values: Array, when: Array) -> Array:
        return np.stack([np.interp(when, t, values[:, k]) for k in range(3)], axis=1)

    measured = at(run.measured_t_s, run.measured_m, grid)
    best: tuple[float, float, float] | None = None
    for lag_ms in range(round(MAX_LAG_S * 1e3) + 1):
        distance = np.linalg.norm(
            measured - at(run.reference_t_s, run.reference_m, grid - lag_ms * 1e-3), axis=1)
        rms = float(np.sqrt(np.mean(distance ** 2)))
        if best is None or rms < best[1]:
            best = (float(lag_ms), rms, float(distance.max()))
    assert best is not None
    return {"delay_ms": best[0], "rms_error_mm": round(best[1] * 1e3, 3),
            "max_error_mm": round(best[2] * 1e3, 3)}


def row_table(name: str, result: dict[str, dict[str, object]]) -> list[list[str]]:
    def said(peer: str) -> str:
        r = result.get(peer, {"failed": "not run"})
        if "failed" in r:
            return f"{peer}: failed ({r['failed']})"
        return (f"{peer} {r['delay_ms']:.0f} ms, {r['rms_error_mm']:.2f} / "
                f"{r['max_error_mm']:.2f} mm")

    franky, bridge = (result.get(p, {"failed": "not run"}) for p in (FRANKY, BRIDGE))
    def at_or_below(key: str) -> bool:
        return float(str(bridge[key])) <= float(str(franky[key]))

    met = (" (not judged: a session failed)" if "failed" in franky or "failed" in bridge else
           " (met)" if at_or_below("delay_ms") and at_or_below("rms_error_mm") else " (not met)")
    rows = [[f"franky vs franka_bridge on franky-sim, {name}: delay; RMS / largest error",
             f"{said(FRANKY)}; {said(BRIDGE)}",
             f"bridge's delay and RMS ≤ franky's{met}"]]
    if BRIDGE_LED in result:
        rows.append([f"franka_bridge with lag_compensation, {name}", said(BRIDGE_LED), ""])
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per row")
    parser.add_argument("--rows", default="all",
                        help="comma-separated row indices (0-5) or 'all'")
    parser.add_argument("--peers", default=f"{FRANKY},{BRIDGE},{BRIDGE_LED}",
                        help="which peers to run")
    parser.add_argument("--note", default="", help="what else used the machine (kept in the json)")
    args = parser.parse_args()
    franky_version = ensure_franky()
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
    from exucobot_bridge.harness.franky_sim_server import CATCH_UP_LIMIT_S, loopback_address
    from exucobot_bridge.nodes.dds_transport import use_project_transport

    use_project_transport()
    base = [circle(50.0, args.duration), circle(200.0, args.duration),
            pendulum_stream(args.duration)]
    streams = [s for b in base for s in (b, b.with_late_samples())]
    chosen = range(len(streams)) if args.rows == "all" else [int(r) for r in args.rows.split(",")]
    work = ROOT / "runs" / f"bench_franky_peer_{time.strftime('%Y%m%d_%H%M%S')}"
    results: dict[str, dict[str, dict[str, object]]] = {}
    table: list[list[str]] = []
    loads: list[float] = []
    k = 0
    for index in chosen:
        stream = streams[index]
        print(f"-- {stream.name}", flush=True)
        row: dict[str, dict[str, object]] = {}
        peers: tuple[tuple[str, Callable[[Stream, str, Path], PeerRun]], ...] = (
            (FRANKY, run_franky), (BRIDGE, run_bridge),
            (BRIDGE_LED, lambda s, a, w: run_bridge(
                s, a, w, ("-p", "streamer.lag_compensation:=true"))))
        for peer, run in peers:
            if peer not in args.peers.split(","):
                continue
            peer_work = work / f"row{index}_{peer}"
            peer_work.mkdir(parents=True, exist_ok=True)
            load_start = os.getloadavg()[0]
            try:
                done = run(stream, loopback_address(os.getpid() * 16 + k), peer_work)
                figures: dict[str, object] = {**judge(done), "counts": done.counts}
            except Exception as exc:  # a failed session is reported as failed, never a figure
                figures = {"failed": failure_reason(exc)}
            k += 1
            load_end = os.getloadavg()[0]
            loads += [load_start, load_end]
            figures["load_average_1min_start_end"] = [round(load_start, 2), round(load_end, 2)]
            row[peer] = figures
            print(f"   {peer}: {figures}", flush=True)
        results[stream.name] = row
        table += row_table(stream.name, row)
    write_result("franky_peer", {
        "what": "the same reference streams played in real time on franky-sim by franky "
                "(one asynchronous absolute CartesianMotion per sample) and by franka_bridge "
                "(fr3 backend, ReferenceSample over Fast DDS), back to back, each on a "
                "franky-sim of its own; measured end effector = franky-sim's O_T_EE",
        "units": {"delay_ms": "ms (best-fit lag of the measured EE behind the reference)",
                  "rms_error_mm": "mm (3-D, that lag removed)",
                  "max_error_mm": "mm (3-D, that lag removed)",
                  "load_average_1min_start_end": "1-min load average",
                  "counts": "franky: samples sent / not sent (older than one sent); bridge: "
                            "its status counters at the end and robot errors logged"},
        "configuration": {
            "row_duration_s": args.duration, "circle_radius_m": RADIUS_M,
            "circle_frequency_hz": CIRCLE_HZ, "circle_ramp_s": RAMP_S,
            "late_share": LATE_SHARE, "late_s": LATE_S, "late_seed": LATE_SEED,
            "judged_from_s": JUDGED_FROM_S, "max_lag_s": MAX_LAG_S,
            "franky_control": franky_version,
            "franky_relative_dynamics_factor": FRANKY_DYNAMICS_FACTOR,
            "franky_motion": "CartesianMotion(Affine(target, start orientation), Absolute, "
                             "return_when_finished=False), robot.move(asynchronous=True); "
                             "RealtimeConfig.Ignore",
            "franky_state_read_period_s": SAMPLE_PERIOD_S,
            "bridge": "config/haptic.yaml + backend:=fr3, franka.realtime_config:=ignore, "
                      "franka.simulated_user_wrench:=true, streamer.drift_policy:=measured "
                      "(tools/demo.py --robot fr3)",
            "franky_sim": importlib.metadata.version("franky-sim"),
            "franky_sim_pacing": f"1 ms deadlines, catch-up limit {CATCH_UP_LIMIT_S} s, nice -10",
            "kernel": os.uname().release, "note": args.note},
        "load_average_1min": {"min": round(min(loads), 2), "max": round(max(loads), 2)}
        if loads else None,
        "machine": machine_info(), "results": results, "table": table,
        "runs_dir": str(work.relative_to(ROOT))})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
