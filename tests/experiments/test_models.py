"""Tests for gmm_grasp.experiments.models: the registry of models."""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
import pytest

from gmm_grasp.experiments.comparison import baseline_experiment
from gmm_grasp.experiments.models import BASELINE_MODELS, MODELS, PAPER_MODELS, default_models
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.scenario import Scenario


def test_every_model_has_its_name_a_label_and_a_colour_of_its_own():
    assert all(name == spec.name for name, spec in MODELS.items())
    labels = [spec.label for spec in MODELS.values()]
    colours = [mcolors.to_rgba(spec.colour) for spec in MODELS.values()]  # a colour matplotlib knows
    assert all(labels) and len(set(labels)) == len(labels)
    assert len(set(colours)) == len(colours)
    assert set(PAPER_MODELS) <= set(MODELS) and set(BASELINE_MODELS) <= set(MODELS)


def test_only_the_oracle_does_not_learn_and_only_the_original_model_is_not_self_taught():
    assert [n for n, s in MODELS.items() if not s.learns] == ["oracle"]
    assert [n for n, s in MODELS.items() if not s.self_taught] == ["original"]
    assert "original" not in BASELINE_MODELS and "improved" in BASELINE_MODELS


def test_default_models_are_fresh_estimators_with_the_configs_prior(layout):
    a = default_models(Scenario(prior_cov_strength=30.0), layout)
    assert list(a) == list(BASELINE_MODELS)
    assert isinstance(a["improved"], ImprovedModel) and a["improved"].prior_cov_strength == 30.0
    b = default_models(layout=layout)
    assert all(a[n] is not b[n] for n in a)
    with pytest.raises(ValueError, match="unknown model 'svm'"):
        default_models(layout=layout, names=["svm"])


@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_of_the_registry_runs_through_the_engine(name, layout):
    r = baseline_experiment([0], layout=layout, models={name: MODELS[name].build(layout=layout)})
    t = r.table
    assert set(t.model) == {name} and set(t.platform) == {"plain", "perturbed"}
    assert np.all((0 <= t.success_rate) & (t.success_rate <= 1))
    assert np.isfinite(t.mean_delta_d_mm).all()
