#!/usr/bin/env python3
"""VR sync benchmark: state-to-render latency, MbsState size and vr_sync CPU.

A publisher process replays MbsState of a model simulated beforehand (the real Exudyn model,
pushed so it moves; replayed so that a model too big for real time on this machine can still be
streamed at the rate) with wall-clock stamps and mbs_sim's QoS; vr_sync (a real process,
rendering with Exudyn under Xvfb) mirrors it. Per configuration: state-to-render latency
(publish stamp -> the render tick that applied the state) p50/p99, transport latency (stamp ->
subscription callback), message size (serialized CDR) and vr_sync CPU (utime + stime from
/proc over the measured window, % of one core). Loopback and across two network namespaces
joined by a veth pair (the two-PC setup). Writes benchmarks/results/vr_sync.json.

    .venv/bin/python benchmarks/bench_vr.py [--duration 10] [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(ROOT / "exucobot_vr" / "test"))
from bench_common import machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.processes import stop_process  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402

BIN = Path(sys.prefix) / "bin"
WARMUP_S = 4.0
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


# ---------------------------------------------------------------- publisher (own process)
def publish(model: str, rate_hz: float, duration_s: float, ready_file: Path) -> None:
    import rclpy
    from rclpy.serialization import serialize_message

    from exucobot_bridge.model import InteractiveModel
    from exucobot_bridge.nodes import conversions as conv
    from exucobot_bridge.nodes.session_topics import mbs_state_qos
    from exucobot_interfaces.msg import MbsState

    sim = InteractiveModel.load(model)
    states = []
    steps_per_state = max(1, round(1.0 / rate_hz / sim.step_size_s))
    for i in range(int(3.0 * rate_hz)):  # 3 s of motion, replayed in a loop
        sim.set_wrench([0.0, 3.0 if i < rate_hz else 0.0, 0.0])
        sim.step(steps_per_state)
        states.append((sim.system_state(), sim.steps_taken))
    use_project_transport()  # the nodes' transport (this may run in a namespace)
    rclpy.init()
    node = rclpy.create_node("bench_state_publisher")
    pub = node.create_publisher(MbsState, "/exucobot/mbs_state", mbs_state_qos(rate_hz))
    size = len(serialize_message(conv.mbs_state_to_msg(states[0][0], 0, 0, "mbs")))
    ready_file.write_text(json.dumps({"message_bytes": size, "states": len(states)}))
    period_ns = int(1e9 / rate_hz)
    next_ns = time.time_ns()
    end_ns = next_ns + int(duration_s * 1e9)
    i = 0
    offset = 0
    try:
        while time.time_ns() < end_ns:
            now = time.time_ns()
            if now < next_ns:
                time.sleep((next_ns - now) * 1e-9)
            state, step = states[i % len(states)]
            if i and i % len(states) == 0:
                offset += states[-1][1]  # keep steps rising over the loop
            pub.publish(conv.mbs_state_to_msg(state, step + offset, time.time_ns(), "mbs"))
            i += 1
            next_ns += period_ns
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


# ---------------------------------------------------------------- measurement
def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def stop(proc: subprocess.Popen[bytes]) -> None:
    stop_process(proc, timeout_s=20.0)


def wait_file(path: Path, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not path.is_file():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.1)


def run_config(model: str, rate_hz: float, on_arrival: bool, duration_s: float, work: Path,
               display: str, prefix_sim: list[str], prefix_vr: list[str],
               env_sim: dict[str, str], env_vr: dict[str, str],
               render: bool = True) -> dict[str, object]:
    tag = (f"{model}_{rate_hz:.0f}_{'arrival' if on_arrival else 'tick'}_{len(prefix_vr)}_"
           f"{int(render)}")
    ready = work / f"{tag}.ready"
    frame_log = work / f"{tag}.frames.json"
    base_env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")
                and k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "EXUCOBOT_DDS_INTERFACES")}
    vr_log = (work / f"{tag}.vr_sync.log").open("w")
    vr = subprocess.Popen(
        [*prefix_vr, "env", *[f"{k}={v}" for k, v in {**env_vr, "DISPLAY": display}.items()],
         str(BIN / "vr_sync"), "--ros-args", "-p", f"model:={model}",
         "-p", f"state_rate_hz:={rate_hz}", "-p", f"tracking.vr_fps:={rate_hz}",
         "-p", "ee_source:=none", "-p", f"apply_on_arrival:={str(on_arrival).lower()}",
         "-p", f"render:={str(render).lower()}",
         "-p", "room.show:=false", "-p", f"frame_log:={frame_log}",
         "-p", "view.window_size_px:=[800, 600]"],
        stdout=vr_log, stderr=subprocess.STDOUT, env=base_env)
    pub_log = (work / f"{tag}.publisher.log").open("w")
    try:
        time.sleep(3.0)  # vr_sync builds its model and opens the window
        pub = subprocess.Popen(
            [*prefix_sim, "env", *[f"{k}={v}" for k, v in env_sim.items()], sys.executable,
             __file__, "--publisher", model, str(rate_hz), str(duration_s + WARMUP_S + 4.0),
             str(ready)], stdout=pub_log, stderr=subprocess.STDOUT, env=base_env)
        try:
            wait_file(ready, 120.0, f"the {model} publisher")
            time.sleep(WARMUP_S)
            cpu0, t0 = cpu_s(vr.pid), time.monotonic()
            t0_ns = time.time_ns()
            time.sleep(duration_s)
            cpu1, t1 = cpu_s(vr.pid), time.monotonic()
            t1_ns = time.time_ns()
        finally:
            stop(pub)
    finally:
        stop(vr)
        vr_log.close()
        pub_log.close()
    payload = json.loads(frame_log.read_text())
    frames = np.array(payload["frames"], dtype=float).reshape(-1, 5)
    window = frames[(frames[:, 0] >= t0_ns) & (frames[:, 0] <= t1_ns)]
    ticks = np.array(payload["ticks"], dtype=float).reshape(-1, 2)
    ticks = ticks[(ticks[:, 0] >= t0_ns) & (ticks[:, 0] <= t1_ns)]
    render_ms = (window[:, 0] - window[:, 1]) * 1e-6
    transport_ms = (window[:, 2] - window[:, 1]) * 1e-6
    frame_ms = 1e3 / rate_hz
    info = json.loads(ready.read_text())
    return {
        "model": model, "state_rate_hz": rate_hz, "render_fps": rate_hz, "render": render,
        "apply": "on arrival (redraw signal)" if on_arrival else "at the next frame tick",
        "frame_period_ms": round(frame_ms, 3),
        "state_to_render_ms": {"p50": float(np.percentile(render_ms, 50)),
                               "p99": float(np.percentile(render_ms, 99)),
                               "max": float(render_ms.max())},
        "transport_ms": {"p50": float(np.percentile(transport_ms, 50)),
                         "p99": float(np.percentile(transport_ms, 99))},
        "state_to_render_below_one_frame_p50": bool(np.percentile(render_ms, 50) < frame_ms),
        "state_to_render_below_one_frame_p99": bool(np.percentile(render_ms, 99) < frame_ms),
        "states_applied": len(window), "render_ticks": len(ticks),
        "render_rate_hz": float(len(ticks) / (duration_s or 1.0)),
        "message_bytes": info["message_bytes"],
        "vr_sync_cpu_percent_of_one_core": float(100.0 * (cpu1 - cpu0) / (t1 - t0)),
        "counters": payload["counters"],
    }


@contextlib.contextmanager
def namespaces() -> Iterator[object | None]:
    import pytest
    from vr_support.netns import netns_pair
    try:
        with netns_pair() as pair:
            yield pair
    except pytest.skip.Exception as exc:
        print(f"network namespaces unavailable, skipping those configurations: {exc}")
        yield None


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--publisher":
        publish(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), Path(sys.argv[5]))
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=10.0, help="measured s per config")
    parser.add_argument("--quick", action="store_true", help="pendulum at 90 Hz only")
    args = parser.parse_args()
    from exucobot_bridge.harness.dds_domain import fresh_domain
    from exucobot_bridge.harness.xvfb import xvfb_display

    loopback: list[tuple[str, float, bool | None]] = [("pendulum", 90.0, True)] \
        if args.quick else [
        ("pendulum", 60.0, True), ("pendulum", 90.0, True), ("pendulum", 60.0, False),
        ("pendulum", 90.0, False), ("chain", 60.0, True), ("chain", 90.0, True),
        ("pendulum", 90.0, None), ("chain", 90.0, None)]  # None: render off, on arrival
    crossing = [] if args.quick else [("pendulum", 60.0, True), ("pendulum", 90.0, True),
                                      ("chain", 90.0, True)]
    results: list[dict[str, object]] = []
    load_before = os.getloadavg()
    domain = fresh_domain()
    keep = os.environ.get("EXUCOBOT_KEEP_BENCH_LOGS")
    work = Path(tempfile.mkdtemp(prefix="bench_vr_"))
    with contextlib.ExitStack() as cleanup:
        if keep:
            print(f"logs in {work}")
        else:
            cleanup.callback(shutil.rmtree, work, ignore_errors=True)
        display = cleanup.enter_context(xvfb_display())
        env = {"ROS_DOMAIN_ID": str(domain)}
        for model, rate, arrival in loopback:
            print(f"loopback {model} {rate:.0f} Hz ...", flush=True)
            r = run_config(model, rate, arrival is not False, args.duration, work, display, [],
                           [], env, env, render=arrival is not None)
            results.append({"link": "loopback", **r})
            print(json.dumps(results[-1]["state_to_render_ms"]), flush=True)
        if crossing:
            with namespaces() as pair:
                if pair is not None:
                    for model, rate, arrival in crossing:
                        print(f"namespaces {model} {rate:.0f} Hz ...", flush=True)
                        r = run_config(
                            model, rate, arrival, args.duration, work, display,
                            ["ip", "netns", "exec", pair.sim_ns],  # type: ignore[attr-defined]
                            ["ip", "netns", "exec", pair.vr_ns],  # type: ignore[attr-defined]
                            pair.ros_env(pair.sim_ns, domain),  # type: ignore[attr-defined]
                            pair.ros_env(pair.vr_ns, domain))  # type: ignore[attr-defined]
                        results.append({"link": "veth between two network namespaces "
                                        "(static peer), no loss, no delay", **r})
                        print(json.dumps(results[-1]["state_to_render_ms"]), flush=True)
    write_result("vr_sync", {
        "machine": machine_info(),
        "load_average_1_5_15_before": list(load_before),
        "load_average_1_5_15_after": list(os.getloadavg()),
        "configuration": {
            "measured_s_per_config": args.duration, "warmup_s": WARMUP_S,
            "publisher": "replays MbsState of the real model (3 s simulated beforehand, pushed "
                         "3 N along y for 1 s), wall-clock stamp at publish, mbs_sim's QoS",
            "vr_sync": "render:=true under Xvfb (Mesa software GL; rows with render false: no "
                       "window), window 800x600, room off, ee_source:=none, vr_fps = state rate",
            "latency": "state_to_render = when vr_sync applied the state and signalled Exudyn's "
                       "render thread to redraw - publish stamp; 'at the next frame tick' adds "
                       "the wait for the vr_fps timer (up to one frame); Exudyn's own draw time "
                       "after the signal is not included",
            "cpu": "vr_sync utime+stime over the measured window / wall time, % of one core",
            "rmw": "rmw_fastrtps_cpp", "units": {"latency": "ms", "size": "bytes"},
        },
        "results": results,
    })
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
