#!/usr/bin/env python3
"""Soak in simulated time: 30 min of the whole loop with a ±0.5 % sim↔robot clock skew.

Each skew runs `harness.system_sim.run` (mbs_sim's core on the skewed simulation-PC clock, the
real control loop and mock Panda at 1 kHz, the pendulum at rest: no push) for `--duration`
simulated seconds, keeping one row per simulated second (`tick_every=1000`) and none of the
samples sent (`keep_samples=False`: the memory measured is the system's). Every loop tick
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
import signal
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


class Stopped(Exception):
    """SIGTERM or SIGINT during a soak: it ends as incomplete, with what it reached."""


_STOP: list[str] = []  # the signal's name once one arrived


def _stop(signum: int, _frame: object) -> None:
    # only noted here: raised inside Exudyn's solver, an exception comes out as a SolverError;
    # on_second raises Stopped between two loop ticks
    _STOP.append(signal.Signals(signum).name)


def soak(skew: float, duration_s: float) -> dict[str, object]:
    key = skew_key(skew)
    scenario = Scenario(duration_s=duration_s, clock_skew=skew, push=None)
    configuration = {"duration_s": duration_s, "clock_skew": skew, "push": None,
                     "model": scenario.model,
                     "sample_rate_hz": scenario.session.sample_rate_hz,
                     "target_fill": scenario.loop.streamer.target_fill, "links": "ideal",
                     "tick_every": 1000, "settled": f"{SETTLE_AFTER_START_S} s after the "
                     "buffer first held a sample"}
    n_s = round(duration_s)
    fill_min = np.full(n_s, np.iinfo(np.int64).max, dtype=np.int64)
    fill_max = np.full(n_s, np.iinfo(np.int64).min, dtype=np.int64)
    underruns = np.zeros(n_s, dtype=np.int64)
    skipped = np.zeros(n_s, dtype=np.int64)
    rss: list[tuple[float, float, float]] = [(0.0, rss_mb(), 0.0)]  # simulated s, MB, wall s
    state: dict[str, object] = {"ints": None, "record": None, "lo": np.iinfo(np.int64).max,
                                "hi": np.iinfo(np.int64).min, "second": 0}
    started = time.perf_counter()

    def figures(upto_s: int) -> dict[str, object]:
        """Over the simulated seconds before `upto_s`: fill after settling, per minute too;
        underruns after settling; skipped; memory (first, last, max, slope after minute 1)."""
        out: dict[str, object] = {"simulated_s": upto_s,
                                  "wall_s": time.perf_counter() - started}
        held = np.flatnonzero(fill_max[:upto_s] > 0)
        t_rss = np.array([t for t, _, _ in rss])
        mb = np.array([m for _, m, _ in rss])
        fit = t_rss >= 60.0  # from the first simulated minute on: loading is not a leak
        out.update({
            "rss_first_mb": float(mb[0]), "rss_last_mb": float(mb[-1]),
            "rss_max_mb": float(mb.max()),
            "rss_slope_mb_per_h": float(np.polyfit(t_rss[fit] / 3600.0, mb[fit], 1)[0])
            if fit.sum() >= 2 else float("nan"),
            "rss_samples_s_mb_wall_s": [list(x) for x in rss],
            "skipped_total": int(skipped[upto_s - 1]) if upto_s else 0,
            "speed": upto_s / max(float(out["wall_s"]), 1e-9)})  # type: ignore[arg-type]
        if not len(held) or held[0] + SETTLE_AFTER_START_S >= upto_s:
            out["settled"] = False
            return out
        settled_from = int(held[0] + SETTLE_AFTER_START_S)
        settled = slice(settled_from, upto_s)
        out.update({
            "settled": True, "settled_from_s": float(settled_from),
            "fill_min_settled": int(fill_min[settled].min()),
            "fill_max_settled": int(fill_max[settled].max()),
            "fill_min_last_minute": int(fill_min[max(settled_from, upto_s - 60):upto_s].min()),
            "fill_max_last_minute": int(fill_max[max(settled_from, upto_s - 60):upto_s].max()),
            "fill_min_per_minute": [int(fill_min[max(settled_from, m):min(m + 60, upto_s)].min())
                                    for m in range(0, upto_s, 60) if m + 60 > settled_from],
            "fill_max_per_minute": [int(fill_max[max(settled_from, m):min(m + 60, upto_s)].max())
                                    for m in range(0, upto_s, 60) if m + 60 > settled_from],
            "underruns_after_settling": int(underruns[upto_s - 1] - underruns[settled_from - 1])})
        return out

    def on_tick(_now_ns: int, record: np.ndarray) -> None:
        if state["record"] is not record:
            state["record"], state["ints"] = record, record.view(np.int64)
        fill = int(state["ints"][L.S_FILL])  # type: ignore[index]
        if fill < state["lo"]:  # type: ignore[operator]
            state["lo"] = fill
        if fill > state["hi"]:  # type: ignore[operator]
            state["hi"] = fill

    def on_second(second: int) -> None:
        i = second - 1
        fill_min[i], fill_max[i] = state["lo"], state["hi"]
        state["lo"], state["hi"] = np.iinfo(np.int64).max, np.iinfo(np.int64).min
        ints = state["ints"]
        underruns[i], skipped[i] = ints[L.S_UNDERRUNS], ints[L.S_SKIPPED]  # type: ignore[index]
        state["second"] = second
        if _STOP:
            raise Stopped(_STOP[0])
        if second % 60 == 0:
            wall = time.perf_counter() - started
            rss.append((float(second), rss_mb(), wall))
            print(f"{key}: {second} s simulated, {wall:.0f} s wall, RSS {rss[-1][1]:.1f} MB, "
                  f"fill {fill_min[max(0, i - 59):i + 1].min()}.."
                  f"{fill_max[max(0, i - 59):i + 1].max()} in the last minute, underruns "
                  f"{underruns[i]}", flush=True)
            update_result(key, {"status": "running",
                                "reason": f"{second} of {n_s} s simulated when last written",
                                "configuration": configuration, "so_far": figures(second)},
                          duration_s)

    update_result(key, {"status": "running", "reason": f"0 of {n_s} s simulated",
                        "configuration": configuration}, duration_s)
    try:
        result = run(scenario, tick_every=1000, on_tick=on_tick, on_second=on_second,
                     keep_samples=False)
    except Stopped as why:
        reached = int(state["second"])  # type: ignore[call-overload]
        return {"status": "incomplete", "configuration": configuration,
                "reason": f"stopped by {why} at {reached} of {n_s} s simulated",
                "so_far": figures(reached)}
    rss.append((float(n_s), rss_mb(), time.perf_counter() - started))
    out = figures(n_s)
    if not out["settled"]:
        return {"status": "failed", "reason": "the buffer never held a sample for "
                f"{SETTLE_AFTER_START_S} s", "configuration": configuration, "so_far": out}
    return {"status": "complete", "configuration": configuration,
            "model_start_s": result.model_start_s, **out,
            "underruns_total": int(result.counters["underruns"]),
            "counters": result.counters, "fault": result.fault}


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=1800.0, help="simulated s per skew")
    parser.add_argument("--skews", type=float, nargs="*", default=[0.005, -0.005])
    args = parser.parse_args()
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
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
        if entry["status"] == "incomplete":  # stopped: the other skews are not run
            for rest in args.skews[args.skews.index(skew) + 1:]:
                update_result(skew_key(rest), {
                    "status": "failed", "reason": "not run: the soak was stopped before",
                    "configuration": {"duration_s": args.duration, "clock_skew": rest}},
                    args.duration)
            break
        print(f"{key}: {entry['status']}: "
              f"{json.dumps({k: v for k, v in entry.items() if not isinstance(v, dict)})}",
              flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
