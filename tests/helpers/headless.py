"""Open a page in headless Chromium over the DevTools protocol (stdlib only).

A small WebSocket client (RFC 6455: client frames masked, server frames read with
their 16- and 64-bit lengths and continuations) speaks the Chrome DevTools protocol to
a ``chromium --headless --remote-debugging-port=0`` started with a fresh profile.
:func:`open_page` navigates to a file and returns what the test asserts on: the
console errors and exceptions, every request's URL, each ``<img>``'s decoded size and
a screenshot.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["CHROMIUM", "INSTALL", "WINDOW", "PageLoad", "chromium_path", "open_page"]

CHROMIUM = "/usr/bin/chromium"
INSTALL = "apt-get install -y chromium"
_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--remote-debugging-port=0",
)
WINDOW = (1280, 1600)  # the browser window (px) a page opens in unless told otherwise


def chromium_path() -> str | None:
    """The Chromium binary: ``/usr/bin/chromium``, else ``chromium`` on the PATH."""
    return CHROMIUM if os.access(CHROMIUM, os.X_OK) else shutil.which("chromium")


@dataclass
class PageLoad:
    """What a page did while it loaded."""

    errors: list[str] = field(default_factory=list)  # console errors, exceptions, error log entries
    requests: list[str] = field(default_factory=list)  # every URL the page requested
    images: list[dict] = field(default_factory=list)  # per <img>: complete, naturalWidth, naturalHeight
    screenshot_png: bytes = b""
    values: dict = field(default_factory=dict)  # each expression asked for, evaluated in the loaded page


class _Socket:
    """A WebSocket connection to ``ws://host:port/path``, text frames only."""

    def __init__(self, url: str, timeout_s: float):
        host_port, _, path = url.removeprefix("ws://").partition("/")
        host, _, port = host_port.partition(":")
        self.stream = socket.create_connection((host, int(port)), timeout=timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET /{path} HTTP/1.1\r\nHost: {host_port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        self.stream.sendall(request.encode())
        response = b""
        while b"\r\n\r\n" not in response:
            chunk = self.stream.recv(4096)
            if not chunk:
                raise ConnectionError("DevTools closed the connection during the handshake")
            response += chunk
        head, _, self.buffer = response.partition(b"\r\n\r\n")
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError(f"DevTools refused the WebSocket: {head[:200]!r}")

    def _read(self, count: int) -> bytes:
        while len(self.buffer) < count:
            chunk = self.stream.recv(1 << 16)
            if not chunk:
                raise ConnectionError("DevTools closed the connection")
            self.buffer += chunk
        data, self.buffer = self.buffer[:count], self.buffer[count:]
        return data

    def send(self, text: str) -> None:
        payload = text.encode()
        header = bytes([0x81])
        if len(payload) < 126:
            header += bytes([0x80 | len(payload)])
        elif len(payload) < 1 << 16:
            header += bytes([0x80 | 126]) + struct.pack(">H", len(payload))
        else:
            header += bytes([0x80 | 127]) + struct.pack(">Q", len(payload))
        mask = os.urandom(4)
        self.stream.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def receive(self) -> str:
        message = b""
        while True:
            first, second = self._read(2)
            length = second & 0x7F
            if length == 126:
                (length,) = struct.unpack(">H", self._read(2))
            elif length == 127:
                (length,) = struct.unpack(">Q", self._read(8))
            payload = self._read(length)
            opcode = first & 0x0F
            if opcode == 0x8:
                raise ConnectionError("DevTools closed the WebSocket")
            if opcode in (0x1, 0x0):
                message += payload
                if first & 0x80:
                    return message.decode()


class _DevTools:
    """Commands and events of one page target."""

    def __init__(self, url: str, timeout_s: float):
        self.socket = _Socket(url, timeout_s)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        self.socket.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.receive())
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, method: str, deadline: float) -> None:
        while not any(event.get("method") == method for event in self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(f"no {method} before the deadline")
            self.events.append(json.loads(self.socket.receive()))


def _port(profile: Path, process: subprocess.Popen, deadline: float) -> int:
    marker = profile / "DevToolsActivePort"
    while not marker.exists() or not marker.read_text().strip():
        if process.poll() is not None:
            raise RuntimeError(f"chromium exited with {process.returncode}: {process.stderr.read()[-2000:]!r}")
        if time.monotonic() > deadline:
            raise TimeoutError("chromium wrote no DevToolsActivePort")
        time.sleep(0.1)
    return int(marker.read_text().split()[0])


def _errors(events: list[dict]) -> list[str]:
    errors = []
    for event in events:
        method, params = event.get("method"), event.get("params", {})
        if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            errors.append(" ".join(str(arg.get("value", arg.get("description"))) for arg in params.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            errors.append(str(params.get("exceptionDetails", {}).get("text")))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            errors.append(str(params["entry"].get("text")))
    return errors


def open_page(
    path: Path, timeout_s: float = 60.0, window: tuple[int, int] = WINDOW, expressions: dict[str, str] | None = None
) -> PageLoad:
    """Load ``path`` in a fresh headless Chromium of ``window`` (width, height in px) and
    report what happened; ``expressions`` (name: JavaScript) are evaluated once it has loaded.

    Raises
    ------
    FileNotFoundError
        Chromium is not installed (the message gives the install line).
    """
    binary = chromium_path()
    if binary is None:
        raise FileNotFoundError(f"{CHROMIUM} not found: install it with `{INSTALL}`")
    deadline = time.monotonic() + timeout_s
    # a renderer that outlives the browser by a moment may still write to the profile:
    # its removal is best-effort (seen once under load: "Directory not empty: Default")
    with tempfile.TemporaryDirectory(prefix="tuner-chromium-", ignore_cleanup_errors=True) as profile:
        process = subprocess.Popen(
            [binary, *_FLAGS, f"--window-size={window[0]},{window[1]}", f"--user-data-dir={profile}", "about:blank"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            port = _port(Path(profile), process, deadline)
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=timeout_s) as answer:
                targets = json.load(answer)
            page = next(target for target in targets if target.get("type") == "page")
            tools = _DevTools(page["webSocketDebuggerUrl"], timeout_s)
            for domain in ("Runtime", "Log", "Page", "Network"):
                tools.call(f"{domain}.enable")
            tools.call("Page.navigate", url=Path(path).resolve().as_uri())
            tools.wait_for("Page.loadEventFired", deadline)
            script = (
                "Array.from(document.images).map(i => ({complete: i.complete, naturalWidth: i.naturalWidth, "
                "naturalHeight: i.naturalHeight}))"
            )
            images = tools.call("Runtime.evaluate", expression=script, returnByValue=True)["result"]["value"]
            values = {
                name: tools.call("Runtime.evaluate", expression=text, returnByValue=True)["result"].get("value")
                for name, text in (expressions or {}).items()
            }
            shot = tools.call("Page.captureScreenshot", format="png")["data"]
            requests = [
                event["params"]["request"]["url"]
                for event in tools.events
                if event.get("method") == "Network.requestWillBeSent"
            ]
            return PageLoad(_errors(tools.events), requests, images, base64.b64decode(shot), values)
        finally:
            process.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(timeout=10)
            if process.poll() is None:
                process.kill()
                process.wait()
