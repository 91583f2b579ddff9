"""A push above the collision threshold makes the mock Panda stop with `cartesian_reflex`, as
the robot does; the error is published by name, mbs_sim pauses, /franka/recover resumes."""

from __future__ import annotations

import re

import pytest
from geometry_msgs.msg import WrenchStamped
from std_srvs.srv import Trigger

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_interfaces.msg import ReferenceSample, StreamerStatus

pytestmark = pytest.mark.dds


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def logged_at_ns(log: str, text: str) -> int:
    """The ROS log time (wall clock, ns) of the first line of `log` containing `text`."""
    for line in log.splitlines():
        if text in line:
            m = re.match(r"\[\w+\] \[(\d+)\.(\d{9})\]", line)
            assert m, line
            return int(m[1]) * 1_000_000_000 + int(m[2])
    raise AssertionError(f"no log line with {text!r}:\n{log}")


def test_reflex_error_is_published_pauses_the_simulation_and_recovers_on_request(tmp_path):
    observer = Observer({"/franka/status": StreamerStatus, "/exucobot/reference": ReferenceSample,
                         "/franka/external_wrench": WrenchStamped},
                        best_effort=("/exucobot/reference",))
    bridge = start_node("mock_panda", tmp_path, "-p", "mock.push_force_n:=[60.0, 0.0, 0.0]",
                        "-p", "mock.push_start_s:=1.0", "-p", "mock.push_duration_s:=0.2")
    sim = start_node("mbs_sim", tmp_path)
    try:
        def status() -> list[StreamerStatus]:
            return [r.msg for r in observer.get("/franka/status")]

        observer.wait_for(lambda: any(s.robot_mode == "reflex" for s in status()), 60.0,
                          "the reflex error")
        reflex = next(s for s in status() if s.robot_mode == "reflex")
        assert reflex.last_error.startswith("cartesian_reflex"), reflex.last_error
        observer.wait_for(lambda: "simulation paused" in sim.log(), 60.0, "mbs_sim to pause")
        paused_at = len(observer.get("/exucobot/reference"))
        # recover once the push is over (a recovery under the 60 N push trips the reflex
        # again, as on the robot): the loop's own wrench, stamped after the reflex, back below
        # 10 N — whenever this process gets to see it
        reflex_ns = logged_at_ns(bridge.log(), "robot error: cartesian_reflex")

        def released() -> bool:
            return any(stamp_ns(r.msg) > reflex_ns and abs(r.msg.wrench.force.x) < 10.0
                       for r in observer.get("/franka/external_wrench")[-100:])
        observer.wait_for(released, 60.0, "the push to end")

        client = observer.node.create_client(Trigger, "/franka/recover")
        assert client.wait_for_service(timeout_sec=60.0)
        future = client.call_async(Trigger.Request())
        observer.wait_for(future.done, 60.0, "the recover service")
        assert future.result().success
        assert "cartesian_reflex" in future.result().message
        observer.wait_for(lambda: status()[-1].robot_mode == "move", 60.0, "the robot to move")
        observer.wait_for(lambda: len(observer.get("/exucobot/reference")) > paused_at + 50,
                          60.0, "mbs_sim to resume streaming")
        assert "re-synchronising the start pose" in sim.log()
        observer.wait_for(lambda: status()[-1].state == "PLAYING", 60.0, "playout to resume")
    finally:
        sim.stop()
        bridge.stop()
        observer.close()
    # paused means no sample stamped between the pause and the recovery, judged by the stamps
    # (mbs_sim's clock) whenever this process took them, so a starved observer cannot blur it
    paused_ns = logged_at_ns(sim.log(), "simulation paused")
    resumed_ns = logged_at_ns(sim.log(), "re-synchronising the start pose")
    stamps = [stamp_ns(r.msg) for r in observer.get("/exucobot/reference")]
    during = [t for t in stamps if paused_ns <= t <= resumed_ns]
    assert not during, (f"sim kept streaming: {len(during)} samples stamped in the "
                        f"{(resumed_ns - paused_ns) * 1e-9:.2f} s of the pause")
    assert any(t < paused_ns for t in stamps) and any(t > resumed_ns for t in stamps)
    assert bridge.popen.returncode == 0, bridge.log()
    assert sim.popen.returncode == 0, sim.log()
