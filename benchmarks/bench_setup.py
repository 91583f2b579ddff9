#!/usr/bin/env python3
"""Setup from a clean clone: `git clone` → tools/setup_env.py (venv, pinned wheels, rosidl build
of exucobot_interfaces, editable packages) — wall time, venv size, and the idempotent re-run.
Writes benchmarks/results/setup.json.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from bench_common import machine_info, write_result

ROOT = Path(__file__).resolve().parent.parent


def du_mb(path: Path) -> float:
    out = subprocess.run(["du", "-sm", str(path)], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        clone = Path(tmp) / "repo"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        t0 = time.perf_counter()
        subprocess.run(["python3", "tools/setup_env.py"], cwd=clone, check=True,
                       stdout=subprocess.DEVNULL)
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run(["python3", "tools/setup_env.py"], cwd=clone, check=True,
                       stdout=subprocess.DEVNULL)
        second = time.perf_counter() - t0
        size = du_mb(clone / ".venv")
    print(f"setup from a clean clone {first:.1f} s, re-run {second:.1f} s, venv {size:.0f} MB")
    write_result("setup", {
        "description": __doc__.strip().splitlines()[0],
        "note": "pip resolves from this machine's local wheel mirror plus PyPI; a cold PyPI "
                "download takes longer",
        "machine": machine_info(),
        "results": {"setup_clean_clone_s": first, "setup_rerun_s": second,
                    "venv_size_mb": size}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
