#!/usr/bin/env python3
"""`make demo`: the haptic loop headless — pendulum (mbs_sim) + mock Panda (franka_bridge), each
its own process over Fast DDS; a scripted 5 N push along +x 2 s after the simulation starts;
prints what was measured.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from exucobot_bridge.runtime.session import SessionSpec, format_table, run_session, summarise

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds of simulation")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    run_dir = ROOT / "runs" / time.strftime("%Y%m%d-%H%M%S")
    print(f"demo: pendulum + mock Panda for {args.duration:.0f} s, 5 N push along +x 2 s after "
          f"the simulation starts (logs in {run_dir})", flush=True)
    result = run_session(SessionSpec(duration_s=args.duration), run_dir)
    for proc in (result.bridge, result.sim):
        if proc.popen.returncode != 0:
            print(f"demo: {proc.name} exited with {proc.popen.returncode}; its log:\n{proc.log()}")
            return 1
    print("demo: measured")
    print(format_table(summarise(result)))
    print(f"demo: node logs in {run_dir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
