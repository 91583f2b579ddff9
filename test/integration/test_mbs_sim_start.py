"""mbs_sim's first start waits for the subscriptions it is told to (`wait_for_subscribers`), so
a recorder or an observer that matched late still gets the reference stream from sample 1."""

from __future__ import annotations

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_interfaces.msg import ReferenceSample

pytestmark = pytest.mark.dds


def test_mbs_sim_streams_only_once_the_subscriptions_it_waits_for_matched(tmp_path):
    observer = Observer({"/exucobot/reference": ReferenceSample},
                        best_effort=("/exucobot/reference",))
    bridge = start_node("mock_panda", tmp_path)
    # the bridge and this observer subscribe: 2 of the 3 it waits for
    sim = start_node("mbs_sim", tmp_path, "-p", "wait_for_subscribers:=3",
                     "-p", "start_pose_timeout_s:=1.0")
    try:
        observer.wait_for(lambda: "2 of 3 subscriptions (wait_for_subscribers) matched"
                          in sim.log(), 60.0, f"mbs_sim to name what it waits for\n{sim.log()}")
        assert observer.get("/exucobot/reference") == [], "mbs_sim streamed before the third"
        observer.node.create_subscription(
            ReferenceSample, "/exucobot/reference", lambda _msg: None,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        observer.wait_for(lambda: len(observer.get("/exucobot/reference")) > 10, 30.0,
                          f"references once the third subscription matched\n{sim.log()}")
    finally:
        sim.stop()
        bridge.stop()
        observer.close()
    assert observer.get("/exucobot/reference")[0].msg.sequence == 1
