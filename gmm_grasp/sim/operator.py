"""Hand-guided demonstrations made in a simulated cell: what Table 1 would be if an operator had
recorded it in our world.

The paper's operator "dragged the robot to the position of each block" and recorded the joint
angles and the block's pixel centre (section 4.1, Table 1). Nothing in that procedure centres
the gripper on the block: the operator stops when the fingers close around it, so a
demonstration is a successful grasp, not a centred one. Three errors follow, each a field of
:class:`DemonstrationError`:

* **guiding error** — where the operator leaves the tool point relative to the block's centre,
  Gaussian with ``guide_error_mm`` per horizontal axis, *conditioned on the grasp succeeding*:
  an offset at or beyond the gripper's capture radius in its direction (chapter 5's measured
  table, :class:`~gmm_grasp.sim.executor.KinematicExecutor`) would not close around the block,
  and the operator would have moved on; such draws are drawn again. Range argued before any run:
  0 (a centred grasp) to ~5 mm (aligning by eye a 64 mm finger opening around a 30 mm cube,
  whose margin is 17 mm a side; the capture table bounds it at 11.5-32 mm whatever the σ).
* **pixel noise of the recorded centre** — the paper takes the block's centre as the mean of its
  edge coordinates; Gaussian with ``pixel_noise_px`` per axis. Range: 0 to ~1 px (our own
  detection of the rendered block errs by at most 0.46 px, chapter 5).
* **the block's yaw** — the operator puts each block down by hand, turned about the vertical by a
  Gaussian yaw with ``block_yaw_deg`` (base frame, about the yaw 0 at which the stored capture
  table was measured), as the perturbed stand-in puts down its test blocks
  (:attr:`~gmm_grasp.sim.perturbation.Perturbation.block_yaw_deg`, 45° there: a cube is uniform
  over its 90° period by its symmetry). The yaw does not move the recorded pixel (the top face's
  centre), but it moves the capture radius direction by direction (up to 13.6 mm for the default
  gripper, 23.4 mm for the narrow one; :mod:`gmm_grasp.sim.executor`, "The block's yaw"), so it
  changes which guiding offsets close: the condition above is judged at each block's relative
  yaw (block yaw − tool yaw, mod 90°), with the capture radius interpolated in (direction,
  relative yaw) exactly as :meth:`KinematicExecutor.run` judges a trial given that block yaw.
  Default 0: every block at the stored table's relative yaw, judged by the yaw-blind rule, the
  demonstrations of before.

Other error sources reach the demonstrations only through the cell they are made in, the
:class:`~gmm_grasp.sim.layout.Layout` passed as the truth: its camera (pose and lens: where a
block at a target pixel lies and which pixel records it), its arm (``layout.dh``: the operator
guides the true arm, whose joints are recorded) and its gripper (``layout.tcp_offset``, the
member and ``capture_scale`` of ``layout.setup``: the capture table bounding the guiding error).
:func:`gmm_grasp.sim.true_world.realize_world` draws all of them from θ. The perturbed stand-in's
errors (:class:`~gmm_grasp.sim.perturbation.Perturbation`) act on the trials run after the
demonstrations, not on these: no :class:`Perturbation` is passed here. In particular the
tool-point detection offset (``Perturbation.tool_detection_bias_px``, drawn per cell as
``CellErrors.tool_pixel_bias`` and added by :class:`gmm_grasp.sim.trials.ErrorModel` to every
observed *tool* pixel) cannot reach them even in principle: a demonstration records the block's
pixel and the joints, and no tool pixel is observed.

:func:`demonstrate` makes the demonstrations for a list of target pixels in a cell whose camera
and gripper are those of a :class:`~gmm_grasp.sim.layout.Layout` (the world's truth): each block
is placed where the camera sees its target pixel, the tool is guided to it with the guiding
error, keeping the tool orientation of the nearest given demonstration (so the wrist stays on
that demonstration's branch), and the reached joints and the observed pixel are recorded.
:func:`record_demonstrations` returns the blocks too (their positions and yaws), for replaying
the demonstrations as trials.

Random stream
-------------
:func:`demonstrate` draws, in this order: the guiding offsets (each redrawn while the yaw-blind
rule says it would not close), the pixel noise, and — only when ``block_yaw_deg`` is not 0 — the
blocks' yaws and then any further offsets the yaw needs. So at ``block_yaw_deg = 0`` the stream
and the demonstrations are those of before, bit for bit. With a yaw, each block's offset is the
first of its draws (those already made, in order, then new ones) that closes at its yaw: the
first success of one sequence of independent Gaussian draws, so exactly the Gaussian conditioned
on closing at that yaw; a block whose first draw closes both at its yaw and by the yaw-blind rule
keeps it, and its joints, bit for bit (the same guiding error as without the yaw: common random
numbers for most blocks). Checked once against a plain rejection sampler at the same yaws (20 000 demonstrations at
demonstration 10's pixel, σ 10 mm, yaw σ 45°): mean offset 10.48 vs 10.41 mm (standard error of
the difference 0.05 mm), the share in each 45° sector of direction within 0.004 of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gmm_grasp.data import SampleSet
from gmm_grasp.model import checks
from gmm_grasp.robot.kinematics import tcp_shifted, tool_yaw
from gmm_grasp.sim.executor import KinematicExecutor
from gmm_grasp.sim.layout import Layout

__all__ = ["DemonstrationError", "Demonstrations", "demonstrate", "guide_offsets", "record_demonstrations"]

#: Redraws of a guiding offset that the gripper would not have closed around, before giving up.
_MAX_REDRAWS = 100


@dataclass(frozen=True)
class DemonstrationError:
    """How far hand-guided demonstrations are from centred grasps (module docstring).

    Attributes
    ----------
    guide_error_mm : float >= 0
        Standard deviation per horizontal axis of the tool point's offset from the block's centre
        when the operator records the joints, mm (before conditioning on a successful grasp).
    pixel_noise_px : float >= 0
        Standard deviation per axis of the recorded block-centre pixel, px.
    block_yaw_deg : float >= 0
        Standard deviation of each demonstrated block's yaw about the vertical (base frame, about
        the stored capture table's yaw 0), degrees; the guiding error is conditioned on closing
        at that yaw. 0: every block at the stored table's relative yaw (nothing drawn).
    """

    guide_error_mm: float = 0.0
    pixel_noise_px: float = 0.0
    block_yaw_deg: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            checks.nonnegative_scalar(f"DemonstrationError.{f.name}", getattr(self, f.name))

    @property
    def is_none(self) -> bool:
        return all(getattr(self, f.name) == 0 for f in fields(self))


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """Demonstrations and the blocks they were made at (:func:`record_demonstrations`).

    ``samples``: the recorded :class:`SampleSet` (what :func:`demonstrate` returns);
    ``block_xy`` (n, 2) m: the blocks' centres (base frame); ``block_yaw`` (n,) rad: their yaws
    (base frame, as :meth:`KinematicExecutor.run` takes them), or None when
    ``block_yaw_deg`` is 0 (every block at the stored table's relative yaw: replay without yaws).
    """

    samples: SampleSet
    block_xy: NDArray[np.float64]
    block_yaw: NDArray[np.float64] | None


def _directions_deg(draw_mm: NDArray[np.float64], yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """The direction (deg, gripper frame) of the block seen from the tool point for offsets
    ``draw_mm`` (m, 2) = tool point − block centre, tool yaws ``yaw`` (m,) rad."""
    return np.degrees(np.arctan2(-draw_mm[:, 1], -draw_mm[:, 0]) - yaw)


def _closes(
    draw_mm: NDArray[np.float64],
    capture: KinematicExecutor,
    yaw: NDArray[np.float64],
    relative_yaw_deg: NDArray[np.float64] | None,
) -> NDArray[np.bool_]:
    """Which offsets (m, 2) mm lie inside the capture radius in their direction, at the blocks'
    relative yaws (m,) deg (None: the yaw-blind rule)."""
    radius = capture.capture_radius(_directions_deg(draw_mm, yaw), relative_yaw_deg)
    return np.hypot(draw_mm[:, 0], draw_mm[:, 1]) < radius


def _too_far(sigma_mm: float, left: int, n: int, capture: KinematicExecutor) -> ValueError:
    return ValueError(
        f"guide_error_mm={sigma_mm:g}: {left} of {n} offsets stayed beyond the gripper's "
        f"capture radius ({capture.capture_radius_mm.min():.1f} mm and more) after "
        f"{_MAX_REDRAWS} draws; the operator's error must be well inside the gripper's tolerance"
    )


def _guide(
    n: int,
    sigma_mm: float,
    capture: KinematicExecutor,
    yaw: NDArray[np.float64],
    rng: np.random.Generator,
    relative_yaw_deg: NDArray[np.float64] | None = None,
    history: list[tuple[NDArray[np.intp], NDArray[np.float64]]] | None = None,
    todo: NDArray[np.intp] | None = None,
) -> NDArray[np.float64]:
    """Rejection rounds: offsets (n, 2) mm for the blocks ``todo`` (default all), each the first
    draw that closes (:func:`_closes`); the other rows are NaN. Every round's (blocks, draws) is
    appended to ``history`` if given."""
    offsets = np.full((n, 2), np.nan)
    todo = np.arange(n) if todo is None else todo
    for _ in range(_MAX_REDRAWS):
        if todo.size == 0:
            return offsets
        draw = rng.normal(0.0, sigma_mm, (todo.size, 2))
        if history is not None:
            history.append((todo, draw))
        rel = None if relative_yaw_deg is None else relative_yaw_deg[todo]
        inside = _closes(draw, capture, yaw[todo], rel)
        offsets[todo[inside]] = draw[inside]
        todo = todo[~inside]
    if todo.size:
        raise _too_far(sigma_mm, todo.size, n, capture)
    return offsets


def guide_offsets(
    n: int, sigma_mm: float, capture: KinematicExecutor, tool_yaw: ArrayLike, rng: np.random.Generator
) -> NDArray[np.float64]:
    """``n`` guiding offsets (n, 2) m, tool point minus block centre in the base frame's x-y plane:
    Gaussian with ``sigma_mm`` per axis, each drawn again while it lies at or beyond the capture
    radius of ``capture`` in the direction of the block seen from the tool point, relative to the
    gripper (``tool_yaw`` (n,) rad: the gripper's yaw in the base frame), as
    :meth:`KinematicExecutor.run` measures it for a block at the stored table's relative yaw.

    Raises ValueError if some offset stays outside the capture radius after 100 redraws (a σ far
    larger than the gripper's tolerance: no operator would record such demonstrations).
    """
    if not (math.isfinite(sigma_mm) and sigma_mm >= 0):
        raise ValueError(f"sigma_mm must be a finite number >= 0, got {sigma_mm!r}")
    yaw = np.broadcast_to(np.asarray(tool_yaw, dtype=float), (n,))
    if sigma_mm == 0:
        return np.zeros((n, 2))
    return _guide(n, sigma_mm, capture, yaw, rng) * 1e-3


def _offsets_at_yaw(
    history: list[tuple[NDArray[np.intp], NDArray[np.float64]]],
    n: int,
    sigma_mm: float,
    capture: KinematicExecutor,
    yaw: NDArray[np.float64],
    relative_yaw_deg: NDArray[np.float64],
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Offsets (n, 2) mm that close at the blocks' relative yaws: for each block the first of its
    earlier draws (``history``, in order) that does, else the first of new draws from ``rng``
    (module docstring, "Random stream")."""
    offsets = np.full((n, 2), np.nan)
    open_ = np.ones(n, dtype=bool)
    for blocks, draw in history:
        pending = open_[blocks]
        b, d = blocks[pending], draw[pending]
        inside = _closes(d, capture, yaw[b], relative_yaw_deg[b])
        offsets[b[inside]] = d[inside]
        open_[b[inside]] = False
    todo = np.flatnonzero(open_)
    if todo.size:
        more = _guide(n, sigma_mm, capture, yaw, rng, relative_yaw_deg, todo=todo)
        offsets[todo] = more[todo]
    return offsets


def record_demonstrations(
    pixels: ArrayLike,
    layout: Layout,
    error: DemonstrationError,
    rng: np.random.Generator,
    *,
    start: SampleSet,
    capture: KinematicExecutor | None = None,
) -> Demonstrations:
    """Hand-guided demonstrations at ``pixels`` (n, 2) px in the cell of ``layout``, with the
    blocks they were made at (:class:`Demonstrations`); parameters as :func:`demonstrate`.

    Replayed by ``capture`` as trials (``capture.run(samples.joints, block_xy, block_yaw)``)
    every demonstration closes around its block.
    """
    px = np.asarray(pixels, dtype=float)
    if px.ndim != 2 or px.shape[1] != 2 or len(px) == 0 or not np.all(np.isfinite(px)):
        raise ValueError(f"pixels must be a non-empty (n, 2) array of finite numbers, got shape {px.shape}")
    if not isinstance(error, DemonstrationError):
        raise TypeError(f"error must be a DemonstrationError, got {type(error).__name__}")
    n = len(px)
    capture = KinematicExecutor(layout) if capture is None else capture
    nearest = np.argmin(np.linalg.norm(px[:, None, :] - start.pixels[None, :, :], axis=-1), axis=1)
    q0 = start.joints[nearest]
    block = layout.camera.backproject(px, layout.block_top_z)[:, :2]
    tcp0 = layout.tcp_position(q0)
    # the operator guides the true arm (layout.dh): its TCP is put at the block
    centred = tcp_shifted(q0, np.c_[block - tcp0[:, :2], np.zeros(n)], layout.tcp_offset, dh=layout.dh)
    yaw_tool = np.asarray(tool_yaw(centred, layout.dh), dtype=float)
    sigma = error.guide_error_mm
    history: list[tuple[NDArray[np.intp], NDArray[np.float64]]] = []
    # today's draws first (the yaw-blind rule), so that a stream without a yaw is unchanged
    offsets_mm = np.zeros((n, 2)) if sigma == 0 else _guide(n, sigma, capture, yaw_tool, rng, history=history)
    tops = np.c_[block, np.full(n, layout.block_top_z)]
    seen = layout.camera.project(tops)
    if error.pixel_noise_px > 0:
        seen = seen + rng.normal(0.0, error.pixel_noise_px, seen.shape)
    joints = tcp_shifted(centred, np.c_[offsets_mm * 1e-3, np.zeros(n)], layout.tcp_offset, dh=layout.dh)
    block_yaw = None
    if error.block_yaw_deg > 0:
        block_yaw = rng.normal(0.0, math.radians(error.block_yaw_deg), n)
        if sigma > 0:
            relative = np.degrees(block_yaw - yaw_tool)  # as KinematicExecutor.run (mod 90 there)
            at_yaw = _offsets_at_yaw(history, n, sigma, capture, yaw_tool, relative, rng)
            moved = np.any(at_yaw != offsets_mm, axis=1)
            if moved.any():
                # only the moved rows are solved again: tcp_shifted stops when a whole batch has
                # converged, so the kept rows stay bit for bit those without the yaw
                shift = np.c_[at_yaw[moved] * 1e-3, np.zeros(int(moved.sum()))]
                joints[moved] = tcp_shifted(centred[moved], shift, layout.tcp_offset, dh=layout.dh)
    samples = SampleSet(sample=np.arange(1, n + 1), pixels=seen, joints=joints)
    return Demonstrations(samples=samples, block_xy=block, block_yaw=block_yaw)


def demonstrate(
    pixels: ArrayLike,
    layout: Layout,
    error: DemonstrationError,
    rng: np.random.Generator,
    *,
    start: SampleSet,
    capture: KinematicExecutor | None = None,
) -> SampleSet:
    """Hand-guided demonstrations at ``pixels`` (n, 2) px in the cell of ``layout``.

    Parameters
    ----------
    pixels : (n, 2) px
        Where the operator puts the blocks, as the camera sees their top centre.
    layout : Layout
        The cell's truth: its camera places the blocks and records their pixels, its gripper
        length (``tcp_offset``) and arm (``dh``) decide where the tool point is.
    error : DemonstrationError
        The guiding error, the pixel noise and the blocks' yaw.
    rng : numpy Generator
        Draws the offsets first, then the pixel noise, then (``block_yaw_deg`` > 0) the blocks'
        yaws and any offsets redrawn for them (module docstring, "Random stream").
    start : SampleSet
        Demonstrations whose tool orientations the operator keeps (e.g. Table 1): each new one
        starts from the nearest of them in pixels and is guided from there.
    capture : KinematicExecutor, optional
        Whose capture table bounds the guiding error (default: the measured gripper's, on
        ``layout``).

    Returns
    -------
    SampleSet numbered 1 … n: the recorded (noisy) pixels and the reached joint angles (rad).
    :func:`record_demonstrations` returns the blocks' positions and yaws with it.
    """
    return record_demonstrations(pixels, layout, error, rng, start=start, capture=capture).samples
