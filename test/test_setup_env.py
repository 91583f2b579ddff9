"""tools/setup_env.py: refusals and errors a user meets on a bad machine or with a bad .msg."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest
from support.setup_env_module import load_setup_env

ROOT = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)


def test_wrong_python_version_is_refused_with_the_version_needed(monkeypatch) -> None:
    setup_env = load_setup_env()
    monkeypatch.setattr(setup_env.sys, "version_info", (3, 12, 1, "final", 0))
    with pytest.raises(setup_env.SetupError, match=r"Python 3\.11 is needed .* is Python 3\.12\.1"):
        setup_env.check_python()


def test_unreachable_registry_names_what_could_not_be_fetched(monkeypatch) -> None:
    setup_env = load_setup_env()
    # Point pip at a closed local port and away from every local wheel source.
    monkeypatch.setenv("PIP_INDEX_URL", "http://127.0.0.1:9/simple")
    monkeypatch.setenv("PIP_EXTRA_INDEX_URL", "")
    monkeypatch.setenv("PIP_FIND_LINKS", "")
    monkeypatch.setenv("PIP_RETRIES", "0")
    monkeypatch.setenv("PIP_TIMEOUT", "2")
    with pytest.raises(setup_env.SetupError, match=r"could not fetch exucobot-no-such-package"):
        setup_env.pip_install(Path(sys.executable), ["exucobot-no-such-package==1.0"], "test")


def test_unpinned_dependency_in_pyproject_is_refused(monkeypatch, tmp_path) -> None:
    setup_env = load_setup_env()
    (tmp_path / "pyproject.toml").write_text('[project]\ndependencies = ["numpy>=2"]\n')
    monkeypatch.setattr(setup_env, "ROOT", tmp_path)
    with pytest.raises(setup_env.SetupError, match=r"must be pinned with ==: \['numpy>=2'\]"):
        setup_env.pinned_requirements()


def test_broken_msg_fails_the_build_with_rosidls_own_error(tmp_path, capsys) -> None:
    setup_env = load_setup_env()
    source = tmp_path / "exucobot_interfaces"
    shutil.copytree(ROOT / "exucobot_interfaces", source)
    msg = source / "msg" / "ReferenceSample.msg"
    msg.write_text(msg.read_text().replace("float64 sim_time", "flaot64 sim_time"))
    with pytest.raises(setup_env.SetupError, match=r"building exucobot_interfaces"):
        setup_env.build_interfaces(VENV, Path(sys.executable), source, tmp_path / "build",
                                   tmp_path / "install")
    shown = capsys.readouterr().err
    assert "flaot64" in shown, "rosidl's message naming the bad type must be shown"
    assert not (tmp_path / "install").exists(), "nothing may be installed from a broken .msg"


def test_activate_sets_what_the_ros2_cli_reads_and_deactivate_restores_it(tmp_path) -> None:
    """ros2cli and ros2launch find packages through ament_index (AMENT_PREFIX_PATH): before,
    every `ros2` verb failed after `source .venv/bin/activate` ("AMENT_PREFIX_PATH is not set
    or empty"). Checked with the lookup itself, ament_index_python, in the activated shell."""
    import subprocess
    setup_env = load_setup_env()
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    setup_env.ensure_activate_sets_ros_env(venv)
    setup_env.ensure_activate_sets_ros_env(venv)  # idempotent
    assert (venv / "bin" / "activate").read_text().count(setup_env.ACTIVATE_MARKER) == 1
    # this suite's venv (made by the setup step) must resolve the project's packages
    script = (f"export AMENT_PREFIX_PATH=/opt/ros/other; unset ROS_DISTRO\n"
              f"source {venv}/bin/activate\n"
              "echo \"in $AMENT_PREFIX_PATH $ROS_DISTRO $ROS_VERSION\"\n"
              "deactivate\n"
              "echo \"out $AMENT_PREFIX_PATH ${ROS_DISTRO-unset}\"\n"
              f"source {VENV}/bin/activate\n"
              "python -c 'from ament_index_python.packages import get_package_share_directory "
              "as g; print(g(\"exucobot_bridge\"))'\n")
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert lines[0] == f"in {venv}:/opt/ros/other jazzy 2", out.stdout
    assert lines[1] == "out /opt/ros/other unset", out.stdout
    assert lines[2] == str(VENV / "share" / "exucobot_bridge"), out.stdout + out.stderr
