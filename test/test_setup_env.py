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
