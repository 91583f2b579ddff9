"""Bad input at the node level: each gets a clear log line naming the problem; invalid
parameters or models make a node refuse to start and say which."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped

from exucobot_bridge.harness.processes import Observer, run_entry_point, start_node

pytestmark = [pytest.mark.dds, pytest.mark.beside_sessions]
PUSH = f"input:={Path(sys.prefix) / 'share/exucobot_bridge/data/user_push.mcap'}"


@pytest.mark.parametrize(("executable", "args", "named"), [
    ("franka_bridge", ("-p", "backend:=fr4"), "unknown backend 'fr4'; choose one of: mock"),
    ("franka_bridge", ("-p", "robot:=ur5"), "robot='ur5'"),
    ("franka_bridge", ("-p", "streamer.target_fill:=0"), "target_fill"),
    ("franka_bridge", ("-p", "pose_rate_hz:=0.0"), "pose_rate_hz"),
    ("mock_panda", ("-p", "backend:=fr3"), "runs only backend 'mock'"),
    ("mbs_sim", ("-p", "sample_rate_hz:=-5.0"), "sample_rate_hz"),
    ("mbs_sim", ("-p", "model:=no_such_model"), "no_such_model"),
    ("mbs_sim", ("-p", "model_params:=[length_m]"), "'length_m' must be 'name=number'"),
    ("mbs_sim", ("-p", "locked_axes:=[w]"), "unknown axis 'w'"),
    ("mbs_sim", ("-p", "effort.max_force_n:=-1.0"), "max_force_n"),
    ("mbs_sim", ("-p", "wait_for_subscribers:=-1"),
     "wait_for_subscribers=-1 must be in [0, 100]"),
    ("mock_panda", ("-p", "mock.push_force_n:=[5.0, 0, 0]"), "mock.push_force_n"),
    ("effort_replay", (), "the MCAP file to replay is not set"),
    ("effort_replay", ("-p", PUSH, "-p", "sign:=2.0"), "sign must be 1 or -1, got 2.0"),
    ("effort_replay", ("-p", PUSH, "-p", "delay_s:=-1.0"), "delay_s must be >= 0, got -1.0"),
    ("effort_replay", ("-p", PUSH, "-p", "wait_for_subscribers:=-1"),
     "wait_for_subscribers must be >= 0, got -1"),
    ("mbs_sim", ("-p", "executor:=multi"),
     "executor='multi' is not an executor; choose one of events, single_threaded"),
    ("recorder", ("-p", "executor:=events"),
     "executor='events' is not one this node can run on; choose one of single_threaded"),
    ("mock_panda", ("-p", "executor:=multi"), "executor='multi' is not an executor"),
    ("mock_panda", ("-p", "strict_parameters:=true", "-p", "pose_rate:=100.0"), "pose_rate"),
])
def test_node_refuses_to_start_on_invalid_input_and_names_it(capfd, executable, args,
                                                             named) -> None:
    """In this process (harness/processes.py, run_entry_point): the executable's own entry
    function and command line; that the process exits with its code is the test below."""
    code = run_entry_point(executable, *args)
    out, err = capfd.readouterr()
    log = out + err
    assert code == 2, f"{executable} {args} exited {code}:\n{log}"
    assert "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log
    assert "control loop started" not in log, "a refused bridge started its control loop"


@pytest.mark.parametrize(("executable", "args", "named"), [
    ("franka_bridge", ("-p", "backend:=fr4"), "unknown backend 'fr4'; choose one of: mock"),
    ("mock_panda", ("-p", "strict_parameters:=true", "-p", "mock.push_forc:=[5.0, 0.0, 0.0]"),
     "mock.push_forc"),
    ("mbs_sim", ("-p", "model:=no_such_model"), "no_such_model"),
    ("effort_replay", (), "the MCAP file to replay is not set"),
    ("recorder", ("-p", "executor:=events"), "executor='events' is not one this node can run"),
])
def test_the_refusing_process_exits_2_and_names_it_on_its_log(tmp_path, executable, args,
                                                               named) -> None:
    """A real process per executable: the console script turns the refusal into exit code 2,
    the name of the problem is in its output, and a bridge refused by a parameter check
    (strict_parameters) never started its control loop."""
    proc = start_node(executable, tmp_path, *args)
    try:
        code = proc.popen.wait(timeout=60)
    finally:
        proc.stop()
    log = proc.log()
    assert code == 2, f"{executable} {args} exited {code}:\n{log}"
    assert "refusing to start" in log and named in log, log
    assert "Traceback" not in log, log
    assert "control loop started" not in log, "a refused bridge started its control loop"


@pytest.mark.parametrize("refusal", [
    ("-p", "executor:=events"),
    ("-p", "strict_parameters:=true", "-p", "compresion:=lz4"),
])
def test_a_refused_recorder_writes_no_file(tmp_path, refusal) -> None:
    output = tmp_path / "refused.mcap"
    proc = start_node("recorder", tmp_path, "-p", f"output:={output}", *refusal)
    try:
        code = proc.popen.wait(timeout=60)
    finally:
        proc.stop()
    assert code == 2 and "refusing to start" in proc.log(), proc.log()
    assert not output.exists(), f"a refused recorder left {output} behind"


def test_model_file_that_fails_to_import_is_named(tmp_path) -> None:
    broken = tmp_path / "broken_model.py"
    broken.write_text("import exudyn\nraise RuntimeError('boom in the user model')\n")
    proc = start_node("mbs_sim", tmp_path, "-p", f"model:={broken}")
    code = proc.popen.wait(timeout=60)
    log = proc.log()
    assert code == 2 and "broken_model" in log and "boom in the user model" in log, log


def wrench(fx: float, frame: str = "panda_link0") -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
    msg.wrench.force.x = fx
    return msg


def test_mbs_sim_names_a_missing_start_pose_and_bad_wrenches(tmp_path) -> None:
    observer = Observer({})
    publisher = observer.node.create_publisher(WrenchStamped, "/franka/external_wrench", 10)
    sim = start_node("mbs_sim", tmp_path, "-p", "start_pose_timeout_s:=1.0")
    try:
        observer.wait_for(lambda: publisher.get_subscription_count() > 0, 30.0,
                          "mbs_sim's wrench subscription")
        for msg in (wrench(math.nan), wrench(math.inf), wrench(500.0), wrench(1.0, "tool0")):
            publisher.publish(msg)
            time.sleep(0.2)
        observer.wait_for(lambda: "still waiting after" in sim.log(), 20.0,
                          "mbs_sim to report the missing start pose")
    finally:
        sim.stop()
        observer.close()
    log = sim.log()
    assert "no start pose on /franka/ee_pose" in log, log
    assert "wrench rejected (non_finite)" in log, log
    assert "wrench rejected (spike)" in log and "500.0 N exceeds spike_force_n" in log, log
    assert "wrench in frame 'tool0', expected 'panda_link0': ignored" in log, log
    assert "4 wrenches rejected" in log, log


def test_recalibrate_service_restarts_the_wrench_calibration(tmp_path) -> None:
    from std_srvs.srv import Trigger

    observer = Observer({})
    sim = start_node("mbs_sim", tmp_path)
    try:
        client = observer.node.create_client(Trigger, "/mbs_sim/recalibrate")
        assert client.wait_for_service(timeout_sec=30.0)
        future = client.call_async(Trigger.Request())
        observer.wait_for(future.done, 10.0, "the recalibrate service")
        response = future.result()
        assert response.success
        assert "recalibrating from the next 250 wrench samples" in response.message
        observer.wait_for(lambda: "do not touch the robot" in sim.log(), 5.0, "the log line")
    finally:
        sim.stop()
        observer.close()


def test_the_bridge_names_a_sample_in_another_frame_and_ignores_a_wrench_with_nan(tmp_path):
    from exucobot_interfaces.msg import ReferenceSample

    observer = Observer({})
    samples = observer.node.create_publisher(ReferenceSample, "/exucobot/reference", 10)
    wrenches = observer.node.create_publisher(WrenchStamped, "/franka/user_wrench", 10)
    bridge = start_node("mock_panda", tmp_path)
    try:
        sample = ReferenceSample()
        sample.header.frame_id, sample.sequence = "world", 7
        broken = ReferenceSample()  # the right frame, a NaN position: the streamer rejects it
        broken.header.frame_id, broken.position.x = "panda_link0", math.nan

        def named_all() -> bool:  # a stream, as a node sends it, until the bridge has seen it
            samples.publish(sample)
            broken.sequence += 1
            samples.publish(broken)
            wrenches.publish(wrench(math.nan))
            log = bridge.log()
            return (("expected 'panda_link0': dropped" in log and "NaN/inf" in log
                     and "reference samples rejected" in log)
                    or bridge.popen.poll() is not None)

        observer.wait_for(named_all, 60.0, "the bridge to name all three")
    finally:
        code = bridge.stop()
        observer.close()
    log = bridge.log()
    assert "reference sample 7 in frame 'world', expected 'panda_link0': dropped" in log, log
    assert "user wrench with NaN/inf ignored" in log, log
    assert "reference samples rejected:" in log and "in total" in log, log
    assert code == 0, log


MISSPELLED = [  # (executable, the misspelled override, the name it should have been)
    ("mbs_sim", "effort.calibraton_samples:=50", "effort.calibration_samples"),
    ("mock_panda", "mock.push_force:=[5.0, 0.0, 0.0]", "mock.push_force_n"),
]


@pytest.mark.parametrize(("executable", "override", "meant"), MISSPELLED)
def test_a_misspelled_parameter_is_named_with_the_one_meant(tmp_path, executable, override,
                                                            meant) -> None:
    """Warned and ignored by default (with the haptic params file: nothing else is named);
    with strict_parameters the node refuses to start on it."""
    name = override.split(":=")[0]
    proc = start_node(executable, tmp_path, "-p", override)
    try:
        deadline = time.monotonic() + 120.0
        while f"parameter '{name}'" not in proc.log() and proc.popen.poll() is None \
                and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        proc.stop()
    log = proc.log()
    assert (f"parameter '{name}' is not a parameter of this node (did you mean '{meant}'?)"
            in log), log
    assert log.count("is not a parameter of this node") == 1, log  # the params file is clean
    (tmp_path / "strict").mkdir()
    strict = start_node(executable, tmp_path / "strict", "-p", override,
                        "-p", "strict_parameters:=true")
    try:
        code = strict.popen.wait(timeout=120)
    finally:
        strict.stop()
    assert code == 2 and "refusing to start: strict_parameters" in strict.log(), strict.log()
    assert f"'{name}'" in strict.log() and "Traceback" not in strict.log(), strict.log()
