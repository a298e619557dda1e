"""The paper's numbers, defined once: what section 4.2 reports and the constants it chose.

Chapters compare their results with these (tables show them beside ours, figures draw them as
reference lines, summaries glue them for the prose). Rates are fractions in [0, 1] unless a name
ends in ``_PCT``; a (model, platform) key is as in :data:`gmm_grasp.chapters.style.COMBO_KEYS`.
"""

from __future__ import annotations

#: The paper's success rates (section 4.2): Fig. 10 18.3 %, Fig. 11 81.7 %, Fig. 12 75 % (of 60).
PAPER_RATES: dict[tuple[str, str], float | None] = {
    ("original", "plain"): None,
    ("original", "perturbed"): 0.183,
    ("improved", "plain"): 0.817,
    ("improved", "perturbed"): 0.75,
}
#: The paper's gap between its simulation and its real robot for the improved model (81.7 − 75 %).
PAPER_GAP: float = 0.817 - 0.75
#: "only six new data were needed" (section 4.2).
PAPER_NEW_SAMPLES: int = 6
#: The paper's percentages are given to 0.1 %: "at or above 81.7 %" means a rate >= 0.8165.
PAPER_RATE_ROUNDING = 0.0005
#: The improved model's success in the paper's simulation, in %, as chapters 4 and 8 quote it.
PAPER_SUCCESS_IMPROVED_SIM_PCT: float = 100 * PAPER_RATES[("improved", "plain")]

#: The sweeps over constants the paper chose (eqs. 22-23, the acceptance rule, the prior), as
#: opposed to the cell's errors, the new area's position and the number of demonstrations.
PAPER_CONSTANTS: tuple[str, ...] = (
    "kappa",
    "lam",
    "acceptance_mm",
    "prior_mean_strength",
    "prior_cov_strength",
)
