#!/usr/bin/env python3
"""Recording benchmark: the recorder at the system's full load, replay timing, report time.

1. The real system (mbs_sim + franka_bridge/mock Panda with its pose at 1 kHz) and the recorder
   (every topic) for --duration s: messages/s, received vs written (lost), recorder CPU, file
   size; a replay of the bundled push during the session.
2. effort_replay alone: timing error p50/p99/max (its own measurement, send vs schedule).
3. exucobot-report on the session file: wall time.
Writes benchmarks/results/recording.json.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).parent))
from bench_common import failure_reason, machine_info, write_result  # noqa: E402

from exucobot_bridge.harness.processes import BIN, start_node  # noqa: E402
from exucobot_bridge.harness.session import SessionSpec, run_session  # noqa: E402
from exucobot_bridge.nodes.dds_transport import use_project_transport  # noqa: E402
from exucobot_bridge.recording.session_reader import (  # noqa: E402
    iter_recording,
    scan_recording,
)

PUSH = ROOT / "exucobot_bridge" / "data" / "user_push.mcap"
TIMING = re.compile(r"timing error p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms")
SUMMARY = re.compile(r"recorded (\d+) messages on (\d+) topics .*; lost (-?\d+)")


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def replay_timing(log: str) -> dict[str, float]:
    m = TIMING.search(log)
    return {} if m is None else {"timing_error_p50_ms": float(m[1]),
                                 "timing_error_p99_ms": float(m[2]),
                                 "timing_error_max_ms": float(m[3])}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0)
    args = parser.parse_args()
    try:
        return measure(args)
    except Exception as exc:  # a session that raised or left nothing to measure: failed
        reason = failure_reason(exc)
        print(f"recording benchmark failed: {reason}", file=sys.stderr)
        write_result("recording", {
            "failed": reason, "machine": machine_info(),
            "table": [["recorder at full load (every topic, bridge pose at 1 kHz requested), "
                       "effort_replay timing, exucobot-report", f"failed ({reason})", ""]]})
        return 1


def measure(args: argparse.Namespace) -> int:
    use_project_transport()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp)
        session = run_dir / "session.mcap"
        spec = SessionSpec(duration_s=args.duration, push_duration_s=0.0, record_to=session,
                           replay_file=PUSH, replay_delay_s=1.0,
                           replay_args=("-p", "loop:=true"),
                           bridge_args=("-p", "pose_rate_hz:=1000.0"))
        result = run_session(spec, run_dir)
        rec_log = result.recorder.log() if result.recorder else ""
        summary = SUMMARY.search(rec_log)
        scan = scan_recording(session)
        times = [m.log_time_ns for m in iter_recording(session, ["/franka/ee_pose"])]
        wall = (times[-1] - times[0]) * 1e-9  # span of the recording, s
        started = time.monotonic()
        done = subprocess.run([str(BIN / "exucobot-report"), str(session), "-o",
                               str(run_dir / "report")], capture_output=True, text=True)
        report_s = time.monotonic() - started
        total = sum(scan.counts.values())
        recording = {
            "messages_written": total,
            "messages_per_s": total / wall,
            "topics": len(scan.counts),
            "recording_span_s": wall,
            "ee_pose_per_s": scan.counts.get("/franka/ee_pose", 0) / wall,
            "lost_received_minus_written": int(summary[3]) if summary else None,
            "file_mb": session.stat().st_size / 1e6,
            "file_mb_per_min": session.stat().st_size / 1e6 / wall * 60.0,
            "replay_during_session": replay_timing(result.replay.log() if result.replay else ""),
            "report_wall_s": report_s,
            "report_ok": done.returncode == 0,
        }
        # the recorder's CPU at that load: a second, shorter run measured from outside
        rec = start_node("recorder", run_dir, "-p", f"output:={run_dir / 'cpu.mcap'}",
                         params_file=None)
        bridge = start_node("mock_panda", run_dir, "-p", "pose_rate_hz:=1000.0")
        time.sleep(5.0)
        c0, t0 = cpu_s(rec.popen.pid), time.monotonic()
        time.sleep(10.0)
        recorder_cpu = (cpu_s(rec.popen.pid) - c0) / (time.monotonic() - t0)
        bridge.stop()
        rec.stop(timeout_s=30.0)
        recording["recorder_cpu_fraction_of_a_core_bridge_only"] = recorder_cpu
        alone = start_node("effort_replay", run_dir, "-p", f"input:={PUSH}",
                           "-p", "output_topic:=/bench/replayed", params_file=None)
        alone.popen.wait(60)
        replay_alone = replay_timing(alone.log())
    r, during = recording, recording["replay_during_session"]

    def ms(t: dict[str, float]) -> str:
        return (f"{t.get('timing_error_p50_ms', float('nan')):.2f} / "
                f"{t.get('timing_error_p99_ms', float('nan')):.2f} / "
                f"{t.get('timing_error_max_ms', float('nan')):.1f} ms")
    table = [
        ["recorder at full load (every topic, bridge pose at 1 kHz requested): messages/s; "
         "lost", f"{r['messages_per_s']:.0f} /s; {r['lost_received_minus_written']}", "0 lost"],
        ["bridge pose rate recorded (1 kHz asked; timer topped up from the tick history)",
         f"{r['ee_pose_per_s']:.0f} Hz", ""],
        ["recorder CPU with the bridge at 1 kHz pose; file growth",
         f"{r['recorder_cpu_fraction_of_a_core_bridge_only'] * 100:.0f} % of a core; "
         f"{r['file_mb_per_min']:.1f} MB/min", ""],
        ["effort_replay timing error p50 / p99 / max: alone", ms(replay_alone), ""],
        ["effort_replay timing error p50 / p99 / max: during a haptic session", ms(during), ""],
        ["exucobot-report on the session file (wall)", f"{r['report_wall_s']:.1f} s", ""],
    ]
    write_result("recording", {
        "table": table,
        "machine": machine_info(),
        "load_average_1_5_15_before_after": [list(load_before), list(os.getloadavg())],
        "configuration": {"duration_s": args.duration, "bridge_pose_rate_hz": 1000.0,
                          "recorder": "every topic, zstd, 256 KiB chunks, flush 0.5 s",
                          "replay": "bundled user_push.mcap, looped, into /franka/user_wrench"},
        "units": {"messages_per_s": "1/s", "file_mb": "MB", "timing_error_*": "ms",
                  "report_wall_s": "s", "recorder_cpu_fraction_of_a_core_bridge_only": "1"},
        "recording": recording,
        "replay_alone": replay_alone,
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
