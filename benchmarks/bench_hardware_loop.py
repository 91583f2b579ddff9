#!/usr/bin/env python3
"""Hardware loop benchmark: the 1 kHz loop's period against franky-sim, isolated vs in-process.

Each configuration runs franky-sim (its own process, 1 ms deadline pacing), franka_bridge with
the fr3 backend (real pylibfranka), mbs_sim (pendulum, pushed by a scripted 5 N injected into
the wrench, franka.simulated_user_wrench) and — when the console script exists — the recorder,
all as processes over Fast DDS on this machine, for `--duration` seconds of streaming:

- isolated: franka_bridge as shipped, the loop in a process of its own (bridge/loop_process.py);
- in_process: the same node with the same ControlLoop run in a thread of the node's
  interpreter, next to the rclpy executor (`InProcessLoop` below; benchmark only).

The loop records every period (time between two robot ticks as the loop sees them) in its
histogram (10 µs bins, exact max, exact count of periods >= 20 ms: the robot aborts after 20
lost packets). Writes benchmarks/results/hardware_loop.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.franky_sim_server import CATCH_UP_LIMIT_S  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402

BIN = Path(sys.prefix) / "bin"
ISOLATED, IN_PROCESS = "isolated", "in_process"


# --------------------------------------------------------------------------- in-process bridge
def run_in_process_bridge(ros_args: list[str]) -> int:
    """franka_bridge whose ControlLoop runs in a thread of the node process."""

    from exucobot_bridge.loop import loop_layout as L
    from exucobot_bridge.loop import loop_process
    from exucobot_bridge.loop.control_loop import ControlLoop
    from exucobot_bridge.loop.loop_config import LoopConfig
    from exucobot_bridge.loop.loop_layout import LoopChannels
    from exucobot_bridge.nodes import franka_bridge
    from exucobot_bridge.nodes.node_main import run_node

    class InProcessLoop(loop_process.LoopProcess):
        def __init__(self, config: LoopConfig, start_timeout_s: float = 30.0) -> None:
            self.config = config
            self._buf = bytearray(L.regions().total)
            self.channels = LoopChannels(memoryview(self._buf))
            self._command = np.zeros(L.COMMAND_WORDS)
            self._loop: ControlLoop | None = None
            self._error: BaseException | None = None
            started = threading.Event()

            def run() -> None:
                try:
                    self._loop = ControlLoop(config, loop_process.make_backend(config),
                                             self.channels)
                except BaseException as exc:  # reported to the constructor
                    self._error = exc
                    started.set()
                    return
                started.set()
                self._loop.run()
                if config.period_histogram_path:
                    loop_process.write_period_summary(config.period_histogram_path,
                                                      self.channels)

            self._thread = threading.Thread(target=run, name="control-loop", daemon=True)
            self._thread.start()
            started.wait(start_timeout_s)
            if self._error is not None or self._loop is None:
                raise loop_process.BackendUnavailableError(f"control loop: {self._error}")

        @property
        def alive(self) -> bool:
            return self._thread.is_alive()

        def close(self, timeout_s: float | None = None) -> bool:
            if self._thread.is_alive():
                self.request_stop()
                self._thread.join(self.config.stop_timeout_s + 5.0)
            return bool(self.snapshot().fields["finished"])

    franka_bridge.LoopProcess = InProcessLoop  # type: ignore[misc]
    return run_node(franka_bridge.FrankaBridge, ["franka_bridge", "--ros-args", *ros_args])


# --------------------------------------------------------------------------- one configuration
def start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    out = log.open("wb")
    try:
        return subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ))
    finally:
        out.close()


def stop(proc: subprocess.Popen[bytes], timeout_s: float = 20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return int(proc.returncode)


def run_config(mode: str, duration_s: float, work: Path, address: str) -> dict[str, object]:
    from exucobot_bridge.harness.franky_sim_server import FrankySim, step_period_summary
    from exucobot_bridge.harness.processes import default_config

    work.mkdir(parents=True, exist_ok=True)
    summary_path = work / "loop_periods.json"
    params = ["--params-file", str(default_config()), "-p", "backend:=fr3",
              "-p", f"franka.robot_ip:={address}", "-p", "franka.realtime_config:=ignore",
              "-p", "franka.simulated_user_wrench:=true", "-p", "streamer.drift_policy:=measured",
              "-p", "mock.push_force_n:=[5.0, 0.0, 0.0]", "-p", "mock.push_start_s:=2.0",
              "-p", "mock.push_duration_s:=0.3", "-p", f"period_histogram_path:={summary_path}"]
    recorder_exe = BIN / "recorder"
    with FrankySim(address, work / "franky-sim.log", verbose=False) as franky:
        if mode == ISOLATED:
            bridge = start([str(BIN / "franka_bridge"), "--ros-args", *params],
                           work / "franka_bridge.log")
        else:
            bridge = start([sys.executable, __file__, "--in-process-bridge", "--ros-args",
                            *params], work / "franka_bridge.log")
        time.sleep(3.0)
        recorder = (start([str(recorder_exe), "--ros-args", "-p",
                           f"output:={work / 'session.mcap'}"], work / "recorder.log")
                    if recorder_exe.exists() else None)
        sim = start([str(BIN / "mbs_sim"), "--ros-args", "--params-file",
                     str(default_config())], work / "mbs_sim.log")
        t0 = time.monotonic()
        load_start = os.getloadavg()
        time.sleep(duration_s + 5.0)  # + mbs_sim's calibration and start pose
        load_end = os.getloadavg()
        codes = {"mbs_sim": stop(sim)}
        if recorder is not None:
            codes["recorder"] = stop(recorder)
        codes["franka_bridge"] = stop(bridge)
        wall_s = time.monotonic() - t0
    if not summary_path.exists():
        raise RuntimeError(f"{mode}: the loop wrote no period summary; bridge log:\n"
                           f"{(work / 'franka_bridge.log').read_text()[-3000:]}")
    summary = json.loads(summary_path.read_text())
    bridge_log = (work / "franka_bridge.log").read_text(errors="replace")
    return {**summary, "franky_sim_step_periods": step_period_summary(franky.log()),
            "exit_codes": codes, "recorder_running": recorder is not None,
            "streaming_s": round(wall_s, 1),
            "load_average_1min_start_end": [round(load_start[0], 2), round(load_end[0], 2)],
            "motion_finished": "motion finished" in bridge_log,
            "robot_errors": bridge_log.count("robot error:")}


def main() -> int:
    if "--in-process-bridge" in sys.argv:
        i = sys.argv.index("--ros-args")
        return run_in_process_bridge(sys.argv[i + 1:])
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per configuration")
    parser.add_argument("--modes", default=f"{ISOLATED},{IN_PROCESS}")
    parser.add_argument("--note", default="", help="what else used the machine (kept in the json)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
    use_project_transport()
    from exucobot_bridge.harness.franky_sim_server import loopback_address

    work = ROOT / "runs" / f"bench_hardware_loop_{time.strftime('%Y%m%d_%H%M%S')}"
    results: dict[str, object] = {}
    for k, mode in enumerate(args.modes.split(",")):
        print(f"-- {mode}: {args.duration:.0f} s", flush=True)
        r = run_config(mode, args.duration, work / mode, loopback_address(os.getpid() * 4 + k))
        hist = r.pop("histogram")
        results[mode] = r
        print(f"   p50 {r['p50_ms']} / p99 {r['p99_ms']} / p99.9 {r['p999_ms']} / max "
              f"{float(r['max_ms']):.2f} ms, gaps >= 20 ms: {r['gaps_ge_20ms']}, "
              f"periods {r['periods']}, missed robot ticks {r['missed_robot_ticks']} (max step "
              f"{r['robot_clock_step_max_ms']} ms), load {r['load_average_1min_start_end']}; "
              f"franky-sim steps {r['franky_sim_step_periods']}", flush=True)
        r["histogram_nonzero_bins"] = len(hist)
    iso = results.get(ISOLATED)
    goal = None
    if isinstance(iso, dict):
        goal = {"isolated_p999_le_1_5_ms": iso["p999_ms"] is not None
                and float(iso["p999_ms"]) <= 1.5,
                "isolated_zero_gaps_ge_20_ms": iso["gaps_ge_20ms"] == 0}
    write_result("hardware_loop", {
        "what": "period of the 1 kHz loop (time between two robot ticks seen by the loop), "
                "fr3 backend (pylibfranka 0.21.3) against franky-sim 1.0.4 (MuJoCo), with "
                "mbs_sim (pendulum, injected 5 N push) and the recorder over Fast DDS",
        "units": {"*_ms": "ms", "gaps_ge_20ms": "count of periods >= 20 ms",
                  "over_1_5ms": "count of periods > 1.5 ms", "periods": "count",
                  "missed_robot_ticks": "robot ticks (1 ms) whose state the loop never saw",
                  "robot_clock_step_max_ms": "ms of robot time between two loop ticks",
                  "franky_sim_step_periods": "the simulator's own step period (ms, count): "
                                             "a long loop period it shares is the robot's",
                  "streaming_s": "s", "load_average_1min_start_end": "1-min load average"},
        "configuration": {"duration_s": args.duration, "modes": args.modes.split(","),
                          "loop_nice": -10, "franky_sim_nice": -10,
                          "realtime_config": "ignore (standard kernel)",
                          "kernel": os.uname().release,
                          "franky_sim_catch_up_limit_s": CATCH_UP_LIMIT_S,
                          "note": args.note},
        "machine": machine_info(), "results": results, "goal": goal,
        "runs_dir": str(work.relative_to(ROOT))})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
