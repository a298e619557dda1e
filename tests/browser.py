"""Headless Chromium for the browser tests, started the one way this machine allows.

Debian's ``chromium`` (installed by ``.ci/run``) runs as root only with ``--no-sandbox``; without
the background-networking flags it keeps trying to reach Google's hosts on a closed network. The
host-resolver rule makes every name lookup fail, so a page that needs the network shows it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest


def chromium_path() -> str:
    """The Chromium executable; skips the test where none is installed (fails under CI)."""
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: .ci/run must install Debian's chromium package")
        pytest.skip("headless chromium not installed (CI installs it)")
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
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}",
            "--host-resolver-rules=MAP * ~NOTFOUND",
            f"--virtual-time-budget={virtual_time_ms}",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
