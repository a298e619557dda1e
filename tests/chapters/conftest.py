"""Fixtures shared by the tests of the chapters' reports and figures: one fast experiment and a
small Monte Carlo, computed once per session."""

import pytest

from gmm_grasp.experiments.monte_carlo import monte_carlo
from gmm_grasp.experiments.success import run_experiment
from gmm_grasp.sim.layout import Layout


@pytest.fixture(scope="session")
def layout():
    return Layout.from_demonstrations()


@pytest.fixture(scope="session")
def draw(layout):
    """The whole experiment for seed 0 with the kinematic executor."""
    return run_experiment(0, layout=layout)


@pytest.fixture(scope="session")
def mc(layout):
    """The whole experiment over seeds 0-11 (kinematic executor)."""
    return monte_carlo(range(12), layout=layout)
