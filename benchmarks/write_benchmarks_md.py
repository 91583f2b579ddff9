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


def with_unit(value: float | None, digits: int, unit: str) -> str:
    text = fmt(value, digits)
    return text if text == "n/a" else f"{text} {unit}"


def failed_note(entry: dict) -> str:
    """'n of m sessions failed: reasons' of a repeated real-process configuration ('' if none;
    results written before failures were recorded count every repeat as complete)."""
    note = entry.get("failed_note")
    if note is not None:
        return str(note)
    reasons = [str(r["failed"]) for r in entry.get("repeats", []) if r.get("failed")]
    return f"{len(reasons)} of {len(entry['repeats'])} sessions failed: {'; '.join(reasons)}" \
        if reasons else ""


def machine_of(d: dict) -> str:
    m = d.get("machine", {})
    cpu = m.get("cpu") or m.get("cpu_model", "?")
    return f"{cpu}, {m.get('cores', 2)} cores, Python {m.get('python', '?')}"


def paired_table(real: dict | None, sim: dict | None) -> list[str]:
    """The haptic-loop configurations in real processes beside simulated time: the machine's
    share of the delay is the real-process delay minus the simulated one, both by the same
    cross-correlation (report/metrics.py)."""
    if sim is None:
        return []
    real_results = real["results"] if real else {}
    lines = [
        "## Haptic loop: real processes beside simulated time",
        "",
        f"Simulated: `benchmarks/bench_system_sim.py` ({sim['date'][:10]}), one run of each "
        "configuration in `harness/system_sim` on a virtual clock (the real mbs_sim core, model, "
        "control loop and mock Panda; the thesis network as a seeded link), on the robot's "
        "simulated clock: the algorithm's delay. Real: `benchmarks/bench_haptic_loop.py`"
        + (f" ({real['date'][:10]}, median of {real.get('repeats', '?')} session(s) per "
           "configuration, failed ones left out)" if real else " (no result)")
        + ", on the publishers' wall clocks. Delays of the EE's x behind the UIP's x as mbs_sim "
        "sent it, by cross-correlation (report/metrics.py, as the real-process table above) and "
        "by level crossings (median, ±50 % of the peak; test/harness/test_system_sim.py). "
        "Machine's share = real − simulated cross-correlation delay. Simulated jitter runs put "
        "the thesis network (log-normal, mean 10 ms, σ 8 ms, max 71 ms, in order) on the "
        "mbs_sim → bridge link, where `jitter_relay` draws a clipped normal with the same "
        "figures. RMS after removing the cross-correlation delay. A negative share says the "
        "two runs differ in more than the machine (the jitter's draws and distribution, the "
        "code between the two dates). Harness speed: simulated s per wall s on this machine at "
        "the time (nice 19, shared).",
        "",
        "| configuration | simulated EE delay: cross-correlation / crossings; reference "
        "(crossings) | real EE delay: cross-correlation (crossings, if measured) | machine's "
        "share | RMS simulated / real | simulated underruns / skipped / clamps / errors | "
        "real underruns while playing / errors (max) | harness speed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for key, s in sim["results"].items():
        r = real_results.get(key)
        summary = r.get("median_of_repeats", r) if r else None
        note = failed_note(r) if r else ""
        ok = s.get("status") == "complete"
        if ok:
            c = s["counters"]
            simulated = [f"{fmt(s.get('ee_delay_xcorr_ms'), 0)} / {fmt(s['ee_delay_ms'], 1)} ms;"
                         f" {fmt(s['reference_delay_ms'], 1)} ms",
                         f"{c['underruns']} / {c['skipped']} / {c['clamps']} / {c['errors']}",
                         f"{fmt(s['speed'], 2)}×", fmt(s.get("rms_after_xcorr_delay_mm"), 2)]
        else:
            simulated = [f"failed ({s.get('reason')})", "", "", "—"]
        if r is None:
            real_cells = ["no result", "", "—", ""]
        elif summary is None:
            real_cells = [f"failed ({note})", "", "—", ""]
        else:
            share = summary["delay_ms"] - s["ee_delay_xcorr_ms"] \
                if ok and "ee_delay_xcorr_ms" in s else None
            crossing = summary.get("crossing_delay_ms")
            real_cells = [f"{fmt(summary['delay_ms'], 0)} ms"
                          + (f" ({fmt(crossing, 0)} ms)" if crossing is not None else "")
                          + (f"; {note}" if note else ""),
                          with_unit(share, 0, "ms"),
                          fmt(summary["rms_tracking_error_mm"], 2),
                          f"{fmt(summary.get('underruns_while_playing_max'), 0)} / "
                          f"{fmt(summary.get('robot_errors_max'), 0)}"]
        lines.append(f"| {key} | {simulated[0]} | {real_cells[0]} | {real_cells[1]} | "
                     f"{simulated[3]} / {real_cells[2]} mm | {simulated[1]} | {real_cells[3]} | "
                     f"{simulated[2]} |")
    lines.append("")
    return lines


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
            paced = r.get("raw_exudyn_factor_paced_cpu")
            rows.append(("mbs_realtime", f"mbs_sim real-time factor with ROS I/O, {key} "
                         "(CPU / wall); raw Exudyn back to back"
                         + ("; raw Exudyn paced like the node (CPU)" if paced else ""),
                         f"{fmt(r['realtime_factor_cpu'])}× / {fmt(r['realtime_factor_wall'])}×;"
                         f" {fmt(r['raw_exudyn_factor_same_chunks'], 0)}×"
                         + (f"; {fmt(paced, 0)}×" if paced else ""), "≥ 50×", date))
    for stem in sorted(p.stem for p in RESULTS.glob("haptic_loop*.json")):
        d = load(stem)
        assert d is not None
        machines.add(machine_of(d))
        date = d["date"][:10]
        sessions = f"{d.get('repeats', '?')} session(s) each"
        goals = {"thesis_30hz_fill3": "thesis: 115 ms (hardware)",
                 "default_200hz_fill4": "≤ 30 ms", "default_200hz_fill4_jitter": "≤ 60 ms",
                 "100hz_fill3_adaptive10_jitter": "≤ 60 ms"}
        for key, r in d["results"].items():
            s = r.get("median_of_repeats", r)
            note = failed_note(r)
            if s is None:  # every session failed: no figure, the reason
                rows.append((stem, f"{key}: reference → measured delay, force → motion,"
                             " RMS, underruns", f"failed ({note})", goals.get(key, ""), date))
                continue
            delay = (f"{fmt(s['delay_ms'], 0)} ms ({fmt(s.get('delay_ms_min'), 0)}–"
                     f"{fmt(s.get('delay_ms_max'), 0)})" + (f"; {note}" if note else ""))
            rows.append((stem, f"{key}: reference → measured delay (median, range; {sessions})",
                         delay, goals.get(key, ""), date))
            rows.append((stem, f"{key}: force → first command / first motion",
                         f"{fmt(s['force_to_first_command_ms'], 0)} / "
                         f"{fmt(s['force_to_first_motion_ms'], 0)} ms",
                         "≤ 40 ms (thesis ≈ 170 ms)" if key.startswith("default") else "", date))
            rows.append((stem, f"{key}: RMS tracking error after delay; underruns "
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
    if d := load("soak"):
        machines.add(machine_of(d))
        date = d["date"][:10]
        for r in d["results"].values():
            c = r.get("configuration", {})
            what = (f"soak {fmt(c.get('duration_s', float('nan')) / 60.0, 0)} min simulated, "
                    f"clock skew {c.get('clock_skew', 0.0) * 100:+.1f} %, at rest: fill after "
                    "settling min–max (last minute); underruns after settling; skipped; RSS "
                    "first / last / max, slope; wall, speed")
            if r.get("status") != "complete":
                why = (f"incomplete: {r.get('reason')}" if r.get("status") in
                       ("running", "incomplete") else r.get("reason"))
                if "so_far" in r:
                    why += "; what it reached is in results/soak.json, not a figure"
                rows.append(("soak", what, f"failed ({why})",
                             "no drift, no underrun, memory flat", date))
                continue
            rows.append(("soak", what,
                         f"{r['fill_min_settled']}–{r['fill_max_settled']} "
                         f"({r['fill_min_last_minute']}–{r['fill_max_last_minute']}) samples; "
                         f"{r['underruns_after_settling']}; {r['skipped_total']}; "
                         f"{fmt(r['rss_first_mb'], 1)} / {fmt(r['rss_last_mb'], 1)} / "
                         f"{fmt(r['rss_max_mb'], 1)} MB, {fmt(r['rss_slope_mb_per_h'], 2)} MB/h; "
                         f"{fmt(r['wall_s'] / 60.0, 0)} min, {fmt(r['speed'], 2)}× real time",
                         "no drift, no underrun, memory flat", date))
    paired = paired_table(load("haptic_loop"), load("system_sim"))
    circumstances = [(p.stem, json.loads(p.read_text())["circumstances"])
                     for p in sorted(RESULTS.glob("*.json"))
                     if "circumstances" in json.loads(p.read_text())]
    handled = {"trajectory_tick", "control_loop_tick", "mbs_realtime", "setup",
               "hardware_loop", "vr_sync", "soak", "system_sim"}
    for path in sorted(RESULTS.glob("*.json")):
        if path.stem in handled or path.stem.startswith("haptic_loop"):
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
        " repeated runs with their range. A session that raised, missed its start, ended early"
        " or left nothing to analyse is not a figure: it is counted as failed with its reason.",
        "",
        "| benchmark | figure | value | goal | date |",
        "|---|---|---|---|---|",
        *[f"| {b} | {f} | {v} | {g} | {dt} |" for b, f, v, g, dt in rows],
        "",
        *[f"`{stem}`: {text}" + "\n" for stem, text in circumstances],
        *paired,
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
