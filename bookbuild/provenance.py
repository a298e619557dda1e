"""Where a build came from: the git commit, the lock's hash, the shipped data, the machine.

Everything here is a fact about the inputs of a run, recorded in each results JSON
(:func:`provenance`) and on the book's "Reproducing this book" page; nothing depends on the time.
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

from bookbuild.config import CONFIG

REPO_ROOT = CONFIG.root
PACKAGE_DIRS = tuple(REPO_ROOT / name for name in CONFIG.packages)
LOCK_FILE = CONFIG.lock
DATA_DIR = CONFIG.data


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: Path) -> str | None:
    """The file's SHA-256, or ``None`` if it does not exist."""
    try:
        return sha256_bytes(Path(path).read_bytes())
    except FileNotFoundError:
        return None


def sha256_tree(root: Path, files: Iterable[Path]) -> str:
    """One hash over the relative names and contents of ``files`` (sorted), so a rename counts."""
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def data_sha256(data_dir: Path = DATA_DIR) -> str:
    """Hash of the shipped data files (Tables 1 and 2), which the chapters read by default."""
    return sha256_tree(data_dir, [p for p in data_dir.glob("*.csv") if p.is_file()])


def lock_sha256(lock: Path = LOCK_FILE) -> str | None:
    return sha256_file(lock)


def git_commit(repo: Path = REPO_ROOT) -> str | None:
    """``HEAD``'s commit, suffixed ``-dirty`` when tracked files differ from it; ``None`` outside git."""
    try:
        head = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    return head + ("-dirty" if status.strip() else "")


def provenance() -> dict[str, str | None]:
    """What every results JSON records about its inputs besides its parameters."""
    return {"git_commit": git_commit(), "lock_sha256": lock_sha256()}


def machine() -> dict[str, str | int | None]:
    """The machine a build ran on (for the reproducing page only: it is not an input)."""
    return {
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "implementation": sys.implementation.name,
        "platform": platform.platform(),
        "machine": platform.machine(),
    }
