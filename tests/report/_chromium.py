"""A real headless Chromium, driven over the DevTools protocol on a pipe (no library needed).

:func:`render` opens a local page in Chromium started with ``--remote-debugging-pipe`` (the
protocol's JSON messages, NUL-terminated, on file descriptors 3 and 4, as puppeteer's pipe
mode uses them), records every request the page makes (``Network.requestWillBeSent``, and any
that failed), waits for its load event, evaluates a JavaScript expression in it and takes a
screenshot.  The browser runs with a new empty profile and without any background networking,
so what is requested is what the page asks for.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field

#: The Debian package's binary first (``apt-get install chromium``), then the other names.
BINARIES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--mute-audio", "--remote-debugging-pipe")


def chromium() -> str | None:
    """The path of a Chromium binary on this machine, or None."""
    return next((p for p in map(shutil.which, BINARIES) if p), None)


@dataclass
class Rendered:
    """What the page did: its requests (URLs), failed loads, the expression's value, the
    screenshot (PNG bytes)."""

    requests: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    value: object = None
    screenshot: bytes = b""


class _Pipe:
    """The DevTools protocol over Chromium's fds 3 (its input) and 4 (its output)."""

    def __init__(self, binary: str, profile: str):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()

        def fds():  # in the child: its fd 3 reads our commands, its fd 4 writes the replies
            high = [fcntl.fcntl(fd, fcntl.F_DUPFD, 10) for fd in (to_child_r, from_child_w)]
            os.dup2(high[0], 3)
            os.dup2(high[1], 4)

        self.proc = subprocess.Popen(  # (3 and 4 kept open when the others are closed)
            [binary, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=fds, pass_fds=(3, 4), close_fds=True)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buffer, self._next, self.events = b"", 0, []

    def send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self._next += 1
        msg = {"id": self._next, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._to_child, json.dumps(msg).encode() + b"\0")
        return self._next

    def _read(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._from_child], [], [], left)[0]:
                raise TimeoutError("Chromium did not answer in time")
            chunk = os.read(self._from_child, 1 << 16)
            if not chunk:
                raise RuntimeError("Chromium closed the DevTools pipe")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 60.0) -> dict:
        """Send a command and wait for its reply (events that arrive meanwhile are kept)."""
        wanted, deadline = self.send(method, params, session), time.monotonic() + timeout
        while True:
            msg = self._read(deadline)
            if msg.get("id") == wanted:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, method: str, timeout: float = 60.0) -> dict:
        """The first event ``method`` (one already received, or the next to come)."""
        for msg in self.events:
            if msg.get("method") == method:
                return msg
        deadline = time.monotonic() + timeout
        while True:
            msg = self._read(deadline)
            self.events.append(msg)
            if msg.get("method") == method:
                return msg

    def close(self) -> None:
        try:
            self.send("Browser.close")
            self.proc.wait(timeout=10)
        except Exception:  # noqa: BLE001 - whatever happened, the browser must go
            self.proc.kill()
            self.proc.wait()
        finally:
            os.close(self._to_child)
            os.close(self._from_child)


def render(url: str, expression: str, width: int = 1200, height: int = 1600,
           timeout: float = 90.0) -> Rendered:
    """Open ``url`` in headless Chromium: its requests, ``expression``'s value once the page
    has loaded, and a screenshot of the first ``width`` × ``height`` pixels."""
    binary = chromium()
    if binary is None:
        raise FileNotFoundError("no Chromium on this machine")
    with tempfile.TemporaryDirectory(prefix="symfall-chromium-") as profile:
        pipe = _Pipe(binary, profile)
        try:
            return _load(pipe, url, expression, width, height, timeout)
        finally:
            pipe.close()


def _load(pipe: _Pipe, url: str, expression: str, width: int, height: int,
          timeout: float) -> Rendered:
    target = pipe.call("Target.createTarget", {"url": "about:blank"}, timeout=timeout)
    session = pipe.call("Target.attachToTarget", {"targetId": target["targetId"],
                                                  "flatten": True})["sessionId"]
    for domain in ("Page.enable", "Network.enable", "Runtime.enable"):
        pipe.call(domain, session=session)
    pipe.call("Emulation.setDeviceMetricsOverride", {"width": width, "height": height,
                                                     "deviceScaleFactor": 1, "mobile": False},
              session=session)
    pipe.events.clear()
    pipe.call("Page.navigate", {"url": url}, session=session)
    pipe.wait_for("Page.loadEventFired", timeout=timeout)
    value = pipe.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                           "awaitPromise": True}, session=session)
    shot = pipe.call("Page.captureScreenshot", {"format": "png"}, session=session)
    out = Rendered(value=(value.get("result") or {}).get("value"),
                   screenshot=base64.b64decode(shot["data"]))
    for msg in pipe.events:
        params = msg.get("params") or {}
        if msg.get("method") == "Network.requestWillBeSent":
            out.requests.append(params["request"]["url"])
        elif msg.get("method") == "Network.loadingFailed":
            out.failed.append(params.get("errorText"))
    return out


def render_pages(urls: list[str], expression: str, timeout: float = 90.0) -> dict[str, Rendered]:
    """:func:`render` of each of ``urls`` in one browser (a new tab a page): {url: what the
    page did}."""
    binary = chromium()
    if binary is None:
        raise FileNotFoundError("no Chromium on this machine")
    out = {}
    with tempfile.TemporaryDirectory(prefix="symfall-chromium-") as profile:
        pipe = _Pipe(binary, profile)
        try:
            for url in urls:
                out[url] = _load(pipe, url, expression, 1200, 900, timeout)
        finally:
            pipe.close()
    return out
