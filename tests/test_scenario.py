"""Tests for gmm_grasp.scenario: the one declared scenario and its flat parameters."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gmm_grasp.cell import CellSetup
from gmm_grasp.model.reward import RewardParameters
from gmm_grasp.scenario import RELABELS, TRAIN_ON, Scenario
from gmm_grasp.sim.perturbation import Perturbation

positive = st.floats(0.01, 100.0, allow_nan=False, allow_infinity=False)
magnitude = st.floats(0.0, 10.0, allow_nan=False, allow_infinity=False)


@st.composite
def flat_parameters(draw) -> dict:
    """Any subset of the flat names, each with a valid value in the chapters' units."""
    x0 = draw(st.floats(0.0, 1000.0))
    y0 = draw(st.floats(0.0, 800.0))
    values = {
        "focal_length_mm": draw(positive),
        "pixel_pitch_um": draw(positive),
        "acceptance_mm": draw(positive),
        "block_edge_mm": draw(st.sampled_from([20.0, 25.0, 30.0, 40.0])),
        "block_mass_g": draw(st.sampled_from([10.0, 30.0, 50.0])),
        "block_friction": draw(st.floats(0.1, 1.5)),
        "table_top_mm": draw(st.sampled_from([-5.0, 0.0, 10.0])),
        "reference_demonstration": draw(st.integers(1, 12)),
        "new_area_px": [x0, x0 + draw(positive), y0, y0 + draw(positive)],
        **{f.name: draw(magnitude) for f in dataclasses.fields(Perturbation)},
        "s_r": draw(positive),
        "lam": draw(positive),
        "s_r_prime": draw(magnitude),
        "kappa": draw(positive),
        "prior_mean_strength": draw(positive),
        "prior_cov_strength": draw(positive),
        "mode": draw(st.sampled_from(["max", "mean"])),
        "relabel": draw(st.sampled_from(RELABELS)),
        "train_on": draw(st.sampled_from(TRAIN_ON)),
        "n_test": draw(st.integers(1, 500)),
        "max_tries": draw(st.integers(0, 500)),
        "allow_overlap": draw(st.booleans()),
    }
    names = draw(st.sets(st.sampled_from(sorted(values))))
    return {n: values[n] for n in names}


@settings(max_examples=60, deadline=None)
@given(flat_parameters())
def test_flat_parameters_round_trip_and_only_the_names_given_change(flat):
    s = Scenario.from_parameters(**flat)
    assert Scenario.from_parameters(**s.to_parameters()) == s
    params, defaults = s.to_parameters(), Scenario().to_parameters()
    assert set(params) == set(Scenario.parameter_names())
    for name, value in params.items():
        if name in flat:
            assert value == pytest.approx(flat[name], rel=1e-12)
        else:
            assert value == defaults[name], name
    assert s.replace() == s and Scenario().replace(**flat) == s


@settings(max_examples=30, deadline=None)
@given(flat_parameters())
def test_a_chapters_namespace_gives_the_scenario_of_its_scenario_names_only(flat):
    # a notebook's globals(): its parameters, other parameters of its own, imports
    namespace = {**flat, "seed": 3, "n_seeds": 200, "executor": "physical", "Scenario": Scenario, "np": None}
    assert Scenario.from_namespace(namespace) == Scenario.from_parameters(**flat)
    assert Scenario.from_namespace({"seed": 1}) == Scenario()


def test_the_defaults_are_the_pieces_defaults():
    s = Scenario()
    assert s.cell == CellSetup() and s.errors == Perturbation() and s.reward == RewardParameters.default()
    assert (s.n_test, s.max_tries, s.relabel, s.train_on) == (60, 100, "observed", "plain")
    assert s.acceptance_mm == s.cell.acceptance_mm and s.new_area_px == s.cell.new_area_px
    assert s.model().get_params() == {"prior_mean_strength": 1.0, "prior_cov_strength": 12.0, "mode": "max"}


def test_replace_reaches_the_pieces_by_flat_name_and_whole_fields():
    s = Scenario().replace(kappa=2.0, joint_noise_mrad=0.0, acceptance_mm=5.0, n_test=10)
    assert s.reward == dataclasses.replace(RewardParameters.default(), kappa=2.0)
    assert s.errors == dataclasses.replace(Perturbation(), joint_noise_mrad=0.0)
    assert s.cell == CellSetup(acceptance_mm=5.0) and s.n_test == 10
    assert Scenario().replace(errors=Perturbation.none()).errors.is_none


@pytest.mark.parametrize(
    "bad, error, match",
    [
        (dict(kapa=3.0), TypeError, "unknown parameter.*kapa"),
        (dict(n_test=0), ValueError, "n_test"),
        (dict(max_tries=-1), ValueError, "max_tries"),
        (dict(relabel="x"), ValueError, "relabel"),
        (dict(train_on="real"), ValueError, "train_on"),
        (dict(mode="median"), ValueError, "mode"),
        (dict(prior_cov_strength=0.0), ValueError, "prior_cov_strength"),
        (dict(acceptance_mm=-1.0), ValueError, "acceptance_mm"),
        (dict(joint_noise_mrad=-1.0), ValueError, "joint_noise_mrad"),
        (dict(allow_overlap=1), TypeError, "allow_overlap"),
    ],
)
def test_bad_parameters_are_refused_with_their_name(bad, error, match):
    with pytest.raises(error, match=match):
        Scenario.from_parameters(**bad)


def test_pieces_of_the_wrong_type_are_refused():
    with pytest.raises(TypeError, match="reward must be a RewardParameters"):
        Scenario(reward=3.0)
