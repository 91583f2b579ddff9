#!/usr/bin/env python3
"""Replay-repeat benchmark: the bundled push replayed into the mock loop N times; how far apart
the end effector (and the simulated reference) moved, compared from the motion's onset like the
replay-twice test, and how much of the push's impulse the mock felt.

Two configurations: mbs_sim's deadband calibrated in every run (the thesis, the default) and
one fixed deadband (`effort.deadband_threshold`, what the test uses). Writes
benchmarks/results/replay_repeat.json.
"""

from __future__ import annotations

import argparse
import itertools
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failed_sessions_note, failure_reason, machine_info, write_result  # noqa: E402

from exucobot_bridge.analysis.replay_comparison import onset_s, replay_difference  # noqa: E402
from exucobot_bridge.harness.session import SessionSpec, header_s, run_session  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402

PUSH = ROOT / "exucobot_bridge" / "data" / "user_push.mcap"
COMPARED_S = 3.5
REPLAYED = 695  # wrenches in the bundled push
FIXED = ("-p", "effort.deadband_threshold:=[1.1, 1.1, 1.1, 0.17, 0.17, 0.17]")


def one_run(run_dir: Path, sim_args: tuple[str, ...]) -> dict[str, object]:
    """One replayed session's series and counts, or {"failed": reason} if the session raised
    (missed its start, a node exited), left no data or its analysis failed."""
    spec = SessionSpec(duration_s=6.0, push_duration_s=0.0, replay_file=PUSH,
                       replay_delay_s=0.5, sim_args=sim_args)
    try:
        r = run_session(spec, run_dir)
    except Exception as exc:  # SessionStartMissed, NodeExited, a timeout: a failed session
        return {"failed": failure_reason(exc)}
    missing = [t for t in ("/franka/user_wrench", "/franka/ee_pose", "/exucobot/reference",
                           "/franka/external_wrench", "/franka/status")
               if not r.observer.get(t)]
    if missing:
        return {"failed": f"no data: nothing received on {', '.join(missing)}"}
    try:
        out = analyse(r)
    except Exception as exc:
        return {"failed": f"analysis failed: {failure_reason(exc)}"}
    for t_key, p_key, what in (("ee_t_s", "ee_xy_m", "EE"), ("ref_t_s", "ref_xy_m", "reference")):
        t = np.asarray(out[t_key])
        try:  # what replay_difference compares: an onset, and the span after it
            onset = onset_s(t, np.asarray(out[p_key]).reshape(len(t), -1)[:, 0])
        except ValueError as exc:
            out["failed"] = f"nothing to compare: {what}: {exc}"
            return out
        if t[-1] < onset + COMPARED_S:
            out["failed"] = (f"incomplete: the {what} ends {t[-1] - onset:.2f} s after its onset "
                             f"(compared over {COMPARED_S} s)")
            return out
    got = out["user_wrenches_received"]
    if got is not None and got < REPLAYED:  # type: ignore[operator]
        out["failed"] = f"incomplete: the bridge received {got} of {REPLAYED} user wrenches"
    return out


def analyse(r) -> dict[str, object]:
    wrenches = r.observer.get("/franka/user_wrench")
    t0 = header_s(wrenches[0].msg)
    poses = r.observer.get("/franka/ee_pose")
    refs = r.observer.get("/exucobot/reference")
    felt = r.observer.get("/franka/external_wrench")  # stamped with the loop's tick
    sent_t = np.array([header_s(m.msg) for m in wrenches]) - t0
    sent_fx = np.array([m.msg.wrench.force.x for m in wrenches])
    felt_t = np.array([header_s(m.msg) for m in felt]) - t0
    felt_fx = np.array([m.msg.wrench.force.x for m in felt])
    rest = np.median(felt_fx[(felt_t > -0.5) & (felt_t < 0.5)])
    window = (felt_t > 0.5) & (felt_t < 2.5)
    status = r.observer.get("/franka/status")[-1].msg
    late = re.search(r"user wrenches: (\d+) received, (\d+) after they were due .*worst "
                     r"([0-9.]+) ms late", r.bridge.log())
    replay_timing = re.search(r"timing error p50 ([0-9.]+) ms, p99 ([0-9.]+) ms, max ([0-9.]+)",
                              r.replay.log() if r.replay else "")
    calibrated = next((line for line in r.sim.log().splitlines() if "deadband threshold" in line),
                      "")
    return {
        "ee_t_s": [header_s(m.msg) - t0 for m in poses],
        "ee_xy_m": [(m.msg.pose.position.x, m.msg.pose.position.y) for m in poses],
        "ref_t_s": [header_s(m.msg) - t0 for m in refs],
        "ref_xy_m": [(m.msg.position.x, m.msg.position.y) for m in refs],
        "impulse_replayed_n_s": float(np.trapezoid(sent_fx[(sent_t > 0.5) & (sent_t < 2.5)],
                                                   sent_t[(sent_t > 0.5) & (sent_t < 2.5)])),
        "impulse_felt_n_s": float(np.trapezoid(-(felt_fx[window] - rest), felt_t[window])),
        "underruns": int(status.underruns), "skipped_samples": int(status.skipped_samples),
        "limit_clamps": int(status.limit_clamps),
        "user_wrenches_received": int(late[1]) if late else None,
        "user_wrenches_late": int(late[2]) if late else None,
        "user_wrench_worst_late_ms": float(late[3]) if late else None,
        "replayer_lateness_p99_max_ms": ([float(replay_timing[2]), float(replay_timing[3])]
                                         if replay_timing else None),
        "deadband": calibrated.split("deadband threshold", 1)[-1].strip(),
    }


def pairwise_mm(runs: list[dict[str, object]], t_key: str, p_key: str) -> list[float]:
    out = []
    for a, b in itertools.combinations(runs, 2):
        d = replay_difference(np.array(a[t_key]), np.array(a[p_key]), np.array(b[t_key]),
                              np.array(b[p_key]), COMPARED_S)
        out.append(d.largest_m * 1e3)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=6)
    args = parser.parse_args()
    use_project_transport()
    load_before = os.getloadavg()
    results: dict[str, dict[str, object]] = {}
    for name, sim_args in (("calibrated_deadband", ()), ("fixed_deadband", FIXED)):
        with tempfile.TemporaryDirectory() as tmp:
            every = [one_run(Path(tmp) / f"run{i}", sim_args) for i in range(args.runs)]
        runs = [r for r in every if not r.get("failed")]
        reasons = [str(r["failed"]) for r in every if r.get("failed")]
        note = failed_sessions_note(reasons, args.runs)
        if len(runs) < 2:  # no pair to compare: no figure
            results[name] = {"sessions": args.runs, "sessions_failed": len(reasons),
                             "failure_reasons": reasons, "failed_note": note, "pairs": 0}
            print(name, f"failed ({note})", flush=True)
            continue
        ee, ref = pairwise_mm(runs, "ee_t_s", "ee_xy_m"), pairwise_mm(runs, "ref_t_s", "ref_xy_m")
        results[name] = {
            "sessions": args.runs, "sessions_failed": len(reasons), "failure_reasons": reasons,
            "failed_note": note,
            "pairs": len(ee),
            "ee_difference_mm_min_median_max": [min(ee), float(np.median(ee)), max(ee)],
            "reference_difference_mm_min_median_max": [min(ref), float(np.median(ref)),
                                                       max(ref)],
            "impulse_felt_n_s": [r["impulse_felt_n_s"] for r in runs],
            "impulse_replayed_n_s": [r["impulse_replayed_n_s"] for r in runs],
            "underruns": [r["underruns"] for r in runs],
            "skipped_samples": [r["skipped_samples"] for r in runs],
            "limit_clamps": [r["limit_clamps"] for r in runs],
            "user_wrenches_received": [r["user_wrenches_received"] for r in runs],
            "user_wrenches_late": [r["user_wrenches_late"] for r in runs],
            "user_wrench_worst_late_ms": [r["user_wrench_worst_late_ms"] for r in runs],
            "replayer_lateness_p99_max_ms": [r["replayer_lateness_p99_max_ms"] for r in runs],
            "deadband_per_run": [r["deadband"] for r in runs],
        }
        print(name, {k: v for k, v in results[name].items() if "difference" in k}, flush=True)

    def span(v: list[float], digits: int) -> str:
        return f"{min(v):.{digits}f}–{max(v):.{digits}f}"

    table = []
    for name, r in results.items():
        label = name.replace("_", " ")
        what = (f"same push replayed {args.runs}× into the mock loop, {label}:"
                " EE / reference difference from the onset, min / median / max of "
                f"{r['pairs']} pairs (x, y; {COMPARED_S} s)")
        if not r["pairs"]:
            table.append([what, f"failed (fewer than 2 complete sessions; {r['failed_note']})",
                          "< 5 mm (test bound)" if name == "fixed_deadband" else ""])
            continue
        ee = r["ee_difference_mm_min_median_max"]
        ref = r["reference_difference_mm_min_median_max"]
        assert isinstance(ee, list) and isinstance(ref, list)
        table.append([what,
                      f"EE {ee[0]:.2f} / {ee[1]:.2f} / {ee[2]:.2f} mm; reference {ref[0]:.2f} / "
                      f"{ref[1]:.2f} / {ref[2]:.2f} mm"
                      + (f"; {r['failed_note']}" if r["failed_note"] else ""),
                      "< 5 mm (test bound)" if name == "fixed_deadband" else ""])
        felt = r["impulse_felt_n_s"]
        sent = r["impulse_replayed_n_s"]
        assert isinstance(felt, list) and isinstance(sent, list)
        table.append([f"{label}: impulse of the push felt by the mock / replayed",
                      f"{span(felt, 3)} / {span(sent, 3)} N·s", ""])
        got, late = r["user_wrenches_received"], r["user_wrenches_late"]
        lateness = r["replayer_lateness_p99_max_ms"]
        assert isinstance(got, list) and isinstance(late, list) and isinstance(lateness, list)
        worst = max((m for _, m in filter(None, lateness)), default=float("nan"))
        table.append([f"{label}: user wrenches the bridge received / of them after they were "
                      "due (stamp + 50 ms), per run; replayer's own lateness, worst",
                      f"{', '.join('n/a' if g is None else str(g) for g in got)} of {REPLAYED} / "
                      f"{', '.join('n/a' if n is None else str(n) for n in late)}; "
                      f"{worst:.1f} ms", ""])
    write_result("replay_repeat", {
        "table": table,
        "machine": machine_info(),
        "load_average_1_5_15_before_after": [list(load_before), list(os.getloadavg())],
        "configuration": {"runs": args.runs, "session_s": 6.0, "compared_after_onset_s":
                          COMPARED_S, "replay": "bundled user_push.mcap into /franka/user_wrench",
                          "user_wrench_delay_s": 0.05, "fixed_deadband": list(FIXED)},
        "units": {"*_difference_mm_*": "mm", "impulse_*": "N·s", "*_ms": "ms"},
        "results": results,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
