"""WebViewerConfig: the web viewer's parameters (``web.*`` of vr_sync)."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

from exucobot_vr.errors import VrConfigError
from exucobot_vr.web.client_range import ClientRange

SOURCE_BUNDLE_DIR = Path(__file__).resolve().parents[2] / "web" / "dist"
"""Where the setup step builds the front end (exucobot_vr/web, `npm run build`)."""
INSTALLED_BUNDLE_DIR = Path(sys.prefix) / "share" / "exucobot_vr" / "web"
"""Where a colcon install puts the built page (setup.py's data_files)."""
DEFAULT_BUNDLE_DIR = SOURCE_BUNDLE_DIR if (SOURCE_BUNDLE_DIR / "index.html").is_file() or not (
    INSTALLED_BUNDLE_DIR / "index.html").is_file() else INSTALLED_BUNDLE_DIR
"""The source tree's build (the venv's editable install), else the installed one."""
STATE_DIR = Path.home() / ".local" / "state" / "exucobot"
DEFAULT_REGISTRATION_FILE = STATE_DIR / "web_registration.json"
"""Where the last registration is kept for the next session."""
DEFAULT_CERTIFICATE_DIR = STATE_DIR / "web_tls"
"""Where the generated certificate is kept (cert.pem, key.pem)."""


@dataclass(frozen=True)
class WebViewerConfig:
    """The HTTP + WebSocket server of the headset view.

    Loopback by default: a headset on the LAN needs ``host`` set to this PC's address on the
    link and its network in ``allowed_clients`` (and HTTPS, which WebXR needs off loopback).
    """

    enable: bool = False
    host: str = "127.0.0.1"
    """Address the server binds to (loopback by default)."""
    port: int = 8765
    """TCP port of the page and of its WebSocket (``/ws``); 0 picks a free one (logged)."""
    https: bool = False
    """Serve HTTPS and WSS with the certificate in ``certificate_dir`` (generated if missing):
    WebXR on a headset on the LAN needs a secure context; loopback works without."""
    certificate_dir: str = ""
    """cert.pem and key.pem; empty: DEFAULT_CERTIFICATE_DIR."""
    allowed_clients: tuple[str, ...] = ("127.0.0.0/8", "::1/128")
    """Networks whose clients are served; any other is refused with a log line."""
    bundle_dir: str = ""
    """The built front end (index.html, viewer.js); empty: the one the setup step builds."""
    max_client_message_bytes: int = 65536
    """A client message longer than this drops the client."""
    max_client_messages_per_s: float = 240.0
    """A client sending more messages than this (averaged over a second) is dropped."""
    page_stale_after_s: float = 1.0
    """The page shows stale when no frame arrived for this long (the stream stopped)."""
    registration_file: str = ""
    """The last accepted registration (JSON), loaded at start; empty: DEFAULT_REGISTRATION_FILE."""
    max_registration_distance_m: float = 2.0
    """A registration whose knob is farther than this from the robot base is refused."""
    device_topic_prefix: str = "/vr/device/"
    """Registered device poses go out as PoseStamped on <prefix><name> (VR frame)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "allowed_clients", tuple(str(c) for c in self.allowed_clients))
        if not self.host:
            raise VrConfigError("web.host is empty; give the address to bind, e.g. 127.0.0.1")
        if not 0 <= self.port <= 65535:
            raise VrConfigError(f"web.port={self.port} must be in 0..65535 (0: a free port)")
        ClientRange.parse(self.allowed_clients)
        if self.max_client_message_bytes < 256:
            raise VrConfigError(f"web.max_client_message_bytes={self.max_client_message_bytes} "
                                "must be >= 256")
        if not self.device_topic_prefix.startswith("/") or not self.device_topic_prefix.endswith(
                "/"):
            raise VrConfigError(f"web.device_topic_prefix={self.device_topic_prefix!r} must "
                                "start and end with '/', e.g. /vr/device/")
        for name in ("max_client_messages_per_s", "page_stale_after_s",
                     "max_registration_distance_m"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise VrConfigError(f"web.{name}={value!r} must be > 0")

    @property
    def client_range(self) -> ClientRange:
        return ClientRange.parse(self.allowed_clients)

    @property
    def registration_path(self) -> Path:
        return Path(self.registration_file) if self.registration_file else \
            DEFAULT_REGISTRATION_FILE

    @property
    def certificate_path(self) -> Path:
        return Path(self.certificate_dir) if self.certificate_dir else DEFAULT_CERTIFICATE_DIR

    @property
    def bundle_path(self) -> Path:
        return Path(self.bundle_dir) if self.bundle_dir else DEFAULT_BUNDLE_DIR
