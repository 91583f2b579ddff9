"""A WebSocket client that completes the handshake on the viewer's `/ws` and never reads: the
slow client of the web viewer's test and benchmark."""

from __future__ import annotations

import base64
import os
import socket


def stalled_client(port: int, timeout_s: float = 30.0) -> socket.socket:
    """Connect to 127.0.0.1:`port`, upgrade to a WebSocket, and return the socket unread
    (its receive buffer shrunk to 4 KiB, so the server's sends back up soon)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  "Sec-WebSocket-Version: 13\r\n\r\n").encode())
    reply = b""
    while b"\r\n\r\n" not in reply:
        reply += sock.recv(1)
    if b" 101 " not in reply:
        sock.close()
        raise RuntimeError(f"the stalled client's handshake failed: {reply[:80]!r}")
    return sock
