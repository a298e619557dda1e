"""Fixtures shared by the tests of the chapters' figures and reports: one fast experiment and a
small Monte Carlo, computed once per session; and the chapters that calibrate a camera, read
from the toc and the chapters' parameters cells. (The one build of the book, ``built_book``, is
in tests/conftest.py.)"""

import pytest

from bookbuild.parameters import notebook_parameters
from bookbuild.pipeline import book_notebooks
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
def camera_chapters():
    """The stems of the book's chapters (``book/_toc.yml``) that calibrate a camera from Table 1:
    those whose parameters cell declares the lens (``focal_length_mm``)."""
    return frozenset(nb.stem for nb in book_notebooks() if "focal_length_mm" in notebook_parameters(nb))
