#!/usr/bin/env python3
"""Regenerate BENCHMARKS.md from benchmarks/results/*.json (run by `make bench`)."""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).parent
RESULTS = HERE / "results"
OUT = HERE.parent / "BENCHMARKS.md"


def load(name: str) -> dict | None:
    path = RESULTS / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def fmt(value: float, digits: int = 1) -> str:
    return "n/a" if value is None or value != value else f"{value:.{digits}f}"


def machine_of(d: dict) -> str:
    m = d.get("machine", {})
    cpu = m.get("cpu") or m.get("cpu_model", "?")
    return f"{cpu}, {m.get('cores', 2)} cores, Python {m.get('python', '?')}"


def main() -> int:
    rows: list[tuple[str, str, str, str, str]] = []  # benchmark, figure, value, goal, date
    machines: set[str] = set()
    if d := load("trajectory_tick"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for key, label in (("consumer_tick_30hz", "streamer tick (buffer+quintic+guard), 30 Hz"),
                           ("consumer_tick_300hz", "streamer tick, 300 Hz samples"),
                           ("consumer_tick_30hz_with_joint_check",
                            "streamer tick + Pinocchio joint check")):
            r = d[key]
            rows.append(("trajectory_tick", f"{label}: median / p99",
                         f"{fmt(r['median_us'])} / {fmt(r['p99_us'])} µs", "p99 ≤ 50 µs", date))
        r = d["ruckig_catch_up_planning"]
        rows.append(("trajectory_tick", "Ruckig catch-up planning: median / p99",
                     f"{fmt(r['median_us'])} / {fmt(r['p99_us'])} µs", "", date))
    if d := load("control_loop_tick"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for key, label in (("tick_total", "control-loop tick incl. mock Panda step"),
                           ("tick_without_mock_step", "control-loop tick without the mock's step"),
                           ("mock_step", "mock Panda step")):
            r = d["results"][key]
            rows.append(("control_loop_tick", f"{label}: median / p99 / max",
                         f"{fmt(r['median_us'])} / {fmt(r['p99_us'])} / {fmt(r['max_us'], 0)} µs",
                         "", date))
    if d := load("mbs_realtime"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for key, r in d["results"].items():
            rows.append(("mbs_realtime", f"mbs_sim real-time factor with ROS I/O, {key} "
                         "(CPU / wall); raw Exudyn",
                         f"{fmt(r['realtime_factor_cpu'])}× / {fmt(r['realtime_factor_wall'])}×;"
                         f" {fmt(r['raw_exudyn_factor_same_chunks'], 0)}×", "≥ 50×", date))
    if d := load("haptic_loop"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        goals = {"thesis_30hz_fill3": "thesis: 115 ms (hardware)",
                 "default_200hz_fill4": "≤ 30 ms", "default_200hz_fill4_jitter": "≤ 60 ms",
                 "100hz_fill3_adaptive10_jitter": "≤ 60 ms"}
        for key, r in d["results"].items():
            s = r.get("median_of_repeats", r)
            delay = (f"{fmt(s['delay_ms'], 0)} ms ({fmt(s.get('delay_ms_min'), 0)}–"
                     f"{fmt(s.get('delay_ms_max'), 0)})")
            rows.append(("haptic_loop", f"{key}: reference → measured delay (median, range)",
                         delay, goals.get(key, ""), date))
            rows.append(("haptic_loop", f"{key}: force → first command / first motion",
                         f"{fmt(s['force_to_first_command_ms'], 0)} / "
                         f"{fmt(s['force_to_first_motion_ms'], 0)} ms",
                         "≤ 40 ms (thesis ≈ 170 ms)" if key.startswith("default") else "", date))
            rows.append(("haptic_loop", f"{key}: RMS tracking error after delay; underruns "
                         "while playing (max); robot errors (max)",
                         f"{fmt(s['rms_tracking_error_mm'], 2)} mm; "
                         f"{fmt(s.get('underruns_while_playing_max'), 0)}; "
                         f"{fmt(s.get('robot_errors_max'), 0)}",
                         "no limit error", date))
    if d := load("setup"):
        machines.add(machine_of(d))
        r, date = d["results"], d["date"][:10]
        rows.append(("setup", "clean clone → setup / idempotent re-run / venv size",
                     f"{fmt(r['setup_clean_clone_s'], 0)} s / {fmt(r['setup_rerun_s'], 1)} s / "
                     f"{fmt(r['venv_size_mb'], 0)} MB", "", date))
    if d := load("hardware_loop"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for mode, r in d["results"].items():
            sim = r.get("franky_sim_step_periods", {})
            rows.append(("hardware_loop", f"fr3 on franky-sim, {mode} loop, with mbs_sim + "
                         "recorder: period p50 / p99 / p99.9 / max; gaps ≥ 20 ms",
                         f"{fmt(r['p50_ms'], 2)} / {fmt(r['p99_ms'], 2)} / {fmt(r['p999_ms'], 1)}"
                         f" / {fmt(r['max_ms'], 1)} ms; {r['gaps_ge_20ms']}",
                         "isolated p99.9 ≤ 1.5 ms, 0 gaps" if mode == "isolated" else "", date))
            rows.append(("hardware_loop", f"{mode}: robot ticks missed by the loop; franky-sim's "
                         "own step p99.9 / max",
                         f"{r['missed_robot_ticks']}; {fmt(sim.get('p999_ms'), 1)} / "
                         f"{fmt(sim.get('max_ms'), 1)} ms", "", date))
    if d := load("vr_sync"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for r in d["results"]:
            lat = r["state_to_render_ms"]
            cpu = r.get("vr_sync_cpu_percent_of_one_core", float("nan"))
            what = (f"vr_sync {r['link']}, {r['model']}, {fmt(r['state_rate_hz'], 0)} Hz states,"
                    f" {'render' if r['render'] else 'no render'}, apply {r['apply']}: "
                    "state → render p50 / p99; message; CPU")
            rows.append(("vr_sync", what, f"{fmt(lat['p50'], 2)} / {fmt(lat['p99'], 2)} ms; "
                         f"{r['message_bytes']} B; {fmt(cpu, 0)} % of a core",
                         "p99 < 11.1 ms (one frame at 90 Hz) on loopback"
                         if r["link"] == "loopback" and r["state_rate_hz"] == 90.0 else "",
                         date))
    # any other result that carries its own summary rows: "table": [[figure, value, goal], ...]
    handled = {"trajectory_tick", "control_loop_tick", "mbs_realtime", "haptic_loop", "setup",
               "hardware_loop", "vr_sync"}
    for path in sorted(RESULTS.glob("*.json")):
        if path.stem in handled:
            continue
        d = json.loads(path.read_text())
        if not d.get("table"):
            continue
        machines.add(machine_of(d))
        for figure, value, goal in d["table"]:
            rows.append((path.stem, figure, value, goal, d["date"][:10]))
    lines = [
        "# Benchmarks",
        "",
        "Generated by `make bench` (`benchmarks/run_all.py` → `benchmarks/write_benchmarks_md.py`)"
        " from `benchmarks/results/*.json`, which hold every figure with its configuration.",
        "Machine: " + "; ".join(sorted(machines)) + " — a shared 2-core sandbox, not isolated:"
        " timings vary between runs, which is why the haptic-loop figures are medians of"
        " repeated runs with their range.",
        "",
        "| benchmark | figure | value | goal | date |",
        "|---|---|---|---|---|",
        *[f"| {b} | {f} | {v} | {g} | {dt} |" for b, f, v, g, dt in rows],
        "",
        "Notes: the mock Panda's velocity lag (15 ms, an assumption, `robot/mock_panda.py`) is"
        " part of every delay. Delay = lag of the measured end-effector x behind the reference"
        " x by cross-correlation, both stamped by their publishers' wall clocks. Jitter runs put"
        " `jitter_relay` (normal, mean 10 ms, σ 8 ms, max 71 ms, in order — the thesis's"
        " measured network) between mbs_sim and the bridge.",
        "",
    ]
    OUT.write_text("\n".join(lines))
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
