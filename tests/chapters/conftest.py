"""Fixtures shared by the tests of the chapters' reports and figures: a small Monte Carlo,
computed once per session (the cell ``layout`` and one experiment ``draw`` are in tests/conftest.py)."""

import pytest

from gmm_grasp.experiments.monte_carlo import monte_carlo


@pytest.fixture(scope="session")
def mc(layout):
    """The whole experiment over seeds 0-11 (kinematic executor)."""
    return monte_carlo(range(12), layout=layout)
