"""Per-tick cost of the consumer side of the trajectory core (not a test; writes a JSON file).

Measures, in µs of wall time (time.perf_counter_ns) on this machine:
- consumer tick: pop pending samples from the SampleRing, `Streamer.offer`, `Streamer.tick`
  (buffer + interpolation + guard), for a 30 Hz and a 300 Hz jittered sinusoid stream;
- the same plus the Pinocchio joint check of the commanded twist, if
  `exucobot_bridge.kinematics` provides `PandaKinematics.check_cartesian_velocity`;
- Ruckig catch-up planning (`RuckigPlanner.catch_up`) on random states.

Usage: python benchmarks/bench_trajectory.py [--ticks N] [--out PATH]
"""

from __future__ import annotations

import argparse
import datetime
import gc
import json
import math
import platform
import random
import sys
import time
from pathlib import Path

import numpy as np

from exucobot_bridge.trajectory.delay_policy import RuckigPlanner
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.sample_ring import SampleRing
from exucobot_bridge.trajectory.streamer import Streamer, StreamerConfig

CENTER_BASE_M = (0.4, 0.0, 0.4)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _summary(samples_ns: list[int]) -> dict[str, float]:
    us = np.asarray(samples_ns, dtype=float) / 1000.0
    return {
        "n": int(us.size),
        "median_us": round(float(np.median(us)), 2),
        "p99_us": round(float(np.percentile(us, 99)), 2),
        "max_us": round(float(us.max()), 2),
    }


def _sample(k: int, period_s: float) -> ReferenceSample:
    w, a = 2 * math.pi * 1.0, 0.1
    t = k * period_s
    s, c = math.sin(w * t), math.cos(w * t)
    return ReferenceSample(
        k, t, period_s, 0, (0.4 + a * s, 0.0, 0.4), (a * w * c, 0.0, 0.0), (-a * w * w * s, 0, 0)
    )


def _find_joint_check():
    try:
        from exucobot_bridge import kinematics
    except ImportError:
        return None, "exucobot_bridge.kinematics not importable"
    cls = getattr(kinematics, "PandaKinematics", None)
    where = "exucobot_bridge.kinematics.PandaKinematics"
    if cls is None:
        try:
            from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics as cls
        except ImportError as exc:
            return None, f"no PandaKinematics: {exc}"
        where = "exucobot_bridge.kinematics.panda_kinematics.PandaKinematics"
    if not hasattr(cls, "check_cartesian_velocity"):
        return None, f"{where} has no check_cartesian_velocity"
    try:
        return cls(), where
    except Exception as exc:  # a missing URDF etc.: record it rather than fail
        return None, f"{where}() failed: {exc}"


def bench_ticks(rate_hz: float, n_ticks: int, kinematics=None) -> dict[str, float]:
    period = 1.0 / rate_hz
    ring = SampleRing(bytearray(SampleRing.nbytes(64)), 64)
    streamer = Streamer(StreamerConfig(), PANDA, CENTER_BASE_M)
    rng = random.Random(0)
    q = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])
    k, next_ns = 1, 0
    times: list[int] = []
    clock = time.perf_counter_ns
    for i in range(n_ticks):
        now = i * 1_000_000
        while next_ns <= now:  # producer side, not timed
            ring.push(_sample(k, period))
            k += 1
            next_ns = round(k * period * 1e9 + rng.uniform(0, 5e6))
        t0 = clock()
        while (sample := ring.pop()) is not None:
            streamer.offer(sample, now)
        out = streamer.tick(now)
        if kinematics is not None:
            kinematics.check_cartesian_velocity(q, out.twist_base)
        times.append(clock() - t0)
    result = _summary(times[1000:])  # skip start-up
    result["clamps"] = streamer.stats.clamps
    result["underruns"] = streamer.stats.underruns
    return result


def bench_catch_up(n: int) -> dict[str, float]:
    planner = RuckigPlanner(PANDA)
    rng = random.Random(0)
    times = []
    for _ in range(n):
        current = [0.4 + rng.uniform(-0.05, 0.05) for _ in range(3)]
        current += [rng.uniform(-0.5, 0.5) for _ in range(3)] + [
            rng.uniform(-3, 3) for _ in range(3)
        ]
        target = [0.4 + rng.uniform(-0.05, 0.05) for _ in range(3)]
        target += [rng.uniform(-0.5, 0.5) for _ in range(3)] + [
            rng.uniform(-3, 3) for _ in range(3)
        ]
        t0 = time.perf_counter_ns()
        planner.catch_up(current, target, rng.uniform(0.0, 0.033))
        times.append(time.perf_counter_ns() - t0)
    result = _summary(times)
    result["failures"] = planner.failures
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=30000)
    parser.add_argument(
        "--out", type=Path, default=Path(__file__).parent / "results" / "trajectory_tick.json"
    )
    args = parser.parse_args()
    gc.collect()
    kinematics, kinematics_source = _find_joint_check()
    results = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {
            "platform": platform.platform(),
            "cpu_model": _cpu_model(),
            "python": sys.version.split()[0],
            "implementation": platform.python_implementation(),
        },
        "configuration": {
            "streamer": "StreamerConfig() defaults (target_fill 3, catch_up, quintic, 1 ms)",
            "profile": PANDA.name,
            "reference": "0.1 m, 1 Hz sinusoid; arrival jitter uniform 0-5 ms",
            "ticks": args.ticks,
            "timed": "ring pops + Streamer.offer + Streamer.tick per 1 ms tick; first 1000 "
            "ticks skipped; gc enabled; shared 2-core machine, not isolated",
        },
        "consumer_tick_30hz": bench_ticks(30.0, args.ticks),
        "consumer_tick_300hz": bench_ticks(300.0, args.ticks),
        "ruckig_catch_up_planning": bench_catch_up(2000),
    }
    if kinematics is None:
        results["consumer_tick_30hz_with_joint_check"] = {"not_measured": kinematics_source}
    else:
        entry = bench_ticks(30.0, args.ticks, kinematics)
        entry["joint_check"] = f"{kinematics_source}.check_cartesian_velocity(q, twist)"
        results["consumer_tick_30hz_with_joint_check"] = entry
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
