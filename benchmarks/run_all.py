#!/usr/bin/env python3
"""`make bench`: run every benchmark, then regenerate BENCHMARKS.md from benchmarks/results/."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
ORDER = ("bench_trajectory.py", "bench_control_loop.py", "bench_mbs_realtime.py",
         "bench_haptic_loop.py", "bench_setup.py")


def main() -> int:
    failed = []
    for script in ORDER:
        print(f"== {script}", flush=True)
        if subprocess.call([sys.executable, str(HERE / script)]) != 0:
            failed.append(script)
    subprocess.check_call([sys.executable, str(HERE / "write_benchmarks_md.py")])
    if failed:
        print(f"benchmarks failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
