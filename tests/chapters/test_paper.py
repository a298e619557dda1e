"""The paper's numbers (gmm_grasp.chapters.paper) agree with each other and with what the chapters
sweep: one definition, no second copy that could drift."""

import pytest

from gmm_grasp.chapters.paper import (
    PAPER_CONSTANTS,
    PAPER_GAP,
    PAPER_RATE_ROUNDING,
    PAPER_RATES,
    PAPER_SUCCESS_IMPROVED_SIM_PCT,
)
from gmm_grasp.experiments.sweep import SENSITIVITY_DEFAULTS


def test_the_gap_and_the_percentages_derive_from_the_rates():
    assert PAPER_GAP == pytest.approx(
        PAPER_RATES[("improved", "plain")] - PAPER_RATES[("improved", "perturbed")]
    )
    assert PAPER_SUCCESS_IMPROVED_SIM_PCT == pytest.approx(100 * PAPER_RATES[("improved", "plain")])


def test_the_rounding_is_half_of_the_printed_last_digit():
    # the paper prints rates to 0.1 %, i.e. to 0.001 as a fraction
    for rate in (r for r in PAPER_RATES.values() if r is not None):
        assert round(rate, 3) == rate
    assert PAPER_RATE_ROUNDING == pytest.approx(0.001 / 2)


def test_the_paper_constants_are_sweeps_chapter_8_runs():
    assert set(PAPER_CONSTANTS) <= set(SENSITIVITY_DEFAULTS)
    assert len(set(PAPER_CONSTANTS)) == len(PAPER_CONSTANTS)
