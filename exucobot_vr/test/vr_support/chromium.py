"""Debian's Chromium, headless, driven over the DevTools protocol (a WebSocket; no driver).

``HeadlessChromium`` starts the browser on a private profile, opens one page at a fixed
viewport size and offers what the browser tests need: navigate, evaluate an expression, wait
until one is true (a wait, not a verdict: it fails with the page's state), and a screenshot.
"""

from __future__ import annotations

import base64
import contextlib
import io
import itertools
import json
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from websockets.sync.client import ClientConnection, connect

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--no-first-run",
         # WebGL on SwiftShader (software), the page is our own: Chromium asks for the opt-in
         "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         # a page in the background must still draw (requestAnimationFrame)
         "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
         "--disable-backgrounding-occluded-windows")
STARTUP_S = 60.0


def chromium_executable() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


class PageError(AssertionError):
    """The page did not reach a state it was waited for; the message carries its state."""


class HeadlessChromium:
    def __init__(self, width_px: int = 640, height_px: int = 480,
                 extra_flags: tuple[str, ...] = ()) -> None:
        executable = chromium_executable()
        if executable is None:
            raise RuntimeError("no chromium on PATH; tools/system_packages.txt lists it for the "
                               "setup step (apt-get install chromium)")
        self.width_px, self.height_px = width_px, height_px
        self._profile = Path(tempfile.mkdtemp(prefix="exucobot_chromium_"))
        self._log = (self._profile / "chromium.log").open("w")
        self.process = subprocess.Popen(
            [executable, *FLAGS, *extra_flags, "--remote-debugging-port=0",
             f"--user-data-dir={self._profile}", f"--window-size={width_px},{height_px}",
             "about:blank"], stdout=self._log, stderr=subprocess.STDOUT)
        self._ids = itertools.count(1)
        self._stack = contextlib.ExitStack()
        self.console: list[str] = []
        self._ws = self._connect_page()
        self.call("Runtime.enable")
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", width=width_px, height=height_px,
                  deviceScaleFactor=1, mobile=False)

    def _connect_page(self) -> ClientConnection:
        active = self._profile / "DevToolsActivePort"
        deadline = time.monotonic() + STARTUP_S
        while not active.is_file() or not active.read_text().strip():
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"chromium did not start (exit {self.process.poll()}): "
                                   f"{self.log()[-2000:]}")
            time.sleep(0.05)
        port = int(active.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as reply:
            targets = json.load(reply)
        page = next(t for t in targets if t["type"] == "page")
        return self._stack.enter_context(
            connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=30))

    def log(self) -> str:
        self._log.flush()
        return (self._profile / "chromium.log").read_text(errors="replace")

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """One DevTools command; returns its result (events in between are kept as console)."""
        ident = next(self._ids)
        self._ws.send(json.dumps({"id": ident, "method": method, "params": params}))
        while True:
            message = json.loads(self._ws.recv(timeout=60))
            if message.get("id") == ident:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                result: dict[str, Any] = message.get("result", {})
                return result
            if message.get("method") == "Runtime.consoleAPICalled":
                args = message["params"].get("args", [])
                self.console.append(" ".join(str(a.get("value", a.get("description", "")))
                                             for a in args))
            elif message.get("method") == "Runtime.exceptionThrown":
                details = message["params"]["exceptionDetails"]
                thrown = details.get("exception", {}).get("description", details.get("text"))
                self.console.append(f"exception: {thrown}")

    def navigate(self, url: str) -> None:
        self.call("Page.navigate", url=url)

    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True,
                           awaitPromise=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"{expression}: {result['exceptionDetails']}")
        return result["result"].get("value")

    def wait_until(self, expression: str, timeout_s: float, what: str,
                   state: str = "window.exucobotViewer") -> Any:
        """Poll ``expression`` until it is truthy; fail naming ``what`` with the page's
        ``state`` and console."""
        deadline = time.monotonic() + timeout_s
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise PageError(f"the page did not reach '{what}' within {timeout_s} s: "
                                f"{json.dumps(self.evaluate(state))}; console: "
                                f"{self.console[-10:]}")
            time.sleep(0.05)

    def screenshot(self) -> np.ndarray:
        """The viewport as RGB, (height, width, 3) uint8."""
        data = self.call("Page.captureScreenshot", format="png")["data"]
        image = Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")
        return np.asarray(image)

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._stack.close()
        self.process.terminate()
        try:
            self.process.wait(10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(10)
        self._log.close()
        shutil.rmtree(self._profile, ignore_errors=True)
