"""The work cell's assumptions, defined once: sensor, lens, acceptance radius, block, table, layout
of the sample vector, and the demonstration used for single-trial figures.

The paper states some of these (a 1600 x 1200 MV-EM200C camera, "a small cube", the Δd < 10 mm
acceptance rule, the sample vector x = [a, o] of eq. 15) and leaves the rest open (the lens, the
sensor's pixel pitch, the cube's size and material). Every module and chapter that depends on one
of them takes it from a :class:`CellSetup`, and a chapter builds its ``CellSetup`` from its own
parameters with :meth:`CellSetup.from_parameters`, so that a book-wide parameter such as
``focal_length_mm`` reaches every chapter that declares it.

This module imports nothing else from the package: it is the bottom of the dependency graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

__all__ = [
    "ASSUMED_FOCAL_LENGTH_MM",
    "ASSUMED_PIXEL_PITCH_UM",
    "ACCEPTANCE_MM",
    "JOINT_DIMS",
    "PIXEL_DIMS",
    "REFERENCE_DEMONSTRATION",
    "SENSOR_SIZE_PX",
    "BlockSpec",
    "CellSetup",
]

#: (width, height) in px of the MV-EM200C camera used in the paper (section 4.1).
SENSOR_SIZE_PX: tuple[int, int] = (1600, 1200)
#: Assumed lens focal length (mm). Not stated in the paper; only the ratio focal length / camera
#: distance is observable in Table 1, so the choice moves the fitted camera, not what it predicts.
ASSUMED_FOCAL_LENGTH_MM: float = 8.0
#: Assumed pixel pitch of the MV-EM200C sensor (µm). Not stated in the paper.
ASSUMED_PIXEL_PITCH_UM: float = 4.4
#: The paper's acceptance radius for a self-taught sample, Δd < 10 mm (section 4.2).
ACCEPTANCE_MM: float = 10.0
#: Indices of the joint angles a (rad) in the sample vector x = [a, o] of eq. 15.
JOINT_DIMS: tuple[int, ...] = (0, 1, 2, 3, 4, 5)
#: Indices of the observable pixel coordinates o = (pixel x, pixel y) in the sample vector.
PIXEL_DIMS: tuple[int, int] = (6, 7)
#: Table 1 sample number whose pose is used for single-trial figures and physical measurements:
#: demonstration 10 sits at the centre of the demonstrated area.
REFERENCE_DEMONSTRATION: int = 10


@dataclass(frozen=True)
class BlockSpec:
    """The cube to be grasped: edge (m), mass (kg), Coulomb friction coefficient, RGB colour.

    "A small cube" in the paper; 30 mm fits a small single-actuator three-finger gripper, 30 g is
    ABS or wood (~1 g/cm³), 0.8 is rubber-tipped fingers on it; red is easy to segment on a grey
    table.
    """

    edge: float = 0.030
    mass: float = 0.030
    friction: float = 0.8
    color: tuple[float, float, float] = (0.85, 0.12, 0.10)

    def __post_init__(self) -> None:
        for name in ("edge", "mass", "friction"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"BlockSpec.{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class CellSetup:
    """Everything about the work cell that the paper fixes or that we assume, in one place.

    Attributes
    ----------
    sensor_size_px : (int, int)
        Image (width, height), px.
    focal_length_mm : float
        Assumed lens focal length, mm.
    pixel_pitch_um : float
        Assumed pixel pitch, µm.
    acceptance_mm : float
        Acceptance radius Δd for a self-taught sample, mm (the paper's 10 mm).
    block : BlockSpec
        The cube (SI units).
    table_top_z : float
        Height of the table top in the UR base frame, m (0: the robot stands on the table).
    reference_demonstration : int
        Table 1 sample number used for single-trial figures and measurements.

    ``joint_dims`` and ``pixel_dims`` give the layout of the sample vector x = [a, o] (eq. 15).
    """

    sensor_size_px: tuple[int, int] = SENSOR_SIZE_PX
    focal_length_mm: float = ASSUMED_FOCAL_LENGTH_MM
    pixel_pitch_um: float = ASSUMED_PIXEL_PITCH_UM
    acceptance_mm: float = ACCEPTANCE_MM
    block: BlockSpec = field(default_factory=BlockSpec)
    table_top_z: float = 0.0
    reference_demonstration: int = REFERENCE_DEMONSTRATION

    joint_dims = JOINT_DIMS
    pixel_dims = PIXEL_DIMS

    def __post_init__(self) -> None:
        w, h = self.sensor_size_px
        if not all(isinstance(s, int) and s > 0 for s in (w, h)):
            raise ValueError(f"sensor_size_px must be two positive integers, got {self.sensor_size_px!r}")
        for name in ("focal_length_mm", "pixel_pitch_um", "acceptance_mm"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not (math.isfinite(value) and value > 0)
            ):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not math.isfinite(self.table_top_z):
            raise ValueError(f"table_top_z must be finite, got {self.table_top_z!r}")
        if isinstance(self.reference_demonstration, bool) or not isinstance(
            self.reference_demonstration, int
        ):
            raise ValueError(
                f"reference_demonstration must be a Table 1 sample number, got {self.reference_demonstration!r}"
            )

    @property
    def focal_px(self) -> float:
        """Focal length in pixels implied by the lens and the pixel pitch (8 mm / 4.4 µm ≈ 1818 px)."""
        return self.focal_length_mm * 1e-3 / (self.pixel_pitch_um * 1e-6)

    @property
    def block_centre_z(self) -> float:
        """Height (m) of the centre of a block resting on the table."""
        return self.table_top_z + self.block.edge / 2

    @property
    def block_top_z(self) -> float:
        """Height (m) of the top face of a block resting on the table."""
        return self.table_top_z + self.block.edge

    @classmethod
    def from_parameters(cls, **parameters: Any) -> CellSetup:
        """The cell described by a chapter's parameters, in the units the chapters use.

        Recognised names: ``focal_length_mm``, ``pixel_pitch_um``, ``acceptance_mm``,
        ``block_edge_mm``, ``block_mass_g``, ``block_friction``, ``table_top_mm`` and
        ``reference_demonstration``; everything not given keeps its default. An unknown name
        raises ``TypeError`` naming it, so that a misspelt parameter cannot silently fall back
        to a default.
        """
        block_keys = {
            "block_edge_mm": ("edge", 1000.0),
            "block_mass_g": ("mass", 1000.0),
            "block_friction": ("friction", 1.0),
        }
        direct = {f.name for f in fields(cls)} - {"block", "table_top_z", "sensor_size_px"}
        unknown = sorted(set(parameters) - direct - set(block_keys) - {"table_top_mm"})
        if unknown:
            raise TypeError(f"CellSetup.from_parameters: unknown parameter(s) {', '.join(unknown)}")
        block = replace(
            BlockSpec(),
            **{
                attr: parameters[key] / per_unit
                for key, (attr, per_unit) in block_keys.items()
                if key in parameters
            },
        )
        kwargs = {k: v for k, v in parameters.items() if k in direct}
        if "table_top_mm" in parameters:
            kwargs["table_top_z"] = parameters["table_top_mm"] / 1000.0
        return cls(block=block, **kwargs)
