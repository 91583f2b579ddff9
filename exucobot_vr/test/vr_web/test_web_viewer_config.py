from __future__ import annotations

import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.web.web_viewer_config import WebViewerConfig


def test_the_default_serves_loopback_only() -> None:
    config = WebViewerConfig()
    assert config.host == "127.0.0.1" and not config.enable
    assert config.client_range.allows("127.0.0.1") and not config.client_range.allows("10.0.0.2")


@pytest.mark.parametrize(("field", "value", "message"), [
    ("port", 70000, r"web.port=70000 must be in 0..65535"),
    ("host", "", r"web.host is empty"),
    ("allowed_clients", ("everyone",), r"'everyone' is not an address or network"),
    ("max_client_message_bytes", 10, r"web.max_client_message_bytes=10 must be >= 256"),
    ("max_client_messages_per_s", 0.0, r"web.max_client_messages_per_s=0.0 must be > 0"),
    ("page_stale_after_s", float("nan"), r"web.page_stale_after_s=nan must be > 0"),
])
def test_a_bad_value_is_refused_by_name(field: str, value: object, message: str) -> None:
    with pytest.raises(VrConfigError, match=message):
        WebViewerConfig(**{field: value})  # type: ignore[arg-type]
