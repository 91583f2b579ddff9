"""Workspace-level test fixtures: an isolated DDS domain per test session."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def isolated_ros_domain() -> None:
    """Keep this run's DDS traffic on loopback and in a domain of its own (parallel runs, CI)."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
