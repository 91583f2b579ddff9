"""The headset view in an immersive session on an emulated headset: iwer's Meta Quest 3 (npm,
added to a copy of the page under test only) in headless Chromium, vr_sync a real process
placing the model from the end-effector pose this test publishes. The page enters the session
and renders XR frames; the emulated controller's tip is put at a known pose and its trigger
pressed (then the tracked right hand pinches); vr_sync registers the robot base in the
headset's space from it, stores the registration in its file, answers the page, and publishes
the registered controller (hand) as /vr/device/controller_right (hand_right), VR frame, and
draws the hand from it (devices.source web, hand_right as the hand tracker). A touch
with a knob 2.5 m from the base is refused with the reason. What only real hardware can show
(a headset's tracking, its browser's WebXR, real hand tracking, passthrough): not here.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from vr_support.chromium import HeadlessChromium, chromium_executable
from vr_support.processes import private_dir, wait_for_log
from vr_support.state_publisher import StatePublisher

from exucobot_bridge.harness.processes import NodeProcess, Observer, start_node
from exucobot_bridge.model import InteractiveModel
from exucobot_vr.tracking import TrackingChain, TrackingConfig
from exucobot_vr.web.registration import KNOB_RADIUS_M, RegistrationStore
from exucobot_vr.web.web_viewer_config import DEFAULT_BUNDLE_DIR

pytestmark = pytest.mark.dds

START_S = 300.0
EVENT_S = 60.0
HEADSET = Path(__file__).parent / "emulated_headset" / "dist" / "emulated_headset.js"
EE_BASE_M = (0.45, 0.05, 0.40)
"""The knob (end effector) in the robot base frame, m."""
TIP_XR_M = (0.3, 1.1, -0.6)
"""Where the test puts the controller's tip (its target ray's origin) in the headset's space."""
YAW_RAD = 0.4
"""The controller points (at the robot) this far from the XR space's -z, about its up axis
(+y), level."""


@dataclass
class Session:
    node: NodeProcess
    publisher: StatePublisher
    observer: Observer
    browser: HeadlessChromium
    url: str
    registration_file: Path


def _page_with_emulated_headset(directory: Path) -> Path:
    """The served page with iwer's runtime loaded before the viewer (the real page never has
    it): a copy of the built bundle plus emulated_headset.js."""
    for name in ("index.html", "viewer.js"):
        shutil.copy(DEFAULT_BUNDLE_DIR / name, directory / name)
    shutil.copy(HEADSET, directory / "emulated_headset.js")
    index = directory / "index.html"
    html = index.read_text()
    viewer_tag = '<script type="module" src="viewer.js"></script>'
    assert viewer_tag in html
    index.write_text(html.replace(viewer_tag, '<script type="module" '
                                  'src="emulated_headset.js"></script>\n' + viewer_tag))
    return directory


@pytest.fixture(scope="module")
def session() -> Iterator[Session]:
    if chromium_executable() is None:
        pytest.fail("no chromium: tools/system_packages.txt lists it; run `make setup` as root")
    for built in (DEFAULT_BUNDLE_DIR / "index.html", HEADSET):
        if not built.is_file():
            pytest.fail(f"{built} is not built; `make setup` builds it with npm")
    with private_dir("web_xr") as root:
        page = root / "page"
        page.mkdir()
        _page_with_emulated_headset(page)
        registration_file = root / "state" / "registration.json"
        node = start_node("vr_sync", root, "-p", "render:=false", "-p", "ee_source:=pose",
                          "-p", "devices.source:=web",
                          "-p", "devices.hand_tracker_serial:=hand_right",
                          "-p", "web.enable:=true",
                          "-p", "web.port:=0", "-p", f"web.bundle_dir:={page}",
                          "-p", f"web.registration_file:={registration_file}",
                          params_file=None)
        publisher = StatePublisher()
        observer = Observer({"/vr/device/controller_right": PoseStamped,
                             "/vr/device/hand_right": PoseStamped})
        browser = None
        try:
            wait_for_log(node, "mirroring model", START_S)
            match = re.search(r"web viewer: serving (http://\S+/)", node.log())
            assert match, node.log()[-3000:]
            assert "registration: none yet" in node.log()
            sim = InteractiveModel.load("pendulum")
            publisher.hold_ee(EE_BASE_M)
            publisher.hold(sim.system_state())
            wait_for_log(node, "placed the model", EVENT_S)
            browser = HeadlessChromium(640, 480)
            yield Session(node, publisher, observer, browser, match.group(1), registration_file)
        finally:
            if browser is not None:
                browser.close()
            observer.close()
            publisher.close()
            node.stop()


def _controller_at(browser: HeadlessChromium, tip_xr_m: tuple[float, float, float],
                   yaw_rad: float) -> None:
    x, y, z = tip_xr_m
    browser.evaluate(f"(() => {{ const c = window.emulatedHeadset.controllers.right;"
                     f" c.position.set({x}, {y}, {z});"
                     f" c.quaternion.set(0, {np.sin(yaw_rad / 2)}, 0, {np.cos(yaw_rad / 2)});"
                     f" return true; }})()")


def _press_trigger(browser: HeadlessChromium) -> None:
    """Press and release the right trigger, a few XR frames each."""
    for value in (1, 0):
        frames = browser.evaluate("window.exucobotViewer.xrFrames")
        browser.evaluate(f"window.emulatedHeadset.controllers.right"
                         f".updateButtonValue('trigger', {value})")
        browser.wait_until(f"window.exucobotViewer.xrFrames > {frames + 5}", EVENT_S,
                           "five XR frames with the trigger " + ("down" if value else "up"))


def test_the_page_enters_an_immersive_session_and_renders_xr_frames(session: Session) -> None:
    browser = session.browser
    browser.navigate(session.url)
    mode = browser.wait_until("document.getElementById('enter')?.dataset.mode", EVENT_S,
                              "the page offering an immersive session")
    assert mode in ("immersive-ar", "immersive-vr")
    browser.call("Runtime.evaluate", expression="document.getElementById('enter').click()",
                 userGesture=True)
    browser.wait_until("window.exucobotViewer.xr && window.exucobotViewer.xrFrames > 30",
                       EVENT_S, "30 XR frames")
    assert browser.evaluate("window.exucobotViewer.xrMode") == mode


def test_a_knob_far_from_the_base_is_refused_with_the_reason(session: Session) -> None:
    session.publisher.hold_ee((2.5, 0.0, 0.0))  # a wrong end-effector reading
    browser = session.browser
    _controller_at(browser, TIP_XR_M, YAW_RAD)
    try:
        # the node must have the far reading before the touch: wait for its knob to move
        _wait_for_knob(session, (2.5, 0.0, 0.0))
        _press_trigger(browser)
        answer = browser.wait_until("window.exucobotViewer.registration", EVENT_S,
                                    "vr_sync's answer to the registration")
    finally:
        session.publisher.hold_ee(EE_BASE_M)
    assert answer["accepted"] is False
    assert "the knob is 2.50 m from the robot base, farther than 2 m" in answer["text"]
    assert "registration from 127.0.0.1:" in session.node.log()
    assert not session.registration_file.exists()


def _wait_for_knob(session: Session, ee_base_m: tuple[float, float, float]) -> None:
    """Until the page shows the knob where vr_sync's tracking chain puts ``ee_base_m``."""
    chain = TrackingChain(TrackingConfig())
    knob_vr = chain.ee_position_vr_m(np.array(ee_base_m))
    session.browser.wait_until(
        "(() => { const v = window.exucobotViewer; return v.knobWorld && "
        f"Math.hypot(v.knobWorld[0] - {knob_vr[0]}, v.knobWorld[1] - {knob_vr[1]}, "
        f"v.knobWorld[2] - {knob_vr[2]}) < 1e-3; }})()", EVENT_S,
        f"the knob at the end effector {ee_base_m}")


def test_a_touch_of_the_knob_registers_stores_and_publishes_the_controller(
        session: Session) -> None:
    browser = session.browser
    _wait_for_knob(session, EE_BASE_M)
    browser.evaluate("window.exucobotViewer.registration = null")
    _controller_at(browser, TIP_XR_M, YAW_RAD)
    _press_trigger(browser)
    answer = browser.wait_until("window.exucobotViewer.registration", EVENT_S,
                                "vr_sync's answer to the registration")
    assert answer["accepted"] is True, answer
    sent = browser.evaluate("window.exucobotViewer.registrationSent")
    assert np.allclose(sent["position_m"], TIP_XR_M, atol=1e-6)  # the emulated tip, as set

    stored = RegistrationStore(session.registration_file).load()
    assert stored is not None
    T_xr_base = stored.T_xr_robotbase
    pointing = np.array([-np.sin(YAW_RAD), 0.0, -np.cos(YAW_RAD)])  # the controller's -z
    knob_xr = np.array(TIP_XR_M) + KNOB_RADIUS_M * pointing  # the tip touched its surface
    assert np.allclose(T_xr_base.apply(np.array(EE_BASE_M)), knob_xr, atol=1e-6)
    assert np.allclose(T_xr_base.rotation[:, 2], [0.0, 1.0, 0.0], atol=1e-6)  # base z up
    assert np.allclose(T_xr_base.rotation[:, 0], -pointing, atol=1e-6)  # pointing at the robot
    assert json.loads(session.registration_file.read_text())["ee_base_m"] == list(EE_BASE_M)

    # the registered controller, VR frame: its tip one knob radius before the knob's centre
    observer = session.observer
    observer.wait_for(lambda: len(observer.get("/vr/device/controller_right")) > 0, EVENT_S,
                      "a registered controller pose")
    msg = observer.get("/vr/device/controller_right")[-1].msg
    chain = TrackingChain(TrackingConfig())
    knob_vr = chain.ee_position_vr_m(np.array(EE_BASE_M))
    p = msg.pose.position
    assert msg.header.frame_id == "vr"
    gap_m = np.linalg.norm(np.array([p.x, p.y, p.z]) - knob_vr)
    assert abs(gap_m - KNOB_RADIUS_M) < 1e-4, ([p.x, p.y, p.z], knob_vr)
    # ... and the page's world is now the headset's space: the knob drawn at the tip
    knob_world = browser.wait_until(
        "(() => { const v = window.exucobotViewer; return v.knobWorld && "
        f"Math.hypot(v.knobWorld[0] - {knob_xr[0]}, v.knobWorld[1] - {knob_xr[1]}, "
        f"v.knobWorld[2] - {knob_xr[2]}) < 1e-3 && v.knobWorld; }})()", EVENT_S,
        "the knob drawn against the controller's tip in the headset's space")
    assert np.allclose(knob_world, knob_xr, atol=1e-3)


def test_a_pinch_with_a_tracked_hand_registers_at_the_pinch_and_publishes_the_hand(
        session: Session) -> None:
    browser = session.browser
    browser.evaluate("window.exucobotViewer.registration = null")
    x, y, z = TIP_XR_M
    browser.evaluate("(() => { const d = window.emulatedHeadset; d.primaryInputMode = 'hand';"
                     f" const h = d.hands.right; h.position.set({x}, {y}, {z});"
                     f" h.quaternion.set(0, {np.sin(YAW_RAD / 2)}, 0, {np.cos(YAW_RAD / 2)});"
                     " return true; })()")
    frames = browser.evaluate("window.exucobotViewer.xrFrames")
    browser.wait_until(f"window.exucobotViewer.xrFrames > {frames + 5}", EVENT_S,
                       "five XR frames with hands")
    for value in (1, 0):
        frames = browser.evaluate("window.exucobotViewer.xrFrames")
        browser.evaluate(f"window.emulatedHeadset.hands.right.updatePinchValue({value})")
        browser.wait_until(f"window.exucobotViewer.xrFrames > {frames + 5}", EVENT_S,
                           "five XR frames with the pinch " + ("closed" if value else "open"))
    answer = browser.wait_until("window.exucobotViewer.registration", EVENT_S,
                                "vr_sync's answer to the pinch")
    assert answer["accepted"] is True, answer
    pinch = np.array(browser.evaluate("window.exucobotViewer.registrationSent.position_m"))
    assert np.linalg.norm(pinch - TIP_XR_M) < 0.25  # between thumb and index, near the hand
    stored = RegistrationStore(session.registration_file).load()
    assert stored is not None
    assert np.allclose(stored.T_xr_robotbase.apply(np.array(EE_BASE_M)), pinch, atol=1e-6)
    observer = session.observer
    observer.wait_for(lambda: len(observer.get("/vr/device/hand_right")) > 0, EVENT_S,
                      "a registered hand pose")
    assert observer.get("/vr/device/hand_right")[-1].msg.header.frame_id == "vr"
    # devices.source web: the tracking chain takes the registered hand as the hand tracker
    browser.wait_until("window.exucobotViewer.handVisible", EVENT_S,
                       "the hand model drawn from the registered hand")
