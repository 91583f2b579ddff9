"""vr_sync refuses to start on invalid input and names it (exit 2, no traceback): each case
through vr_sync's entry function in the test process, one as a real process."""

from __future__ import annotations

import os

import openvr
import pytest

from exucobot_bridge.harness.processes import run_entry_point, start_node

pytestmark = [pytest.mark.dds, pytest.mark.beside_sessions]

CASES = [
    (("-p", "ee_source:=tcp"), "unknown ee_source 'tcp'; choose one of: pose, joint_states"),
    (("-p", "model:=no_such_model"), "no_such_model"),
    (("-p", "tracking.vr_fps:=0.0"), "vr_fps"),
    (("-p", "tracking.rotation_vr_robotbase:=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]"),
     "rotation_vr_robotbase is a reflection"),
    (("-p", "room.tables_room_m:=[0.0, 0.0, 0.0]"), "8 per table"),
    (("-p", "devices.source:=vive"), "unknown devices.source 'vive'"),
    (("-p", "deadline_periods:=1.0"), "deadline_periods"),
    (("-p", "render:=true"), "no DISPLAY for the Exudyn renderer"),
    (("-p", "web.enable:=true", "-p", "web.allowed_clients:=[everyone]"),
     "'everyone' is not an address or network"),
    (("-p", "web.enable:=true", "-p", "web.port:=0", "-p", "web.bundle_dir:=/nonexistent"),
     "web viewer: no built front end at /nonexistent"),
    (("-p", "devices.source:=web"), "devices.source:=web takes the devices of the headset view"),
]
if not openvr.isRuntimeInstalled():
    CASES.append((("-p", "devices.source:=openvr", "-p", "render:=false"),
                  "no OpenVR runtime (SteamVR) is installed"))


def _without_display(monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert "DISPLAY" not in os.environ


@pytest.mark.parametrize(("args", "named"), CASES)
def test_vr_sync_refuses_to_start_and_names_the_problem(capfd, monkeypatch, args,
                                                         named) -> None:
    """In this process (run_entry_point: vr_sync's own entry function and command line); that
    the process exits with the code is the test below."""
    _without_display(monkeypatch)
    extra = () if "render:=true" in args or "render:=false" in args else ("-p", "render:=false")
    code = run_entry_point("vr_sync", *args, *extra, params_file=None)
    out, err = capfd.readouterr()
    log = out + err
    assert code == 2, f"vr_sync {args} exited {code}:\n{log}"
    assert "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log


def test_the_refusing_vr_sync_process_exits_2_and_names_it(tmp_path, monkeypatch) -> None:
    _without_display(monkeypatch)
    args, named = CASES[0]
    proc = start_node("vr_sync", tmp_path, *args, "-p", "render:=false", params_file=None)
    try:
        code = proc.popen.wait(timeout=60)
    finally:
        proc.stop()
    log = proc.log()
    assert code == 2, f"vr_sync {args} exited {code}:\n{log}"
    assert "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log
