"""A push above the collision threshold makes the mock Panda stop with `cartesian_reflex`, as
the robot does; the error is published by name, mbs_sim pauses, /franka/recover resumes."""

from __future__ import annotations

import time

import pytest
from std_srvs.srv import Trigger

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_interfaces.msg import ReferenceSample, StreamerStatus

pytestmark = pytest.mark.dds


def test_reflex_error_is_published_pauses_the_simulation_and_recovers_on_request(tmp_path):
    observer = Observer({"/franka/status": StreamerStatus, "/exucobot/reference": ReferenceSample},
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
        time.sleep(0.5)
        paused_at = len(observer.get("/exucobot/reference"))
        time.sleep(1.0)
        assert len(observer.get("/exucobot/reference")) == paused_at, "sim kept streaming"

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
    assert bridge.popen.returncode == 0, bridge.log()
    assert sim.popen.returncode == 0, sim.log()
