"""Headless Chromium for the browser tests, started the one way this machine allows.

Debian's ``chromium`` (installed by ``.ci/run``) runs as root only with ``--no-sandbox``; without
the background-networking flags it keeps trying to reach Google's hosts on a closed network. The
host-resolver rule makes every name lookup fail, so a page that needs the network shows it.

Two ways to drive it:

* :func:`run_chromium` runs one command-line job (``--dump-dom URL``, ``--screenshot``) and exits;
* :class:`DevTools` starts one browser and talks the DevTools protocol to it over a websocket:
  open a tab per page, collect its console messages and exceptions, evaluate JavaScript and take
  screenshots, and kill the browser at the end (it is a context manager).
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest

#: The flags every run uses (see the module docstring for why).
BASE_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)

#: WebGL without a GPU. With ``--disable-gpu`` WebGL runs on SwiftShader, the CPU rasteriser
#: behind ANGLE (the context reports "ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device ...))").
#: Chromium 150 still falls back to it on its own, but logs "Automatic fallback to software WebGL
#: has been deprecated. Please use the --enable-unsafe-swiftshader flag" and will drop the
#: fallback; the flag opts in explicitly ("unsafe" concerns untrusted pages, these are the
#: book's own). ``--use-angle=swiftshader`` changes nothing here (same renderer, same warning).
WEBGL_FLAGS = ("--enable-unsafe-swiftshader",)

INSTALL_HINT = "apt-get install -y chromium"


def chromium_path() -> str:
    """The Chromium executable; skips the test where none is installed (fails under CI)."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: .ci/run must install Debian's chromium package")
        pytest.skip(f"headless chromium not installed (CI installs it; locally: {INSTALL_HINT})")
    return found


def run_chromium(
    profile: Path, *args: str, virtual_time_ms: int = 8000, timeout: float = 120
) -> subprocess.CompletedProcess:
    """Run headless Chromium with a fresh profile in ``profile`` and extra ``args`` (e.g.
    ``--dump-dom URL``); returns the finished process with its text output."""
    profile.mkdir(parents=True, exist_ok=True)
    return subprocess.run(
        [
            chromium_path(),
            *BASE_FLAGS,
            f"--user-data-dir={profile}",
            f"--virtual-time-budget={virtual_time_ms}",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
    )


class DevToolsError(RuntimeError):
    """The browser did not start, answered a command with an error, or timed out."""


class DevTools:
    """One headless Chromium driven over the DevTools protocol (one websocket, flat sessions).

    Parameters
    ----------
    profile : Path
        A fresh folder for ``--user-data-dir``; Chromium writes ``DevToolsActivePort`` there.
    flags : tuple of str
        Flags added to :data:`BASE_FLAGS` (e.g. :data:`WEBGL_FLAGS`, ``--window-size=W,H``).
    timeout : float
        Default seconds to wait for the browser to start and for each command's answer.

    Each tab is a target attached with ``flatten=True``: its commands carry the tab's
    ``sessionId`` and its events are collected per session (:meth:`events`), so one reader serves
    all tabs without threads.
    """

    def __init__(self, profile: Path, flags: tuple[str, ...] = (), *, timeout: float = 60):
        import websocket  # websocket-client, only needed by the DevTools tests

        self.timeout = timeout
        self._next_id = 0
        self._events: dict[str | None, list[dict]] = {}
        self._targets: dict[str, str] = {}  # session id -> target id of each open tab
        self.ws = None
        profile = Path(profile)
        profile.mkdir(parents=True, exist_ok=True)
        port_file = profile / "DevToolsActivePort"
        port_file.unlink(missing_ok=True)
        self._stderr = open(profile / "chromium.stderr", "w+b")  # closed in close()
        self.proc = subprocess.Popen(
            [
                chromium_path(),
                *BASE_FLAGS,
                *flags,
                f"--user-data-dir={profile}",
                "--remote-debugging-port=0",  # any free port, written to DevToolsActivePort
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=self._stderr,
            # its own process group: close() can then kill the renderer and GPU processes too,
            # by this group's id, if the browser does not exit when asked
            start_new_session=True,
        )
        try:
            port, path = self._wait_for_port(port_file)
            self.ws = websocket.create_connection(
                f"ws://127.0.0.1:{port}{path}", timeout=timeout, suppress_origin=True
            )
        except BaseException:
            self.close()
            raise

    def _wait_for_port(self, port_file: Path) -> tuple[int, str]:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise DevToolsError(f"chromium exited with {self.proc.returncode}:\n{self.stderr_tail()}")
            lines = port_file.read_text().split("\n") if port_file.is_file() else []
            if len(lines) >= 2 and lines[0].strip().isdigit() and lines[1].startswith("/devtools/"):
                return int(lines[0]), lines[1].strip()
            time.sleep(0.05)
        raise DevToolsError(f"no {port_file} after {self.timeout} s:\n{self.stderr_tail()}")

    def stderr_tail(self, n: int = 2000) -> str:
        """The end of Chromium's stderr (for error messages)."""
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")[-n:]

    # ------------------------------------------------------------------ protocol

    def send(
        self,
        method: str,
        params: dict | None = None,
        *,
        session: str | None = None,
        timeout: float | None = None,
    ) -> dict:
        """Send one command and return its ``result``; events that arrive meanwhile are kept."""
        self._next_id += 1
        msg_id = self._next_id
        msg = {"id": msg_id, "method": method, "params": params or {}}
        if session is not None:
            msg["sessionId"] = session
        self.ws.send(json.dumps(msg))
        reply = self._read_until(lambda m: m.get("id") == msg_id, timeout, f"the answer to {method}")
        if "error" in reply:
            raise DevToolsError(f"{method} failed: {reply['error']}")
        return reply.get("result", {})

    def _read_until(self, done: Callable[[dict], bool], timeout: float | None, what: str) -> dict:
        import websocket

        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DevToolsError(f"timed out waiting for {what}")
            self.ws.settimeout(left)
            try:
                msg = json.loads(self.ws.recv())
            except websocket.WebSocketTimeoutException:
                raise DevToolsError(f"timed out waiting for {what}") from None
            except websocket.WebSocketConnectionClosedException:
                raise DevToolsError(f"chromium closed the connection:\n{self.stderr_tail()}") from None
            if "method" in msg:
                self._events.setdefault(msg.get("sessionId"), []).append(msg)
            if done(msg):
                return msg

    def wait_event(
        self, method: str, *, session: str | None = None, timeout: float | None = None, since: int = 0
    ) -> dict:
        """The first event ``method`` of ``session`` at or after index ``since`` of its events,
        waiting for it if it has not arrived yet."""
        for ev in self._events.get(session, [])[since:]:
            if ev["method"] == method:
                return ev
        return self._read_until(
            lambda m: m.get("method") == method and m.get("sessionId") == session, timeout, method
        )

    def events(self, session: str | None = None) -> list[dict]:
        """Every event received so far for ``session`` (None: the browser's own)."""
        return self._events.get(session, [])

    # ------------------------------------------------------------------ tabs

    def new_tab(self, width: int = 1280, height: int = 900) -> str:
        """Open a blank tab of the given viewport size; return its session id (Runtime, Log and
        Page events enabled)."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        self._targets[session] = target
        for domain in ("Page", "Runtime", "Log"):
            self.send(f"{domain}.enable", session=session)
        self.send(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
            session=session,
        )
        return session

    def navigate(self, session: str, url: str, *, timeout: float | None = None) -> None:
        """Load ``url`` in the tab and wait for its load event (which waits for its iframes)."""
        since = len(self.events(session))
        reply = self.send("Page.navigate", {"url": url}, session=session, timeout=timeout)
        if reply.get("errorText"):
            raise DevToolsError(f"navigating to {url}: {reply['errorText']}")
        self.wait_event("Page.loadEventFired", session=session, timeout=timeout, since=since)

    def evaluate(self, session: str, expression: str, *, timeout: float | None = None):
        """The JSON value of ``expression`` in the tab (promises awaited); a thrown exception
        raises :class:`DevToolsError` with its description."""
        reply = self.send(
            "Runtime.evaluate",
            {"expression": expression, "awaitPromise": True, "returnByValue": True},
            session=session,
            timeout=timeout,
        )
        if "exceptionDetails" in reply:
            details = reply["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text")
            raise DevToolsError(f"evaluating JavaScript failed: {text}")
        return reply["result"].get("value")

    def screenshot(
        self, session: str, path: Path, *, full_page: bool = True, timeout: float | None = None
    ) -> Path:
        """Save a PNG of the tab (the whole page, not only the viewport, if ``full_page``)."""
        params: dict = {"format": "png"}
        if full_page:
            params["captureBeyondViewport"] = True
        data = self.send("Page.captureScreenshot", params, session=session, timeout=timeout)["data"]
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(data))
        return path

    def close_tab(self, session: str) -> None:
        target = self._targets.pop(session, None)
        if target is not None:
            self.send("Target.closeTarget", {"targetId": target})
        self._events.pop(session, None)

    # ------------------------------------------------------------------ lifetime

    def close(self) -> None:
        """Ask the browser to quit, kill its process group if it does not (idempotent)."""
        if self.ws is not None:
            try:
                self.send("Browser.close", timeout=10)
            except Exception:  # the browser may already be gone; it is killed below
                pass
            try:
                self.ws.close()
            except Exception:
                pass
            self.ws = None
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)  # leftover renderers, even after a clean exit
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:  # until the kernel has removed the whole group
                os.killpg(self.proc.pid, 0)
                time.sleep(0.05)
        except (ProcessLookupError, PermissionError):
            pass
        if self.proc.poll() is None:
            self.proc.wait(timeout=30)
        if not self._stderr.closed:
            self._stderr.close()

    def __enter__(self) -> DevTools:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
