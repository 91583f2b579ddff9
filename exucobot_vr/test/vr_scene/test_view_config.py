from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.view_config import ViewConfig


@pytest.mark.parametrize("timeout_s", [0.0, -1.0, float("nan")])
def test_a_renderer_startup_timeout_that_is_not_positive_is_refused_by_name(
        timeout_s: float) -> None:
    with pytest.raises(VrConfigError, match=r"view.startup_timeout_s=.* must be > 0 s"):
        ViewConfig(startup_timeout_s=timeout_s)
