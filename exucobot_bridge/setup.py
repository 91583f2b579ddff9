"""ament_python package exucobot_bridge (colcon on a Jazzy install, pip -e in the embedded venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "exucobot_bridge"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/data", glob("data/*.mcap")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="exuCobot developers",
    maintainer_email="dev@exucobot.org",
    description="exuCobot bridge: MBS node, Franka bridge with its 1 kHz trajectory core",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"demo_probe = {PACKAGE}.nodes.demo_probe:main",
            f"franka_bridge = {PACKAGE}.nodes.franka_bridge:main",
            f"mock_panda = {PACKAGE}.nodes.franka_bridge:main_mock",
            f"mbs_sim = {PACKAGE}.nodes.mbs_sim:main",
            f"jitter_relay = {PACKAGE}.nodes.jitter_relay:main",
            f"recorder = {PACKAGE}.nodes.recorder:main",
            f"effort_replay = {PACKAGE}.nodes.effort_replay:main",
            f"exucobot-report = {PACKAGE}.report.cli:main",
            f"exucobot-scenario = {PACKAGE}.harness.scenario_cli:main",
        ],
    },
)
