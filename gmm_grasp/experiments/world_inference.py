"""The paper's world inferred from the paper's measurements of it: ABC-SMC over the cell's
unknowns θ (:class:`~gmm_grasp.sim.true_world.CellUnknowns`), then the paper's experiment run in
worlds drawn from the posterior.

The data
--------
Two tables measure the paper's cell (section 4.1-4.2): Table 1's twelve demonstrations and Table
2's six commanded joint vectors with the Δd the cell measured for them. A world θ
(:func:`~gmm_grasp.sim.true_world.realize_world`) simulates both
(:func:`simulate_tables`): the reprojection RMS a pinhole calibration leaves on its
demonstrations (0.73 px on the paper's Table 1) and the six Δd of Table 2. Neither has a likelihood
we could write without the world's latent draws (the arm's DH errors, the camera's pose, each
demonstration's offset), so the posterior is found by approximate Bayesian computation: pyabc's
ABC-SMC with an adaptive (per-statistic, MAD-scaled) Euclidean distance, a multivariate normal
transition and a median (α = 0.5) acceptance threshold per generation — pyabc's defaults.

The *inverse question* (:data:`OUTCOME_STATISTICS`) adds the reported outcomes to the data: the
success rates 11/60, 49/60, 45/60 and the six samples the self-taught run needed, each simulated
by running the paper's experiment in the world (:func:`simulate_outcomes`, one Monte Carlo seed
per simulation). Its posterior says which worlds would reproduce what the paper reports; it is
what the claims require of the cell, not evidence about the cell.

Randomness and parallel runs
----------------------------
pyabc draws proposals from numpy's legacy global generator. :class:`SeededSampler` gives every
sampling task of a generation its own seed, derived from ``(seed, generation, task)``, and joins
the tasks' particles in task order, so a run is the same on one core, a LocalCluster or any Dask
cluster (a worker process runs one task at a time: threads_per_worker = 1). Each model evaluation
draws its world's seed from that generator, so a particle's world is a function of the task's
seed too.
"""

from __future__ import annotations

import functools
import math
import random
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import pandas as pd
import pyabc
from pyabc.sampler import Sampler

from gmm_grasp.cell import CellSetup
from gmm_grasp.data import SampleSet, load_table1, load_table2
from gmm_grasp.scenario import Scenario
from gmm_grasp.sim.layout import Layout
from gmm_grasp.sim.true_world import (
    CellUnknowns,
    TrueWorld,
    realize_world,
    table1_rms_px,
    table2_deviation_mm,
)

__all__ = [
    "CLAIMS",
    "OUTCOME_STATISTICS",
    "PRIORS",
    "REPORTED_OUTCOMES",
    "Prior",
    "SeededSampler",
    "WorldPosterior",
    "infer_world",
    "observed_statistics",
    "posterior_predictive",
    "predictive_p_value",
    "prior_draws",
    "reproduces_jointly",
    "verdicts",
    "simulate_outcomes",
    "simulate_tables",
    "statistics_model",
]


# --------------------------------------------------------------------------- priors
@dataclass(frozen=True)
class Prior:
    """A uniform prior on one unknown, with its unit and the argument for its range."""

    low: float
    high: float
    unit: str
    source: str

    @property
    def sd(self) -> float:
        return (self.high - self.low) / math.sqrt(12)


#: The physical ranges of θ, fixed before any inference ran (the chapter states them with these
#: arguments). Uniform on each range.
PRIORS: dict[str, Prior] = {
    "guide_error_mm": Prior(
        0.0,
        5.0,
        "mm",
        "an operator aligning a 64 mm finger opening around a 30 mm cube by eye: centred (0) to a "
        "few millimetres; 5 mm is a third of the 17 mm margin a side",
    ),
    "pixel_noise_px": Prior(
        0.0,
        1.0,
        "px",
        "the centre as the mean of detected edge points: our own detector errs by at most 0.46 px "
        "on rendered blocks (chapter 5); 1 px allows a real image's blur and lighting",
    ),
    "radial_k1": Prior(
        -0.3,
        0.1,
        "",
        "an 8 mm C-mount lens on a 1/1.8-inch sensor: k1 = -0.3 is 9 % barrel distortion at the "
        "corner (a cheap wide lens), 0.1 is 3 % pincushion; machine-vision lenses lie well inside",
    ),
    "arm_error": Prior(
        0.0,
        1.0,
        "mm / mrad",
        "an uncalibrated arm: DH lengths and angles off by up to ~1 mm and ~1 mrad, mm-level "
        "absolute accuracy where the repeatability is 0.03 mm (kinematic-calibration literature)",
    ),
    "capture_scale": Prior(
        0.2,
        1.5,
        "×",
        "the paper's gripper is not described: from a tight one (0.2 × our measured capture radii, "
        "2-6 mm) to a more forgiving one than ours (1.5 ×)",
    ),
}

#: The names of the table statistics (the data of the inference): Table 1's reprojection RMS,
#: then Table 2's six Δd in the table's order.
TABLE_STATISTICS: tuple[str, ...] = ("t1_rms_px", *(f"t2_dd{i}_mm" for i in range(1, 7)))

#: What the paper reports of its experiment (section 4.2): the original model on the real robot
#: (11 of 60), the improved model in simulation (49 of 60) and on the real robot (45 of 60), and
#: the number of self-taught samples it needed (6).
REPORTED_OUTCOMES: dict[str, float] = {
    "original_robot": 11 / 60,
    "improved_sim": 49 / 60,
    "improved_robot": 45 / 60,
    "n_samples": 6.0,
}
OUTCOME_STATISTICS: tuple[str, ...] = tuple(REPORTED_OUTCOMES)


def observed_statistics(
    table1: SampleSet | None = None, table2: SampleSet | None = None, setup: CellSetup | None = None
) -> dict[str, float]:
    """The table statistics of the paper's own tables (:data:`TABLE_STATISTICS`)."""
    table1 = load_table1() if table1 is None else table1
    table2 = load_table2() if table2 is None else table2
    rms = Layout.from_demonstrations(table1, CellSetup() if setup is None else setup).calibration.rms_px
    return {"t1_rms_px": float(rms)} | {f"t2_dd{i}_mm": float(d) for i, d in enumerate(table2.delta_d_mm, 1)}


# --------------------------------------------------------------------------- the simulator
def simulate_tables(world: TrueWorld, table2: SampleSet, rng: np.random.Generator) -> dict[str, float]:
    """The table statistics (:data:`TABLE_STATISTICS`) of one world."""
    dd = table2_deviation_mm(world, table2, rng)
    return {"t1_rms_px": table1_rms_px(world)} | {f"t2_dd{i}_mm": float(d) for i, d in enumerate(dd, 1)}


def simulate_outcomes(
    world: TrueWorld, scenario: Scenario, seed: int, models: Sequence[str] | None = None
) -> dict[str, float]:
    """The paper's experiment in ``world`` for Monte Carlo seed ``seed``
    (:func:`~gmm_grasp.experiments.success.experiment_lanes`, the kinematic executor): the
    original and improved models learn from the world's demonstrations; "robot" is the perturbed
    platform (the world plus the stand-in's errors), "sim" the plain one (the world alone).

    ``models`` (names of :data:`~gmm_grasp.experiments.models.MODELS`, default the paper's two)
    adds ``rate_<model>_<sim|robot>`` for each: every model learns from the world's
    demonstrations and the run's samples, and the oracle calibrates its camera and gripper length
    from the demonstrations (:attr:`TrueWorld.calibrated`), as a user of the cell would. Adding a
    model changes no other model's outcomes (the engine's common random numbers)."""
    from gmm_grasp.experiments.models import MODELS, PAPER_MODELS, default_models
    from gmm_grasp.experiments.success import experiment_lanes

    scenario = scenario.replace(allow_overlap=True, capture_scale=world.unknowns.capture_scale)
    names = tuple(PAPER_MODELS if models is None else models)
    for name in ("original", "improved"):
        if name not in names:
            names = (name, *names)
    built = {n: MODELS[n] for n in names if n == "original"} | default_models(
        scenario, world.calibrated, names=[n for n in names if n != "original"]
    )
    ex = experiment_lanes(
        [int(seed)], scenario, layout=world.layout, demos=world.demonstrations, models=built
    )
    rate = {k: float(np.mean(v.success)) for k, v in ex.tests.items()}
    out = {
        "original_robot": rate[("original", "perturbed")],
        "improved_sim": rate[("improved", "plain")],
        "improved_robot": rate[("improved", "perturbed")],
        "n_samples": float(ex.lanes.accepted.sum()),
    }
    if models is not None:
        for name in names:
            out[f"rate_{name}_sim"] = rate[(name, "plain")]
            out[f"rate_{name}_robot"] = rate[(name, "perturbed")]
    return out


def statistics_model(
    parameters: Mapping[str, float],
    *,
    setup: CellSetup,
    scenario: Scenario | None = None,
    table1: SampleSet | None = None,
    table2: SampleSet | None = None,
    seed: int | None = None,
    models: Sequence[str] | None = None,
    block_yaw_deg: float = 0.0,
) -> dict[str, float]:
    """pyabc's model: θ -> the statistics of one simulated world (the tables'; with a
    ``scenario``, the reported outcomes' too, and with ``models`` every named model's rates,
    :func:`simulate_outcomes`). The world's seed comes from numpy's global generator (which
    :class:`SeededSampler` seeds per task) unless given. ``table1`` / ``table2`` default to the
    paper's; callers that simulate many worlds pass them, read once. ``block_yaw_deg`` (σ, deg)
    turns the blocks the operator demonstrates on (:func:`~gmm_grasp.sim.true_world.realize_world`;
    0: every block at the capture table's yaw)."""
    if seed is None:
        # pyabc's proposals come from the legacy global generator, which the sampler seeds per task
        seed = int(np.random.randint(0, 2**31 - 1))  # noqa: NPY002
    rng = np.random.default_rng(seed)
    table2 = load_table2() if table2 is None else table2
    world = realize_world(
        CellUnknowns.from_mapping(parameters), rng, setup=setup, table1=table1, block_yaw_deg=block_yaw_deg
    )
    out = simulate_tables(world, table2, rng)
    if scenario is not None:
        out |= simulate_outcomes(world, scenario, seed, models)
    return out


# --------------------------------------------------------------------------- the sampler
def _in_kernel() -> bool:
    from distributed.utils import is_kernel

    return bool(is_kernel())


def _sample_until_accepted(pickled: bytes, seed: int, factory: Any, max_eval: int) -> tuple[Any, int]:
    """One task: with the global generators seeded, simulate until one particle is accepted."""
    simulate_one = cloudpickle.loads(pickled)
    np.random.seed(seed)  # noqa: NPY002 - pyabc draws its proposals from the legacy generator
    random.seed(seed)
    sample = factory()
    for k in range(1, max_eval + 1):
        particle = simulate_one()
        sample.append(particle)
        if particle.accepted:
            return sample, k
    return sample, max_eval


class SeededSampler(Sampler):
    """A deterministic pyabc sampler: each of a generation's ``n`` tasks samples until it has one
    accepted particle, from the seed ``SeedSequence([seed, generation]).generate_state(n)[task]``;
    the tasks run on ``client`` (a :class:`distributed.Client`) or, without one, here, and their
    particles are joined in task order. A task gives up after ``max_eval_per_task`` simulations.
    Prints one progress line per generation to ``progress`` (default stderr; None: silent), with
    its wall time unless inside a notebook kernel (a book page must be the same on every build);
    ``generation_log`` keeps the times either way."""

    def __init__(
        self, seed: int, client: Any = None, *, max_eval_per_task: int = 2000, progress: Any = sys.stderr
    ):
        super().__init__()
        self.seed = int(seed)
        self.client = client
        self.max_eval_per_task = int(max_eval_per_task)
        self.progress = progress
        self.generation_log: list[dict[str, float]] = []

    def sample_until_n_accepted(
        self, n, simulate_one, t, *, max_eval=np.inf, all_accepted=False, ana_vars=None
    ):
        t0 = time.perf_counter()
        seeds = np.random.SeedSequence([self.seed, int(t) + 1]).generate_state(n)
        pickled = cloudpickle.dumps(simulate_one)
        task = functools.partial(
            _sample_until_accepted,
            pickled,
            factory=self.sample_factory,
            max_eval=self.max_eval_per_task,
        )
        if self.client is None:
            results = [task(int(s)) for s in seeds]
        else:
            futures = self.client.map(task, [int(s) for s in seeds], pure=False)
            results = self.client.gather(futures)
        sample = self._create_empty_sample()
        evaluations = 0
        for part, k in results:
            sample += part
            evaluations += k
        self.nr_evaluations_ = evaluations
        if sample.n_accepted < n:
            sample.ok = False
        elapsed = time.perf_counter() - t0
        self.generation_log.append({"t": int(t), "simulations": evaluations, "seconds": elapsed})
        if self.progress is not None:
            # in a notebook the line becomes part of the page, which must not change between builds
            took = "" if _in_kernel() else f" in {elapsed:.1f} s"
            print(
                f"ABC-SMC generation {t}: {sample.n_accepted} particles from {evaluations} simulations{took}",
                file=self.progress,
                flush=True,
            )
        return sample


# --------------------------------------------------------------------------- the inference
def _weighted_quantile(x: np.ndarray, w: np.ndarray, q: Sequence[float]) -> np.ndarray:
    order = np.argsort(x)
    cw = np.cumsum(w[order])
    cw = (cw - 0.5 * w[order]) / cw[-1]
    return np.interp(q, cw, x[order])


@dataclass(frozen=True, eq=False)
class WorldPosterior:
    """An ABC-SMC posterior over θ and how it was reached.

    Attributes
    ----------
    particles : DataFrame, one row per particle of the last generation: θ's columns and ``weight``
        (summing to 1)
    generations : DataFrame, one row per generation ``t``: ``epsilon``, ``particles``,
        ``simulations``, ``acceptance`` (particles / simulations), ``ess`` (effective sample size of
        the weights), ``seconds``
    observed : the statistics conditioned on
    priors : the priors of θ's unknowns
    elapsed_s : wall time of the whole run, s
    """

    particles: pd.DataFrame
    generations: pd.DataFrame
    observed: dict[str, float]
    priors: dict[str, Prior]
    elapsed_s: float
    fixed: dict[str, float] = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.priors)

    @property
    def n_simulations(self) -> int:
        return int(self.generations["simulations"].sum())

    @property
    def ess(self) -> float:
        w = self.particles["weight"].to_numpy()
        return float(1.0 / np.sum(w**2))

    def summary(self, level: float = 0.9) -> pd.DataFrame:
        """Per unknown: the prior's range, the posterior's weighted mean and central ``level``
        interval, and ``shrinkage`` = 1 − posterior sd / prior sd (0: the data say nothing)."""
        lo, hi = (1 - level) / 2, (1 + level) / 2
        w = self.particles["weight"].to_numpy()
        rows = []
        for name, prior in self.priors.items():
            x = self.particles[name].to_numpy()
            mean = float(np.sum(w * x))
            sd = float(np.sqrt(np.sum(w * (x - mean) ** 2)))
            q = _weighted_quantile(x, w, [lo, 0.5, hi])
            rows.append(
                {
                    "unknown": name,
                    "unit": prior.unit,
                    "prior_low": prior.low,
                    "prior_high": prior.high,
                    "mean": mean,
                    "median": float(q[1]),
                    "low": float(q[0]),
                    "high": float(q[2]),
                    "shrinkage": 1.0 - sd / prior.sd,
                }
            )
        return pd.DataFrame(rows).set_index("unknown")

    def draws(self, n: int, seed: int) -> list[CellUnknowns]:
        """``n`` worlds' θ resampled from the particles by weight (with replacement)."""
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xAB0]))
        w = self.particles["weight"].to_numpy()
        idx = rng.choice(len(w), size=n, p=w / w.sum())
        rows = self.particles.iloc[idx]
        return [CellUnknowns.from_mapping(self.fixed | dict(r)) for _, r in rows.iterrows()]


def _pyabc_prior(priors: Mapping[str, Prior]):
    return pyabc.Distribution(**{n: pyabc.RV("uniform", p.low, p.high - p.low) for n, p in priors.items()})


def infer_world(
    observed: Mapping[str, float],
    *,
    setup: CellSetup | None = None,
    scenario: Scenario | None = None,
    priors: Mapping[str, Prior] | None = None,
    fixed: Mapping[str, float] | None = None,
    population_size: int = 200,
    generations: int = 5,
    seed: int = 0,
    client: Any = None,
    progress: Any = sys.stderr,
    model: Callable[..., dict[str, float]] = statistics_model,
    block_yaw_deg: float = 0.0,
) -> WorldPosterior:
    """ABC-SMC posterior of θ given ``observed`` statistics (the tables'; with ``scenario`` and
    the outcome statistics in ``observed``, the inverse question's).

    Parameters
    ----------
    observed : the statistics conditioned on (their names select what the model must return)
    setup : the cell's stated assumptions (lens, sensor, block); default :class:`CellSetup`
    scenario : the experiment run in each world when outcomes are conditioned on
    priors : θ's priors (default :data:`PRIORS`); an unknown given in ``fixed`` is held there
    population_size, generations : particles per generation and the number of generations
    seed : the run's seed (:class:`SeededSampler`)
    client : a :class:`distributed.Client` to run the generations' tasks on (None: here)
    model : the simulator, called as :func:`statistics_model` is (θ's mapping; ``setup``,
        ``scenario``, and the paper's ``table1`` and ``table2``, read once per inference; and
        ``block_yaw_deg`` when it is not 0)
    block_yaw_deg : σ (deg) of the demonstrated blocks' yaw (:func:`statistics_model`)
    """
    priors = dict(PRIORS if priors is None else priors)
    fixed = dict(fixed or {})
    for name in fixed:
        priors.pop(name, None)
    setup = CellSetup() if setup is None else setup
    unknown = sorted(set(observed) - set(TABLE_STATISTICS) - set(OUTCOME_STATISTICS))
    if unknown:
        raise ValueError(f"observed: unknown statistic(s) {', '.join(unknown)}")
    wants_outcomes = any(k in OUTCOME_STATISTICS for k in observed)
    if wants_outcomes and scenario is None:
        raise ValueError("observed includes outcomes: give the scenario the experiment runs")
    keys = tuple(observed)

    tables = {"table1": load_table1(), "table2": load_table2()}  # read once, not per simulation
    if block_yaw_deg != 0:
        tables["block_yaw_deg"] = block_yaw_deg

    def pick(parameters):
        out = model(
            fixed | dict(parameters), setup=setup, scenario=scenario if wants_outcomes else None, **tables
        )
        return {k: out[k] for k in keys}

    sampler = SeededSampler(seed, client, progress=progress)
    abc = pyabc.ABCSMC(
        pick,
        _pyabc_prior(priors),
        pyabc.AdaptivePNormDistance(p=2),
        population_size=population_size,
        sampler=sampler,
    )
    t0 = time.perf_counter()
    np.random.seed(np.random.SeedSequence([int(seed), 0]).generate_state(1)[0])  # noqa: NPY002 - as the tasks
    with tempfile.TemporaryDirectory(prefix="gmm-grasp-abc-") as tmp:
        abc.new("sqlite:///" + str(Path(tmp) / "abc.db"), dict(observed))
        history = abc.run(max_nr_populations=generations)
        frame, w = history.get_distribution(m=0, t=history.max_t)
        pops = history.get_all_populations()
        per_t = history.get_nr_particles_per_population()
        ess = {}
        for t in range(history.max_t + 1):
            _, wt = history.get_distribution(m=0, t=t)
            ess[t] = float(1.0 / np.sum((wt / wt.sum()) ** 2))
    elapsed = time.perf_counter() - t0
    pops = pops[pops["t"] >= 0].copy()
    log = pd.DataFrame(sampler.generation_log).drop_duplicates("t", keep="last").set_index("t")
    gens = pd.DataFrame(
        {
            "epsilon": pops.set_index("t")["epsilon"],
            "particles": per_t[per_t.index >= 0],
            "simulations": pops.set_index("t")["samples"],
        }
    )
    gens["acceptance"] = gens["particles"] / gens["simulations"]
    gens["ess"] = pd.Series(ess)
    gens["seconds"] = log["seconds"].reindex(gens.index)
    gens.index.name = "t"
    particles = frame.reset_index(drop=True)[list(priors)].copy()
    particles["weight"] = np.asarray(w, float) / np.sum(w)
    return WorldPosterior(particles, gens, dict(observed), priors, elapsed, fixed)


# --------------------------------------------------------------------------- posterior predictive
def _draw_seed(seed: int, j: int) -> int:
    return int(np.random.SeedSequence([int(seed), 0x9D, int(j)]).generate_state(1)[0] >> 1)


def posterior_predictive(
    thetas: Sequence[CellUnknowns],
    *,
    setup: CellSetup | None = None,
    scenario: Scenario | None = None,
    seed: int = 0,
    client: Any = None,
    models: Sequence[str] | None = None,
    block_yaw_deg: float = 0.0,
) -> pd.DataFrame:
    """One simulated world per θ of ``thetas`` (each with its own seed, from ``seed``): its table
    statistics, and with a ``scenario`` the paper's experiment's outcomes in it (one Monte Carlo
    seed a world, so the spread includes the 60 trials' own chance; ``models``: every named
    model's rates too, :func:`simulate_outcomes`; ``block_yaw_deg``: the demonstrated blocks'
    yaw σ, :func:`statistics_model`). One row per world, θ's columns first. Runs on ``client``
    when given (the order of the rows is the order of ``thetas``)."""
    setup = CellSetup() if setup is None else setup
    params = [t.as_dict() for t in thetas]
    seeds = [_draw_seed(seed, j) for j in range(len(params))]
    fn = functools.partial(
        statistics_model,
        setup=setup,
        scenario=scenario,
        models=models,
        table1=load_table1(),
        table2=load_table2(),
        block_yaw_deg=block_yaw_deg,
    )
    if client is None:
        stats = [fn(p, seed=s) for p, s in zip(params, seeds, strict=True)]
    else:
        stats = client.gather(client.map(lambda p, s: fn(p, seed=s), params, seeds, pure=False))
    frame = pd.DataFrame([p | s for p, s in zip(params, stats, strict=True)])
    if scenario is not None:
        frame["effect"] = frame["improved_sim"] - frame["original_robot"]
    return frame


def predictive_p_value(simulated: Sequence[float], observed: float) -> float:
    """Two-sided posterior predictive p-value of ``observed`` among ``simulated`` draws, mid-p for
    ties: 2 min(P(X < x) + P(X = x)/2, P(X > x) + P(X = x)/2), at most 1."""
    x = np.asarray(simulated, float)
    below = np.mean(x < observed) + 0.5 * np.mean(x == observed)
    above = np.mean(x > observed) + 0.5 * np.mean(x == observed)
    return float(min(1.0, 2 * min(below, above)))


#: The paper's claims the verdict judges: the reported value and its kind ("rate" in [0, 1],
#: "count" in samples). ``effect`` is the headline: improved (simulation) − original (robot).
CLAIMS: dict[str, tuple[float, str]] = {
    "original_robot": (REPORTED_OUTCOMES["original_robot"], "rate"),
    "improved_sim": (REPORTED_OUTCOMES["improved_sim"], "rate"),
    "improved_robot": (REPORTED_OUTCOMES["improved_robot"], "rate"),
    "effect": (REPORTED_OUTCOMES["improved_sim"] - REPORTED_OUTCOMES["original_robot"], "rate"),
    "n_samples": (REPORTED_OUTCOMES["n_samples"], "count"),
}

#: The verdict's rule, fixed before any prediction ran: a claim is *not replicated* when its
#: predictive p-value is below ``alpha``; otherwise *inconclusive* when the central ``level``
#: interval is wider than ``INCONCLUSIVE_WIDTH`` of its kind (the worlds the tables allow disagree
#: too much to say), else *replicated*.
VERDICT_ALPHA: float = 0.10
VERDICT_LEVEL: float = 0.90
INCONCLUSIVE_WIDTH: dict[str, float] = {"rate": 0.4, "count": 10.0}


def verdicts(
    predictive: pd.DataFrame,
    *,
    alpha: float = VERDICT_ALPHA,
    level: float = VERDICT_LEVEL,
    inconclusive_width: Mapping[str, float] | None = None,
) -> pd.DataFrame:
    """Each claim of :data:`CLAIMS` against the posterior predictive draws (:func:`posterior_predictive`
    with a scenario): reported value, predictive median and central ``level`` interval, p-value,
    ``verdict`` ("replicated", "not replicated", "inconclusive") and ``side`` ("below" / "above":
    where the paper's value lies relative to the interval, "" inside). One row per claim."""
    widths = dict(INCONCLUSIVE_WIDTH if inconclusive_width is None else inconclusive_width)
    lo, hi = (1 - level) / 2, (1 + level) / 2
    rows = []
    for claim, (reported, kind) in CLAIMS.items():
        x = predictive[claim].to_numpy(float)
        low, med, high = np.quantile(x, [lo, 0.5, hi])
        p = predictive_p_value(x, reported)
        if p < alpha:
            verdict = "not replicated"
        elif high - low > widths[kind]:
            verdict = "inconclusive"
        else:
            verdict = "replicated"
        side = "below" if reported < low else "above" if reported > high else ""
        rows.append(
            {
                "claim": claim,
                "kind": kind,
                "reported": reported,
                "median": float(med),
                "low": float(low),
                "high": float(high),
                "p_value": p,
                "verdict": verdict,
                "side": side,
            }
        )
    return pd.DataFrame(rows).set_index("claim")


#: How close a world's outcomes must come to the reported ones to "reproduce" them jointly:
#: every rate within 10 points, the sample count within 3.
REPRODUCE_TOLERANCE: dict[str, float] = {"rate": 0.10, "count": 3.0}


def reproduces_jointly(predictive: pd.DataFrame, tolerance: Mapping[str, float] | None = None) -> np.ndarray:
    """(n,) bool: the worlds whose outcomes come within ``tolerance`` of every reported outcome."""
    tol = dict(REPRODUCE_TOLERANCE if tolerance is None else tolerance)
    ok = np.ones(len(predictive), bool)
    for name in OUTCOME_STATISTICS:
        reported, kind = CLAIMS[name]
        ok &= np.abs(predictive[name].to_numpy(float) - reported) <= tol[kind]
    return ok


def prior_draws(n: int, seed: int, priors: Mapping[str, Prior] | None = None) -> list[CellUnknowns]:
    """``n`` θ drawn from the (uniform) priors, independently per unknown."""
    priors = PRIORS if priors is None else priors
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x9A1]))
    return [
        CellUnknowns.from_mapping({k: rng.uniform(p.low, p.high) for k, p in priors.items()})
        for _ in range(n)
    ]
