"""Shared helpers of the benchmarks: machine description and result files."""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def machine_info() -> dict[str, object]:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(),
            "python": sys.version.split()[0], "hostname": platform.node()}


def git_commit() -> str:
    """HEAD of the repository when the result was written ('' outside git). The benchmark
    imported the code when it started: others may commit while it runs."""
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=RESULTS.parent, text=True,
                              capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def write_result(name: str, payload: dict[str, object]) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    payload = {"name": name, "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
               "commit": git_commit(), **payload}
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2, default=float) + "\n")
    print(f"wrote {path}")
    return path


def failure_reason(exc: BaseException) -> str:
    """One line naming why a session failed: the exception's type and its message's first
    line (a NodeExited message ends with the node's log, which stays in the session's logs)."""
    text = str(exc).strip().splitlines()
    first = text[0] if text else "(no message)"
    if first.endswith("its log ends:"):  # NodeExited: name the error the node's log ends with
        errors = [ln.strip() for ln in text[1:] if re.search(r"\w(Error|Exception): ", ln)]
        first = first.removesuffix(" its log ends:").rstrip(";") + (
            f"; its log ends with {errors[-1][:200]}" if errors else "")
    return f"{type(exc).__name__}: {first}"


def failed_sessions_note(reasons: list[str], sessions: int) -> str:
    """'n of m sessions failed: reason; reason' ('' if none failed), for BENCHMARKS.md."""
    if not reasons:
        return ""
    counted: dict[str, int] = {}
    for reason in reasons:
        counted[reason] = counted.get(reason, 0) + 1
    why = "; ".join(f"{r} (×{n})" if n > 1 else r for r, n in counted.items())
    return f"{len(reasons)} of {sessions} sessions failed: {why}"
