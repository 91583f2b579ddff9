"""Every custom message crosses between two processes over real Fast DDS and arrives equal."""

from __future__ import annotations

import base64
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message

from exucobot_interfaces.msg import MbsState, ReferenceSample, StreamerStatus

ECHO = Path(__file__).parent / "support" / "dds_echo.py"


def populated_reference_sample() -> ReferenceSample:
    m = ReferenceSample()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_765_000_000, 123_456_789
    m.header.frame_id = "panda_link0"
    m.sequence = 2**63 + 7
    m.sim_time, m.duration = 12.345, 1.0 / 30.0
    m.position.x, m.position.y, m.position.z = 0.307, -0.0001, 0.59
    m.velocity.x, m.velocity.y, m.velocity.z = -0.25, 1e-9, 0.0
    m.acceleration.x, m.acceleration.y, m.acceleration.z = 3.5, -2.0, 9.81
    m.jerk.x, m.jerk.y, m.jerk.z = 100.0, -1e3, 0.5
    return m


def populated_mbs_state() -> MbsState:
    m = MbsState()
    m.header.frame_id = "mbs"
    m.sim_time, m.step = 3.001, 3001
    m.ode2 = [0.1 * i for i in range(12)]
    m.ode2_t = [-0.5, 0.25, 1e-12]
    m.ode1 = []
    m.algebraic = [float(i) for i in range(300)]
    m.data = [42.0]
    return m


def populated_streamer_status() -> StreamerStatus:
    m = StreamerStatus()
    m.header.frame_id = "panda_link0"
    m.state = "PLAYING"
    m.buffer_fill, m.buffer_target = 3, 3
    m.underruns, m.late_samples, m.duplicate_samples = 2, 5, 1
    m.dropped_samples, m.rejected_samples = 0, 4
    m.last_reject_reason = "duration 0.0 s <= 0 (sequence 17) — Größe ✓"
    m.drift, m.limit_clamps, m.skew_factor = 0.0012, 9, 1.004
    m.loop_period_mean, m.loop_period_p99, m.loop_period_max = 0.001, 0.00166, 0.0037
    m.loop_overruns = 11
    m.robot_mode = "move"
    m.command_success_rate = 0.998
    m.last_error = "cartesian_motion_generator_velocity_discontinuity"
    return m


CASES = {
    "ReferenceSample": (ReferenceSample, populated_reference_sample),
    "MbsState": (MbsState, populated_mbs_state),
    "StreamerStatus": (StreamerStatus, populated_streamer_status),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_message_survives_serialization_round_trip(name: str) -> None:
    msg_type, make = CASES[name]
    original = make()
    restored = deserialize_message(serialize_message(original), msg_type)
    assert restored == original
    assert restored != msg_type(), "the populated message must differ from the default one"


@pytest.mark.dds
@pytest.mark.beside_sessions
@pytest.mark.parametrize("name", sorted(CASES))
def test_message_arrives_equal_in_another_process_over_fast_dds(name: str) -> None:
    msg_type, make = CASES[name]
    original = make()
    topic = f"/exucobot_test/{name.lower()}"
    echo = subprocess.Popen(
        [sys.executable, str(ECHO), f"exucobot_interfaces.msg.{name}", topic, "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        assert echo.stdout is not None
        assert echo.stdout.readline().strip() == "READY"
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node("dds_test_publisher", context=context)
        publisher = node.create_publisher(msg_type, topic, 10)
        deadline = time.monotonic() + 15.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert publisher.get_subscription_count() == 1, "the echo process was never discovered"
        publisher.publish(original)
        out, err = echo.communicate(timeout=20.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    finally:
        if echo.poll() is None:
            echo.kill()
    assert echo.returncode == 0, f"echo process failed: {err}"
    received = deserialize_message(base64.b64decode(out.split()[0]), msg_type)
    assert received == original
