"""Fixtures shared by the tests of the chapters' figures and reports: one fast experiment and a
small Monte Carlo, computed once per session; and one build of the whole book for every test that
inspects the HTML (``test_build``, ``test_browser``, ``test_links``)."""

import os
import shutil

import pytest

from gmm_grasp.book.pipeline import BOOK_DIR, build_book
from gmm_grasp.experiments.monte_carlo import monte_carlo
from gmm_grasp.experiments.success import run_experiment
from gmm_grasp.sim.layout import Layout


@pytest.fixture(scope="session")
def layout():
    return Layout.from_demonstrations()


@pytest.fixture(scope="session")
def draw(layout):
    """The whole experiment for seed 0 on the fast platforms."""
    return run_experiment(0, layout=layout)


@pytest.fixture(scope="session")
def mc(layout):
    """The whole experiment over seeds 0-11 (fast platforms)."""
    return monte_carlo(range(12), layout=layout)


@pytest.fixture(scope="session")
def built_book(tmp_path_factory):
    """The book built once per session into a copy: ``(html_dir, results_dir, timing)``.

    The copy leaves out ``_build`` and the executed ``chapters`` of the working tree, so the
    build executes every notebook itself (a few minutes) and never touches ``book/``.
    """
    root = tmp_path_factory.mktemp("book")
    book = root / "book"
    shutil.copytree(BOOK_DIR, book, ignore=shutil.ignore_patterns("_build", "chapters", ".staging-*"))
    timing = build_book(
        book_dir=book, results_dir=root / "results", jobs=os.cpu_count() or 1, log=lambda *a: None
    )
    return book / "_build" / "html", root / "results", timing
