"""Workspace-level test fixtures: an isolated DDS domain per test session (per xdist worker)."""

from __future__ import annotations

import os

import pytest

from exucobot_bridge.harness.dds_domain import fresh_domain


@pytest.fixture(scope="session", autouse=True)
def isolated_ros_domain() -> None:
    """Keep this worker's DDS traffic in a domain of its own (the other worker, parallel runs,
    CI): always a fresh domain, whatever the shell exported (loopback: the root conftest)."""
    os.environ["ROS_DOMAIN_ID"] = str(fresh_domain())
