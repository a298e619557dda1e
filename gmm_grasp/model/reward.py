"""The improved model's evaluation mechanism: reward (eq. 22) and termination (eq. 23).

While the robot extends its model to a new area, every accepted self-taught sample is scored
by how close the actual grasp position came to the desired one::

    r  = S_r · exp(−λ Δd) + S_r′,    Δd = √((x_a − x_d)² + (y_a − y_d)²)     (eq. 22)

and updating stops once the scores add up past a threshold::

    R  = Σᵢ rᵢ > κ                                                          (eq. 23)

The paper defines the symbols only in words (S_r "the evaluated value when Δd is 0", λ "for
ensuring convergence of e^(−λΔd) to 0 when Δd is high enough", S_r′ "the value evaluated after
another new sample is used") and gives no numbers. The functions here therefore take every
parameter as a required keyword. :meth:`RewardParameters.default` is the project's default, argued
from the set-up before looking at any outcome; :meth:`RewardParameters.paper_reading` is the
*paper-matching reading*, whose κ was chosen to make Table 2 stop at six samples (kept for
comparison, not as a default). The book accompanies both with a sensitivity analysis.

Units: Δd in millimetres (as in Table 2 and the paper's 10 mm acceptance rule), so λ is in mm⁻¹.
Note that this κ (the termination threshold) is unrelated to the ``kappa`` of
:class:`gmm_grasp.model.niw.NormalInverseWishart`; the paper uses the same letter for both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.model import checks

__all__ = [
    "RewardParameters",
    "cumulative_reward",
    "is_terminated",
    "position_deviation",
    "reward",
    "samples_to_termination",
]


def _check_reward_parameters(s_r: float, lam: float, s_r_prime: float) -> tuple[float, float, float]:
    s_r = checks.positive_scalar("s_r", s_r, " (the reward must fall as the error grows)")
    lam = checks.positive_scalar("lam", lam, " so that exp(-lam * delta_d) vanishes for large delta_d")
    s_r_prime = checks.real_scalar("s_r_prime", s_r_prime)
    return s_r, lam, s_r_prime


def _check_delta_d(name: str, delta_d: ArrayLike) -> np.ndarray:
    # +inf is a valid (if useless) distance: its reward is exactly S_r′.
    delta_d = checks.float_array(name, delta_d, allow_inf=True)
    if np.any(delta_d < 0):
        raise ValueError(f"{name} must be >= 0 (it is a distance)")
    return delta_d


def _check_rewards(rewards: ArrayLike) -> np.ndarray:
    rewards = checks.float_array("rewards", rewards)
    if rewards.ndim != 1:
        raise ValueError(f"rewards must be a 1-d sequence, got shape {rewards.shape}")
    return rewards


def reward(delta_d: ArrayLike, *, s_r: float, lam: float, s_r_prime: float) -> float | NDArray[np.float64]:
    """Evaluation value of one sample, eq. 22: ``r = S_r · exp(−λ Δd) + S_r′``.

    Parameters
    ----------
    delta_d : float or array (...)
        Positional error Δd ≥ 0 of the grasp, in mm (the same unit as 1/λ).
    s_r : float > 0
        S_r: the reward of a perfect grasp (Δd = 0), not counting S_r′.
    lam : float > 0
        λ in mm⁻¹: the reward's exponential part halves every ln 2 / λ mm and vanishes for
        large Δd.
    s_r_prime : float
        S_r′: the constant credit for having added another sample, whatever its error.

    Returns
    -------
    float for scalar input, otherwise an array of the shape of ``delta_d``.
    """
    s_r, lam, s_r_prime = _check_reward_parameters(s_r, lam, s_r_prime)
    delta_d = _check_delta_d("delta_d", delta_d)
    r = s_r * np.exp(-lam * delta_d) + s_r_prime
    return float(r) if r.ndim == 0 else r


def position_deviation(actual_xy: ArrayLike, desired_xy: ArrayLike) -> float | NDArray[np.float64]:
    """Δd of eq. 22: Euclidean distance between actual and desired positions.

    Parameters
    ----------
    actual_xy, desired_xy : (..., 2)
        (x, y) positions, broadcast against each other; Δd comes out in their unit (mm for the
        reward's λ in mm⁻¹).

    Returns
    -------
    float, or array (...) of the broadcast leading shape.
    """
    a = checks.float_array("actual_xy", actual_xy)
    b = checks.float_array("desired_xy", desired_xy)
    for name, arr in (("actual_xy", a), ("desired_xy", b)):
        if arr.shape[-1:] != (2,):
            raise ValueError(f"{name} must have shape (..., 2), got {arr.shape}")
    diff = a - b
    dd = np.hypot(diff[..., 0], diff[..., 1])
    return float(dd) if dd.ndim == 0 else dd


def cumulative_reward(rewards: ArrayLike) -> float:
    """R = Σᵢ rᵢ, the left side of eq. 23. An empty sequence gives 0.0."""
    return float(np.sum(_check_rewards(rewards)))


def is_terminated(rewards: ArrayLike, kappa: float) -> bool:
    """Eq. 23: has the new area been updated, i.e. is ``Σᵢ rᵢ > κ``?

    Strictly greater, as printed: reaching κ exactly does not terminate.
    """
    kappa = checks.real_scalar("kappa", kappa)
    return cumulative_reward(rewards) > kappa


def samples_to_termination(
    delta_ds: ArrayLike, *, s_r: float, lam: float, s_r_prime: float, kappa: float
) -> int | None:
    """How many accepted samples it takes for eq. 23 to fire.

    Parameters
    ----------
    delta_ds : (n,)
        Δd (mm) of the accepted samples, in the order they were added.
    s_r, lam, s_r_prime : see :func:`reward`
    kappa : float
        Termination threshold κ of eq. 23.

    Returns
    -------
    The smallest m (1-based count) with ``Σ_{i≤m} rᵢ > κ``, or None if the whole sequence does
    not get there.
    """
    kappa = checks.real_scalar("kappa", kappa)
    delta_ds = _check_delta_d("delta_ds", delta_ds)
    if delta_ds.ndim != 1:
        raise ValueError(f"delta_ds must be a 1-d sequence, got shape {delta_ds.shape}")
    r = np.atleast_1d(reward(delta_ds, s_r=s_r, lam=lam, s_r_prime=s_r_prime))
    hits = np.flatnonzero(np.cumsum(r) > kappa)
    return int(hits[0]) + 1 if hits.size else None


@dataclass(frozen=True)
class RewardParameters:
    """The four numbers eq. 22-23 leave open: S_r, λ (mm⁻¹), S_r′ and the threshold κ.

    Validated on construction (s_r > 0, lam > 0, all finite). :meth:`default` gives the values
    this project uses by default and why; :meth:`paper_reading` the paper-matching reading.
    """

    s_r: float
    lam: float
    s_r_prime: float
    kappa: float

    def __post_init__(self) -> None:
        s_r, lam, s_r_prime = _check_reward_parameters(self.s_r, self.lam, self.s_r_prime)
        object.__setattr__(self, "s_r", s_r)
        object.__setattr__(self, "lam", lam)
        object.__setattr__(self, "s_r_prime", s_r_prime)
        object.__setattr__(self, "kappa", checks.real_scalar("kappa", self.kappa))

    @classmethod
    def default(cls) -> RewardParameters:
        """The default: ``RewardParameters(s_r=1, lam=ln 2 / 5 mm⁻¹, s_r_prime=0, kappa=3)``.

        Each number is argued from the set-up, before looking at any outcome of the self-taught
        expansion:

        * **S_r = 1**: rewards are measured in "perfect grasps" (Δd = 0); only ratios to κ matter.
        * **λ = ln 2 / 5 mm⁻¹**: the reward halves every half acceptance radius (the paper's
          acceptance radius is 10 mm), so a sample at the 10 mm limit is worth 1/4 of a perfect
          one and a sample at twice the limit 1/16.
        * **S_r′ = 0**: no credit for merely adding a sample; termination is driven by grasp
          accuracy alone (see :meth:`paper_reading` for the other readings of S_r′).
        * **κ = 3**: three perfect grasps' worth of evidence. Eq. 17 is an affine map from the two
          pixel coordinates to each joint angle (an offset and two slopes), and three samples
          are the fewest that determine it; κ asks for that much evidence, discounted by each
          sample's accuracy. At a typical Δd of 5 mm (r = 1/2) that is six samples' worth —
          because eq. 23's inequality is strict, six samples at exactly 5 mm reach R = κ and the
          seventh terminates; six at a mean Δd below 5 mm terminate at the sixth.

        Consequences: every accepted sample (Δd < 10 mm) earns 1/4 < r ≤ 1, so the update stops
        after at least 4 (R > 3 needs more than three perfect grasps) and at most 12 accepted
        samples. Table 2's six samples (R₆ ≈ 2.798) do *not* terminate under this default; that
        is an outcome to report, not a reason to change κ.
        """
        return cls(s_r=1.0, lam=math.log(2.0) / 5.0, s_r_prime=0.0, kappa=3.0)

    @classmethod
    def paper_reading(cls) -> RewardParameters:
        """The *paper-matching reading* (not the default):
        ``RewardParameters(s_r=1, lam=ln 2 / 5 mm⁻¹, s_r_prime=0, kappa=2.5)``.

        * **S_r = 1**: rewards are measured in "perfect grasps"; only ratios to κ matter.
        * **λ = ln 2 / 5 mm⁻¹**: the reward halves every 5 mm of positional error, half the
          paper's 10 mm acceptance limit, so a sample at the acceptance limit still earns 1/4 of
          a perfect one and the reward is small (≤ 1/16) beyond twice the limit.
        * **S_r′ = 0**: no credit for merely adding a sample; termination is driven by grasp
          accuracy alone. *Alternative reading*: the paper's "the value evaluated after another
          new sample is used" could instead be a **negative** per-sample penalty (S_r′ < 0): each
          sample then costs something, rewards of poor samples become negative, and eq. 23 trades
          accuracy against the number of samples (a poor area may then never terminate).
          A positive S_r′ would instead put a hard budget of ⌈κ / S_r′⌉ samples on the update.
        * **κ = 2.5**: ten samples at the 10 mm acceptance limit (1/4 each), or two and a half
          perfect ones. Since every accepted sample has Δd < 10 mm, hence 1/4 < r ≤ 1, the update
          always stops after at least 3 and at most 10 accepted samples. Six samples at Table 2's
          mean error (6.0 mm, r ≈ 0.435) terminate at the sixth; Table 2's own six samples give
          R₅ ≈ 2.447 and R₆ ≈ 2.798, so they terminate at exactly the sixth, as the paper reports.

        **Caveat**: κ was picked *because* it reproduces the paper's "six new samples sufficed"
        (any κ in [2.447, 2.798) does, and κ = 2.5 sits close to the lower end). It ties κ to the
        paper's outcome, so the number of samples to termination under this reading is an input,
        not a result; the book must show it with a sensitivity analysis over κ (and λ).
        """
        return cls(s_r=1.0, lam=math.log(2.0) / 5.0, s_r_prime=0.0, kappa=2.5)

    @property
    def max_reward(self) -> float:
        """The largest reward any sample can earn, S_r + S_r′ (at Δd = 0)."""
        return self.s_r + self.s_r_prime

    def can_terminate(self, n_samples: int) -> bool:
        """Whether ``n_samples`` samples could satisfy eq. 23 at all: ``R = 0 > κ`` for none, else
        whether ``n_samples · max(S_r + S_r′, 0) > κ`` (the best case, every Δd = 0)."""
        n = checks.integer_scalar("n_samples", n_samples, 0)
        if n == 0 or self.max_reward <= 0:
            return self.kappa < 0
        return n * self.max_reward > self.kappa

    def reward(self, delta_d: ArrayLike) -> float | NDArray[np.float64]:
        """:func:`reward` with these parameters."""
        return reward(delta_d, s_r=self.s_r, lam=self.lam, s_r_prime=self.s_r_prime)

    def samples_to_termination(self, delta_ds: ArrayLike) -> int | None:
        """:func:`samples_to_termination` with these parameters."""
        return samples_to_termination(
            delta_ds, s_r=self.s_r, lam=self.lam, s_r_prime=self.s_r_prime, kappa=self.kappa
        )
