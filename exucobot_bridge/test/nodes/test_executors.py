"""The executor choice of every node (nodes/executors.py)."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.nodes.executors import MESSAGE_INFO_EXECUTORS, make_executor


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()


def test_each_named_executor_is_made_and_spins_a_timer(context) -> None:
    for name in ("events", "single_threaded"):
        executor = make_executor(name, context=context)
        node = rclpy.create_node(f"spun_by_{name}", context=context)
        ticks = []
        node.create_timer(0.001, lambda ticks=ticks: ticks.append(1))
        executor.add_node(node)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
            if len(ticks) >= 3:
                break
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        assert len(ticks) >= 3, name


def test_a_callback_error_comes_out_of_spin_once_with_either_executor(context) -> None:
    """run_node reports a crash from what spin_once raises: both executors must raise."""
    for name in ("events", "single_threaded"):
        executor = make_executor(name, context=context)
        node = rclpy.create_node(f"failing_{name}", context=context)

        def fail(name: str = name) -> None:
            raise RuntimeError(f"boom in {name}")
        node.create_timer(0.001, fail)
        executor.add_node(node)
        with pytest.raises(RuntimeError, match=f"boom in {name}"):
            for _ in range(40):
                executor.spin_once(timeout_sec=0.05)
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()


def test_an_unknown_or_unsupported_executor_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="executor='multi' is not an executor; choose one of "
                                          "events, single_threaded"):
        make_executor("multi")
    with pytest.raises(ConfigError, match="executor='events' is not one this node can run on"):
        make_executor("events", allowed=MESSAGE_INFO_EXECUTORS)


def test_the_message_info_executors_do_call_a_message_info_callback(context) -> None:
    """What MESSAGE_INFO_EXECUTORS claims (the recorder needs it); if a new rclpy lets the
    events executor do the same, the recorder can be measured on it."""
    from std_msgs.msg import Int32
    executor = make_executor(MESSAGE_INFO_EXECUTORS[0], context=context)
    assert isinstance(executor, SingleThreadedExecutor)
    node = rclpy.create_node("info_taker", context=context)
    got = []
    node.create_subscription(Int32, "/executor_test/info", lambda msg, info: got.append(info),
                             10)
    pub = node.create_publisher(Int32, "/executor_test/info", 10)
    executor.add_node(node)
    for _ in range(100):
        pub.publish(Int32(data=1))
        executor.spin_once(timeout_sec=0.02)
        if got:
            break
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    assert got and got[0]["source_timestamp"] > 0
