#!/usr/bin/env python3
"""Regenerate exucobot_bridge/data/user_push.mcap, the bundled "user push" for replays.

Runs the haptic loop (pendulum + mock Panda) with the recorder, the mock feeling a scripted push
of (5, 2, 0) N for 0.3 s, then keeps 1 s before to 1.5 s after the push of the recorded
/franka/external_wrench (the mock's measured wrench: its sensor offsets and noise included) in a
small MCAP written with the project's recording core.
Usage: .venv/bin/python tools/make_push_recording.py
       .venv/bin/python tools/make_push_recording.py --rewrite-schemas
(the second keeps the file's messages and writes them again with the schemas the recorder
writes now, e.g. after a change of their spelling.)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from exucobot_bridge.harness.session import SessionSpec, run_session
from exucobot_bridge.nodes.dds_transport import use_project_transport
from exucobot_bridge.recording.session_reader import ScanResult, iter_recording
from exucobot_bridge.recording.session_writer import ChannelSpec, SessionWriter

ROOT = Path(__file__).resolve().parent.parent
TOPIC = "/franka/external_wrench"
PUSH_N = (5.0, 2.0, 0.0)
PUSH_START_S, PUSH_DURATION_S = 2.0, 0.3
BEFORE_S, AFTER_S = 1.0, 1.5


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "exucobot_bridge" / "data"
                        / "user_push.mcap")
    parser.add_argument("--rewrite-schemas", action="store_true",
                        help="keep the messages of --out, write them with today's schemas")
    args = parser.parse_args()
    if args.rewrite_schemas:
        return rewrite_schemas(args.out)
    use_project_transport()
    with tempfile.TemporaryDirectory() as tmp:
        full = Path(tmp) / "session.mcap"
        run_session(SessionSpec(duration_s=5.0, push_force_n=PUSH_N, push_start_s=PUSH_START_S,
                                push_duration_s=PUSH_DURATION_S, record_to=full,
                                recorder_args=("-p", f"topics:=[{TOPIC}]")), Path(tmp))
        scan = ScanResult(full)
        messages = list(iter_recording(full, [TOPIC], scan=scan))
        if not messages:
            print(f"make_push_recording: the session recorded no {TOPIC}", file=sys.stderr)
            return 1
        # the push, seen in the wrench: the largest deviation from the first second's mean
        from geometry_msgs.msg import WrenchStamped
        from rclpy.serialization import deserialize_message
        fx = [deserialize_message(m.data, WrenchStamped).wrench.force.x for m in messages]
        t = [m.publish_time_ns * 1e-9 for m in messages]
        base = sum(fx[:100]) / 100
        pushed = [ti for ti, f in zip(t, fx, strict=True) if abs(f - base) > 2.0]
        if not pushed:
            print("make_push_recording: no push visible in the recorded wrench", file=sys.stderr)
            return 1
        start, stop = pushed[0] - BEFORE_S, pushed[-1] + AFTER_S
        info = scan.channels[TOPIC]
        args.out.parent.mkdir(parents=True, exist_ok=True)
        writer = SessionWriter(args.out)
        writer.add_channel(ChannelSpec(TOPIC, info.schema_name,
                                       info.metadata["offered_qos_profiles"],
                                       info.metadata.get("topic_type_hash", "")))
        kept = [m for m in messages if start <= m.publish_time_ns * 1e-9 <= stop]
        for m in kept:
            writer.write(TOPIC, m.log_time_ns, m.publish_time_ns, m.data)
        writer.close({"exucobot_push": {
            "description": f"mock Panda, scripted push {PUSH_N} N for {PUSH_DURATION_S} s; "
                           f"{TOPIC} from {BEFORE_S} s before to {AFTER_S} s after it",
            "generator": "tools/make_push_recording.py"}})
    print(f"wrote {args.out}: {len(kept)} messages, {args.out.stat().st_size} bytes")
    return 0


def rewrite_schemas(path: Path) -> int:
    """Write `path` again: the same messages, channels and metadata, today's schemas."""
    scan = ScanResult(path)
    messages = list(iter_recording(path, [TOPIC], scan=scan))
    info = scan.channels[TOPIC]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / path.name
        writer = SessionWriter(out)
        writer.add_channel(ChannelSpec(TOPIC, info.schema_name,
                                       info.metadata["offered_qos_profiles"],
                                       info.metadata.get("topic_type_hash", "")))
        for m in messages:
            writer.write(TOPIC, m.log_time_ns, m.publish_time_ns, m.data)
        writer.close(dict(scan.metadata))
        out.replace(path)
    print(f"rewrote {path}: {len(messages)} messages with today's schemas")
    return 0


if __name__ == "__main__":
    sys.exit(main())
