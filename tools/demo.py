#!/usr/bin/env python3
"""`make demo`: two real nodes exchange custom messages over DDS and print what they measured."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.prefix) / "bin"


def main() -> int:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    echo = subprocess.Popen([str(BIN / "demo_probe"), "--ros-args", "-p", "role:=echo"], env=env)
    try:
        return subprocess.call([str(BIN / "demo_probe"), "--ros-args", "-p", "role:=probe"],
                               env=env)
    finally:
        echo.terminate()
        echo.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
