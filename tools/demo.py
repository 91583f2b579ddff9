#!/usr/bin/env python3
"""`make demo`: the whole haptic loop headless, recorded, with its report.

pendulum (mbs_sim) + mock Panda (franka_bridge) + recorder + effort_replay of the bundled user
push (exucobot_bridge/data/user_push.mcap), each its own process over Fast DDS, for about 10 s;
then the report of the recording. Prints the metrics table and the paths of
runs/<timestamp>/session.mcap and the report. Options: --robot fr3 (the fr3 backend against
franky-sim), --vr (also the VR mirror, vr_sync, rendering under Xvfb).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

from exucobot_bridge.harness.franky_sim_server import FrankySim, loopback_address
from exucobot_bridge.harness.session import (
    NodeExited,
    SessionResult,
    SessionSpec,
    SessionStartMissed,
    run_session,
)
from exucobot_bridge.harness.xvfb import XvfbError, display_env, xvfb_display
from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_bridge.recording.errors import RecordingError
from exucobot_bridge.report.cli import write_report
from exucobot_bridge.report.metrics import format_table

ROOT = Path(__file__).resolve().parent.parent


def installed_or_source(share: str, source: str) -> Path:
    installed = Path(sys.prefix) / "share" / share
    return installed if installed.is_file() else ROOT / source


def vr_node(run_dir: Path) -> tuple[str, tuple[str, ...]]:
    config = installed_or_source("exucobot_vr/config/thesis_lab.yaml",
                                 "exucobot_vr/config/thesis_lab.yaml")
    return ("vr_sync", ("--params-file", str(config),
                        # the walls of the room hide the model from the desktop camera
                        "-p", "room.show:=false",
                        "-p", f"snapshot:={run_dir / 'vr_last_frame.png'}",
                        "-p", f"frame_log:={run_dir / 'vr_frames.json'}"))


def run(robot: str, spec: SessionSpec, run_dir: Path) -> SessionResult:
    if robot == "mock":
        return run_session(spec, run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    with FrankySim(loopback_address(os.getpid()), run_dir / "franky-sim.log") as sim:
        # franky-sim estimates no external wrench: the bridge subtracts the replayed user wrench
        # from O_F_ext_hat_K (franka.simulated_user_wrench); franky-sim's velocity control
        # drifts, so the playout follows the measured pose (drift_policy measured)
        return run_session(replace(spec, bridge_executable="franka_bridge", bridge_args=(
            "-p", "backend:=fr3", "-p", f"franka.robot_ip:={sim.address}",
            "-p", "franka.realtime_config:=ignore", "-p", "franka.simulated_user_wrench:=true",
            "-p", "streamer.drift_policy:=measured")), run_dir)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of simulation")
    parser.add_argument("--replay", type=Path, default=None,
                        help="the recording whose wrench is replayed (default: the bundled push)")
    parser.add_argument("--robot", choices=("mock", "fr3"), default="mock",
                        help="mock: the mock Panda; fr3: franka_bridge's fr3 backend (pylibfranka)"
                             " against franky-sim, a libfranka-protocol FR3 simulator")
    parser.add_argument("--vr", action="store_true",
                        help="also run vr_sync with the thesis lab's config, rendering under a "
                             "private Xvfb unless DISPLAY is set; saves its last frame")
    args = parser.parse_args()
    use_project_transport()
    run_dir = ROOT / "runs" / time.strftime("%Y%m%d-%H%M%S")
    push = (args.replay or installed_or_source("exucobot_bridge/data/user_push.mcap",
                                               "exucobot_bridge/data/user_push.mcap")).resolve()
    session = run_dir / "session.mcap"
    robot = "mock Panda" if args.robot == "mock" else "fr3 backend on franky-sim"
    print(f"demo: pendulum + {robot} + recorder{' + vr_sync' if args.vr else ''} for "
          f"{args.duration:.0f} s; replaying the push of {push} 1 s after the simulation starts "
          f"(logs in {run_dir})", flush=True)
    # the metrics come from the recording: this process observes only what the session's
    # start check needs, leaving the CPU to the nodes
    spec = SessionSpec(duration_s=args.duration, push_duration_s=0.0, record_to=session,
                       replay_file=push, replay_delay_s=1.0, observed_topics=())
    with contextlib.ExitStack() as stack:
        if args.vr:
            if not os.environ.get("DISPLAY"):  # a private Xvfb, stopped with the stack
                try:
                    stack.enter_context(display_env(stack.enter_context(xvfb_display())))
                except XvfbError as exc:
                    raise SystemExit(f"demo --vr: no DISPLAY, and {exc}") from None
            spec = replace(spec, extra_nodes=(vr_node(run_dir),))
        try:
            result = run(args.robot, spec, run_dir)
        except (SessionStartMissed, NodeExited) as exc:
            print(f"demo: the session failed: {exc}\ndemo: node logs in {run_dir}")
            return 1
    for proc in (result.bridge, result.sim, result.recorder, result.replay, *result.extra):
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
    frames = run_dir / "vr_frames.json"
    if args.vr and frames.is_file():
        counters = json.loads(frames.read_text()).get("counters", {})
        print(f"demo: vr_sync applied {counters.get('applied')} states, refused "
              f"{counters.get('mismatched')}, {counters.get('stale_episodes')} stale episodes; "
              f"last frame {run_dir / 'vr_last_frame.png'}")
    print(f"demo: node logs in {run_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
