"""Tests for gmm_grasp.experiments.world_inference: the statistics of a world, the seeded ABC-SMC
sampler, the posterior and its predictive checks, and the verdict's rule."""

from __future__ import annotations

import io

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import load_table2
from gmm_grasp.experiments import world_inference as wi
from gmm_grasp.experiments.world_inference import (
    CLAIMS,
    INCONCLUSIVE_WIDTH,
    OUTCOME_STATISTICS,
    PRIORS,
    REPORTED_OUTCOMES,
    TABLE_STATISTICS,
    VERDICT_ALPHA,
    Prior,
    WorldPosterior,
    infer_world,
    observed_statistics,
    posterior_predictive,
    predictive_p_value,
    prior_draws,
    reproduces_jointly,
    simulate_outcomes,
    statistics_model,
    verdicts,
)
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.true_world import CellUnknowns, realize_world, table2_deviation_mm

SETUP = CellSetup()
TABLE2 = load_table2()
NOISY = CellUnknowns(
    guide_error_mm=1.0, pixel_noise_px=0.3, radial_k1=-0.05, arm_error=0.3, capture_scale=0.8
)


def _posterior(particles: pd.DataFrame, *, fixed=None, priors=None) -> WorldPosterior:
    """A WorldPosterior built by hand around ``particles`` (θ's columns and ``weight``)."""
    priors = dict(PRIORS if priors is None else priors)
    n = len(particles)
    generations = pd.DataFrame(
        {
            "epsilon": [2.0],
            "particles": [n],
            "simulations": [2 * n],
            "acceptance": [0.5],
            "ess": [1.0 / np.sum(particles["weight"].to_numpy() ** 2)],
            "seconds": [0.5],
        },
        index=pd.Index([0], name="t"),
    )
    return WorldPosterior(particles, generations, {}, priors, 1.0, dict(fixed or {}))


def _frame(thetas, weights=None) -> pd.DataFrame:
    frame = pd.DataFrame([t.as_dict() for t in thetas])
    w = np.full(len(frame), 1.0 / len(frame)) if weights is None else np.asarray(weights, float)
    frame["weight"] = w
    return frame


# ----------------------------------------------------------------------------- the data
def test_observed_statistics_are_the_papers_tables():
    obs = observed_statistics()
    assert tuple(obs) == TABLE_STATISTICS
    assert obs["t1_rms_px"] == pytest.approx(0.73, abs=0.005)  # chapter 1's pinhole calibration
    assert [obs[f"t2_dd{i}_mm"] for i in range(1, 7)] == pytest.approx(TABLE2.delta_d_mm.tolist())
    assert obs["t2_dd1_mm"] == 5.26 and obs["t2_dd2_mm"] == 1.63  # as printed
    # a longer lens calibrates to the same residual in px to within the focal-length trade-off
    assert observed_statistics(setup=CellSetup(focal_length_mm=12.0))["t1_rms_px"] == pytest.approx(
        obs["t1_rms_px"], rel=0.05
    )


def test_statistics_model_returns_exactly_the_table_statistics_and_is_seeded():
    a = statistics_model(NOISY.as_dict(), setup=SETUP, seed=11)
    assert tuple(a) == TABLE_STATISTICS
    assert all(np.isfinite(v) and v >= 0 for v in a.values())
    assert statistics_model(NOISY.as_dict(), setup=SETUP, seed=11) == a
    assert statistics_model(NOISY.as_dict(), setup=SETUP, seed=12) != a
    # without a seed, the world's seed comes from numpy's global generator (seeded per task)
    np.random.seed(3)  # noqa: NPY002
    b = statistics_model(NOISY.as_dict(), setup=SETUP)
    np.random.seed(3)  # noqa: NPY002
    assert statistics_model(NOISY.as_dict(), setup=SETUP) == b


def test_statistics_model_of_the_zero_world_is_its_tables():
    out = statistics_model({}, setup=SETUP, seed=0)  # every unknown at its default: the fitted cell
    assert out["t1_rms_px"] < 1e-6
    world = realize_world(CellUnknowns(), np.random.default_rng(0))
    expected = table2_deviation_mm(world, TABLE2, np.random.default_rng(0))
    assert [out[f"t2_dd{i}_mm"] for i in range(1, 7)] == pytest.approx(expected.tolist(), abs=1e-9)


@pytest.fixture(scope="module")
def with_outcomes():
    return statistics_model(NOISY.as_dict(), setup=SETUP, scenario=Scenario(), seed=5)


def test_statistics_model_with_a_scenario_adds_the_reported_outcomes(with_outcomes):
    out = with_outcomes
    assert tuple(out) == TABLE_STATISTICS + OUTCOME_STATISTICS
    tables = statistics_model(NOISY.as_dict(), setup=SETUP, seed=5)
    assert {k: out[k] for k in TABLE_STATISTICS} == tables  # the experiment draws after the tables
    for k in ("original_robot", "improved_sim", "improved_robot"):
        assert 0.0 <= out[k] <= 1.0
        assert out[k] * 60 == pytest.approx(round(out[k] * 60))  # successes of 60 test grasps
    assert out["n_samples"] >= 0 and out["n_samples"] == int(out["n_samples"])


def test_simulate_outcomes_depends_on_the_world_and_the_seed_only(with_outcomes):
    world = realize_world(NOISY, np.random.default_rng(5))
    out = simulate_outcomes(world, Scenario(), 5)
    assert out == {k: with_outcomes[k] for k in OUTCOME_STATISTICS}


# ----------------------------------------------------------------------------- p-values, verdicts
def test_predictive_p_value_closed_forms():
    x = np.arange(1.0, 6.0)  # 1 … 5
    assert predictive_p_value(x, 10.0) == 0.0  # every draw below
    assert predictive_p_value(x, -10.0) == 0.0  # every draw above
    assert predictive_p_value(x, 3.0) == 1.0  # the median: mid-p 2 (2/5 + 1/10)
    assert predictive_p_value(x, 5.0) == pytest.approx(2 * (0.5 * 0.2))  # the top draw: 0.2
    assert predictive_p_value(x, 4.5) == pytest.approx(2 * 0.2)  # one of five above
    assert predictive_p_value([1.0, 1.0, 2.0, 2.0], 1.0) == pytest.approx(0.5)  # ties count half
    assert predictive_p_value([7.0] * 9, 7.0) == 1.0
    assert predictive_p_value(np.zeros(99), 1e-12) == 0.0


@given(
    st.lists(st.integers(-5, 5), min_size=1, max_size=40),
    st.integers(-6, 6),
)
def test_predictive_p_value_is_a_probability_and_symmetric(draws, observed):
    p = predictive_p_value(draws, observed)
    assert 0.0 <= p <= 1.0
    assert p == pytest.approx(predictive_p_value([-d for d in draws], -observed))
    # beyond every draw the paper's value is never reproduced; at a lone draw it is (p = 1)
    assert predictive_p_value(draws, max(draws) + 1) == 0.0
    assert predictive_p_value([observed], observed) == 1.0


def _claims_frame(offsets: dict[str, np.ndarray]) -> pd.DataFrame:
    """Synthetic predictive draws: each claim's reported value plus the given offsets."""
    return pd.DataFrame({c: CLAIMS[c][0] + np.asarray(d, float) for c, d in offsets.items()})


def test_verdicts_rule_on_synthetic_predictions():
    grid = np.linspace(-1.0, 1.0, 101)  # symmetric: its median is 0
    frame = _claims_frame(
        {
            "original_robot": 0.02 * grid,  # tight around the paper's value
            "improved_sim": -0.3 + 0.02 * grid,  # far below it
            "improved_robot": 0.4 * grid,  # around it, but 0.72 wide
            "effect": 0.2 + 0.01 * grid,  # far above it
            "n_samples": np.round(1.5 * grid),  # a sample or two either way
        }
    )
    v = verdicts(frame)
    assert list(v.index) == list(CLAIMS)
    assert v["verdict"].to_dict() == {
        "original_robot": "replicated",
        "improved_sim": "not replicated",
        "improved_robot": "inconclusive",
        "effect": "not replicated",
        "n_samples": "replicated",
    }
    assert v["side"].to_dict() == {
        "original_robot": "",
        "improved_sim": "above",  # the paper's value lies above the predicted interval
        "improved_robot": "",
        "effect": "below",
        "n_samples": "",
    }
    assert v.loc["original_robot", "p_value"] == 1.0 and v.loc["improved_sim", "p_value"] == 0.0
    assert v.loc["original_robot", "median"] == pytest.approx(REPORTED_OUTCOMES["original_robot"])
    assert v.loc["improved_robot", "high"] - v.loc["improved_robot", "low"] > INCONCLUSIVE_WIDTH["rate"]
    assert (v["low"] <= v["median"]).all() and (v["median"] <= v["high"]).all()
    assert v.loc["n_samples", "kind"] == "count" and v.loc["effect", "kind"] == "rate"
    # the width rule is a parameter: wide enough a tolerance and the wide claim is replicated
    relaxed = verdicts(frame, inconclusive_width={"rate": 1.0, "count": 10.0})
    assert relaxed.loc["improved_robot", "verdict"] == "replicated"


def test_verdicts_count_claims_and_the_p_value_threshold():
    grid = np.linspace(-1.0, 1.0, 101)
    frame = _claims_frame({c: 0.01 * grid for c in CLAIMS} | {"n_samples": 8.0 * grid})  # 16 samples wide
    assert verdicts(frame).loc["n_samples", "verdict"] == "inconclusive"
    # a narrow prediction with the paper's value in its lower tail: p just below alpha
    q = VERDICT_ALPHA / 2 - 0.01
    frame = _claims_frame({c: 0.01 * (grid - np.quantile(grid, q)) for c in CLAIMS} | {"n_samples": grid})
    v = verdicts(frame)
    assert v.loc["original_robot", "p_value"] < VERDICT_ALPHA
    assert v.loc["original_robot", "verdict"] == "not replicated"
    assert v.loc["n_samples", "verdict"] == "replicated"
    assert verdicts(frame, alpha=0.01).loc["original_robot", "verdict"] == "replicated"


def test_reproduces_jointly_needs_every_outcome_within_its_tolerance():
    r = REPORTED_OUTCOMES
    rows = [
        {},  # the paper itself
        {
            "original_robot": r["original_robot"] + 0.09,
            "improved_sim": r["improved_sim"] - 0.09,
            "n_samples": 9.0,
        },
        {"improved_robot": r["improved_robot"] + 0.11},  # one rate 11 points off
        {"n_samples": 2.0},  # the count off by 4
        {"original_robot": 0.8},  # an original model that works
    ]
    frame = pd.DataFrame([r | row for row in rows])
    assert reproduces_jointly(frame).tolist() == [True, True, False, False, False]
    assert reproduces_jointly(frame, {"rate": 0.7, "count": 5.0}).tolist() == [True] * 5
    assert reproduces_jointly(frame.iloc[:0]).shape == (0,)


# ----------------------------------------------------------------------------- priors, posterior
def test_prior_draws_are_seeded_and_inside_the_priors():
    draws = prior_draws(200, seed=4)
    assert len(draws) == 200 and all(isinstance(t, CellUnknowns) for t in draws)
    frame = pd.DataFrame([t.as_dict() for t in draws])
    for name, p in PRIORS.items():
        assert p.low <= frame[name].min() and frame[name].max() <= p.high
        assert frame[name].std() == pytest.approx(p.sd, rel=0.2)
    assert prior_draws(5, seed=4) == draws[:5]
    assert prior_draws(5, seed=5) != draws[:5]
    narrow = {"guide_error_mm": Prior(1.0, 2.0, "mm", "a test")}
    assert all(1.0 <= t.guide_error_mm <= 2.0 and t.arm_error == 0.0 for t in prior_draws(20, 0, narrow))


def test_summary_shrinkage_is_zero_for_the_prior_and_one_for_a_point_mass():
    prior = _posterior(_frame(prior_draws(4000, seed=1)))
    s = prior.summary()
    assert list(s.index) == list(PRIORS)
    assert set(s.columns) == {"unit", "prior_low", "prior_high", "mean", "median", "low", "high", "shrinkage"}
    np.testing.assert_allclose(s["shrinkage"], 0.0, atol=0.05)
    for name, p in PRIORS.items():
        width = p.high - p.low
        assert s.loc[name, "median"] == pytest.approx((p.low + p.high) / 2, abs=0.03 * width)
        assert s.loc[name, "low"] == pytest.approx(p.low + 0.05 * width, abs=0.02 * width)
        assert s.loc[name, "high"] == pytest.approx(p.high - 0.05 * width, abs=0.02 * width)
        assert s.loc[name, "unit"] == p.unit
    # a wider level reaches further out
    assert (prior.summary(0.99)["low"] < s["low"]).all()
    point = _posterior(_frame([NOISY] * 30))
    s = point.summary()
    np.testing.assert_allclose(s["shrinkage"], 1.0, atol=1e-12)
    for name, value in NOISY.as_dict().items():
        assert s.loc[name, "low"] == s.loc[name, "median"] == s.loc[name, "high"] == pytest.approx(value)
    assert point.ess == pytest.approx(30) and point.n_simulations == 60


def test_summary_weighs_the_particles():
    low, high = CellUnknowns(guide_error_mm=1.0), CellUnknowns(guide_error_mm=3.0)
    post = _posterior(_frame([low, high], weights=[0.25, 0.75]))
    assert post.summary().loc["guide_error_mm", "mean"] == pytest.approx(2.5)
    assert post.ess == pytest.approx(1 / (0.25**2 + 0.75**2))


def test_draws_resample_by_weight_and_carry_the_fixed_unknowns():
    thetas = [CellUnknowns(guide_error_mm=g) for g in (0.5, 1.5, 2.5)]
    post = _posterior(_frame(thetas, weights=[0.0, 1.0, 0.0]))
    assert post.draws(50, seed=0) == [thetas[1]] * 50
    post = _posterior(_frame(thetas[:2], weights=[0.25, 0.75]))
    draws = post.draws(4000, seed=2)
    assert np.mean([t == thetas[1] for t in draws]) == pytest.approx(0.75, abs=0.03)
    assert post.draws(20, seed=2) == draws[:20]  # a function of the seed
    assert post.draws(20, seed=3) != draws[:20]
    # an unknown held fixed in the inference comes back in every drawn world
    frame = _frame(thetas).drop(columns="capture_scale")
    priors = {k: p for k, p in PRIORS.items() if k != "capture_scale"}
    held = _posterior(frame, fixed={"capture_scale": 0.4}, priors=priors)
    assert all(t.capture_scale == 0.4 for t in held.draws(10, seed=0))
    assert "capture_scale" not in held.summary().index


# ----------------------------------------------------------------------------- the inference
def test_a_tiny_inference_returns_a_weighted_population_inside_the_priors(world_posterior):
    post = world_posterior
    p = post.particles
    assert list(p.columns) == [*PRIORS, "weight"] and len(p) == 20
    assert p["weight"].sum() == pytest.approx(1.0, abs=1e-12) and (p["weight"] > 0).all()
    for name, prior in PRIORS.items():
        assert p[name].between(prior.low, prior.high).all(), name
    g = post.generations
    assert list(g.index) == [0] and g.index.name == "t"
    assert set(g.columns) == {"epsilon", "particles", "simulations", "acceptance", "ess", "seconds"}
    assert ((g["acceptance"] > 0) & (g["acceptance"] <= 1)).all()
    np.testing.assert_allclose(g["acceptance"], g["particles"] / g["simulations"])
    assert (g["particles"] == 20).all() and (g["simulations"] >= 20).all()
    assert np.isfinite(g["epsilon"]).all() and (g["epsilon"] > 0).all() and (g["seconds"] > 0).all()
    assert 1.0 <= post.ess <= 20.0 + 1e-9 and g["ess"].iloc[-1] == pytest.approx(post.ess)
    assert post.n_simulations == int(g["simulations"].sum())
    assert post.observed == observed_statistics() and post.fixed == {} and post.names == tuple(PRIORS)
    assert post.elapsed_s > 0
    s = post.summary()
    assert np.isfinite(s[["mean", "median", "low", "high", "shrinkage"]].to_numpy()).all()


@pytest.mark.slow
def test_an_inference_is_a_function_of_its_seed(world_posterior):
    again = infer_world(observed_statistics(), population_size=20, generations=1, seed=0, progress=None)
    pd.testing.assert_frame_equal(again.particles, world_posterior.particles, check_exact=True)
    cols = ["epsilon", "particles", "simulations", "acceptance", "ess"]
    pd.testing.assert_frame_equal(
        again.generations[cols], world_posterior.generations[cols], check_exact=True
    )
    other = infer_world(observed_statistics(), population_size=20, generations=1, seed=1, progress=None)
    assert not np.array_equal(other.particles.to_numpy(), world_posterior.particles.to_numpy())


@pytest.mark.slow
def test_the_seeded_sampler_gives_the_same_particles_on_a_dask_cluster(world_posterior):
    from gmm_grasp.experiments.sweep import client

    with client(None, 2) as c:
        assert len(c.nthreads()) == 2
        on_cluster = infer_world(
            observed_statistics(), population_size=20, generations=1, seed=0, client=c, progress=None
        )
    pd.testing.assert_frame_equal(on_cluster.particles, world_posterior.particles, check_exact=True)
    assert on_cluster.n_simulations == world_posterior.n_simulations


def _stub_model(parameters, *, setup, scenario, table1, table2):
    """A quick stand-in for statistics_model: Table 1's RMS is twice the guiding error. It insists
    that the held unknown arrives at its value and that no experiment is asked for (the tables
    arrive read once, as infer_world passes them)."""
    if parameters["capture_scale"] != 0.5 or scenario is not None or set(parameters) != set(PRIORS):
        raise AssertionError(f"unexpected call: {dict(parameters)}, {scenario}")
    return {"t1_rms_px": 2.0 * parameters["guide_error_mm"]}


def test_fixed_holds_an_unknown_out_of_the_inference():
    progress = io.StringIO()
    post = infer_world(
        {"t1_rms_px": 0.73},
        fixed={"capture_scale": 0.5},
        population_size=10,
        generations=2,
        seed=0,
        progress=progress,
        model=_stub_model,
    )
    assert "capture_scale" not in post.particles and "capture_scale" not in post.priors
    assert list(post.particles.columns) == [n for n in PRIORS if n != "capture_scale"] + ["weight"]
    assert post.fixed == {"capture_scale": 0.5}
    assert all(t.capture_scale == 0.5 for t in post.draws(5, seed=0))
    assert list(post.generations.index) == [0, 1]
    assert post.generations["epsilon"].is_monotonic_decreasing
    # the data (guiding error ≈ 0.37 mm) pull the guiding error's posterior towards 0
    assert post.summary().loc["guide_error_mm", "median"] < PRIORS["guide_error_mm"].high / 2
    # one progress line per generation (and one for pyabc's calibration sample)
    lines = progress.getvalue().splitlines()
    assert [ln.split(":")[0] for ln in lines] == [f"ABC-SMC generation {t}" for t in (-1, 0, 1)]
    assert "10 particles from" in lines[-1]


def _model_expecting(yaw):
    """A stand-in model that insists on the demonstrated blocks' yaw (it runs unpickled in the
    sampler's tasks, so it cannot report back: it raises instead)."""

    def model(parameters, *, setup, scenario, table1, table2, block_yaw_deg=0.0):
        if block_yaw_deg != yaw:
            raise AssertionError(f"block_yaw_deg {block_yaw_deg}, expected {yaw}")
        return {"t1_rms_px": 2.0 * parameters["guide_error_mm"]}

    return model


def test_the_demonstrated_blocks_yaw_reaches_every_simulated_world(monkeypatch):
    for yaw in (0.0, 45.0):
        post = infer_world(
            {"t1_rms_px": 0.73},
            population_size=4,
            generations=1,
            progress=None,
            model=_model_expecting(yaw),
            block_yaw_deg=yaw,
        )
        assert len(post.particles) == 4
    with pytest.raises(AssertionError, match="expected 45"):
        infer_world(
            {"t1_rms_px": 0.73}, population_size=4, generations=1, progress=None, model=_model_expecting(45.0)
        )
    # the predictive worlds: statistics_model gets it, and realize_world from it
    real, calls = wi.statistics_model, []
    monkeypatch.setattr(
        wi, "statistics_model", lambda p, **kw: calls.append(kw["block_yaw_deg"]) or real(p, **kw)
    )
    posterior_predictive([NOISY], seed=0, block_yaw_deg=30.0)
    assert calls == [30.0]
    worlds = []
    monkeypatch.setattr(wi, "realize_world", lambda *a, **kw: worlds.append(kw) or realize_world(*a, **kw))
    statistics_model(NOISY.as_dict(), setup=SETUP, seed=1, block_yaw_deg=30.0)
    assert worlds[-1]["block_yaw_deg"] == 30.0


def test_infer_world_rejects_unknown_statistics_and_outcomes_without_a_scenario():
    with pytest.raises(ValueError, match="unknown statistic.*t3_rms_px"):
        infer_world({"t1_rms_px": 0.73, "t3_rms_px": 1.0}, progress=None)
    with pytest.raises(ValueError, match="scenario"):
        infer_world(observed_statistics() | REPORTED_OUTCOMES, progress=None)
    with pytest.raises(ValueError, match="scenario"):
        infer_world({"improved_sim": 0.8}, progress=None)


# ----------------------------------------------------------------------------- the prediction
def test_posterior_predictive_runs_one_seeded_world_per_theta():
    thetas = [NOISY, NOISY, CellUnknowns()]
    pred = posterior_predictive(thetas, seed=3)
    assert list(pred.columns) == [*CellUnknowns.names(), *TABLE_STATISTICS] and len(pred) == 3
    assert "effect" not in pred
    pd.testing.assert_frame_equal(pred.iloc[:, :5], pd.DataFrame([t.as_dict() for t in thetas]))
    assert pred.loc[0, "t1_rms_px"] != pred.loc[1, "t1_rms_px"]  # the same θ, two worlds
    assert pred.loc[2, "t1_rms_px"] < 1e-6  # the zero world
    pd.testing.assert_frame_equal(posterior_predictive(thetas, seed=3), pred)
    pd.testing.assert_frame_equal(posterior_predictive(thetas[:1], seed=3), pred.iloc[:1])  # per index
    assert not posterior_predictive(thetas, seed=4).equals(pred)


def test_posterior_predictive_with_a_scenario_has_the_outcomes_and_the_effect():
    pred = posterior_predictive([NOISY, CellUnknowns()], scenario=Scenario(), seed=0)
    assert set(OUTCOME_STATISTICS) <= set(pred.columns) and "effect" in pred
    np.testing.assert_allclose(pred["effect"], pred["improved_sim"] - pred["original_robot"])
    assert set(CLAIMS) <= set(pred.columns)  # what verdicts() judges
    assert verdicts(pred)["verdict"].isin(["replicated", "not replicated", "inconclusive"]).all()
