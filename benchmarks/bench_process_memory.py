#!/usr/bin/env python3
"""Resident memory of every process of a real session over wall time, at rest and with motion.

Each phase is one session of `--duration` s (harness/session.py, real processes over Fast DDS):
the bridge with the mock Panda (its node and its 1 kHz control-loop process), mbs_sim, the
recorder recording every topic; `motion` adds effort_replay looping the bundled push
(data/user_push.mcap, 2.8 s) into the mock's user input, so the pendulum and the arm move all
the time; `rest` has no push. Every `--sample-every` s this process reads VmRSS (and RssAnon)
of each process descended from it (/proc/<pid>/status). Reported per process, over the time
all of them ran: RSS first / at the middle / last; over the last half (the first half is
warm-up): growth (last − middle), spread (max − min) and the least-squares slope in MB/h. The
goal: every process within 1 MB over the last half (with the default 10 min, the last 5 min).
A session that fails is reported as failed with its reason, not as a figure (one whose
observer missed part of the stream is not: the figures come from /proc, noted in
`observer_missed`).
Writes benchmarks/results/process_memory.json (a `table` row per phase for BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failure_reason, machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.processes import BIN  # noqa: E402
from exucobot_bridge.harness.session import (  # noqa: E402
    SessionSpec,
    SessionStartMissed,
    run_session,
)

PUSH = ROOT / "exucobot_bridge" / "data" / "user_push.mcap"
NODES = {"mock_panda": "bridge node", "mbs_sim": "mbs_sim", "recorder": "recorder",
         "effort_replay": "effort_replay"}
GROWTH_GOAL_MB = 1.0
TRAILING_SAMPLES_LEFT_OUT = 2
"""Samples before the first process ended that are not used: the session's stop (SIGINT to
each node in turn) has begun by then."""


def process_name(argv: list[str], parent_name: str | None) -> str | None:
    """What a process of the session is, from its command line (None: not one of them)."""
    for executable, name in NODES.items():
        if str(BIN / executable) in argv[:2]:
            return name
    joined = " ".join(argv)
    if parent_name == "bridge node" and "multiprocessing" in joined:
        return ("bridge resource tracker" if "resource_tracker" in joined
                else "control loop")
    return None


def descendants(root: int) -> dict[int, int]:
    """pid → parent pid of every process below `root`."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parents[int(entry)] = int(stat[1])
    below: dict[int, int] = {}
    frontier = [root]
    while frontier:
        parent = frontier.pop()
        for pid, ppid in parents.items():
            if ppid == parent and pid not in below:
                below[pid] = ppid
                frontier.append(pid)
    return below


def status_mb(pid: int) -> tuple[float, float] | None:
    """(VmRSS, RssAnon) of `pid`, MB; None once it has ended."""
    try:
        fields = dict(line.split(":", 1) for line in
                      Path(f"/proc/{pid}/status").read_text().splitlines() if ":" in line)
        return (int(fields["VmRSS"].split()[0]) * 1024 / 1e6,
                int(fields["RssAnon"].split()[0]) * 1024 / 1e6)
    except (OSError, KeyError, ValueError):
        return None


class MemorySampler:
    """Every period_s, the RSS of each session process below this one: name → samples
    (wall s since the sampler started, VmRSS MB, RssAnon MB)."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.series: dict[str, list[tuple[float, float, float]]] = {}
        self._names: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._started = time.monotonic()

    def __enter__(self) -> MemorySampler:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _name(self, pid: int, ppid: int) -> str | None:
        if pid not in self._names:
            try:
                argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                return None
            name = process_name(argv.split("\0"), self._names.get(ppid))
            if name is None:
                return None
            if name in self.series and name not in self._names.values():
                name = f"{name} (pid {pid})"  # a second process of that name
            self._names[pid] = name
        return self._names[pid]

    def _run(self) -> None:
        me = os.getpid()
        while not self._stop.is_set():
            now = time.monotonic() - self._started
            for pid, ppid in sorted(descendants(me).items()):
                name = self._name(pid, ppid)
                mb = status_mb(pid) if name is not None else None
                if name is not None and mb is not None:
                    self.series.setdefault(name, []).append((now, *mb))
            self._stop.wait(self.period_s)


def figures(series: dict[str, list[tuple[float, float, float]]],
            period_s: float) -> dict[str, object]:
    """Per process over the window all of them ran (less the stop's last samples): RSS first /
    middle / last, and over the last half growth, spread and slope."""
    starts = [s[0][0] for s in series.values()]
    ends = [s[-1][0] for s in series.values()]
    t0 = max(starts)
    t1 = min(ends) - TRAILING_SAMPLES_LEFT_OUT * period_s
    if t1 - t0 < 4 * period_s:
        raise RuntimeError(f"the processes ran together for {t1 - t0:.0f} s only")
    middle = 0.5 * (t0 + t1)
    out: dict[str, object] = {"window_s": t1 - t0, "last_half_s": t1 - middle}
    per_process = {}
    for name, samples in sorted(series.items()):
        t = np.array([s[0] for s in samples])
        rss, anon = np.array([s[1] for s in samples]), np.array([s[2] for s in samples])
        inside = (t >= t0) & (t <= t1)
        last = inside & (t >= middle)
        first_of_last = int(np.flatnonzero(last)[0])
        last_of_last = int(np.flatnonzero(last)[-1])
        per_process[name] = {
            "rss_first_mb": float(rss[inside][0]), "rss_middle_mb": float(rss[first_of_last]),
            "rss_last_mb": float(rss[last_of_last]),
            "growth_last_half_mb": float(rss[last_of_last] - rss[first_of_last]),
            "spread_last_half_mb": float(rss[last].max() - rss[last].min()),
            "slope_last_half_mb_per_h": float(np.polyfit(t[last] / 3600.0, rss[last], 1)[0]),
            "anon_growth_last_half_mb": float(anon[last_of_last] - anon[first_of_last]),
            "samples_s_rss_mb_anon_mb": [[round(a, 1), b, c] for a, b, c in samples]}
        per_process[name]["within_goal"] = bool(
            abs(per_process[name]["growth_last_half_mb"]) <= GROWTH_GOAL_MB  # type: ignore[arg-type]
            and per_process[name]["spread_last_half_mb"] <= GROWTH_GOAL_MB)  # type: ignore[operator]
    out["processes"] = per_process
    return out


def phase(name: str, duration_s: float, period_s: float, run_dir: Path) -> dict[str, object]:
    spec = SessionSpec(duration_s=duration_s, push_duration_s=0.0,
                       record_to=run_dir / "session.mcap", observed_topics=(),
                       replay_file=PUSH if name == "motion" else None, replay_delay_s=1.0,
                       replay_args=("-p", "loop:=true"))
    configuration = {"duration_s": duration_s, "sample_every_s": period_s,
                     "push": "effort_replay looping data/user_push.mcap" if name == "motion"
                     else None, "recorder": "every topic"}
    observer_missed = ""
    with MemorySampler(period_s) as sampler:
        try:
            run_session(spec, run_dir)
        except SessionStartMissed as exc:
            # what this process's observer missed (a few looped wrenches under load) is no
            # part of the figures: the processes' memory is measured from /proc
            observer_missed = str(exc)
        except Exception as exc:  # reported as failed, with its reason
            return {"status": "failed", "reason": failure_reason(exc),
                    "configuration": configuration}
    try:
        out = figures(sampler.series, period_s)
    except RuntimeError as exc:
        return {"status": "failed", "reason": str(exc), "configuration": configuration}
    expected = {"bridge node", "control loop", "mbs_sim", "recorder"} | (
        {"effort_replay"} if name == "motion" else set())
    missing = expected - set(sampler.series)
    if missing:
        return {"status": "failed", "reason": f"not sampled: {', '.join(sorted(missing))}",
                "configuration": configuration}
    return {"status": "complete", "configuration": configuration,
            "observer_missed": observer_missed, **out}


def table_row(name: str, entry: dict[str, object]) -> list[str]:
    duration_min = float(entry["configuration"]["duration_s"]) / 60.0  # type: ignore[index]
    figure = (f"process memory, {name}, {duration_min:g} min session (mock, mbs_sim, "
              "recorder" + (", effort_replay looping a push" if name == "motion" else "")
              + "): each process's RSS first → last, growth over the last half (slope)")
    goal = f"≤ {GROWTH_GOAL_MB:.0f} MB over the last half, every process"
    if entry["status"] != "complete":
        return [figure, f"failed ({entry['reason']})", goal]
    cells = []
    for process, p in entry["processes"].items():  # type: ignore[attr-defined]
        cells.append(f"{process} {p['rss_first_mb']:.1f} → {p['rss_last_mb']:.1f} MB, "
                     f"{p['growth_last_half_mb']:+.2f} MB ({p['slope_last_half_mb_per_h']:+.1f}"
                     " MB/h)")
    return [figure, "; ".join(cells), goal]


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=600.0, help="s per phase")
    parser.add_argument("--sample-every", type=float, default=5.0, help="s between samples")
    parser.add_argument("--phases", nargs="*", default=["rest", "motion"],
                        choices=["rest", "motion"])
    args = parser.parse_args()
    results: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory(prefix="bench_process_memory_") as tmp:
        for name in args.phases:
            print(f"{name}: {args.duration:.0f} s session", flush=True)
            results[name] = phase(name, args.duration, args.sample_every, Path(tmp) / name)
            entry = results[name]
            print(f"{name}: {' | '.join(table_row(name, entry)[1:2])}", flush=True)
    write_result("process_memory", {
        "description": __doc__.strip().splitlines()[0],
        "units": {"*_mb": "MB", "*_mb_per_h": "MB per wall hour", "*_s": "s (wall)"},
        "machine": machine_info(), "results": results,
        "table": [table_row(name, entry) for name, entry in results.items()]})
    ok = all(e["status"] == "complete" and all(
        p["within_goal"] for p in e["processes"].values())  # type: ignore[attr-defined]
        for e in results.values())
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
