"""The launch file for real Jazzy installs cannot run here (no launch wheels on PyPI): check that
it parses, defines generate_launch_description, names only executables the package installs,
and is installed to share/exucobot_bridge/launch."""

from __future__ import annotations

import ast
import sys
from importlib.metadata import entry_points
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = ROOT / "exucobot_bridge" / "launch" / "haptic.launch.py"


def test_launch_file_parses_and_names_installed_executables() -> None:
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    functions = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    named = {kw.value.value for n in ast.walk(tree) if isinstance(n, ast.Call)
             for kw in n.keywords if kw.arg == "executable" and isinstance(kw.value, ast.Constant)}
    installed = {ep.name for ep in entry_points(group="console_scripts")
                 if ep.value.startswith("exucobot_bridge.")}
    assert named and named <= installed, f"{named - installed} not installed"


def test_launch_file_is_installed_with_the_package() -> None:
    installed = Path(sys.prefix) / "share" / "exucobot_bridge" / "launch" / LAUNCH.name
    assert installed.is_file()


def test_mbs_sim_waits_for_the_recorder_when_the_launch_records() -> None:
    """The recording holds the session from its first sample: mbs_sim's start counts the
    recorder's subscription when `record` is given (wait_for_subscribers 2, else the bridge
    alone: 1)."""
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    sim = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
               and any(kw.arg == "executable" and isinstance(kw.value, ast.Constant)
                       and kw.value.value == "mbs_sim" for kw in n.keywords))
    parameters = next(kw.value for kw in sim.keywords if kw.arg == "parameters")
    text = ast.unparse(parameters)
    assert "'wait_for_subscribers'" in text and "2 if '" in text and "else 1" in text, text
    assert "LaunchConfiguration('record')" in text, text
