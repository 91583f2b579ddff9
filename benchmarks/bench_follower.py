#!/usr/bin/env python3
"""The follower against the former default, side by side on one generated matrix, in
simulated time (deterministic: the algorithms' figures, not this machine's).

harness/follower_matrix.py's models livelier than the robot (14 cases), each played through
the real loop and mock Panda with over_limit_policy 'follow' (trajectory/follower.py) and
'pursue'. Per run and axis: the command's largest distance from the reference, the offline
optimum (analysis/offline_follower.py) within the follower's per-axis limits at the ready pose
and within the worst-direction norms per axis (the issue's yardstick), how far the measured
end effector went beyond the range the reference covered, the robot's fault, refused samples.
Then the closed loop (examples/door.py, the real mbs_sim core and Exudyn, pushes along y):
the end effector's largest and RMS distance from the model's path (the samples sent, delay
within 60 ms removed: analysis/model_path.py), how far beyond the range the door went, and
the farthest episode the bridge reports. Writes benchmarks/results/follower.json.

Usage: python benchmarks/bench_follower.py
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
from bench_common import machine_info, write_result

from exucobot_bridge.analysis.model_path import path_distance
from exucobot_bridge.analysis.offline_follower import offline_optimum_m
from exucobot_bridge.harness.follower_matrix import (
    PUSH_AT_S,
    admissible,
    beyond_range_m,
    follow,
    generated_models,
)
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.loop.loop_config import ScriptedPush

CASES = 14
POLICIES = ("follow", "pursue")
DOOR = str(Path(__file__).resolve().parents[1] / "examples" / "door.py")
DOOR_CASES = ((1.0, 4.0, 0.1), (2.0, 8.0, 0.1), (1.0, 3.0, 0.3), (1.0, 6.0, 0.1),
              (0.5, 4.0, 0.1))
"""(door mass kg, push N along y, push s)"""


def door(case: tuple[float, float, float, str]) -> dict[str, object]:
    mass, force, duration, policy = case
    scenario = Scenario(duration_s=8.0, model=DOOR, model_params={"mass_kg": mass},
                        push=ScriptedPush((0.0, force, 0.0), 0.5, duration))
    streamer = replace(scenario.loop.streamer, over_limit_policy=policy)
    r = run(replace(scenario, loop=replace(scenario.loop, streamer=streamer)))
    d = path_distance(r.t_s, r.measured_base_m, r.sample_sent_s, r.sample_position_base_m,
                      max_delay_s=0.06)
    stats = r.streamer_stats
    return {"case": f"door {mass} kg, {force} N for {duration} s", "policy": policy,
            "fault": r.fault, "rejected": r.counters["rejected"],
            "largest_from_path_mm": d.largest_m * 1e3, "rms_from_path_mm": d.rms_m * 1e3,
            "delay_ms": d.delay_s * 1e3, "beyond_range_mm": d.beyond_range_m * 1e3,
            "reported_farthest_mm": (stats.farthest_off_reference_m * 1e3
                                     if stats is not None else float("nan"))}


def one(case: tuple[int, str]) -> dict[str, object]:
    index, policy = case
    model = [m for m in generated_models(CASES * 2) if admissible(m)][index]
    run = follow(model, policy)
    on = run.t_s > PUSH_AT_S - 0.1
    ref, cmd = run.reference_m[on], run.commanded_m[on]
    axes = []
    # the yardstick is the same for both policies: the follower's limits of the 'follow' run
    box = follow(model, "follow") if policy != "follow" else run
    for i in range(3):
        axes.append({
            "worst_mm": float(np.abs(cmd[:, i] - ref[:, i]).max() * 1e3),
            "optimum_box_mm": offline_optimum_m(ref[:, i], 1e-3, box.velocity_limits_m_s[i],
                                                box.acceleration_limits_m_s2[i]) * 1e3,
            "optimum_worst_direction_mm": offline_optimum_m(
                ref[:, i], 1e-3, box.worst_velocity_m_s, box.worst_acceleration_m_s2) * 1e3,
        })
    beyond = beyond_range_m(run)
    return {"case": index, "policy": policy, "model": repr(model), "fault": run.fault,
            "rejected": run.rejected, "axes": axes,
            "beyond_range_mm": max(beyond) * 1e3,
            "worst_over_optimum_box": max(
                a["worst_mm"] / max(a["optimum_box_mm"], 1.0) for a in axes),
            "within_1_3x_plus_3mm_of_box_optimum": all(
                a["worst_mm"] <= 1.3 * a["optimum_box_mm"] + 3.0 for a in axes)}


def main() -> int:
    cases = [(i, p) for i in range(CASES) for p in POLICIES]
    with ProcessPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(one, cases))
        doors = list(pool.map(door, [(*c, p) for c in DOOR_CASES for p in POLICIES]))
    summary = {}
    for policy in POLICIES:
        mine = [r for r in rows if r["policy"] == policy]
        summary[policy] = {
            "runs": len(mine),
            "robot_errors": sum(1 for r in mine if r["fault"]),
            "refused_samples": sum(int(r["rejected"]) for r in mine),  # type: ignore[call-overload]
            "largest_beyond_range_mm": max(float(r["beyond_range_mm"]) for r in mine),  # type: ignore[arg-type]
            "runs_beyond_range_over_3mm": sum(1 for r in mine if float(r["beyond_range_mm"]) > 3.0),  # type: ignore[arg-type]
            "runs_within_1_3x_plus_3mm_of_optimum": sum(
                1 for r in mine if r["within_1_3x_plus_3mm_of_box_optimum"]),
            "largest_worst_over_optimum": max(float(r["worst_over_optimum_box"]) for r in mine),  # type: ignore[arg-type]
        }
        mine_doors = [r for r in doors if r["policy"] == policy]
        summary[policy]["door_largest_beyond_range_mm"] = max(
            float(r["beyond_range_mm"]) for r in mine_doors)  # type: ignore[arg-type]
        summary[policy]["door_rms_from_path_mm"] = [
            round(float(r["rms_from_path_mm"]), 1) for r in mine_doors]  # type: ignore[arg-type]
        summary[policy]["door_reported_over_measured"] = [
            round(float(r["reported_farthest_mm"]) / max(float(r["largest_from_path_mm"]), 1e-9),
                  2) for r in mine_doors]  # type: ignore[arg-type]
        print(policy, summary[policy])
    table = []
    for policy in POLICIES:
        m = summary[policy]
        table += [
            (f"{policy}: runs within 1.3 × the offline optimum + 3 mm on every axis",
             f"{m['runs_within_1_3x_plus_3mm_of_optimum']} of {m['runs']}", "all"),
            (f"{policy}: worst distance / offline optimum (largest over the runs)",
             f"{m['largest_worst_over_optimum']:.1f}", "≤ 1.3 (+ 3 mm)"),
            (f"{policy}: farthest beyond the reference's range (measured EE)",
             f"{m['largest_beyond_range_mm']:.1f} mm", "≤ 3 mm"),
            (f"{policy}: robot errors / refused samples",
             f"{m['robot_errors']} / {m['refused_samples']}", "0 / 0"),
            (f"{policy}: door (closed loop, 5 pushes): farthest beyond the door's range",
             f"{m['door_largest_beyond_range_mm']:.1f} mm", "≤ 3 mm"),
            (f"{policy}: door: RMS from the model's path per push",
             " / ".join(f"{x:.1f}" for x in m["door_rms_from_path_mm"]) + " mm", ""),
            (f"{policy}: door: reported farthest / measured largest per push",
             " / ".join(f"{x:.2f}" for x in m["door_reported_over_measured"]), "1 ± 0.25"),
        ]
    write_result("follower", {"machine": machine_info(), "summary": summary, "runs": rows,
                              "door_runs": doors,
                              "table": table,
                              "configuration": {"cases": CASES, "policies": POLICIES,
                                                "sample_rate_hz": 200, "run_s": 3.5}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
