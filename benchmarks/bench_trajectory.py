"""Per-tick cost of the consumer side of the trajectory core (not a test; writes a JSON file).

Measures, in µs of wall time (time.perf_counter_ns) on this machine:
- consumer tick: pop pending samples from the SampleRing, `Streamer.offer`, `Streamer.tick`
  (buffer + interpolation + guard), for a 30 Hz and a 300 Hz jittered sinusoid stream;
- the same plus the Pinocchio joint check of the commanded twist, if
  `exucobot_bridge.kinematics` provides `PandaKinematics.check_cartesian_velocity`;
- Ruckig catch-up planning (`RuckigPlanner.catch_up`) on random states;
- lag recovery, in robot time (deterministic): after a 100 ms loop stall, a 100 ms producer
  stall (underrun, then a burst), a burst of 60 / 150 ms of early samples and a start on a
  moving reference, how long until the playout delay is back within one sample period of the
  nominal one and the commanded position within 0.5 mm of the reference; clamps, skips, the
  envelope peaks, and the tick cost during those runs (wall time).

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
from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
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


ENVELOPE = {"translation_velocity_m_s": 0.5, "translation_acceleration_m_s2": 1.5,
            "translation_jerk_m_s3": 750.0}  # LoopConfig's joint-safe envelope


def _swing_sample(k: int, period_s: float, phase: float, amplitude_m: float) -> ReferenceSample:
    """x: pendulum-like swing at 0.7 Hz; y: 20 mm/s drift that tells the played sim time."""
    w, t = 2 * math.pi * 0.7, k * period_s
    s, c = math.sin(w * t + phase), math.cos(w * t + phase)
    return ReferenceSample(
        k, t, period_s, 0,
        (0.4 + amplitude_m * (s - math.sin(phase)), 0.02 * t, 0.4),
        (amplitude_m * w * c, 0.02, 0.0), (-amplitude_m * w * w * s, 0.0, 0.0))  # fmt: skip


def _lag_run(name: str, ticks_ms: list[int], arrival_ms, after_s: float, phase: float = 1.0,
             amplitude_m: float = 0.033) -> dict[str, object]:
    import dataclasses

    period = 0.005
    profile = dataclasses.replace(PANDA, **ENVELOPE)
    streamer = Streamer(StreamerConfig(target_fill=4), profile, (0.4, 0.0, 0.4))
    samples = [(arrival_ms(k) * 1_000_000, _swing_sample(k, period, phase, amplitude_m))
               for k in range(1, 1000)]  # fmt: skip
    samples.sort(key=lambda a: a[0])
    j, newest = 0, 0.0
    bare = [0.0] * 12
    t, delays, errors, twists, cost = [], [], [], [], []
    for ms in ticks_ms:
        now = ms * 1_000_000
        t0 = time.perf_counter_ns()
        while j < len(samples) and samples[j][0] <= now:
            streamer.offer(samples[j][1], now)
            newest = max(newest, samples[j][1].sim_time_s)
            j += 1
        out = streamer.tick(now)
        cost.append(time.perf_counter_ns() - t0)
        streamer._segment.evaluate_into(streamer._segment_t_s, bare)  # without the blend
        t.append(ms * 1e-3)
        delays.append(newest - bare[1] / 0.02)
        errors.append(math.dist(out.commanded_position_base_m, bare[0:3]))
        twists.append(out.twist_base.copy())
    ta, da, ea = np.array(t), np.array(delays), np.array(errors)
    nominal = 3.5 * period if after_s < 0.5 else float(
        np.median(da[(ta > after_s - 1.0) & (ta < after_s - 0.05)]))
    playing = ta >= after_s + (0.025 if after_s < 0.5 else 0.0)
    late = np.flatnonzero(playing & (np.abs(da - nominal) > period))
    off = np.flatnonzero((ta >= after_s) & (ea > 0.5e-3))
    stats = streamer.stats
    peaks = backward_euler_peaks(np.array(twists))
    return {
        "scenario": name,
        "nominal_delay_ms": round(nominal * 1e3, 2),
        "peak_delay_ms": round(float(da[playing].max()) * 1e3, 1),
        "delay_recovered_after_ms": round(float(ta[late[-1]] - after_s) * 1e3, 1)
        if len(late) else 0.0,
        "position_rejoined_after_ms": round(float(ta[off[-1]] - after_s) * 1e3, 1)
        if len(off) else 0.0,
        "inside_envelope": within_limits(peaks, profile),
        "peak_acceleration_m_s2": round(peaks["translation_acceleration"], 3),
        "peak_jerk_m_s3": round(peaks["translation_jerk"], 1),
        "clamps": stats.clamps, "skipped": stats.skipped, "underruns": stats.underruns,
        "dropped_overflow": stats.dropped_overflow, "blends": stats.catch_ups,
        "tick": _summary(cost),
    }


def bench_lag_recovery() -> list[dict[str, object]]:
    every = list(range(0, 4000))
    return [
        _lag_run("loop stall 100 ms at 2.0 s (robot time = elapsed time)",
                 [m for m in every if not 2000 <= m < 2100], lambda k: 5 * k, 2.1),
        _lag_run("producer stall 100 ms at 2.0 s, then the burst",
                 every, lambda k: max(5 * k, 2100) if 400 <= k < 420 else 5 * k, 2.1),
        _lag_run("60 ms of early samples at once at 1.995 s (12 samples)",
                 every, lambda k: max(5 * k - 60, 1995) if k >= 400 else 5 * k, 1.995),
        _lag_run("150 ms of early samples at once at 1.995 s (30 samples, capacity 16)",
                 every, lambda k: max(5 * k - 150, 1995) if k >= 400 else 5 * k, 1.995),
        _lag_run("start on a moving reference (0.145 m/s, 33 mm swing)",
                 every, lambda k: 5 * k, 0.0, phase=0.0),
        _lag_run("start on a moving reference (0.22 m/s, 50 mm swing)",
                 every, lambda k: 5 * k, 0.0, phase=0.0, amplitude_m=0.05),
    ]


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
            "streamer": "StreamerConfig() defaults (target_fill 3, catch_up, quintic, 1 ms, "
            "skip_window_s 0.1, blend_fraction 0.5)",
            "profile": PANDA.name,
            "reference": "0.1 m, 1 Hz sinusoid; arrival jitter uniform 0-5 ms",
            "ticks": args.ticks,
            "timed": "ring pops + Streamer.offer + Streamer.tick per 1 ms tick; first 1000 "
            "ticks skipped; gc enabled; shared 2-core machine, not isolated",
        },
        "consumer_tick_30hz": bench_ticks(30.0, args.ticks),
        "consumer_tick_300hz": bench_ticks(300.0, args.ticks),
        "ruckig_catch_up_planning": bench_catch_up(2000),
        "lag_recovery": {
            "configuration": "200 Hz samples, target_fill 4, capacity 16, catch_up, the "
            "envelope 0.5 m/s, 1.5 m/s², 750 m/s³; robot time, 1 ms ticks; delay = newest "
            "arrived sim time - played sim time; recovered = back within one sample period "
            "(5 ms) of the undisturbed delay for good; rejoined = commanded position within "
            "0.5 mm of the reference for good",
            "scenarios": bench_lag_recovery(),
        },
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
