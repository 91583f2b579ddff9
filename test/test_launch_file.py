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
