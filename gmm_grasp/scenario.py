"""The scenario: everything an experiment depends on besides the seed and the demonstrations, declared once.

A :class:`Scenario` is the world the experiments of section 4.2 run in and the sizes they run
at: the work cell (:class:`~gmm_grasp.cell.CellSetup`: lens, acceptance radius, block, table, the
new area), the error sources of the perturbed platform (:class:`~gmm_grasp.sim.perturbation.Perturbation`),
the reward and termination of the self-taught expansion (:class:`~gmm_grasp.model.reward.RewardParameters`,
eqs. 22-23), the improved model's prior strengths (eq. 20), what an accepted sample pairs, which
platform the self-taught run uses, and the experiment's sizes (test points, try budget).

Chapters declare their parameters flat (``kappa: float = 3.0``); :meth:`Scenario.from_parameters`
builds the scenario from any subset of those names (the rest keep their defaults; an unknown
name is refused), :meth:`Scenario.to_parameters` gives them back, and :meth:`Scenario.replace`
changes fields by the same flat names — which is how the sweeps vary a scenario.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from gmm_grasp.cell import CellSetup
from gmm_grasp.model import checks
from gmm_grasp.model.improved import ImprovedModel
from gmm_grasp.model.reward import RewardParameters
from gmm_grasp.sim.perturbation import Perturbation

__all__ = ["DEFAULT_MAX_TRIES", "RELABELS", "TRAIN_ON", "Scenario"]

#: The two readings of what an accepted sample pairs (:mod:`gmm_grasp.experiments.self_taught`).
RELABELS: tuple[str, str] = ("observed", "target")
#: The platforms a self-taught run can collect its samples on.
TRAIN_ON: tuple[str, str] = ("plain", "perturbed")
#: Default try budget of a self-taught run. Under the default reward every accepted sample earns
#: more than 1/4, so eq. 23 fires after at most 12 accepted samples; 100 tries exhaust only if
#: fewer than one try in eight is accepted — an area the original model rarely reaches within the
#: acceptance radius, which is not "adjacent" in the paper's sense and is better reported than forced.
DEFAULT_MAX_TRIES: int = 100

#: Flat names of the scenario's own fields (the cell's, the errors' and the reward's names are
#: those of :meth:`CellSetup.parameter_names`, :class:`Perturbation` and :class:`RewardParameters`).
_OWN: tuple[str, ...] = (
    "prior_mean_strength",
    "prior_cov_strength",
    "mode",
    "relabel",
    "train_on",
    "n_test",
    "max_tries",
    "allow_overlap",
)


@dataclass(frozen=True)
class Scenario:
    """The world and the sizes of an experiment (module docstring).

    Attributes
    ----------
    cell : CellSetup
        The work cell: lens, acceptance radius (``cell.acceptance_mm``, mm: a try is accepted if
        Δd < it), block, table, reference demonstration and the new area (``cell.new_area_px``,
        (x_min, x_max, y_min, y_max) px).
    errors : Perturbation
        The perturbed platform's error magnitudes (each seed draws its own cell from them).
    reward : RewardParameters
        S_r, λ (per mm), S_r′ and κ of eqs. 22-23 (default :meth:`RewardParameters.default`).
    prior_mean_strength, prior_cov_strength : float
        The improved model's NIW prior (eq. 20): κ₀ and ν₀ − d − 1, in pseudo-demonstrations.
    mode : {"max", "mean"}
        The improved model's prediction rule.
    relabel : {"observed", "target"}
        What an accepted sample pairs (:mod:`gmm_grasp.experiments.self_taught`).
    train_on : {"plain", "perturbed"}
        Platform of the self-taught run (default plain: the paper's new samples came from its
        simulation model, section 3.1).
    n_test : int >= 1
        Test points in the new area (the paper's 60).
    max_tries : int >= 0
        The self-taught run's try budget.
    allow_overlap : bool
        Allow a new area that overlaps the trained one.
    """

    cell: CellSetup = field(default_factory=CellSetup)
    errors: Perturbation = field(default_factory=Perturbation)
    reward: RewardParameters = field(default_factory=RewardParameters.default)
    prior_mean_strength: float = 1.0
    prior_cov_strength: float = 12.0
    mode: str = "max"
    relabel: str = "observed"
    train_on: str = "plain"
    n_test: int = 60
    max_tries: int = DEFAULT_MAX_TRIES
    allow_overlap: bool = False

    def __post_init__(self) -> None:
        for name, cls in (("cell", CellSetup), ("errors", Perturbation), ("reward", RewardParameters)):
            if not isinstance(getattr(self, name), cls):
                raise TypeError(f"{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        checks.integer_scalar("n_test", self.n_test, 1)
        checks.integer_scalar("max_tries", self.max_tries, 0)
        if self.relabel not in RELABELS:
            raise ValueError(f"relabel must be one of {RELABELS}, got {self.relabel!r}")
        if self.train_on not in TRAIN_ON:
            raise ValueError(f"train_on must be one of {TRAIN_ON}, got {self.train_on!r}")
        if not isinstance(self.allow_overlap, bool):
            raise TypeError(f"allow_overlap must be a bool, got {self.allow_overlap!r}")
        checks.positive_scalar(
            "prior_mean_strength", self.prior_mean_strength, " (pseudo-demonstrations on the mean)"
        )
        checks.positive_scalar(
            "prior_cov_strength",
            self.prior_cov_strength,
            " (pseudo-demonstrations on the covariance; E[Σ] needs ν₀ > d + 1)",
        )
        if self.mode not in ("max", "mean"):
            raise ValueError(f"mode must be 'max' or 'mean', got {self.mode!r}")

    # ------------------------------------------------------------------ the pieces
    @property
    def acceptance_mm(self) -> float:
        """The acceptance radius, mm (the cell's)."""
        return self.cell.acceptance_mm

    @property
    def new_area_px(self) -> tuple[float, float, float, float]:
        """The new area's bounds (x_min, x_max, y_min, y_max), px (the cell's)."""
        return self.cell.new_area_px

    def model(self) -> ImprovedModel:
        """A fresh, unfitted improved model with this scenario's prior strengths and mode."""
        return ImprovedModel(self.prior_mean_strength, self.prior_cov_strength, self.mode)

    # ------------------------------------------------------------------ flat parameters
    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """Every flat name :meth:`from_parameters` understands: the cell's, the errors', the
        reward's, then the scenario's own, in a fixed order."""
        return (
            *CellSetup.parameter_names(),
            *(f.name for f in fields(Perturbation)),
            *(f.name for f in fields(RewardParameters)),
            *_OWN,
        )

    @classmethod
    def from_parameters(cls, **parameters: Any) -> Scenario:
        """The scenario a chapter's flat parameters describe (e.g. ``kappa=3.0, n_test=60,
        joint_noise_mrad=0.025, focal_length_mm=8.0``): only the names given change the
        defaults; an unknown name raises ``TypeError`` naming it (a misspelt parameter cannot
        silently fall back to a default)."""
        return cls().replace(**parameters)

    @classmethod
    def from_namespace(cls, namespace: Mapping[str, Any]) -> Scenario:
        """The scenario of a chapter's parameters cell, in one line: ``Scenario.from_namespace(globals())``.

        Takes the names of ``namespace`` that are scenario parameters (:meth:`parameter_names`)
        and ignores every other name (imports, the chapter's own parameters such as ``seed`` or
        ``n_seeds``), so a chapter declares each parameter once, in its parameters cell, and
        papermill's overrides reach the scenario without being listed again."""
        names = cls.parameter_names()
        return cls.from_parameters(**{name: namespace[name] for name in names if name in namespace})

    def replace(self, **parameters: Any) -> Scenario:
        """This scenario with the fields named by flat names (:meth:`parameter_names`) replaced,
        e.g. ``scenario.replace(kappa=2.0, joint_noise_mrad=0.0)``; the fields ``cell``, ``errors``
        and ``reward`` may also be replaced whole (``scenario.replace(errors=Perturbation.none())``)."""
        names = set(self.parameter_names()) | {"cell", "errors", "reward"}
        unknown = sorted(set(parameters) - names)
        if unknown:
            raise TypeError(
                f"Scenario: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(self.parameter_names())}"
            )
        cell_names = set(CellSetup.parameter_names())
        error_names = {f.name for f in fields(Perturbation)}
        reward_names = {f.name for f in fields(RewardParameters)}
        own = {k: v for k, v in parameters.items() if k in _OWN or k in ("cell", "errors", "reward")}
        cell = own.pop("cell", self.cell)
        errors = own.pop("errors", self.errors)
        reward = own.pop("reward", self.reward)
        flat_cell = {k: v for k, v in parameters.items() if k in cell_names}
        if flat_cell:
            cell = cell.replace_parameters(**flat_cell)
        flat_errors = {k: v for k, v in parameters.items() if k in error_names}
        if flat_errors:
            errors = dataclasses.replace(errors, **flat_errors)
        flat_reward = {k: v for k, v in parameters.items() if k in reward_names}
        if flat_reward:
            reward = dataclasses.replace(reward, **flat_reward)
        return dataclasses.replace(self, cell=cell, errors=errors, reward=reward, **own)

    def to_parameters(self) -> dict[str, Any]:
        """This scenario as flat parameters (the inverse of :meth:`from_parameters`; tuples as
        lists, as a chapter's parameters cell declares them)."""
        out = dict(self.cell.to_parameters())
        out |= {f.name: getattr(self.errors, f.name) for f in fields(Perturbation)}
        out |= {f.name: getattr(self.reward, f.name) for f in fields(RewardParameters)}
        out |= {name: getattr(self, name) for name in _OWN}
        return out
