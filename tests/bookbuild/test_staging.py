"""Tests for bookbuild.staging: staging folders carry their owner and are swept when it died."""

import os
import subprocess
import sys
import time

from bookbuild import staging


def _dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_staging_folder_names_its_process(tmp_path):
    path = staging.staging_dir(tmp_path / "out")
    assert path.parent == tmp_path / "out" and path.name.startswith(f".staging-{os.getpid()}-")
    assert staging.sweep_stale(tmp_path / "out") == []  # ours: alive


def test_sweep_removes_dead_owners_and_old_legacy_folders_only(tmp_path):
    dead = tmp_path / f".staging-{_dead_pid()}-x"
    old_trash = tmp_path / f".old-{_dead_pid()}-chapters"
    legacy_old, legacy_new = tmp_path / ".staging-abc", tmp_path / ".staging-def"
    other = tmp_path / "chapters"
    for d in (dead, old_trash, legacy_old, legacy_new, other):
        d.mkdir()
    past = time.time() - 2 * staging.LEGACY_AGE_S
    os.utime(legacy_old, (past, past))
    removed = staging.sweep_stale(tmp_path)
    assert sorted(p.name for p in removed) == sorted([dead.name, old_trash.name, legacy_old.name])
    assert legacy_new.exists() and other.exists()


def test_replace_dir_swaps_whole_directories(tmp_path):
    old, new = tmp_path / "html", tmp_path / "new"
    old.mkdir()
    (old / "a").write_text("old")
    new.mkdir()
    (new / "b").write_text("new")
    staging.replace_dir(new, old)
    assert [p.name for p in old.iterdir()] == ["b"] and not new.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["html"]
