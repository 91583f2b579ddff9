"""The mock Panda's user input `/franka/user_wrench` between real processes: a stamped wrench is
never felt before `user_wrench_delay_s` after it was sent; an unstamped one is felt (on arrival),
with one warning that names it. Judged by the loop's own stamps, so a loaded machine can delay
the feel but not break the verdict. (How soon after its due time a wrench is felt is the
user-wrench timing of the simulated-time harness.)"""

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


def wait_for_loop_time(observer: Observer, after_s: float) -> None:
    """Until the bridge has published a wrench stamped after `after_s` (loop time, s)."""
    observer.wait_for(lambda: any(header_s(r.msg) > after_s
                                  for r in observer.get("/franka/external_wrench")[-50:]),
                      120.0, f"the loop's wrench stamped after {after_s:.3f}")


def felt_at(observer: Observer, since_s: float, rest_n: float) -> float | None:
    """Loop time (s) at which the published wrench first moved 2.5 N off `rest_n` after
    `since_s` (Franka's convention: the robot reports minus the user's push); None before."""
    rows = observer.get("/franka/external_wrench")
    t = np.array([header_s(r.msg) for r in rows])
    fx = np.array([r.msg.wrench.force.x for r in rows])
    moved = np.flatnonzero((t > since_s) & (fx < rest_n - 2.5))
    return float(t[moved[0]]) if len(moved) else None


def rest_before(observer: Observer, since_s: float) -> float:
    """The published force along x (N) before `since_s`: the median of the 0.3 s before."""
    rows = observer.get("/franka/external_wrench")
    t = np.array([header_s(r.msg) for r in rows])
    fx = np.array([r.msg.wrench.force.x for r in rows])
    return float(np.median(fx[(t > since_s - 0.3) & (t < since_s)]))


def wait_until_felt(observer: Observer, since_s: float, rest_n: float) -> float:
    """Until the push sent from `since_s` is felt; returns its loop time (s). A wait, not a
    verdict on when: a node starved under load takes the wrenches late (an unstamped one is
    then timed by that late arrival), so a wait that ends at a fixed loop time after the send
    can end before the push is applied."""
    observer.wait_for(lambda: felt_at(observer, since_s, rest_n) is not None, 120.0,
                      f"the push sent at {since_s:.3f} felt (2.5 N off the rest {rest_n:.2f} N)")
    felt = felt_at(observer, since_s, rest_n)
    assert felt is not None
    return felt


def wait_until_released(observer: Observer, after_s: float, rest_n: float) -> float:
    """Until 0.3 s of loop time after `after_s` are back within 1 N of `rest_n`; returns the
    loop time (s) the last of them is stamped."""
    def released() -> float | None:
        rows = observer.get("/franka/external_wrench")[-1000:]
        t = np.array([header_s(r.msg) for r in rows])
        fx = np.array([r.msg.wrench.force.x for r in rows])
        pushed = np.flatnonzero((t > after_s) & (np.abs(fx - rest_n) > 1.0))
        start = t[pushed[-1]] if len(pushed) else after_s
        return float(t[-1]) if len(t) and t[-1] > start + 0.3 else None
    observer.wait_for(lambda: released() is not None, 120.0,
                      f"the push after {after_s:.3f} released (within 1 N of the rest)")
    done = released()
    assert done is not None
    return done


def test_a_stamped_wrench_is_never_felt_before_its_delay_an_unstamped_one_is_felt_and_named(
        tmp_path):
    observer = Observer({"/franka/external_wrench": WrenchStamped})
    bridge = start_node("mock_panda", tmp_path)
    try:
        pub = observer.node.create_publisher(WrenchStamped, "/franka/user_wrench", 10)
        observer.wait_for(lambda: pub.get_subscription_count() > 0
                          and len(observer.get("/franka/external_wrench")) > 100, 60.0,
                          "DDS discovery of the bridge")
        wait_for_loop_time(observer, time.time() + 0.3)  # a rest before the push
        sent = push(observer, pub, stamped=True)
        rest = rest_before(observer, sent)
        felt = wait_until_felt(observer, sent, rest)
        assert felt >= sent + DELAY_S - 0.002, felt - sent  # never before its due time
        wait_until_released(observer, felt, rest)  # the timeout (0.2 s) ends it
        assert "header stamp" not in bridge.log()

        sent = push(observer, pub, stamped=False)
        wait_until_felt(observer, sent, rest)  # felt, by arrival
        log = bridge.log()
        assert log.count("user wrench without a header stamp: applied by arrival time") == 1, log
    finally:
        bridge.stop()
        observer.close()
    assert bridge.popen.returncode == 0, bridge.log()


def test_a_bridge_node_without_cpu_for_300_ms_leaves_no_gap_in_the_published_wrench(tmp_path):
    """SIGSTOP stops the node's process for 300 ms while its 1 kHz loop (a process of its own)
    goes on: the wrenches of that time come out after SIGCONT, one per period, stamped when the
    loop measured them (loop/tick_history.py). Before, the topic had a 300 ms hole: a push
    in it never reached mbs_sim or the recording (then none is stamped inside the stop). Bound:
    5 of the 65 periods inside it, a contract, not a rate: the loop itself loses ticks on a
    loaded machine (a 139 ms hole of the loop's own was seen with a test suite running beside;
    idle, every period has its wrench: 55-56 of them)."""
    import os
    import signal
    observer = Observer({"/franka/external_wrench": WrenchStamped})
    bridge = start_node("mock_panda", tmp_path)
    try:
        observer.wait_for(lambda: len(observer.get("/franka/external_wrench")) > 100, 60.0,
                          "the bridge's wrenches")
        stopped_s = time.time()
        os.kill(bridge.popen.pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(bridge.popen.pid, signal.SIGCONT)
        resumed_s = time.time()
        wait_for_loop_time(observer, resumed_s + 0.2)
    finally:
        os.kill(bridge.popen.pid, signal.SIGCONT)
        bridge.stop()
        observer.close()
    stamps = np.array([header_s(r.msg) for r in observer.get("/franka/external_wrench")])
    inside = stamps[(stamps > stopped_s + 0.02) & (stamps < resumed_s - 0.02)]
    gaps = np.diff(inside)
    print(f"{len(inside)} wrenches stamped inside the {resumed_s - stopped_s:.2f} s stop; largest "
          f"gap {gaps.max() * 1e3 if len(gaps) else float('nan'):.0f} ms")
    assert len(inside) >= 5, f"only {len(inside)} wrenches stamped inside the stop"
    assert "wrenches published from the loop's history" in bridge.log(), bridge.log()
    assert bridge.popen.returncode == 0, bridge.log()
