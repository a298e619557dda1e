"""Where a build came from: the git commit, the lock's hash, the library's source, the machine.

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

REPO_ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIR = REPO_ROOT / "gmm_grasp"
LOCK_FILE = REPO_ROOT / "environment.lock"
DATA_DIR = REPO_ROOT / "data"

#: The package files whose content can change what a chapter computes.
_SOURCE_SUFFIXES = (".py", ".json", ".urdf")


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


def library_sha256(package_dir: Path = PACKAGE_DIR) -> str:
    """Hash of the library's source and package data (``__pycache__`` excluded)."""
    files = [
        p
        for p in package_dir.rglob("*")
        if p.is_file() and p.suffix in _SOURCE_SUFFIXES and "__pycache__" not in p.parts
    ]
    return sha256_tree(package_dir, files)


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
