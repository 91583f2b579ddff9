#!/usr/bin/env python3
"""`make demo`: the whole haptic loop headless, recorded, with its report.

pendulum (mbs_sim) + mock Panda (franka_bridge) + recorder + effort_replay of the bundled user
push (exucobot_bridge/data/user_push.mcap), each its own process over Fast DDS, for about 10 s;
then the report of the recording. Prints the metrics table and the paths of
runs/<timestamp>/session.mcap and the report.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from exucobot_bridge.recording.errors import RecordingError
from exucobot_bridge.report.cli import write_report
from exucobot_bridge.report.metrics import format_table
from exucobot_bridge.robot.franky_sim_server import FrankySim, loopback_address
from exucobot_bridge.runtime.session import SessionSpec, run_session

ROOT = Path(__file__).resolve().parent.parent


def bundled_push() -> Path:
    installed = Path(sys.prefix) / "share" / "exucobot_bridge" / "data" / "user_push.mcap"
    source = ROOT / "exucobot_bridge" / "data" / "user_push.mcap"
    return installed if installed.is_file() else source


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of simulation")
    parser.add_argument("--replay", type=Path, default=None,
                        help="the recording whose wrench is replayed (default: the bundled push)")
    parser.add_argument("--robot", choices=("mock", "fr3"), default="mock",
                        help="mock: the mock Panda; fr3: franka_bridge's fr3 backend (pylibfranka)"
                             " against franky-sim, a libfranka-protocol FR3 simulator")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    run_dir = ROOT / "runs" / time.strftime("%Y%m%d-%H%M%S")
    push = (args.replay or bundled_push()).resolve()
    session = run_dir / "session.mcap"
    robot = "mock Panda" if args.robot == "mock" else "fr3 backend on franky-sim"
    print(f"demo: pendulum + {robot} + recorder for {args.duration:.0f} s; replaying the "
          f"push of {push} 1 s after the simulation starts (logs in {run_dir})", flush=True)
    spec = SessionSpec(duration_s=args.duration, push_duration_s=0.0, record_to=session,
                       replay_file=push, replay_delay_s=1.0)
    if args.robot == "fr3":
        run_dir.mkdir(parents=True, exist_ok=True)
        with FrankySim(loopback_address(os.getpid()), run_dir / "franky-sim.log") as sim:
            # franky-sim estimates no external wrench: the bridge subtracts the replayed user
            # wrench from O_F_ext_hat_K (franka.simulated_user_wrench); franky-sim's velocity
            # control drifts, so the playout follows the measured pose (drift_policy measured)
            spec = replace(spec, bridge_executable="franka_bridge", bridge_args=(
                "-p", "backend:=fr3", "-p", f"franka.robot_ip:={sim.address}",
                "-p", "franka.realtime_config:=ignore",
                "-p", "franka.simulated_user_wrench:=true",
                "-p", "streamer.drift_policy:=measured"))
            result = run_session(spec, run_dir)
    else:
        result = run_session(spec, run_dir)
    for proc in (result.bridge, result.sim, result.recorder, result.replay):
        if proc is not None and proc.popen.returncode != 0:
            print(f"demo: {proc.name} exited with {proc.popen.returncode}; its log:\n{proc.log()}")
            return 1
    try:
        page, metrics = write_report(session, run_dir / "report")
    except RecordingError as exc:
        print(f"demo: the report failed: {exc}")
        return 1
    print("demo: measured (from the recording)")
    print(format_table(metrics))
    print(f"demo: recording {session}")
    print(f"demo: report    {page}")
    print(f"demo: node logs in {run_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
