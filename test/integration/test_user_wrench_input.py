"""The mock Panda's user input `/franka/user_wrench` between real processes: a stamped wrench is
felt `user_wrench_delay_s` after it was sent; an unstamped one is felt on arrival, with one
warning that names it."""

from __future__ import annotations

import time

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped

from exucobot_bridge.harness.processes import Observer, start_node
from exucobot_bridge.harness.session import header_s

pytestmark = pytest.mark.dds
DELAY_S = 0.05  # LoopConfig.user_wrench_delay_s default


def push(observer: Observer, pub, stamped: bool, force_n: float = 5.0) -> float:
    """0.4 s of `force_n` along x at 100 Hz; returns the first send time (s)."""
    first = time.time()
    for _ in range(40):
        msg = WrenchStamped()
        msg.header.frame_id = "panda_link0"
        if stamped:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
        msg.wrench.force.x = force_n
        pub.publish(msg)
        time.sleep(0.01)
    return first


def felt_from(observer: Observer, since_s: float) -> float:
    """Loop time (s) at which the published wrench first moved 2.5 N off its rest after `since_s`
    (Franka's convention: the robot reports minus the user's push)."""
    rows = observer.get("/franka/external_wrench")
    t = np.array([header_s(r.msg) for r in rows])
    fx = np.array([r.msg.wrench.force.x for r in rows])
    rest = np.median(fx[(t > since_s - 0.3) & (t < since_s)])
    moved = np.flatnonzero((t > since_s) & (fx < rest - 2.5))
    assert len(moved), "the push was not felt"
    return float(t[moved[0]])


def test_a_stamped_wrench_is_felt_after_the_delay_an_unstamped_one_on_arrival(tmp_path):
    observer = Observer({"/franka/external_wrench": WrenchStamped})
    bridge = start_node("mock_panda", tmp_path)
    try:
        pub = observer.node.create_publisher(WrenchStamped, "/franka/user_wrench", 10)
        observer.wait_for(lambda: pub.get_subscription_count() > 0
                          and len(observer.get("/franka/external_wrench")) > 100, 60.0,
                          "DDS discovery of the bridge")
        time.sleep(0.5)
        sent = push(observer, pub, stamped=True)
        time.sleep(0.6)  # released: the timeout (0.2 s) ends it
        felt = felt_from(observer, sent)
        # not before its due time; the upper bound leaves room for this machine's DDS latency
        assert sent + DELAY_S - 0.002 <= felt < sent + DELAY_S + 0.1, felt - sent
        assert "header stamp" not in bridge.log()

        sent = push(observer, pub, stamped=False)
        time.sleep(0.6)
        felt = felt_from(observer, sent)
        assert felt < sent + 0.1, felt - sent
        log = bridge.log()
        assert log.count("user wrench without a header stamp: applied by arrival time") == 1, log
    finally:
        bridge.stop()
        observer.close()
    assert bridge.popen.returncode == 0, bridge.log()
