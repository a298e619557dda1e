"""Benchmark the book: the time each chapter takes to execute, against a kernel's fixed cost.

Every chapter is executed with papermill exactly as ``make book`` does (default parameters, into a
temporary copy of the book), and its wall time is printed beside the cost of executing an empty
notebook with the same kernel in the same run — the reference that says how much of a chapter is
computation and how much is papermill and a kernel starting. The total is compared with the
5-minute budget of ``make book`` on a 2-core machine.

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_book.py`` (about 2-3 minutes).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path

from bookbuild.pipeline import BOOK_DIR, execute_book, execute_staged

BUDGET_S = 300.0


def empty_notebook_seconds(workdir: Path) -> float:
    """Execute a notebook with only a parameters cell and one Results record (the chapters' minimum)."""
    nb = {
        "cells": [
            {"cell_type": "code", "id": "params", "metadata": {"tags": ["parameters"]},
             "source": ["seed: int = 0  # a seed\n"], "outputs": [], "execution_count": None},
            {"cell_type": "code", "id": "record", "metadata": {}, "outputs": [], "execution_count": None,
             "source": ["from bookbuild.results import Results\n", 'Results("empty").record("seed", seed)\n']},
        ],
        "metadata": {"kernelspec": {"name": "gmm-grasp", "display_name": "Python (gmm-grasp)", "language": "python"}},
        "nbformat": 4,
        "nbformat_minor": 5,
    }  # fmt: skip
    path = workdir / "empty.ipynb"
    path.write_text(json.dumps(nb), encoding="utf-8")
    staging = workdir / "staging"
    staging.mkdir()
    start = time.perf_counter()
    execute_staged(path, {}, staging)
    return time.perf_counter() - start


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="gmm_grasp_bench_book_") as tmp:
        root = Path(tmp)
        reference = empty_notebook_seconds(root)
        book = root / "book"
        shutil.copytree(BOOK_DIR, book, ignore=shutil.ignore_patterns("_build", "chapters", ".staging-*"))
        timing = execute_book(book_dir=book, results_dir=root / "results", log=lambda *a: None)
    total = sum(timing.values())
    print(f"empty notebook (kernel start + papermill): {reference:.1f} s")
    print(f"{'chapter':24s} {'seconds':>8s} {'x empty':>8s}")
    for stem, seconds in timing.items():
        print(f"{stem:24s} {seconds:8.1f} {seconds / reference:8.1f}")
    print(f"{'all chapters':24s} {total:8.1f} {total / reference:8.1f}   "
          f"({total / BUDGET_S:.0%} of the {BUDGET_S / 60:.0f}-minute budget, before Sphinx)")  # fmt: skip


if __name__ == "__main__":
    main()
