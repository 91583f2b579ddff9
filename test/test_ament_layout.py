"""The ament layout `ros2 run` relies on, checked with ament_index_python (no ros2 CLI needed).

Two installs are checked: the embedded venv (tools/setup_env.py) and a real `colcon build` of this
repository against the Jazzy wheels, as a Jazzy install would build it. colcon builds the two
ament_python packages; exucobot_interfaces, an ament_cmake package, is the venv's: setup builds it
with the same CMake project and arguments colcon's cmake step would pass (a second rosidl compile
here took a minute of CPU and checked nothing new).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import pytest
from ament_index_python.packages import (
    PackageNotFoundError,
    get_package_prefix,
    get_package_share_directory,
)

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
PYTHON_PACKAGES = ("exucobot_bridge", "exucobot_vr")


def executables_of(package: str) -> list[str]:
    return sorted(ep.name for ep in entry_points(group="console_scripts")
                  if ep.value.startswith(f"{package}."))


def share_files_named(package: str, file_name: str) -> list[str]:
    """ros2launch's lookup of `ros2 launch <package> <file_name>` (os.walk, no followlinks)."""
    share = get_package_share_directory(package)
    return [os.path.join(root, name) for root, _, files in os.walk(share)
            for name in files if name == file_name]


def check_layout(prefix_path: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AMENT_PREFIX_PATH", prefix_path)
    for package in (*PYTHON_PACKAGES, "exucobot_interfaces"):
        prefix = Path(get_package_prefix(package))
        share = Path(get_package_share_directory(package))
        assert (share / "package.xml").is_file(), f"{package}: share/package.xml missing"
        assert f"<name>{package}</name>" in (share / "package.xml").read_text()
        if package in PYTHON_PACKAGES:
            for exe in executables_of(package):
                path = prefix / "lib" / package / exe
                assert path.is_file() and os.access(path, os.X_OK), f"{path} not executable"
    assert (Path(get_package_share_directory("exucobot_bridge")) / "config").is_dir()
    # `ros2 launch exucobot_bridge haptic.launch.py` looks the file up the way
    # ros2launch.api.get_share_file_path_from_package does: os.walk of the share directory,
    # which does not follow directory symlinks (a linked launch/ made the file "not found")
    for name in ("haptic.launch.py", "haptic.yaml"):
        found = share_files_named("exucobot_bridge", name)
        assert len(found) == 1 and Path(found[0]).is_file(), (name, found)
    with pytest.raises(PackageNotFoundError):
        get_package_prefix("exucobot_no_such_package")


def test_bridge_declares_executables() -> None:
    assert "demo_probe" in executables_of("exucobot_bridge")


def test_venv_has_the_ament_layout_of_every_package(monkeypatch) -> None:
    check_layout(str(VENV), monkeypatch)
    for exe in executables_of("exucobot_bridge"):
        assert (VENV / "bin" / exe).resolve() == (VENV / "lib" / "exucobot_bridge" / exe).resolve()


@pytest.fixture(scope="module")
def colcon_install(tmp_path_factory) -> Path:
    base = tmp_path_factory.mktemp("colcon")
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f"{VENV / 'bin'}{os.pathsep}{os.environ['PATH']}")
    src = base / "src"
    src.mkdir()
    for package in PYTHON_PACKAGES:
        shutil.copytree(ROOT / package, src / package, symlinks=True,
                        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    shutil.copytree(ROOT / "config", src / "config")  # exucobot_bridge/config links to ../config
    cmd = [str(VENV / "bin" / "colcon"), "build", "--base-paths", str(src),
           "--build-base", str(base / "build"), "--install-base", str(base / "install"),
           "--event-handlers", "console_cohesion-"]
    proc = subprocess.run(cmd, cwd=base, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"colcon build failed:\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}"
    return base / "install"


def test_colcon_build_installs_the_layout_ros2_run_uses(colcon_install, monkeypatch) -> None:
    prefixes = [*(str(colcon_install / p) for p in PYTHON_PACKAGES), str(VENV)]
    check_layout(os.pathsep.join(prefixes), monkeypatch)
    config = colcon_install / "exucobot_bridge" / "share" / "exucobot_bridge" / "config"
    assert sorted(p.name for p in config.glob("*.yaml")) == sorted(
        p.name for p in (ROOT / "config").glob("*.yaml"))
    launch = colcon_install / "exucobot_bridge" / "share" / "exucobot_bridge" / "launch"
    assert (launch / "haptic.launch.py").is_file()
