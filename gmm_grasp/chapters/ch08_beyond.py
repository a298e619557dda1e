"""Chapter 8 (notebook ``08_beyond``): beyond the paper: baselines, sample efficiency, sensitivity.

Reports: the baselines (GPR, GMR, k-NN, the camera + IK oracle) against the improved model on
chapter 6's test (:func:`baseline_summary`, :func:`baseline_table`), the success against the number
of self-taught samples (:func:`sample_efficiency_curves`, :func:`sample_efficiency_summary`), the
sensitivity sweeps read as panels for :func:`gmm_grasp.chapters.style.sweep_panels` and as numbers
(:func:`sensitivity_panels`, :func:`sensitivity_readings`), the success with demonstrations made
by a simulated operator (:func:`model_curves`, :func:`demonstration_error_summary`), and what each
Dask sweep ran. Figures: success against a swept quantity per model (:func:`model_success_curves`),
the sample-efficiency curves (:func:`sample_efficiency`). Success in % where a key ends in
``_pct``."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from gmm_grasp.chapters.paper import (
    PAPER_CONSTANTS,
    PAPER_SUCCESS_IMPROVED_SIM_PCT,
)
from gmm_grasp.experiments.models import MODELS

#: The self-taught sample counts whose success chapter 8 quotes.
QUOTED_COUNTS: tuple[int, ...] = (0, 3, 6, 10, 20, 30)


def baseline_summary(table: pd.DataFrame, *, n_test: int) -> dict[str, Any]:
    """Per model and platform of a baseline sweep table (one row per seed, model and platform:
    :func:`~gmm_grasp.experiments.baselines.baseline_task`): mean success and its 5–95 % over the
    seeds, the Wilson interval of all trials pooled, the Δd-within rate, mean Δd and samples."""
    from gmm_grasp.experiments.comparison import summarize_rates

    s = summarize_rates(table, ["model", "platform"], n_test)
    out: dict[str, Any] = {"baseline_n_seeds": int(table["seed"].nunique()), "baseline_n_test": n_test}
    for r in s.itertuples(index=False):
        key = f"{r.model}_{r.platform}"
        out |= {
            f"success_{key}_pct": 100 * r.success_mean,
            f"success_{key}_p5_pct": 100 * r.success_p5,
            f"success_{key}_p95_pct": 100 * r.success_p95,
            f"success_{key}_ci95_pct": [
                100 * r.success_pooled_wilson_low,
                100 * r.success_pooled_wilson_high,
            ],
            f"within_{key}_pct": 100 * r.within_mean,
            f"mean_delta_d_{key}_mm": r.mean_delta_d_mm,
            f"n_samples_{key}": r.n_samples_mean,
        }
    best = s[s["platform"] == "plain"].sort_values("success_mean", ascending=False, kind="stable")
    learners = best[[MODELS[m].learns for m in best["model"]]]
    out["best_learner"] = str(learners["model"].iloc[0])
    out["best_learner_label"] = MODELS[out["best_learner"]].label
    return out


def baseline_table(summary: Mapping[str, Any], models: Sequence[str]) -> pd.DataFrame:
    """The baseline table chapter 8 displays, from :func:`baseline_summary`'s numbers: per model
    and platform the mean success, its 5–95 % over seeds and the mean Δd; the pooled Wilson
    intervals stay in the results (they are narrow: thousands of trials, but not independent of
    the seeds' shared samples)."""
    rows = []
    for m in models:
        row: dict[str, Any] = {"model": MODELS[m].label}
        for platform in ("plain", "perturbed"):
            key = f"{m}_{platform}"
            row[f"success, {platform} (%)"] = round(summary[f"success_{key}_pct"], 1)
            row[f"{platform}: 5–95 % of seeds"] = (
                f"{summary[f'success_{key}_p5_pct']:.0f}–{summary[f'success_{key}_p95_pct']:.0f}"
            )
            row[f"Δd, {platform} (mm)"] = round(summary[f"mean_delta_d_{key}_mm"], 1)
        row["samples used"] = round(summary[f"n_samples_{m}_plain"], 1)
        rows.append(row)
    return pd.DataFrame(rows).set_index("model")


def model_curves(table: pd.DataFrame, x: str, *, n_test: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Per model of a sweep table (one row per seed, model and value of column ``x``, plain
    platform): the values of ``x`` and the success rate in % (mean, 5 %, 95 % of the seeds that
    have a rate there)."""
    from gmm_grasp.experiments.comparison import summarize_rates

    s = summarize_rates(table.assign(platform="plain"), ["model", x], n_test)
    curves = {}
    for model, g in s.groupby("model", sort=False):
        g = g.sort_values(x)
        curves[str(model)] = (
            g[x].to_numpy(),
            100 * g["success_mean"].to_numpy(float),
            100 * g["success_p5"].to_numpy(float),
            100 * g["success_p95"].to_numpy(float),
        )
    return curves


def sample_efficiency_curves(table: pd.DataFrame, *, n_test: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Per model of a sample-efficiency sweep table (one row per seed, model and count k:
    :func:`~gmm_grasp.experiments.comparison.sample_efficiency_task`): k and the success rate in %
    (mean, 5 %, 95 % of the seeds that had k samples)."""
    return {m: (c[0].astype(int), *c[1:]) for m, c in model_curves(table, "k", n_test=n_test).items()}


def demonstration_error_summary(
    curves: Mapping[str, tuple[np.ndarray, ...]], table: pd.DataFrame
) -> dict[str, Any]:
    """What chapter 8 quotes from the noisy-demonstration sweep (one row per seed, model and
    guiding error: :func:`~gmm_grasp.experiments.comparison.demonstration_error_task`): the
    smallest and the largest guiding error (mm), the recorded pixels' noise (px), the seeds, and
    each model's mean success (%) at both ends, ``demo_error_<model>_first_pct`` and
    ``demo_error_<model>_last_pct``, and the largest loss of any model against its exact-demonstration
    success (percentage points, at its worst error: ``demo_error_max_loss_pct``) with that model's
    label (``demo_error_max_loss_label``)."""
    errors = np.unique(table["guide_error_mm"].to_numpy(float))
    out: dict[str, Any] = {
        "demo_error_first_mm": float(errors[0]),
        "demo_error_last_mm": float(errors[-1]),
        "demo_error_pixel_noise_px": float(table["pixel_noise_px"].iloc[0]),
        "demo_error_n_seeds": int(table["seed"].nunique()),
    }
    loss = {}
    for model, (_, mean, _, _) in curves.items():
        out[f"demo_error_{model}_first_pct"] = float(mean[0])
        out[f"demo_error_{model}_last_pct"] = float(mean[-1])
        loss[model] = float(mean[0] - np.min(mean))
    worst = max(loss, key=loss.get)
    out["demo_error_max_loss_pct"] = loss[worst]
    out["demo_error_max_loss_label"] = MODELS[worst].label
    return out


def samples_to_target(
    table: pd.DataFrame,
    model: str,
    target_pct: float,
    *,
    n_boot: int = 2000,
    percentiles: tuple[float, float] = (5.0, 95.0),
    seed: int = 0,
) -> tuple[int | None, float | None, float | None]:
    """The fewest self-taught samples k on the grid after which ``model``'s mean success over the
    seeds reaches ``target_pct`` (None if it never does), and a bootstrap interval of that k over
    the seeds: the seeds are resampled with replacement ``n_boot`` times, each resample's mean
    curve gives its own k (a resample that never reaches the target counts as beyond the grid),
    and ``percentiles`` of those k are returned (None where they lie beyond the grid).

    ``table``: one row per seed, model and k (:func:`~gmm_grasp.experiments.comparison.sample_efficiency_task`),
    success in ``success_rate`` (0-1); seeds without k samples are NaN there and left out of
    that k's mean."""
    sel = table[table["model"] == model]
    wide = sel.pivot_table(index="seed", columns="k", values="success_rate", aggfunc="first", dropna=False)
    ks = wide.columns.to_numpy(int)
    rates = 100 * wide.to_numpy(float)  # (seeds, k)

    beyond = len(ks)  # the index of "not reached on this grid"

    def first_k(means: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            hit = means >= target_pct
        return np.where(hit.any(axis=-1), np.argmax(hit, axis=-1), beyond)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a k no resampled seed reached: NaN mean
        point = int(first_k(np.nanmean(rates, axis=0)[None])[0])
        rng = np.random.default_rng(seed)
        draws = rng.integers(0, len(rates), size=(n_boot, len(rates)))
        boot = first_k(np.nanmean(rates[draws], axis=1))
    # percentiles taken among the resamples' own k (no interpolation between grid counts)
    lo = int(np.percentile(boot, percentiles[0], method="lower"))
    hi = int(np.percentile(boot, percentiles[1], method="higher"))
    return (
        None if point == beyond else int(ks[point]),
        None if lo == beyond else float(ks[lo]),
        None if hi == beyond else float(ks[hi]),
    )


def sample_efficiency_summary(
    curves: Mapping[str, tuple[np.ndarray, ...]],
    table: pd.DataFrame,
    *,
    target_pct: float = PAPER_SUCCESS_IMPROVED_SIM_PCT,
    counts: Iterable[int] = QUOTED_COUNTS,
) -> dict[str, Any]:
    """The numbers chapter 8 quotes from the curves: each model's mean success at the quoted
    counts, and the fewest samples after which its mean success reaches ``target_pct`` (the
    paper's 81.7 %; None if it never does on the grid) with its bootstrap interval over the seeds
    (:func:`samples_to_target`: ``_k_to_target_low`` / ``_high``, None beyond the grid) and a text
    that says both."""
    out: dict[str, Any] = {
        "efficiency_n_seeds": int(table["seed"].nunique()),
        "efficiency_k_max": int(table["k"].max()),
        "efficiency_collected_min": int(table.groupby("seed")["n_collected"].first().min()),
    }
    for model, (k, mean, _, _) in curves.items():
        for c in counts:
            hit = np.flatnonzero(k == c)
            if hit.size:
                out[f"efficiency_{model}_k{c}_pct"] = float(mean[hit[0]])
        point, lo, hi = samples_to_target(table, model, target_pct)
        out[f"efficiency_{model}_k_to_target"] = point
        out[f"efficiency_{model}_k_to_target_low"] = lo
        out[f"efficiency_{model}_k_to_target_high"] = hi
        beyond = f"more than {int(k.max())}"
        low = f"{lo:g}" if lo is not None else beyond
        high = f"{hi:g}" if hi is not None else beyond
        spread = (
            f"every resample of the seeds: {low}"
            if low == high
            else f"5–95 % over resampled seeds: {low} to {high}"
        )
        out[f"efficiency_{model}_k_to_target_text"] = (
            f"{point if point is not None else beyond} samples ({spread})"
        )
    out["efficiency_target_pct"] = target_pct
    return out


#: How chapter 8 labels each sensitivity sweep's x axis, and how a sweep value is shown.
SENSITIVITY_LABELS: dict[str, tuple[str, Any]] = {
    "kappa": ("κ (eq. 23)", lambda v: v),
    "lam": ("reward half-distance ln 2 / λ (mm)", lambda v: math.log(2.0) / v),
    "acceptance_mm": ("acceptance radius (mm)", lambda v: v),
    "prior_mean_strength": ("prior on the mean (pseudo-demonstrations)", lambda v: v),
    "prior_cov_strength": ("prior on the covariance (pseudo-demonstrations)", lambda v: v),
    "perturbation_scale": ("perturbation (× the stated magnitudes)", lambda v: v),
    "new_area_shift_px": ("new area moved right by (px)", lambda v: v),
    "n_demos": ("demonstrations (subset of Table 1)", lambda v: v),
    "capture_scale": ("gripper's capture radii (× the measured table)", lambda v: v),
}


def _quantity(summary: pd.DataFrame, sweep: str, quantity: str) -> pd.DataFrame:
    return summary[(summary["sweep"] == sweep) & (summary["quantity"] == quantity)]


def sensitivity_panels(summary: pd.DataFrame, sweeps: Sequence[str]) -> list[dict[str, Any]]:
    """Columns of :func:`gmm_grasp.chapters.style.sweep_panels` from a
    :func:`~gmm_grasp.experiments.sweep.sensitivity_bands`: per sweep, accepted samples at the
    end of the run and the improved model's success (mean and the 95 % interval of the mean),
    the original model's success; the perturbation sweep shows the perturbed platform (the one
    it perturbs), the others the plain one. The default value of each parameter is marked."""
    from gmm_grasp.experiments.sweep import SENSITIVITY_DEFAULTS

    panels = []
    for sweep in sweeps:
        if sweep not in SENSITIVITY_LABELS:
            raise ValueError(f"no label for sweep {sweep!r}; known: {', '.join(SENSITIVITY_LABELS)}")
        label, show = SENSITIVITY_LABELS[sweep]
        platform = "perturbed" if sweep == "perturbation_scale" else "plain"
        samples = _quantity(summary, sweep, "n_new_samples")
        improved = _quantity(summary, sweep, f"success_improved_{platform}")
        original = _quantity(summary, sweep, f"success_original_{platform}")
        if samples.empty:
            raise ValueError(f"the summary has no sweep {sweep!r}")
        x = np.array([show(v) for v in samples[sweep]], float)
        panels.append(
            {
                "x": x,
                "xlabel": label,
                "samples": (samples["mean"], samples["low"], samples["high"]),
                "success": tuple(100 * improved[c].to_numpy(float) for c in ("mean", "low", "high")),
                "baseline": 100 * original["mean"].to_numpy(float),
                "markers": {"default": float(show(SENSITIVITY_DEFAULTS[sweep]))},
                "log_x": sweep in ("lam", "prior_mean_strength", "prior_cov_strength"),
                "success_label": f"improved, {platform}",
                "band_label": "95 % CI of the mean",
                "samples_label": "mean",
            }
        )
    return panels


def sensitivity_readings(summary: pd.DataFrame, sweeps: Sequence[str]) -> dict[str, Any]:
    """Per sweep, the improved model's success at the grid's two ends (%), the samples at the
    ends, and how far the success moves over the grid; keyed ``sens_<sweep>_*``. Also the sweeps
    that move it most and least (``sens_largest_lever``, ``sens_smallest_lever``) and the same
    among the paper's constants (:data:`PAPER_CONSTANTS`: ``sens_largest_constant``, ...)."""
    out: dict[str, Any] = {}
    for sweep in sweeps:
        platform = "perturbed" if sweep == "perturbation_scale" else "plain"
        s = _quantity(summary, sweep, f"success_improved_{platform}")
        o = _quantity(summary, sweep, f"success_original_{platform}")
        n = _quantity(summary, sweep, "n_new_samples")
        _, show = SENSITIVITY_LABELS[sweep]
        x = [float(show(v)) for v in s[sweep]]
        m = 100 * s["mean"].to_numpy(float)
        out |= {
            f"sens_{sweep}_first": x[0],
            f"sens_{sweep}_last": x[-1],
            f"sens_{sweep}_success_first_pct": m[0],
            f"sens_{sweep}_success_last_pct": m[-1],
            f"sens_{sweep}_success_range_pct": float(m.max() - m.min()),
            f"sens_{sweep}_original_first_pct": 100 * float(o["mean"].iloc[0]),
            f"sens_{sweep}_original_last_pct": 100 * float(o["mean"].iloc[-1]),
            f"sens_{sweep}_samples_first": float(n["mean"].iloc[0]),
            f"sens_{sweep}_samples_last": float(n["mean"].iloc[-1]),
        }
    ranges = {sw: out[f"sens_{sw}_success_range_pct"] for sw in sweeps}
    constants = {sw: r for sw, r in ranges.items() if sw in PAPER_CONSTANTS}
    for name, pool in (("lever", ranges), ("constant", constants)):
        if not pool:
            continue
        for end, pick in (("largest", max), ("smallest", min)):
            sweep = pick(pool, key=pool.get)
            out[f"sens_{end}_{name}"] = sweep
            out[f"sens_{end}_{name}_label"] = SENSITIVITY_LABELS[sweep][0]
            out[f"sens_{end}_{name}_range_pct"] = pool[sweep]
    return out


def sweep_run_summary(result: Any, name: str) -> dict[str, Any]:
    """What a sweep ran (never how long: timings differ from build to build and live on the
    reproducing page): tasks, failures, rows, workers and mode, keyed ``<name>_*``."""
    return {
        f"{name}_n_tasks": int(len(result.tasks)),
        f"{name}_n_failed": int(len(result.failures)),
        f"{name}_n_rows": int(len(result.table)),
    }


def model_success_curves(
    curves: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]], *, xlabel: str
) -> Figure:
    """Success in the new area against one swept quantity, one line per model (model -> (x,
    mean, low, high), success in %) with its band across seeds, in the model's colour and under
    its label from :data:`gmm_grasp.experiments.models.MODELS`; ``xlabel`` names the quantity
    and its unit."""
    if not curves:
        raise ValueError("curves must name at least one model")
    fig = Figure(figsize=(8.0, 4.6), layout="constrained")
    ax = fig.subplots()
    for model, (x, mean, lo, hi) in curves.items():
        x, mean, lo, hi = (np.asarray(a, float) for a in (x, mean, lo, hi))
        if not (x.shape == mean.shape == lo.shape == hi.shape):
            raise ValueError(f"model {model!r}: x, mean, low and high must have the same shape")
        spec = MODELS[model]  # a model missing from the registry is an error, not an uncoloured line
        ax.fill_between(x, lo, hi, color=spec.colour, alpha=0.15, linewidth=0)
        ax.plot(
            x, mean, marker="o", markersize=3, color=spec.colour, label=f"{spec.label}: mean, 5–95 % of seeds"
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("grasp success in the new area (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    return fig


def sample_efficiency(
    curves: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]],
    *,
    paper: tuple[int, float] | None = None,
) -> Figure:
    """Success in the new area against the number of self-taught samples
    (:func:`model_success_curves`); ``paper`` = (the paper's sample count, its success in %) is
    drawn as a point."""
    fig = model_success_curves(curves, xlabel="self-taught samples added to Table 1's 12 demonstrations")
    if paper is not None:
        ax = fig.axes[0]
        ax.plot(*paper, marker="*", markersize=14, color="tab:red", linestyle="none",
                label=f"the paper: {paper[0]} samples, {paper[1]:g} % (V-REP)")  # fmt: skip
        ax.legend(fontsize="small", loc="lower right")
    return fig
