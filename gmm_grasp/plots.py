"""Figures: one function per paper figure, plus the chapters' diagnostic figures.

Every function takes plain arrays (or a :class:`~gmm_grasp.data.SampleSet`), draws on a new
:class:`matplotlib.figure.Figure` and returns it; nothing is shown or saved here, so the
notebooks decide how figures are displayed and tests can inspect them. Distances are drawn in
millimetres, angles in radians, pixels in the sensor's coordinates (x right, y down).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from gmm_grasp.data import JOINT_NAMES, SENSOR_SIZE, SampleSet

JOINT_LABELS = {
    "base": "base",
    "shoulder": "shoulder",
    "elbow": "elbow",
    "wrist1": "wrist 1",
    "wrist2": "wrist 2",
    "wrist3": "wrist 3",
}
TRAIN_STYLE = dict(marker="s", color="tab:blue", label="Table 1 (demonstrations)")
NEW_STYLE = dict(marker="o", color="tab:orange", label="Table 2 (self-taught samples)")


def fig6_joint_angles(train: SampleSet, new: SampleSet | None = None) -> Figure:
    """Fig. 6: each demonstrated joint angle against the block's pixel coordinates.

    One row per joint, base at the bottom up to wrist 3 at the top (the paper's order); the left
    column plots against pixel x, the right against pixel y. Table 2's samples, if given, are
    overlaid to show how far the new area extends each joint's range.
    """
    fig = Figure(figsize=(9, 11), layout="constrained")
    axes = fig.subplots(len(JOINT_NAMES), 2, sharex="col")
    sets = [(train, TRAIN_STYLE)] + ([(new, NEW_STYLE)] if new is not None else [])
    for row, joint in enumerate(reversed(JOINT_NAMES)):
        j = JOINT_NAMES.index(joint)
        for col, coord in enumerate(("x", "y")):
            ax = axes[row, col]
            for samples, style in sets:
                ax.scatter(samples.pixels[:, col], samples.joints[:, j], s=28, **style)
            if col == 0:
                ax.set_ylabel(f"{JOINT_LABELS[joint]} (rad)")
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("pixel x")
    axes[-1, 1].set_xlabel("pixel y")
    axes[0, 0].legend(loc="best", fontsize="small")
    fig.suptitle("Joint angles of the samples against their pixel coordinates (cf. paper Fig. 6)")
    return fig


def flange_plan_view(
    train_xyz_m: ArrayLike,
    train_pixels: ArrayLike,
    new_xyz_m: ArrayLike | None = None,
    new_pixels: ArrayLike | None = None,
    *,
    sample_numbers: tuple[ArrayLike, ArrayLike | None] | None = None,
) -> Figure:
    """Where the tool flange was (plan view, robot base frame) beside where the block was seen.

    Left: flange x, y in mm, with the flange height as colour. Right: the pixel plane (the whole
    1600×1200 sensor outlined). The same sample numbers label both panels, so a reader can match
    the two grids.
    """
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    ax_xy, ax_px = fig.subplots(1, 2)
    train_xyz = np.asarray(train_xyz_m) * 1000
    sets = [(train_xyz, np.asarray(train_pixels), TRAIN_STYLE, 0)]
    if new_xyz_m is not None and new_pixels is not None:
        sets.append((np.asarray(new_xyz_m) * 1000, np.asarray(new_pixels), NEW_STYLE, 1))
    z_all = np.concatenate([s[0][:, 2] for s in sets])
    for xyz, px, style, k in sets:
        sc = ax_xy.scatter(xyz[:, 0], xyz[:, 1], c=xyz[:, 2], cmap="viridis", vmin=z_all.min(),
                           vmax=z_all.max(), s=60, edgecolors="k", marker=style["marker"], label=style["label"])
        ax_px.scatter(px[:, 0], px[:, 1], s=50, **style)
        if sample_numbers is not None and sample_numbers[k] is not None:
            for n, p, q in zip(np.asarray(sample_numbers[k]), xyz, px):
                ax_xy.annotate(str(n), p[:2], textcoords="offset points", xytext=(5, 4), fontsize=8)
                ax_px.annotate(str(n), q, textcoords="offset points", xytext=(5, 4), fontsize=8)
    fig.colorbar(sc, ax=ax_xy, label="flange height z (mm)")
    ax_xy.set(xlabel="robot x (mm)", ylabel="robot y (mm)", title="Tool flange, UR base frame (plan view)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.legend(fontsize="small", loc="best")
    w, h = SENSOR_SIZE
    ax_px.add_patch(_rectangle(w, h))
    ax_px.set(xlim=(-40, w + 40), ylim=(h + 40, -40), xlabel="pixel x", ylabel="pixel y",
              title=f"Block centre in the {w}×{h} image")
    ax_px.set_aspect("equal")
    ax_px.legend(fontsize="small", loc="lower right")
    for ax in (ax_xy, ax_px):
        ax.grid(alpha=0.3)
    return fig


def _rectangle(w: float, h: float):
    from matplotlib.patches import Rectangle

    return Rectangle((0, 0), w, h, fill=False, edgecolor="0.4", linestyle="--", label="sensor")


def camera_residuals(pixels: ArrayLike, residuals_px: ArrayLike, *, scale: float = 50.0) -> Figure:
    """Reprojection residuals of a camera fit, as arrows on the pixel plane (exaggerated)."""
    pixels = np.asarray(pixels, float)
    res = np.asarray(residuals_px, float)
    fig = Figure(figsize=(6.5, 5), layout="constrained")
    ax = fig.subplots()
    ax.scatter(pixels[:, 0], pixels[:, 1], marker="s", color="tab:blue", label="observed pixel")
    ax.quiver(pixels[:, 0], pixels[:, 1], res[:, 0], res[:, 1], angles="xy", scale_units="xy",
              scale=1 / scale, color="tab:red", width=0.004, label=f"residual ×{scale:g}")
    ax.set(xlabel="pixel x", ylabel="pixel y", title="Camera fit: projected − observed pixel")
    ax.invert_yaxis()
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def table2_check(sample_numbers: ArrayLike, recomputed_mm: ArrayLike, printed_mm: ArrayLike,
                 *, threshold_mm: float = 10.0) -> Figure:
    """Table 2's printed Δd beside the distance recomputed from its pixels and joint angles."""
    n = np.asarray(sample_numbers)
    x = np.arange(len(n))
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.bar(x - 0.2, printed_mm, width=0.4, label="Δd printed in Table 2")
    ax.bar(x + 0.2, recomputed_mm, width=0.4, label="recomputed: back-projected pixel ↔ flange")
    ax.axhline(threshold_mm, color="k", linestyle="--", linewidth=1, label=f"acceptance Δd < {threshold_mm:g} mm")
    ax.set_xticks(x, [str(v) for v in n])
    ax.set(xlabel="Table 2 sample", ylabel="distance (mm)", title="Table 2: printed vs recomputed position error")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig
