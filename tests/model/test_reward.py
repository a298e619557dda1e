"""Tests for gmm_grasp.model.reward: reward (eq. 22) and termination (eq. 23)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gmm_grasp.data import load_table2
from gmm_grasp.model.reward import (
    RewardParameters,
    cumulative_reward,
    is_terminated,
    position_deviation,
    reward,
    samples_to_termination,
)

TABLE2_DELTA_D_MM = [5.26, 1.63, 8.86, 8.64, 4.02, 7.57]


def test_reward_closed_form_values():
    lam = 0.3
    assert reward(0.0, s_r=2.0, lam=lam, s_r_prime=0.5) == pytest.approx(2.5)
    assert reward(math.log(2) / lam, s_r=2.0, lam=lam, s_r_prime=0.5) == pytest.approx(1.5)
    assert reward(4.0, s_r=1.0, lam=0.25, s_r_prime=-0.1) == pytest.approx(math.exp(-1) - 0.1)
    assert reward(1e6, s_r=3.0, lam=1.0, s_r_prime=0.2) == pytest.approx(0.2)
    assert isinstance(reward(1.0, s_r=1.0, lam=1.0, s_r_prime=0.0), float)


def test_reward_is_vectorised():
    dd = np.array([[0.0, 1.0], [2.0, 3.0]])
    r = reward(dd, s_r=1.0, lam=0.5, s_r_prime=0.1)
    assert r.shape == (2, 2)
    np.testing.assert_allclose(r, np.exp(-0.5 * dd) + 0.1)


@settings(max_examples=100, deadline=None)
@given(
    a=st.floats(0, 100, allow_nan=False),
    b=st.floats(0, 100, allow_nan=False),
    s_r=st.floats(1e-3, 1e3),
    lam=st.floats(1e-3, 2.0),
    s_r_prime=st.floats(-10, 10),
)
def test_reward_decreases_with_deviation(a, b, s_r, lam, s_r_prime):
    lo, hi = sorted((a, b))
    r_lo = reward(lo, s_r=s_r, lam=lam, s_r_prime=s_r_prime)
    r_hi = reward(hi, s_r=s_r, lam=lam, s_r_prime=s_r_prime)
    assert r_hi <= r_lo
    gap = s_r * (math.exp(-lam * lo) - math.exp(-lam * hi))
    if gap > 1e-12 * (s_r + abs(s_r_prime)):  # strictly, where the difference is representable
        assert r_hi < r_lo


def test_position_deviation():
    assert position_deviation([3.0, 0.0], [0.0, 4.0]) == pytest.approx(5.0)
    actual = np.array([[1.0, 1.0], [4.0, 5.0], [0.0, 0.0]])
    np.testing.assert_allclose(position_deviation(actual, [1.0, 1.0]), [0.0, 5.0, math.sqrt(2)])
    assert position_deviation(actual[None], actual[:, None]).shape == (3, 3)


def test_cumulative_reward_and_strict_termination():
    assert cumulative_reward([0.5, 0.25, 1.0]) == pytest.approx(1.75)
    assert cumulative_reward([]) == 0.0
    assert is_terminated([1.0, 1.5], kappa=2.4)
    assert not is_terminated([1.0, 1.5], kappa=2.5)  # R == κ does not terminate: ">" as printed
    assert not is_terminated([1.0, 1.0], kappa=2.5)
    assert not is_terminated([], kappa=0.0)
    assert is_terminated([0.1], kappa=0.0)


def test_samples_to_termination_hand_computed():
    # λ = ln 2 mm⁻¹: rewards 2^-Δd → 1, 1/2, 1/4, 1/8, 1 ; cumulative 1, 1.5, 1.75, 1.875, 2.875
    dd = [0.0, 1.0, 2.0, 3.0, 0.0]
    kw = dict(s_r=1.0, lam=math.log(2), s_r_prime=0.0)
    assert samples_to_termination(dd, **kw, kappa=0.5) == 1
    assert samples_to_termination(dd, **kw, kappa=1.0) == 2  # R₁ = 1 is not > 1
    assert samples_to_termination(dd, **kw, kappa=1.7) == 3
    assert samples_to_termination(dd, **kw, kappa=1.8) == 4
    assert samples_to_termination(dd, **kw, kappa=1.875) == 5  # strict again
    assert samples_to_termination(dd, **kw, kappa=2.875) is None
    assert samples_to_termination([], **kw, kappa=0.0) is None
    # A constant per-sample credit S_r′ = 1 adds 1 to each reward: cumulative 2, 3.5, 4.75, ...
    assert samples_to_termination(dd, s_r=1.0, lam=math.log(2), s_r_prime=1.0, kappa=3.4) == 2


def test_paper_reading_values():
    p = RewardParameters.paper_reading()
    assert p.s_r == 1.0 and p.s_r_prime == 0.0 and p.kappa == 2.5
    assert math.log(2) / p.lam == pytest.approx(5.0)  # halves every 5 mm
    assert p.reward(0.0) == pytest.approx(1.0)
    assert p.reward(10.0) == pytest.approx(0.25)  # at the 10 mm acceptance limit


def test_paper_reading_terminates_table2_at_the_sixth_sample():
    p = RewardParameters.paper_reading()
    dd = load_table2().delta_d_mm
    np.testing.assert_allclose(dd, TABLE2_DELTA_D_MM)
    r = p.reward(dd)
    np.testing.assert_allclose(r, 2.0 ** (-np.asarray(TABLE2_DELTA_D_MM) / 5.0))
    R = np.cumsum(r)
    # Values quoted in the paper_reading() docstring.
    assert R[4] == pytest.approx(2.447, abs=5e-4) and R[5] == pytest.approx(2.798, abs=5e-4)
    assert p.samples_to_termination(dd) == 6
    assert not is_terminated(r[:5], p.kappa) and is_terminated(r, p.kappa)
    # Six samples at Table 2's mean error (≈ 6.0 mm) also need exactly six.
    assert p.samples_to_termination(np.full(10, dd.mean())) == 6


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0, 9.999), min_size=10, max_size=10))
def test_paper_reading_accepted_samples_terminate_within_3_to_10(dds):
    """Documented guarantee: every accepted sample (Δd < 10 mm) earns 1/4 < r ≤ 1, κ = 2.5."""
    n = RewardParameters.paper_reading().samples_to_termination(dds)
    assert n is not None and 3 <= n <= 10


def test_validation_errors():
    kw = dict(s_r=1.0, lam=0.1, s_r_prime=0.0)
    with pytest.raises(ValueError, match="lam"):
        reward(1.0, s_r=1.0, lam=0.0, s_r_prime=0.0)
    with pytest.raises(ValueError, match="lam"):
        reward(1.0, s_r=1.0, lam=-0.1, s_r_prime=0.0)
    with pytest.raises(ValueError, match="lam"):
        reward(1.0, s_r=1.0, lam=float("nan"), s_r_prime=0.0)
    with pytest.raises(ValueError, match="s_r"):
        reward(1.0, s_r=0.0, lam=0.1, s_r_prime=0.0)
    with pytest.raises(ValueError, match="s_r_prime"):
        reward(1.0, s_r=1.0, lam=0.1, s_r_prime=float("nan"))
    with pytest.raises(ValueError, match="delta_d"):
        reward(-0.1, **kw)
    with pytest.raises(ValueError, match="delta_d"):
        reward([1.0, float("nan")], **kw)
    with pytest.raises(TypeError):
        reward(1.0, 1.0, 0.1, 0.0)  # parameters are keyword-only
    with pytest.raises(ValueError, match="actual_xy"):
        position_deviation([1.0, 2.0, 3.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="desired_xy"):
        position_deviation([1.0, 2.0], [0.0, float("nan")])
    with pytest.raises(ValueError, match="rewards"):
        cumulative_reward([1.0, float("nan")])
    with pytest.raises(ValueError, match="rewards"):
        cumulative_reward([[1.0]])
    with pytest.raises(ValueError, match="kappa"):
        is_terminated([1.0], kappa=float("nan"))
    with pytest.raises(ValueError, match="kappa"):
        samples_to_termination([1.0], **kw, kappa=float("nan"))
    with pytest.raises(ValueError, match="delta_d"):
        samples_to_termination([1.0, -2.0], **kw, kappa=1.0)
    with pytest.raises(ValueError, match="delta_ds"):
        samples_to_termination([[1.0]], **kw, kappa=1.0)
    with pytest.raises(ValueError, match="lam"):
        RewardParameters(s_r=1.0, lam=0.0, s_r_prime=0.0, kappa=1.0)
    with pytest.raises(ValueError, match="kappa"):
        RewardParameters(s_r=1.0, lam=1.0, s_r_prime=0.0, kappa=float("inf"))
    with pytest.raises(AttributeError):
        RewardParameters.paper_reading().kappa = 3.0  # frozen


# ----------------------------------------------------------------- the default (argued) reading


def test_default_values_and_their_stated_meaning():
    p = RewardParameters.default()
    assert p.s_r == 1.0 and p.s_r_prime == 0.0 and p.kappa == 3.0
    assert math.log(2) / p.lam == pytest.approx(5.0)  # halves every half acceptance radius
    assert p.reward(0.0) == pytest.approx(1.0)
    assert p.reward(5.0) == pytest.approx(0.5)  # "a typical Δd of 5 mm (r = 1/2)"
    assert p.reward(10.0) == pytest.approx(0.25)  # at the 10 mm acceptance limit
    assert p.reward(20.0) == pytest.approx(1 / 16)
    assert p.max_reward == 1.0


def test_default_is_not_the_paper_matching_reading():
    d, r = RewardParameters.default(), RewardParameters.paper_reading()
    assert d != r and (d.s_r, d.lam, d.s_r_prime) == (r.s_r, r.lam, r.s_r_prime)
    assert (d.kappa, r.kappa) == (3.0, 2.5)


def test_default_six_samples_at_5mm_reach_kappa_and_the_seventh_terminates():
    p = RewardParameters.default()
    assert p.samples_to_termination(np.full(12, 5.0)) == 7  # R₆ = 3 is not > 3 (strict eq. 23)
    assert p.samples_to_termination(np.full(12, 4.9)) == 6
    assert p.samples_to_termination(np.zeros(12)) == 4  # three perfect grasps are not > 3
    # Table 2's six samples (R₆ ≈ 2.798) do not terminate under the default
    assert p.samples_to_termination(load_table2().delta_d_mm) is None


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0, 9.999), min_size=12, max_size=12))
def test_default_accepted_samples_terminate_within_4_to_12(dds):
    """Documented guarantee: every accepted sample (Δd < 10 mm) earns 1/4 < r ≤ 1, κ = 3."""
    n = RewardParameters.default().samples_to_termination(dds)
    assert n is not None and 4 <= n <= 12


def test_can_terminate():
    p = RewardParameters.default()
    assert not p.can_terminate(0) and not p.can_terminate(3) and p.can_terminate(4)
    assert RewardParameters(s_r=1.0, lam=0.1, s_r_prime=0.0, kappa=-1.0).can_terminate(0)
    never = RewardParameters(s_r=1.0, lam=0.1, s_r_prime=-1.0, kappa=0.0)  # every r <= 0
    assert never.max_reward == 0.0 and not never.can_terminate(10**6)
    with pytest.raises(ValueError, match="n_samples"):
        p.can_terminate(-1)
