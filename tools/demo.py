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
from pathlib import Path

from exucobot_bridge.recording.errors import RecordingError
from exucobot_bridge.report.cli import write_report
from exucobot_bridge.report.metrics import format_table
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
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    run_dir = ROOT / "runs" / time.strftime("%Y%m%d-%H%M%S")
    push = (args.replay or bundled_push()).resolve()
    session = run_dir / "session.mcap"
    print(f"demo: pendulum + mock Panda + recorder for {args.duration:.0f} s; replaying the "
          f"push of {push} 1 s after the simulation starts (logs in {run_dir})", flush=True)
    result = run_session(SessionSpec(duration_s=args.duration, push_duration_s=0.0,
                                     record_to=session, replay_file=push, replay_delay_s=1.0),
                         run_dir)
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
