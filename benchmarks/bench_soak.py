#!/usr/bin/env python3
"""Soak in simulated time: 30 min of the whole loop with a ±0.5 % sim↔robot clock skew.

Each skew runs `harness.system_sim.run` (mbs_sim's core on the skewed simulation-PC clock, the
real control loop and mock Panda at 1 kHz, the pendulum at rest: no push) for `--duration`
simulated seconds, keeping one row per simulated second (`tick_every=1000`). Every loop tick
the buffer fill is read from the loop's state record (`loop_layout.S_FILL`); every simulated
second the underrun and skip counters; every simulated minute this process's resident memory
(/proc/self/statm). Reports, after settling (3 s after the model started, as the skew test in
test/harness/test_system_sim.py): fill min / max (buffer drift), underruns, skipped samples;
over the whole soak: memory first / last / max and its slope in MB per simulated hour; wall
time and the harness's speed (simulated s per wall s).

`--skews` picks the skews of this process; the results are merged into
benchmarks/results/soak.json under a lock, so two processes (one per skew, at `nice 19`) can
share the file. While a skew runs its entry says "running" with the simulated time reached; a
process that stops early leaves it "incomplete", which BENCHMARKS.md reports as failed.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.loop import loop_layout as L

sys.path.insert(0, str(Path(__file__).parent))
from bench_common import RESULTS, machine_info, write_result

SETTLE_AFTER_START_S = 3.0
PAGE_BYTES = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """This process's resident set size, MB (second field of /proc/self/statm, pages)."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * PAGE_BYTES / 1e6


def skew_key(skew: float) -> str:
    return f"skew_{skew * 100:+.1f}pct"


def update_result(key: str, entry: dict[str, object], duration_s: float) -> None:
    """Merge one skew's entry into results/soak.json (locked: two processes may share it)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    lock = os.open(RESULTS, os.O_RDONLY)  # the results folder itself: no lock file left
    try:
        fcntl.flock(lock, fcntl.LOCK_EX)
        path = RESULTS / "soak.json"
        results = json.loads(path.read_text()).get("results", {}) if path.exists() else {}
        if results and any(r.get("configuration", {}).get("duration_s") != duration_s
                           for r in results.values()):
            results = {}  # a soak of another length: start afresh
        results[key] = entry
        write_result("soak", {
            "description": __doc__.strip().splitlines()[0],
            "units": {"*_s": "s (simulated unless wall_s)", "*_mb": "MB",
                      "*_mb_per_h": "MB per simulated hour", "fill*": "samples",
                      "speed": "simulated s per wall s"},
            "machine": machine_info(), "results": dict(sorted(results.items()))})
    finally:
        os.close(lock)  # releases the lock


def soak(skew: float, duration_s: float) -> dict[str, object]:
    key = skew_key(skew)
    scenario = Scenario(duration_s=duration_s, clock_skew=skew, push=None)
    configuration = {"duration_s": duration_s, "clock_skew": skew, "push": None,
                     "model": scenario.model,
                     "sample_rate_hz": scenario.session.sample_rate_hz,
                     "target_fill": scenario.loop.streamer.target_fill, "links": "ideal",
                     "tick_every": 1000, "settled": f"{SETTLE_AFTER_START_S} s after the "
                     "model started"}
    n_s = round(duration_s)
    fill_min = np.full(n_s, np.iinfo(np.int64).max, dtype=np.int64)
    fill_max = np.full(n_s, np.iinfo(np.int64).min, dtype=np.int64)
    underruns = np.zeros(n_s, dtype=np.int64)
    skipped = np.zeros(n_s, dtype=np.int64)
    rss: list[tuple[float, float]] = [(0.0, rss_mb())]
    state = {"ints": None, "record": None, "lo": np.iinfo(np.int64).max,
             "hi": np.iinfo(np.int64).min}
    started = time.perf_counter()

    def on_tick(_now_ns: int, record: np.ndarray) -> None:
        if state["record"] is not record:
            state["record"], state["ints"] = record, record.view(np.int64)
        fill = int(state["ints"][L.S_FILL])
        if fill < state["lo"]:
            state["lo"] = fill
        if fill > state["hi"]:
            state["hi"] = fill

    def on_second(second: int) -> None:
        i = second - 1
        fill_min[i], fill_max[i] = state["lo"], state["hi"]
        state["lo"], state["hi"] = np.iinfo(np.int64).max, np.iinfo(np.int64).min
        ints = state["ints"]
        underruns[i], skipped[i] = ints[L.S_UNDERRUNS], ints[L.S_SKIPPED]
        if second % 60 == 0:
            rss.append((float(second), rss_mb()))
            wall = time.perf_counter() - started
            print(f"{key}: {second} s simulated, {wall:.0f} s wall, RSS {rss[-1][1]:.1f} MB, "
                  f"fill {fill_min[max(0, i - 59):i + 1].min()}.."
                  f"{fill_max[max(0, i - 59):i + 1].max()} in the last minute, underruns "
                  f"{underruns[i]}", flush=True)
            update_result(key, {"status": "running",
                                "reason": f"{second} of {n_s} s simulated when last written",
                                "configuration": configuration}, duration_s)

    update_result(key, {"status": "running", "reason": f"0 of {n_s} s simulated",
                        "configuration": configuration}, duration_s)
    result = run(scenario, tick_every=1000, on_tick=on_tick, on_second=on_second)
    wall_s = time.perf_counter() - started
    settled_from = int(np.ceil(result.model_start_s + SETTLE_AFTER_START_S))
    if not np.isfinite(result.model_start_s) or settled_from >= n_s:
        return {"status": "failed", "reason": "the model never started" if not
                np.isfinite(result.model_start_s) else "never settled",
                "configuration": configuration, "wall_s": wall_s}
    settled = slice(settled_from, n_s)
    t_rss = np.array([t for t, _ in rss])
    mb = np.array([m for _, m in rss])
    fit = t_rss >= 60.0  # from the first simulated minute on: loading the model is not a leak
    slope = float(np.polyfit(t_rss[fit] / 3600.0, mb[fit], 1)[0]) if fit.sum() >= 2 else \
        float("nan")
    base_underruns = int(underruns[settled_from - 1]) if settled_from else 0
    minute_min = [int(fill_min[max(settled_from, m):m + 60].min())
                  for m in range(0, n_s, 60) if m + 60 > settled_from]
    minute_max = [int(fill_max[max(settled_from, m):m + 60].max())
                  for m in range(0, n_s, 60) if m + 60 > settled_from]
    return {
        "status": "complete", "configuration": configuration,
        "model_start_s": result.model_start_s, "settled_from_s": float(settled_from),
        "fill_min_settled": int(fill_min[settled].min()),
        "fill_max_settled": int(fill_max[settled].max()),
        "fill_min_last_minute": int(fill_min[n_s - 60:].min()),
        "fill_max_last_minute": int(fill_max[n_s - 60:].max()),
        "fill_min_per_minute": minute_min, "fill_max_per_minute": minute_max,
        "underruns_after_settling": int(underruns[-1]) - base_underruns,
        "underruns_total": int(result.counters["underruns"]),
        "skipped_total": int(result.counters["skipped"]),
        "counters": result.counters, "fault": result.fault,
        "rss_first_mb": float(mb[0]), "rss_last_mb": float(mb[-1]), "rss_max_mb": float(mb.max()),
        "rss_slope_mb_per_h": slope, "rss_samples": [[t, m] for t, m in rss],
        "wall_s": wall_s, "speed": duration_s / wall_s}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=1800.0, help="simulated s per skew")
    parser.add_argument("--skews", type=float, nargs="*", default=[0.005, -0.005])
    args = parser.parse_args()
    failed = 0
    for skew in args.skews:
        key = skew_key(skew)
        try:
            entry = soak(skew, args.duration)
        except Exception as exc:  # the soak is reported as failed, with its reason
            entry = {"status": "failed", "reason": f"{type(exc).__name__}: {exc}",
                     "traceback": traceback.format_exc(),
                     "configuration": {"duration_s": args.duration, "clock_skew": skew}}
        failed += entry["status"] != "complete"
        update_result(key, entry, args.duration)
        print(f"{key}: {json.dumps({k: v for k, v in entry.items() if not isinstance(v, list)})}",
              flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
