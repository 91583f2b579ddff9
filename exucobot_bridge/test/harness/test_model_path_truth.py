"""The episode figure the bridge logs is the distance the recording shows (issue 28 item 4),
and what the follower changes about it: a light door (examples/door.py, 2 kg, 8 N along y for
0.1 s) asks more than the robot can render, in simulated time with the real mbs_sim core,
loop and mock Panda.

- 'pursue' (the default): the largest offset of its episodes is the end effector's largest
  distance from the model's path (delay removed, analysis/model_path.py) within 25 % -- it
  was the offset from the path plus the blend back onto it (12.6 mm said, 135 mm measured) --
  and it goes well beyond where the door went;
- 'follow': never beyond the door's range by more than 3 mm, and its episode figure is the
  same measure within 25 %.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from exucobot_bridge.analysis.model_path import path_distance
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_config import ScriptedPush
from exucobot_bridge.loop.loop_process import LoopSnapshot
from exucobot_bridge.nodes.conversions import status_msg

DOOR = str(Path(__file__).resolve().parents[3] / "examples" / "door.py")


def door_run(policy: str, keep_messages: bool = False) -> SystemRun:
    scenario = Scenario(duration_s=6.0, model=DOOR, model_params={"mass_kg": 2.0},
                        push=ScriptedPush((0.0, 8.0, 0.0), 0.5, 0.1))
    streamer = replace(scenario.loop.streamer, over_limit_policy=policy)
    return run(replace(scenario, loop=replace(scenario.loop, streamer=streamer)),
               keep_messages=keep_messages)


@pytest.mark.parametrize("policy", ["pursue", "follow"])
def test_the_logged_episode_offset_is_the_distance_from_the_models_path(policy: str):
    result = door_run(policy, keep_messages=True)
    assert result.fault == "" and result.counters["rejected"] == 0
    # the delay is the transport's, the buffer's and the robot's lag: under 60 ms here (a
    # longer fitted one would only shift a follower that gives up amplitude onto its swing)
    distance = path_distance(result.t_s, result.measured_base_m, result.sample_sent_s,
                             result.sample_position_base_m, max_delay_s=0.06)
    stats = result.streamer_stats
    assert stats is not None and stats.tracking_episodes >= 1
    assert distance.largest_m > 0.05  # the door asks more than the robot renders
    said = stats.farthest_off_reference_m
    assert said == pytest.approx(distance.largest_m, rel=0.25), (said, distance)
    if policy == "follow":
        assert distance.beyond_range_m <= 3e-3, distance
    else:  # the catch-up design's pursuit goes where the door never was
        assert distance.beyond_range_m > 0.05, distance
    # /franka/status counts the episodes and carries the farthest, as the bridge publishes it
    # (nodes/conversions.status_msg of the loop's record; the last one of the run)
    _, record, last_error = [p for p in result.bridge_published
                                 if p[0] == "/franka/status"][-1]
    status = status_msg(LoopSnapshot(0, record, L.state_fields(record)),
                        {"last_error": last_error}, "panda_link0")
    assert status.farthest_off_reference == pytest.approx(said, rel=0.01)
    assert status.tracking_episodes == stats.finished_tracking_episodes
