"""Recordings open in Foxglove: every schema parses and every message decodes with the
libraries Foxglove uses for ros2msg (@mcap/core, @foxglove/rosmsg with ros2: true,
@foxglove/rosmsg2-serialization), run under Node. The recorder's own session is decoded so in
test/integration/test_haptic_loop.py."""

from __future__ import annotations

import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import Writer
from support.foxglove import foxglove_counts

from exucobot_bridge.harness.run_recording import write_mcap
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import run
from exucobot_bridge.recording.message_definitions import expanded_definition

BUNDLED = Path(sys.prefix) / "share" / "exucobot_bridge" / "data" / "user_push.mcap"


def python_counts(path: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for _, channel, _ in make_reader(path.open("rb")).iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
    return counts


def test_the_bundled_push_and_a_harness_run_decode_message_for_message(tmp_path) -> None:
    harness_run = tmp_path / "run.mcap"
    write_mcap(run(Scenario(duration_s=2.0), keep_messages=True), harness_run)
    decoded = foxglove_counts(BUNDLED, harness_run)
    for path in (BUNDLED, harness_run):
        assert decoded[str(path)] == python_counts(path), path
    assert len(decoded[str(harness_run)]) >= 4 and all(decoded[str(harness_run)].values())


def test_the_old_dependency_spelling_is_what_foxglove_refused(tmp_path) -> None:
    """The check can fail: `MSG: std_msgs/msg/Header` (the recorder's spelling before) is
    refused, the way Foxglove refused every schema of a recording."""
    path = tmp_path / "old.mcap"
    definition = expanded_definition("geometry_msgs/msg/WrenchStamped")
    old = definition.replace("MSG: std_msgs/Header", "MSG: std_msgs/msg/Header")
    assert old != definition
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start("ros2", "test")
        schema = writer.register_schema("geometry_msgs/msg/WrenchStamped", "ros2msg",
                                        old.encode())
        writer.register_channel("/w", "cdr", schema)
        writer.finish()
    try:
        foxglove_counts(path)
    except AssertionError as exc:
        assert "Expected 1 top level type definition for 'std_msgs/Header'" in str(exc)
    else:
        raise AssertionError("the old spelling decoded")
