#!/usr/bin/env python3
"""`make bench`: run every benchmark, then regenerate BENCHMARKS.md from benchmarks/results/."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
# these first, in this order; any other benchmarks/bench_*.py after them, by name
ORDER = ("bench_trajectory.py", "bench_control_loop.py", "bench_mbs_realtime.py",
         "bench_haptic_loop.py", "bench_setup.py")


def scripts() -> list[str]:
    found = sorted(p.name for p in HERE.glob("bench_*.py") if p.name != "bench_common.py")
    return [s for s in ORDER if s in found] + [s for s in found if s not in ORDER]


def main() -> int:
    failed = []
    for script in scripts():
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
