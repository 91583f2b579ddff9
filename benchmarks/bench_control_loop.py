#!/usr/bin/env python3
"""Per-tick cost of the whole 1 kHz control loop in-process (no pacing): ring → Streamer →
mock Panda step → inertia compensation → state slot, with 200 Hz reference samples of a
sinusoid; the mock Panda's step alone (the part a real robot does not spend in Python); and
what a stall costs the mock to catch up (`miss_periods`: the missed periods simulated with the
last command held, robot time = elapsed time). Writes benchmarks/results/control_loop_tick.json.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels, regions
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

sys.path.insert(0, str(Path(__file__).parent))
from bench_common import machine_info, write_result

TICKS = 20_000


def stats_us(samples_s: list[float]) -> dict[str, float]:
    a = np.array(samples_s) * 1e6
    return {"n": len(a), "median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)),
            "p999_us": float(np.percentile(a, 99.9)), "max_us": float(a.max())}


def main() -> int:
    config = LoopConfig(realtime=False)
    channels = LoopChannels(memoryview(bytearray(regions().total)))
    backend = MockPanda(config.mock)
    loop = ControlLoop(config, backend, channels)
    p0 = loop.state.position_base_m.copy()
    tick_s, step_s = [], []
    original_step = backend.step

    def timed_step(twist):
        t = time.perf_counter()
        try:
            return original_step(twist)
        finally:
            step_s.append(time.perf_counter() - t)

    backend.step = timed_step  # type: ignore[method-assign]
    seq = 0
    for k in range(TICKS):
        if k % 5 == 0:  # 200 Hz samples of a 0.05 m, 0.5 Hz sinusoid along x
            seq += 1
            t = seq * 0.005
            w = 2 * math.pi * 0.5
            channels.ring.push(ReferenceSample.from_arrays(
                seq, t, 0.005, 0, p0 + np.array([0.05 * math.sin(w * t), 0, 0]),
                [0.05 * w * math.cos(w * t), 0, 0], [-0.05 * w * w * math.sin(w * t), 0, 0]))
        t0 = time.perf_counter()
        loop.tick()
        tick_s.append(time.perf_counter() - t0)
    skip = 1000
    total = stats_us(tick_s[skip:])
    mock = stats_us(step_s[skip:])
    own = stats_us([a - b for a, b in zip(tick_s[skip:], step_s[skip:], strict=True)])
    backend.step = original_step  # type: ignore[method-assign]
    missed = []  # a 100 ms stall, caught up: 100 periods with the last command held
    for _ in range(20):
        t0 = time.perf_counter()
        backend.miss_periods(100)
        missed.append((time.perf_counter() - t0) / 100)
        for _ in range(50):
            loop.tick()
    print(f"control loop tick: median {total['median_us']:.1f} us, p99 {total['p99_us']:.1f} us;"
          f" without the mock's step: median {own['median_us']:.1f} us, p99 "
          f"{own['p99_us']:.1f} us; errors {loop.state.error}")
    write_result("control_loop_tick", {
        "description": __doc__.strip().splitlines()[0],
        "configuration": {"ticks": TICKS, "skipped": skip, "samples": "200 Hz",
                          "loop": "LoopConfig(realtime=False) defaults, mock Panda"},
        "machine": machine_info(),
        "results": {"tick_total": total, "mock_step": mock, "tick_without_mock_step": own,
                    "mock_missed_period": {
                        **stats_us(missed),
                        "how": "MockPanda.miss_periods(100) x 20 (between 50 loop ticks), "
                               "time per missed period"},
                    "success_rate_after": loop.state.control_command_success_rate,
                    "robot_error": loop.state.error or ""}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
