"""effort_replay's trigger: it starts on the first message of `start_after_topic`, then drops that
subscription (the trigger is usually mbs_sim's 200 Hz reference stream), and still replays every
wrench of the recording."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Empty

from exucobot_bridge.harness.processes import Observer, start_node

pytestmark = pytest.mark.dds
PUSH = next(p for p in (
    Path(sys.prefix) / "share/exucobot_bridge/data/user_push.mcap",
    Path(__file__).resolve().parents[2] / "exucobot_bridge/data/user_push.mcap") if p.is_file())


def test_the_replay_drops_its_trigger_subscription_once_triggered_and_sends_everything(tmp_path):
    observer = Observer({"/franka/user_wrench": WrenchStamped})
    trigger = observer.node.create_publisher(Empty, "/test/trigger", 10)
    replay = start_node("effort_replay", tmp_path, "-p", f"input:={PUSH}",
                        "-p", "start_after_topic:=/test/trigger", "-p", "delay_s:=0.0",
                        "-p", "wait_for_subscribers:=1", params_file=None)
    try:
        observer.wait_for(lambda: (trigger.get_subscription_count() == 1
                                   and observer.matched_publishers("/franka/user_wrench") == 1)
                          or replay.popen.poll() is not None, 60.0,
                          "effort_replay's trigger subscription, and this observer's match of "
                          "its wrench publisher")
        assert replay.popen.poll() is None, replay.log()
        trigger.publish(Empty())
        observer.wait_for(lambda: trigger.get_subscription_count() == 0
                          or replay.popen.poll() is not None, 60.0,
                          "effort_replay to drop its trigger subscription")
        code = replay.popen.wait(timeout=60)  # exit_when_done: it ends once it has played
    finally:
        replay.stop()
        observer.close()
    log = replay.log()
    assert code == 0, log
    sent = int(log.split("replayed ")[1].split(" messages")[0])
    assert sent == int(log.split("replaying ")[1].split(" messages")[0]), log
    assert len(observer.get("/franka/user_wrench")) == sent, log
