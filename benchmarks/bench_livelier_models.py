#!/usr/bin/env python3
"""Issue 13's matrix of models livelier than the robot, in simulated time (deterministic: the
algorithm's figures, not this machine's): the light pendulum, the 10-link chain and the stiff
spring under 5, 10 and 20 N pushes of 0.3 s along x, y and z (4 s each, `harness/system_sim`:
the real control loop and mock Panda, which judges every joint as the robot does), and slow
references straight along ±x, y, ±z from the ready pose at 0.2 and 0.5 m/s (3.5 s, robot
time). Per run: the robot's fault (none wanted), samples refused by reason, clamped ticks, the
farthest the robot was from the reference. Writes benchmarks/results/livelier_models.json.

Usage: python benchmarks/bench_livelier_models.py
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from bench_common import machine_info, write_result

from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig, ScriptedPush
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

STIFF_SPRING = {"mass_kg": 1.0, "stiffness_x_n_m": 200.0, "stiffness_y_n_m": 200.0,
                "stiffness_z_n_m": 200.0, "damping_x_ns_m": 2.0, "damping_y_ns_m": 2.0,
                "damping_z_ns_m": 2.0}
MODELS = {"light pendulum": ("pendulum", {"tip_mass_kg": 1.0, "damping_nms_rad": 0.2}),
          "10-link chain": ("chain", {}), "stiff spring": ("mass_spring_damper", STIFF_SPRING)}
FORCES_N = (5.0, 10.0, 20.0)
DIRECTIONS = {"+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
              "up": (0.0, 0.0, 1.0), "down": (0.0, 0.0, -1.0)}
SPEEDS_M_S = (0.2, 0.5)


def push_case(case: tuple[str, float, int]) -> dict[str, object]:
    name, force_n, axis = case
    model, params = MODELS[name]
    force = [0.0, 0.0, 0.0]
    force[axis] = force_n
    r = run(Scenario(duration_s=4.0, model=model, model_params=params,
                     push=ScriptedPush((force[0], force[1], force[2]), 0.5, 0.3)))
    offset = np.linalg.norm(r.reference_base_m - r.measured_base_m, axis=1)
    stats = r.streamer_stats
    return {"case": f"{name}, {force_n:.0f} N along {'xyz'[axis]}", "fault": r.fault,
            "refused": dict(stats.rejected_by_reason) if stats is not None else {},
            "clamps": r.counters["clamps"], "farthest_mm": float(offset.max() * 1e3)}


def reference_case(case: tuple[str, float]) -> dict[str, object]:
    name, speed = case
    config = LoopConfig(backend="mock", realtime=False, streamer=StreamerConfig(target_fill=4),
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    u = np.array(DIRECTIONS[name])
    ramp_s, ticks = 0.5, 3500
    for tick in range(ticks + 1000):
        if tick % 5 == 0 and tick < ticks:  # 200 Hz: a cosine ramp, then cruise
            t = (tick + 5) * 1e-3
            if t < ramp_s:
                s = speed * (t - ramp_s / math.pi * math.sin(math.pi * t / ramp_s)) / 2
                v = speed * (1.0 - math.cos(math.pi * t / ramp_s)) / 2
            else:
                s, v = speed * (ramp_s / 2 + t - ramp_s), speed
            channels.ring.push(ReferenceSample.from_arrays(tick // 5 + 1, t, 0.005, 0,
                                                           p0 + u * s, u * v, np.zeros(3)))
        loop.tick()
        if loop.state.error is not None:
            break
    moved = loop.state.position_base_m - p0
    return {"case": f"reference {name} at {speed} m/s", "fault":
            "" if loop.state.error is None else channels.read_text()["last_error"],
            "refused": dict(loop.streamer.stats.rejected_by_reason),
            "moved_mm": float(moved @ u * 1e3)}


def main() -> int:
    pushes = [(name, f, axis) for name in MODELS for f in FORCES_N for axis in range(3)]
    references = [(name, speed) for name in DIRECTIONS for speed in SPEEDS_M_S]
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(push_case, pushes)) + list(pool.map(reference_case, references))
    faults = [r for r in runs if r["fault"]]
    for r in runs:
        print(f"{r['case']}: fault {r['fault'] or 'none'}; refused {r['refused'] or 'none'}")
    refused_limits = sum(int(r["refused"].get("EXCEEDS_LIMITS", 0))  # type: ignore[union-attr]
                         for r in runs)
    table = [
        ["livelier models and slow references: runs with a robot error",
         f"{len(faults)} of {len(runs)}"
         + (": " + "; ".join(f"{r['case']}: {r['fault']}" for r in faults) if faults else ""),
         "0"],
        ["samples refused beyond admission_factor × the robot's limits, all runs",
         str(refused_limits), ""],
    ]
    write_result("livelier_models", {
        "machine": machine_info(),
        "configuration": {"clock": "simulated (deterministic)", "push_s": 0.3,
                          "forces_n": list(FORCES_N), "models": {k: v[0] for k, v in
                                                                 MODELS.items()},
                          "reference_speeds_m_s": list(SPEEDS_M_S),
                          "admission_factor": StreamerConfig().admission_factor},
        "runs": runs, "table": table})
    return 1 if faults else 0


if __name__ == "__main__":
    sys.exit(main())
