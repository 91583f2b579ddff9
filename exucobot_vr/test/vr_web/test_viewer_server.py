"""The web viewer's server in this process (no ROS): the page's files, the WebSocket stream,
and every bad client: refused outside the range, dropped for garbage, an oversized message or
too many messages, each with a log line naming it; a stalled client gets frames dropped while
another client receives every newest frame."""

from __future__ import annotations

import contextlib
import json
import socket
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from vr_support.stalled_client import stalled_client
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

from exucobot_vr.web.viewer_server import ViewerServer, WebViewerError
from exucobot_vr.web.web_viewer_config import WebViewerConfig

SCENE = json.dumps({"type": "scene", "items": []})
WAIT_S = 30.0


class Logs:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def __call__(self, text: str) -> None:
        self.lines.append(text)

    def having(self, text: str) -> list[str]:
        return [line for line in self.lines if text in line]

    def wait_for(self, text: str) -> list[str]:
        """The lines with ``text``, waiting for the server's thread to log them (a wait)."""
        deadline = time.monotonic() + WAIT_S
        while not self.having(text) and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.having(text)


@pytest.fixture
def bundle(tmp_path: Path) -> Path:
    (tmp_path / "index.html").write_text("<!doctype html><title>viewer</title>")
    (tmp_path / "viewer.js").write_text("console.log('viewer');")
    (tmp_path.parent / "secret.txt").write_text("not served")
    return tmp_path


def _server(bundle: Path, logs: Logs, **config: object) -> ViewerServer:
    server = ViewerServer(WebViewerConfig(enable=True, port=0, bundle_dir=str(bundle),
                                          **config),  # type: ignore[arg-type]
                          SCENE, info=logs, warning=logs)
    server.start()
    return server


@pytest.fixture
def served(bundle: Path) -> Iterator[tuple[ViewerServer, Logs]]:
    logs = Logs()
    server = _server(bundle, logs)
    try:
        yield server, logs
    finally:
        server.stop()


@contextlib.contextmanager
def _client(server: ViewerServer) -> Iterator[ClientConnection]:
    with connect(f"ws://127.0.0.1:{server.port}/ws", max_size=None,
                 open_timeout=WAIT_S) as client:
        assert json.loads(client.recv(timeout=WAIT_S))["type"] == "scene"
        yield client


def _closed_code(client: ClientConnection) -> int | None:
    try:
        while True:
            client.recv(timeout=WAIT_S)
    except ConnectionClosed as exc:
        return exc.rcvd.code if exc.rcvd is not None else None


def test_the_page_and_its_script_are_served_and_nothing_outside_the_bundle(served) -> None:
    server, _ = served
    base = f"http://127.0.0.1:{server.port}"
    with urllib.request.urlopen(f"{base}/", timeout=WAIT_S) as reply:
        assert b"<title>viewer</title>" in reply.read()
    with urllib.request.urlopen(f"{base}/viewer.js", timeout=WAIT_S) as reply:
        assert reply.headers["Content-Type"] == "text/javascript"
    for path in ("/../secret.txt", "/%2e%2e/secret.txt", "/missing.js"):
        with pytest.raises(urllib.error.HTTPError, match="404"):
            urllib.request.urlopen(f"{base}{path}", timeout=WAIT_S)


def test_a_client_gets_the_scene_first_then_the_frames(served) -> None:
    server, logs = served
    with _client(server) as client:
        server.publish('{"type": "frame", "seq": 1}')
        assert json.loads(client.recv(timeout=WAIT_S))["seq"] == 1
    assert logs.having("web viewer: client 127.0.0.1:")


def test_a_client_outside_the_allowed_range_is_refused_with_a_log_line(bundle: Path) -> None:
    logs = Logs()
    server = _server(bundle, logs, allowed_clients=("192.168.10.0/24",))
    try:
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(f"http://127.0.0.1:{server.port}/", timeout=WAIT_S)
        with pytest.raises(Exception, match="403"):
            connect(f"ws://127.0.0.1:{server.port}/ws", open_timeout=WAIT_S)
    finally:
        server.stop()
    refused = logs.having("web viewer: refused client 127.0.0.1:")
    assert len(refused) == 2 and "outside web.allowed_clients (192.168.10.0/24)" in refused[0]
    assert server.refused == 2


@pytest.mark.parametrize(("message", "logged"), [
    ("hello", "not JSON: 'hello'"),
    ('{"type": "teleport"}', "unknown message type 'teleport'"),
    ('{"type": "registration", "pose": "here"}', "registration: controller must be an object"),
    (b"\x00" * 16, "a binary message (16 bytes)"),
])
def test_a_client_sending_garbage_is_dropped_with_a_log_line_naming_it(
        served, message: str | bytes, logged: str) -> None:
    server, logs = served
    with _client(server) as client:
        port = client.local_address[1]
        client.send(message)
        assert _closed_code(client) == 1008
    assert logs.having(f"web viewer: dropped client 127.0.0.1:{port}: {logged}")


def test_a_client_sending_an_oversized_message_is_dropped_with_a_log_line(served) -> None:
    server, logs = served
    with _client(server) as client:
        port = client.local_address[1]
        client.send("x" * 70_000)
        assert _closed_code(client) == 1009
    assert logs.wait_for(f"web viewer: dropped client 127.0.0.1:{port}: a message longer than "
                       "web.max_client_message_bytes=65536")


def test_a_client_sending_too_many_messages_is_dropped_with_a_log_line(served) -> None:
    server, logs = served
    shown = json.dumps({"type": "shown", "seq": 1, "stamp_ns": 1, "shown_unix_ns": 2})
    with _client(server) as client:
        port = client.local_address[1]
        with contextlib.suppress(ConnectionClosed):  # the drop may come before the last send
            for _ in range(1000):
                client.send(shown)
        assert _closed_code(client) == 1008
    assert logs.having(f"web viewer: dropped client 127.0.0.1:{port}: too much data: more than "
                       "240 messages/s")


def test_a_stalled_client_gets_frames_dropped_and_never_holds_up_another(served) -> None:
    server, _ = served
    stalled = stalled_client(server.port, WAIT_S)
    try:
        with _client(server) as fast:
            padding = "p" * 50_000  # a few frames fill the stalled client's buffers
            last = 0
            for seq in range(1, 201):
                server.publish(json.dumps({"type": "frame", "seq": seq, "pad": padding}))
                # the fast client reads as frames come: it sees the newest, in order
                while last < seq:
                    got = json.loads(fast.recv(timeout=WAIT_S))["seq"]
                    assert got > last
                    last = got
            assert last == 200
    finally:
        stalled.close()
    stats = {s.address: s for s in server.client_stats()}
    slow = [s for s in stats.values() if s.frames_sent < 200]
    assert slow, stats
    assert slow[0].frames_dropped > 0 and slow[0].frames_sent + slow[0].frames_dropped <= 200


def test_a_missing_bundle_is_refused_naming_where_it_was_looked_for(tmp_path: Path) -> None:
    server = ViewerServer(WebViewerConfig(enable=True, port=0, bundle_dir=str(tmp_path)),
                          SCENE, info=print, warning=print)
    with pytest.raises(WebViewerError, match=rf"no built front end at {tmp_path}.*make setup"):
        server.start()


def test_a_port_in_use_is_refused_naming_the_address(bundle: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        server = ViewerServer(WebViewerConfig(enable=True, port=port, bundle_dir=str(bundle)),
                              SCENE, info=print, warning=print)
        with pytest.raises(WebViewerError, match=rf"cannot serve on 127.0.0.1:{port}"):
            server.start()
