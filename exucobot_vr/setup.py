"""ament_python package exucobot_vr (colcon on a Jazzy install, pip -e in the embedded venv)."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "exucobot_vr"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", ["config/thesis_lab.yaml"]),
        # the headset view's page, when the setup step (npm) built it
        (f"share/{PACKAGE}/web", sorted(str(p) for p in Path("web/dist").glob("*")
                                        if p.is_file() and not p.name.startswith("."))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="exuCobot developers",
    maintainer_email="dev@exucobot.org",
    description="exuCobot VR sync node: mirrored Exudyn scene, tracking chain, rendering",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    entry_points={"console_scripts": [
        "vr_sync = exucobot_vr.nodes.vr_sync:main",
    ]},
)
