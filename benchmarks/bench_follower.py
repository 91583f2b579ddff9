#!/usr/bin/env python3
"""The follower against the former default, side by side on one generated matrix, in
simulated time (deterministic: the algorithms' figures, not this machine's).

harness/follower_matrix.py's models livelier than the robot (14 cases), each played through
the real loop and mock Panda with over_limit_policy 'follow' (trajectory/follower.py) and
'pursue'. Per run and axis: the command's largest distance from the reference, the offline
optimum (analysis/offline_follower.py) within the follower's per-axis limits at the ready pose
and within the worst-direction norms per axis (the issue's yardstick), how far the measured
end effector went beyond the range the reference covered, the robot's fault, refused samples.
Writes benchmarks/results/follower.json.

Usage: python benchmarks/bench_follower.py
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from bench_common import machine_info, write_result

from exucobot_bridge.analysis.offline_follower import offline_optimum_m
from exucobot_bridge.harness.follower_matrix import (
    PUSH_AT_S,
    admissible,
    beyond_range_m,
    follow,
    generated_models,
)

CASES = 14
POLICIES = ("follow", "pursue")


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
        ]
    write_result("follower", {"machine": machine_info(), "summary": summary, "runs": rows,
                              "table": table,
                              "configuration": {"cases": CASES, "policies": POLICIES,
                                                "sample_rate_hz": 200, "run_s": 3.5}})
    return 0


if __name__ == "__main__":
    sys.exit(main())
