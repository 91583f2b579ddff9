"""ViewerServer: the page (HTTP) and its WebSocket (``/ws``) on one port, on a thread of its own.

The node hands it the scene once (:meth:`start`) and a frame per tick (:meth:`publish`, which
never blocks: it only schedules the frame onto the server's event loop). Each client has a
:class:`~exucobot_vr.web.latest_slot.LatestSlot` and a sender task: a client that reads slowly
gets the newest frame when it is ready again, the frames in between are dropped and counted;
neither the node nor another client waits for it.

Refused with a log line naming the client: an address outside ``web.allowed_clients`` (HTTP 403);
dropped: a message that is not the protocol's, longer than ``web.max_client_message_bytes``, or
more messages than ``web.max_client_messages_per_s``.
"""

from __future__ import annotations

import asyncio
import mimetypes
import ssl
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from exucobot_vr.errors import ExucobotVrError
from exucobot_vr.web.latest_slot import LatestSlot
from exucobot_vr.web.message_budget import MessageBudget
from exucobot_vr.web.viewer_messages import (
    ClientMessage,
    ClientMessageError,
    ShownFrame,
    parse_client_message,
)
from exucobot_vr.web.web_viewer_config import WebViewerConfig

WS_PATH = "/ws"
SHOWN_KEPT = 100_000
"""How many 'shown' reports are kept (for the latency figures)."""
REQUESTS_KEPT = 64
"""Registration and device messages waiting for the node (the oldest go first)."""
CONTROL_KEPT = 16
"""Messages to a page besides frames (registration answers) waiting to be sent."""
MESSAGE_TOO_BIG = 1009
POLICY_VIOLATION = 1008

Log = Callable[[str], None]


class WebViewerError(ExucobotVrError):
    """The web viewer cannot serve (bundle not built, address not available)."""


@dataclass
class ClientStats:
    address: str
    frames_sent: int = 0
    frames_dropped: int = 0
    bytes_sent: int = 0
    connected_ns: int = 0


@dataclass
class _Client:
    stats: ClientStats
    connection: ServerConnection
    slot: LatestSlot[str] = field(default_factory=LatestSlot)
    control: deque[str] = field(default_factory=lambda: deque(maxlen=CONTROL_KEPT))
    wakeup: asyncio.Event = field(default_factory=asyncio.Event)
    budget: MessageBudget | None = None


@dataclass(frozen=True)
class Shown:
    """A 'shown' report: which client, which frame, state stamp and draw time (ns), and when
    the server received it (wall clock, ns)."""

    client: str
    report: ShownFrame
    received_unix_ns: int


def _peer(connection: ServerConnection) -> str:
    address = connection.remote_address
    if not address:
        return "unknown client"
    host, port = address[0], address[1]
    return f"[{host}]:{port}" if ":" in str(host) else f"{host}:{port}"


class ViewerServer:
    """Serves ``bundle`` (index.html, viewer.js) and streams the scene to WebSocket clients.

    Args:
        config: the ``web.*`` parameters.
        scene_text: the scene message, sent once to each client on connect.
        info, warning: log functions (the node's logger).
        tls: an SSL context to serve HTTPS / WSS, or None for plain HTTP.
    """

    def __init__(self, config: WebViewerConfig, scene_text: str, info: Log, warning: Log,
                 tls: ssl.SSLContext | None = None) -> None:
        self._config = config
        self._range = config.client_range
        self._bundle = config.bundle_path.resolve()
        self._scene_text = scene_text
        self._info, self._warning = info, warning
        self.tls = tls
        self._loop = asyncio.new_event_loop()
        self._thread: threading.Thread | None = None
        self._server: Server | None = None
        self._stopped: asyncio.Future[None] | None = None
        self._clients: dict[str, _Client] = {}
        self._lock = threading.Lock()
        self._closed: list[ClientStats] = []
        self.shown: deque[Shown] = deque(maxlen=SHOWN_KEPT)
        self._requests: deque[tuple[str, ClientMessage]] = deque(maxlen=REQUESTS_KEPT)
        self.refused = 0
        self.dropped_clients = 0
        self.frames_published = 0
        self.port = 0

    # ------------------------------------------------------------------ node side
    def start(self, timeout_s: float = 10.0) -> int:
        """Bind and serve; return the port. Raises WebViewerError (no bundle, bind failed)."""
        index = self._bundle / "index.html"
        if not index.is_file():
            raise WebViewerError(
                f"web viewer: no built front end at {self._bundle} (no index.html); the setup "
                "step builds it with npm (`make setup`; exucobot_vr/web: npm ci && npm run "
                "build), or set web.bundle_dir")
        started = threading.Event()
        failure: list[BaseException] = []

        def run() -> None:
            asyncio.set_event_loop(self._loop)
            try:
                self._loop.run_until_complete(self._serve(started))
            except BaseException as exc:  # reported to start(); nothing else awaits it
                failure.append(exc)
                started.set()

        self._thread = threading.Thread(target=run, name="web_viewer", daemon=True)
        self._thread.start()
        if not started.wait(timeout_s):
            raise WebViewerError(f"web viewer: the server did not start within {timeout_s} s")
        if failure:
            raise WebViewerError(f"web viewer: cannot serve on {self._config.host}:"
                                 f"{self._config.port}: {failure[0]}") from failure[0]
        return self.port

    def publish(self, frame_text: str) -> None:
        """Offer a frame to every client; returns at once (safe from any thread)."""
        if self._stopped is None or self._loop.is_closed():
            return
        try:
            self._loop.call_soon_threadsafe(self._offer, frame_text)
        except RuntimeError:  # the loop closed meanwhile
            return

    def take_requests(self) -> list[tuple[str, ClientMessage]]:
        """Registration and device messages received since the last call: (client, message)."""
        taken = []
        while self._requests:
            taken.append(self._requests.popleft())
        return taken

    def broadcast(self, text: str) -> None:
        """Send ``text`` to every page, besides the frames (never dropped for a newer frame)."""
        if self._stopped is None or self._loop.is_closed():
            return
        try:
            self._loop.call_soon_threadsafe(self._offer_control, text)
        except RuntimeError:
            return

    def stop(self) -> None:
        if self._thread is None:
            return
        stopped = self._stopped

        def finish() -> None:
            if stopped is not None and not stopped.done():
                stopped.set_result(None)

        if not self._loop.is_closed():
            self._loop.call_soon_threadsafe(finish)
        self._thread.join(10.0)
        self._thread = None

    def client_stats(self) -> list[ClientStats]:
        """Connected and closed clients (copies)."""
        with self._lock:
            for client in self._clients.values():
                client.stats.frames_dropped = client.slot.dropped
            live = [c.stats for c in self._clients.values()]
            return [ClientStats(**vars(s)) for s in (*self._closed, *live)]

    @property
    def clients(self) -> int:
        with self._lock:
            return len(self._clients)

    def counters(self) -> dict[str, object]:
        stats = self.client_stats()
        return {"port": self.port, "clients": self.clients, "refused": self.refused,
                "dropped_clients": self.dropped_clients,
                "frames_published": self.frames_published,
                "frames_sent": sum(s.frames_sent for s in stats),
                "frames_dropped": sum(s.frames_dropped for s in stats),
                "bytes_sent": sum(s.bytes_sent for s in stats)}

    # ------------------------------------------------------------------ server side
    async def _serve(self, started: threading.Event) -> None:
        self._stopped = self._loop.create_future()
        # close_timeout: a dropped client that floods the server is not read any more (max_queue)
        # and never sees its close frame answered; it is cut after 1 s instead of 10
        async with serve(self._handle, self._config.host, self._config.port,
                         process_request=self._process_request, ssl=self.tls,
                         compression=None, max_size=self._config.max_client_message_bytes,
                         max_queue=4, close_timeout=1.0) as server:
            self._server = server
            self.port = int(next(iter(server.sockets)).getsockname()[1])
            started.set()
            await self._stopped

    def _process_request(self, connection: ServerConnection, request: Request) -> Response | None:
        peer = _peer(connection)
        host = str(connection.remote_address[0]) if connection.remote_address else ""
        if not self._range.allows(host):
            self.refused += 1
            self._warning(f"web viewer: refused client {peer}: outside web.allowed_clients "
                          f"({self._range.describe()})")
            return connection.respond(403, "this address is not among web.allowed_clients\n")
        path = request.path.split("?", 1)[0]
        if path == WS_PATH:
            return None  # the WebSocket handshake
        return self._static(connection, path)

    def _static(self, connection: ServerConnection, path: str) -> Response:
        name = "index.html" if path in ("", "/") else path.lstrip("/")
        target = (self._bundle / name).resolve()
        if not target.is_file() or self._bundle not in target.parents:
            return connection.respond(404, f"not found: {path}\n")
        body = target.read_bytes()
        kind = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        if target.suffix in (".js", ".mjs"):
            kind = "text/javascript"
        headers = Headers([("Content-Type", kind), ("Content-Length", str(len(body))),
                           ("Cache-Control", "no-store")])
        return Response(200, "OK", headers, body)

    def _offer(self, text: str) -> None:
        self.frames_published += 1
        for client in self._clients.values():
            client.slot.offer(text)
            client.wakeup.set()

    def _offer_control(self, text: str) -> None:
        for client in self._clients.values():
            client.control.append(text)
            client.wakeup.set()

    async def _handle(self, connection: ServerConnection) -> None:
        peer = _peer(connection)
        rate = self._config.max_client_messages_per_s
        client = _Client(ClientStats(peer, connected_ns=time.time_ns()), connection,
                         budget=MessageBudget(rate, burst=rate))
        with self._lock:
            self._clients[peer] = client
        self._info(f"web viewer: client {peer} connected ({len(self._clients)} connected)")
        sender = asyncio.create_task(self._send(client))
        try:
            await self._receive(client)
        finally:
            sender.cancel()
            with self._lock:
                self._clients.pop(peer, None)
                self._closed.append(client.stats)
            client.stats.frames_dropped = client.slot.dropped
            self._info(f"web viewer: client {peer} left: {client.stats.frames_sent} frames sent, "
                       f"{client.stats.frames_dropped} dropped for a slow connection")

    async def _send(self, client: _Client) -> None:
        try:
            await client.connection.send(self._scene_text)
            client.stats.bytes_sent += len(self._scene_text)
            while True:
                await client.wakeup.wait()
                client.wakeup.clear()
                while client.control:
                    control = client.control.popleft()
                    await client.connection.send(control)
                    client.stats.bytes_sent += len(control)
                text = client.slot.take()
                if text is None:
                    continue
                await client.connection.send(text)
                client.stats.frames_sent += 1
                client.stats.bytes_sent += len(text)
        except ConnectionClosed:
            return

    async def _receive(self, client: _Client) -> None:
        peer = client.stats.address
        try:
            async for message in client.connection:
                budget = client.budget
                if budget is not None and not budget.spend(time.monotonic_ns()):
                    await self._drop(client, "too much data: more than "
                                     f"{self._config.max_client_messages_per_s:g} messages/s")
                    return
                try:
                    report = parse_client_message(message)
                except ClientMessageError as exc:
                    await self._drop(client, str(exc))
                    return
                if isinstance(report, ShownFrame):
                    self.shown.append(Shown(peer, report, time.time_ns()))
                else:
                    self._requests.append((peer, report))
        except ConnectionClosed as exc:
            if exc.sent is not None and exc.sent.code == MESSAGE_TOO_BIG:
                self.dropped_clients += 1
                self._warning(f"web viewer: dropped client {peer}: a message longer than "
                              f"web.max_client_message_bytes="
                              f"{self._config.max_client_message_bytes}")

    async def _drop(self, client: _Client, reason: str) -> None:
        self.dropped_clients += 1
        self._warning(f"web viewer: dropped client {client.stats.address}: {reason}")
        await client.connection.close(POLICY_VIOLATION, reason[:120])
