"""The session's topic table (nodes/session_topics.py): what the recorder subscribes from its
start must be what the nodes publish, type and reliability, or the early subscription would
not match and the topic would be recorded late."""

from __future__ import annotations

import importlib

import pytest
from rclpy.qos import ReliabilityPolicy

from exucobot_bridge.nodes.session_topics import (
    DEFAULT_STATE_RATE_HZ,
    SESSION_TOPICS,
    mbs_state_qos,
    session_topic,
)
from exucobot_bridge.simulation.sim_session import SimSessionConfig


def test_every_type_of_the_table_imports_and_no_topic_is_listed_twice() -> None:
    topics = [t.topic for t in SESSION_TOPICS]
    assert len(topics) == len(set(topics))
    for entry in SESSION_TOPICS:
        package, kind, name = entry.type_name.split("/")
        assert hasattr(importlib.import_module(f"{package}.{kind}"), name), entry.type_name


def test_the_mbs_state_entry_offers_what_mbs_sim_offers_at_its_default_rate() -> None:
    assert SimSessionConfig().state_rate_hz == DEFAULT_STATE_RATE_HZ
    offered = session_topic("/exucobot/mbs_state").offered_qos
    assert offered == mbs_state_qos(SimSessionConfig().state_rate_hz)
    assert offered.reliability == ReliabilityPolicy.BEST_EFFORT


def test_the_reference_is_best_effort_and_the_bridge_topics_reliable() -> None:
    assert session_topic("/exucobot/reference").offered_qos.reliability \
        == ReliabilityPolicy.BEST_EFFORT
    for name in ("/franka/ee_pose", "/franka/joint_states", "/franka/external_wrench",
                 "/franka/status", "/franka/commanded_twist", "/franka/user_wrench"):
        assert session_topic(name).offered_qos.reliability == ReliabilityPolicy.RELIABLE, name
    assert session_topic("/franka/external_wrench").offered_qos.depth == 250


def test_an_unknown_topic_is_named_with_the_ones_there_are() -> None:
    with pytest.raises(KeyError, match=r"'/franka/pose' is not a session topic; they are "
                                       r"/exucobot/reference, "):
        session_topic("/franka/pose")
