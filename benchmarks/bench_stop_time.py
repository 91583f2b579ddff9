#!/usr/bin/env python3
"""Stop time after a stall of the references, from 0.1, 0.3 and 0.5 m/s (issue 13's
benchmark), in robot time: the real control loop and mock Panda stepped tick by tick
(`harness/stall_stop.py`, the scenario test/robot/test_stop_time_in_loop.py asserts), along
the base axes and three diagonals around the ready pose. Deterministic: the figures are the
algorithm's, not this machine's. Each stop: ms from the last sample's due time to rest (the
buffer's playout and the streamer's hold included), the braking the joint limits allowed, and
whether it ended within the robot's limits (the mock judges every joint). Writes
benchmarks/results/stop_time.json.

Usage: python benchmarks/bench_stop_time.py
"""

from __future__ import annotations

import sys

import numpy as np
from bench_common import machine_info, write_result

from exucobot_bridge.harness.stall_stop import (
    DIRECTIONS_BASE,
    SAMPLE_PERIOD_S,
    TARGET_FILL,
    stall_stop,
)
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

SPEEDS_M_S = (0.1, 0.3, 0.5)
GOAL_MS = 200.0


def main() -> int:
    stops: dict[str, dict[str, object]] = {}
    failed: list[str] = []
    for speed in SPEEDS_M_S:
        for name, direction in DIRECTIONS_BASE.items():
            stop = stall_stop(speed, direction)
            key = f"{speed} m/s {name}"
            stops[key] = {"speed_m_s": speed, "direction": name, "rest_ms": stop.rest_ms,
                          "bound_ms": stop.bound_ms, "budget_m_s2": stop.budget_m_s2,
                          "planned_m_s2": stop.planned_m_s2, "error": stop.error,
                          "coasted": stop.coasted}
            if stop.error is not None or stop.coasted:
                failed.append(f"{key}: {stop.error or 'moved again after rest'}")
            print(f"{key}: at rest {stop.rest_ms:.0f} ms (bound {stop.bound_ms:.0f} ms), "
                  f"braking {stop.planned_m_s2:.2f} m/s²"
                  + (f", FAILED: {stop.error or 'coasted'}" if key in failed[-1:] else ""))
    hold_ms = StreamerConfig().hold_timeout_s * 1e3
    table = []
    for speed in SPEEDS_M_S:
        rows = [s for s in stops.values() if s["speed_m_s"] == speed
                and s["error"] is None and not s["coasted"]]
        if not rows:
            table.append([f"stop from {speed} m/s", "failed: no stop ended at rest within "
                          "limits", f"≤ {GOAL_MS:.0f} ms"])
            continue
        rest = np.array([float(str(s["rest_ms"])) for s in rows])
        worst = rows[int(np.argmax(rest))]
        within = int(np.sum(rest <= GOAL_MS))
        braking = np.array([float(str(s["planned_m_s2"])) for s in rows])
        table.append([
            f"stop from {speed} m/s over {len(DIRECTIONS_BASE)} directions: min / median / max "
            "(worst direction); within 200 ms",
            f"{rest.min():.0f} / {np.median(rest):.0f} / {rest.max():.0f} ms "
            f"({worst['direction']}); {within} of {len(rows)}",
            f"≤ {GOAL_MS:.0f} ms from any speed"])
        table.append([f"braking from {speed} m/s: min / median / max",
                      f"{braking.min():.2f} / {np.median(braking):.2f} / {braking.max():.2f} "
                      "m/s²", "the joint limits at the configuration"])
    table.append(["of which playout + hold (every stop)",
                  f"{TARGET_FILL * SAMPLE_PERIOD_S * 1e3:.0f} + {hold_ms:.0f} ms",
                  "target_fill 4 of 5 ms samples; hold_timeout_s"])
    if failed:
        table.append(["stops that failed", "; ".join(failed), "none"])
    write_result("stop_time", {
        "machine": machine_info(),
        "configuration": {"clock": "robot time (deterministic)", "target_fill": TARGET_FILL,
                          "sample_period_s": SAMPLE_PERIOD_S, "hold_timeout_s": hold_ms / 1e3,
                          "stop_joint_margin": LoopConfig.stop_joint_margin,
                          "speeds_m_s": list(SPEEDS_M_S),
                          "directions_base": {k: list(v) for k, v in DIRECTIONS_BASE.items()}},
        "stops": stops, "table": table})
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
