from __future__ import annotations

import numpy as np

from exucobot_vr.devices import DeviceSelection
from exucobot_vr.devices.web_source import WebDeviceSource
from exucobot_vr.tracking.rigid_transform import RigidTransform

S = 1_000_000_000


def test_the_pages_devices_are_picked_by_name_as_the_hand_tracker() -> None:
    source = WebDeviceSource()
    source.update({"hand_right": RigidTransform.from_translation([1.0, 1.2, 0.3]),
                   "controller_left": RigidTransform.identity()}, now_ns=10 * S)
    _, hand = DeviceSelection(hand_tracker_serial="hand_right").pick(source.poll(10 * S))
    assert hand is not None and hand.device_class == "hand"
    assert np.allclose(hand.T_vr_device.translation_m, [1.0, 1.2, 0.3])


def test_a_device_the_page_stopped_reporting_is_left_out_after_half_a_second() -> None:
    source = WebDeviceSource()
    source.update({"hand_right": RigidTransform.identity()}, now_ns=10 * S)
    assert "hand_right" in source.poll(10 * S + S // 2)
    assert source.poll(10 * S + S // 2 + 1) == {}
