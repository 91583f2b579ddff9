from __future__ import annotations

import numpy as np
import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.view_config import ViewConfig


@pytest.mark.parametrize("timeout_s", [0.0, -1.0, float("nan")])
def test_a_renderer_startup_timeout_that_is_not_positive_is_refused_by_name(
        timeout_s: float) -> None:
    with pytest.raises(VrConfigError, match=r"view.startup_timeout_s=.* must be > 0 s"):
        ViewConfig(startup_timeout_s=timeout_s)


def test_the_default_view_puts_mbs_z_against_gravity_screen_up() -> None:
    view = ViewConfig()
    pivot_u, pivot_v = view.pixel_of(np.zeros(3))
    tip_u, tip_v = view.pixel_of(np.array([0.0, 0.0, -0.5]))  # hanging, gravity along -z
    right_u, _ = view.pixel_of(np.array([0.1, 0.0, 0.0]))
    assert tip_v > pivot_v and tip_u == pytest.approx(pivot_u)  # v grows downwards
    assert right_u > pivot_u
