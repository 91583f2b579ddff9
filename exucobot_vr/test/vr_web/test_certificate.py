"""HTTPS for a headset on the LAN: the generated certificate names the served address, is kept
for the next session, and the viewer's server speaks HTTPS and WSS with it."""

from __future__ import annotations

import json
import ssl
import subprocess
import urllib.request
from pathlib import Path

import pytest
from websockets.sync.client import connect

from exucobot_vr.web.certificate import (
    CertificateError,
    ensure_certificate,
    server_context,
)
from exucobot_vr.web.viewer_server import ViewerServer
from exucobot_vr.web.web_viewer_config import WebViewerConfig


def _names(cert: Path) -> str:
    return subprocess.run(["openssl", "x509", "-in", str(cert), "-noout", "-ext",
                           "subjectAltName"], capture_output=True, text=True, check=True).stdout


def test_the_certificate_names_the_served_address_and_is_kept_for_the_next_session(
        tmp_path: Path) -> None:
    cert, key = ensure_certificate(tmp_path, "192.168.10.2")
    assert "IP Address:192.168.10.2" in _names(cert) and "IP Address:127.0.0.1" in _names(cert)
    made = cert.read_bytes()
    assert ensure_certificate(tmp_path, "192.168.10.2") == (cert, key)
    assert cert.read_bytes() == made  # not made anew
    ensure_certificate(tmp_path, "headset-pc.local")  # another address: a new certificate
    assert "DNS:headset-pc.local" in _names(cert) and cert.read_bytes() != made


def test_the_server_speaks_https_and_wss_with_it(tmp_path: Path) -> None:
    bundle = tmp_path / "bundle"
    bundle.mkdir()
    (bundle / "index.html").write_text("<title>secure viewer</title>")
    cert, key = ensure_certificate(tmp_path / "tls", "127.0.0.1")
    server = ViewerServer(WebViewerConfig(enable=True, port=0, bundle_dir=str(bundle)),
                          json.dumps({"type": "scene"}), info=print, warning=print,
                          tls=server_context(cert, key))
    server.start()
    try:
        trusting = ssl.create_default_context(cafile=str(cert))
        with urllib.request.urlopen(f"https://127.0.0.1:{server.port}/", context=trusting,
                                    timeout=30) as reply:
            assert b"secure viewer" in reply.read()
        with connect(f"wss://127.0.0.1:{server.port}/ws", ssl=trusting,
                     open_timeout=30) as client:
            assert json.loads(client.recv(timeout=30))["type"] == "scene"
    finally:
        server.stop()


def test_a_key_that_does_not_fit_the_certificate_is_refused_naming_both(tmp_path: Path) -> None:
    cert, _ = ensure_certificate(tmp_path / "a", "127.0.0.1")
    _, other_key = ensure_certificate(tmp_path / "b", "127.0.0.1")
    with pytest.raises(CertificateError, match=rf"cannot use the certificate {cert} with "
                                               rf"{other_key}"):
        server_context(cert, other_key)
