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

from gmm_grasp.cell import SENSOR_SIZE_PX
from gmm_grasp.data import JOINT_NAMES, SampleSet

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


def _finish_pixel_axes(ax, title: str, *, legend_loc: str = "best", grid: bool = True) -> None:
    """Label a pixel-plane axes the way every figure does: image rows grow downwards, square pixels."""
    ax.set(xlabel="pixel x", ylabel="pixel y", title=title)
    ax.invert_yaxis()
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize="small", loc=legend_loc)
    if grid:
        ax.grid(alpha=0.3)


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
        for col in range(2):  # against pixel x, then pixel y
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
        sc = ax_xy.scatter(
            xyz[:, 0],
            xyz[:, 1],
            c=xyz[:, 2],
            cmap="viridis",
            vmin=z_all.min(),
            vmax=z_all.max(),
            s=60,
            edgecolors="k",
            marker=style["marker"],
            label=style["label"],
        )
        ax_px.scatter(px[:, 0], px[:, 1], s=50, **style)
        if sample_numbers is not None and sample_numbers[k] is not None:
            for n, p, q in zip(np.asarray(sample_numbers[k]), xyz, px):
                ax_xy.annotate(str(n), p[:2], textcoords="offset points", xytext=(5, 4), fontsize=8)
                ax_px.annotate(str(n), q, textcoords="offset points", xytext=(5, 4), fontsize=8)
    fig.colorbar(sc, ax=ax_xy, label="flange height z (mm)")
    ax_xy.set(xlabel="robot x (mm)", ylabel="robot y (mm)", title="Tool flange, UR base frame (plan view)")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.legend(fontsize="small", loc="best")
    w, h = SENSOR_SIZE_PX
    ax_px.add_patch(_rectangle(w, h))
    ax_px.set(
        xlim=(-40, w + 40),
        ylim=(h + 40, -40),
        xlabel="pixel x",
        ylabel="pixel y",
        title=f"Block centre in the {w}×{h} image",
    )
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
    ax.quiver(
        pixels[:, 0],
        pixels[:, 1],
        res[:, 0],
        res[:, 1],
        angles="xy",
        scale_units="xy",
        scale=1 / scale,
        color="tab:red",
        width=0.004,
        label=f"residual ×{scale:g}",
    )
    _finish_pixel_axes(ax, "Camera fit: projected − observed pixel")
    return fig


def table2_check(
    sample_numbers: ArrayLike, recomputed_mm: ArrayLike, printed_mm: ArrayLike, *, acceptance_mm: float
) -> Figure:
    """Table 2's printed Δd beside the distance recomputed from its pixels and joint angles."""
    n = np.asarray(sample_numbers)
    x = np.arange(len(n))
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.bar(x - 0.2, printed_mm, width=0.4, label="Δd printed in Table 2")
    ax.bar(x + 0.2, recomputed_mm, width=0.4, label="recomputed: back-projected pixel ↔ flange")
    ax.axhline(
        acceptance_mm, color="k", linestyle="--", linewidth=1, label=f"acceptance Δd < {acceptance_mm:g} mm"
    )
    ax.set_xticks(x, [str(v) for v in n])
    ax.set(
        xlabel="Table 2 sample", ylabel="distance (mm)", title="Table 2: printed vs recomputed position error"
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig


# ----------------------------------------------------------------------------- chapter 2: EM


def _ellipse(ax, mean, cov, *, n_std=2.0, **kwargs):
    """Draw the n_std-sigma ellipse of a 2-D Gaussian."""
    from matplotlib.patches import Ellipse

    vals, vecs = np.linalg.eigh(np.asarray(cov, float))
    angle = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    w, h = 2 * n_std * np.sqrt(np.maximum(vals[::-1], 0))
    ax.add_patch(Ellipse(mean, w, h, angle=angle, fill=False, **kwargs))


def em_iterations(X: ArrayLike, history: list, iterations: list[int], *, true_params=None) -> Figure:
    """EM on a 2-D example: data and each component's 2σ ellipse after the chosen iterations.

    ``history`` is ``GaussianMixture.history_``: one ``(weights, means, covariances)`` per
    iteration (index 0 = the initialisation). ``true_params`` (optional) is drawn dashed.
    """
    X = np.asarray(X, float)
    iterations = [i for i in iterations if i < len(history)]
    ncols = min(3, len(iterations))
    nrows = -(-len(iterations) // ncols)
    fig = Figure(figsize=(3.6 * ncols, 3.4 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).ravel()
    for ax in axes[len(iterations) :]:
        ax.set_visible(False)
    lo, hi = X.min(axis=0), X.max(axis=0)
    pad = 0.1 * (hi - lo)
    colors = [f"C{k}" for k in range(len(history[0][0]))]
    for ax, it in zip(axes, iterations):
        weights, means, covs = history[it]
        ax.scatter(X[:, 0], X[:, 1], s=4, color="0.6")
        for k, (m, c) in enumerate(zip(means, covs)):
            _ellipse(ax, m, c, color=colors[k], linewidth=2)
            ax.plot(*m, "x", color=colors[k], markersize=8, mew=2)
        if true_params is not None:
            for m, c in zip(true_params[1], true_params[2]):
                _ellipse(ax, m, c, color="k", linestyle="--", linewidth=1)
        ax.set_title("initialisation" if it == 0 else f"after iteration {it}")
        ax.set(xlim=(lo[0] - pad[0], hi[0] + pad[0]), ylim=(lo[1] - pad[1], hi[1] + pad[1]))
        ax.set_aspect("equal", adjustable="box")
    fig.suptitle("EM on a two-dimensional example: 2σ ellipses of each component")
    return fig


def convergence(curves: dict[str, ArrayLike]) -> Figure:
    """Mean log-likelihood per sample against the iteration: one panel per labelled run.

    Separate panels, because runs on different data live on unrelated log-likelihood scales.
    """
    fig = Figure(figsize=(4.2 * len(curves), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(curves)))
    for i, (ax, (label, ll)) in enumerate(zip(axes, curves.items())):
        ll = np.asarray(ll, float)
        ax.plot(np.arange(1, len(ll) + 1), ll, marker="o", markersize=3, color=f"C{i}")
        ax.set(xlabel="iteration", title=label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean log-likelihood per sample")
    fig.suptitle("EM convergence")
    return fig


def information_criteria(
    n_components: ArrayLike,
    bic: ArrayLike,
    aic: ArrayLike | None = None,
    *,
    n_parameters: ArrayLike | None = None,
    n_samples: int | None = None,
) -> Figure:
    """BIC (and AIC) against the number of components; optionally the parameter count vs n."""
    k = np.asarray(n_components)
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(k, bic, marker="o", label="BIC")
    if aic is not None:
        ax.plot(k, aic, marker="s", label="AIC")
    ax.set(xlabel="number of components K", ylabel="criterion (lower is better)")
    ax.set_xticks(k)
    if n_parameters is not None and n_samples is not None:
        ax2 = ax.twinx()
        ax2.bar(k, n_parameters, alpha=0.15, color="k", label="free parameters")
        ax2.axhline(n_samples, color="k", linestyle=":", label=f"samples (n = {n_samples})")
        ax2.set_ylabel("count")
        ax2.legend(loc="lower right", fontsize="small")
    ax.legend(loc="upper left", fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def components_on_pixel_plane(
    pixels: ArrayLike,
    responsibilities: ArrayLike,
    means_px: ArrayLike,
    covs_px: ArrayLike,
    *,
    labels: ArrayLike | None = None,
) -> Figure:
    """Which mixture component claims each sample, drawn on the pixel plane.

    ``means_px`` (K, 2) and ``covs_px`` (K, 2, 2) are the components' pixel marginals; samples
    are coloured by their most responsible component, with the responsibility as marker size.
    """
    pixels = np.asarray(pixels, float)
    resp = np.asarray(responsibilities, float)
    k_best = resp.argmax(axis=1)
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.subplots()
    for k in range(resp.shape[1]):
        sel = k_best == k
        ax.scatter(
            pixels[sel, 0],
            pixels[sel, 1],
            s=30 + 70 * resp[sel, k],
            color=f"C{k}",
            label=f"component {k + 1} (n_k = {resp[:, k].sum():.1f})",
        )
        _ellipse(ax, means_px[k], covs_px[k], color=f"C{k}", linewidth=1.5)
    if labels is not None:
        for n, p in zip(np.asarray(labels), pixels):
            ax.annotate(str(n), p, textcoords="offset points", xytext=(4, 3), fontsize=7)
    _finish_pixel_axes(ax, "Mixture components on the pixel plane (2σ of the pixel marginal)")
    return fig


# ---------------------------------------------------------------------- chapter 3: conditioning


def fig7_pixel_plane(
    train_pixels: ArrayLike,
    test_pixels: ArrayLike,
    success: ArrayLike,
    *,
    trained_vertices: ArrayLike | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 7: training samples (squares) and test points, successes and failures, on the pixel plane.

    A legend names every symbol, because the paper's Fig. 7 and Figs. 10-12 use opposite
    conventions for hollow and solid circles.
    """
    train = np.asarray(train_pixels, float)
    test = np.asarray(test_pixels, float)
    ok = np.asarray(success, bool)
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    if trained_vertices is not None:
        v = np.asarray(trained_vertices, float)
        ax.fill(v[:, 0], v[:, 1], color="tab:blue", alpha=0.08, label="trained area (hull of Table 1)")
    ax.scatter(train[:, 0], train[:, 1], marker="s", s=45, color="tab:blue", label="training sample")
    ax.scatter(
        test[ok, 0],
        test[ok, 1],
        s=40,
        facecolors="none",
        edgecolors="tab:green",
        linewidths=1.5,
        label=f"test point, grasped ({ok.sum()})",
    )
    ax.scatter(test[~ok, 0], test[~ok, 1], s=40, color="tab:red", label=f"test point, missed ({(~ok).sum()})")
    _finish_pixel_axes(ax, title or "Pixel plane: training samples and test points (cf. paper Fig. 7)")
    return fig


def error_map(
    xx: ArrayLike,
    yy: ArrayLike,
    delta_d_mm: ArrayLike,
    train_pixels: ArrayLike,
    *,
    acceptance_mm: float,
    new_pixels: ArrayLike | None = None,
) -> Figure:
    """Δd (mm) of a model's prediction over a pixel grid, with the contour Δd = ``acceptance_mm``."""
    dd = np.asarray(delta_d_mm, float)
    fig = Figure(figsize=(8, 4.8), layout="constrained")
    ax = fig.subplots()
    levels = np.unique(np.r_[0, np.linspace(0, max(dd.max(), acceptance_mm * 1.01), 12)])
    cs = ax.contourf(xx, yy, dd, levels=levels, cmap="magma_r")
    ax.contour(xx, yy, dd, levels=[acceptance_mm], colors="k", linewidths=2)
    fig.colorbar(cs, ax=ax, label="position error Δd (mm)")
    train = np.asarray(train_pixels, float)
    ax.scatter(train[:, 0], train[:, 1], marker="s", s=30, color="tab:blue", label="training sample")
    if new_pixels is not None:
        new = np.asarray(new_pixels, float)
        ax.scatter(new[:, 0], new[:, 1], marker="o", s=30, color="tab:orange", label="Table 2 pixel")
    ax.plot([], [], color="k", linewidth=2, label=f"Δd = {acceptance_mm:g} mm")
    _finish_pixel_axes(
        ax, "Position error of the prediction over the pixel plane", legend_loc="lower right", grid=False
    )
    return fig


def _binned_median(x: np.ndarray, y: np.ndarray, n_bins: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Median of ``y`` in equal-width bins of ``x``; empty bins are dropped."""
    edges = np.linspace(x.min(), x.max(), n_bins + 1)
    idx = np.clip(np.digitize(x, edges) - 1, 0, n_bins - 1)
    keep = [b for b in range(n_bins) if np.any(idx == b)]
    return (np.array([x[idx == b].mean() for b in keep]), np.array([np.median(y[idx == b]) for b in keep]))


def error_vs_distance(
    distance_px: ArrayLike,
    delta_d_mm: ArrayLike,
    *,
    acceptance_mm: float,
    std_curves_mm: dict[str, tuple[ArrayLike, ArrayLike]] | None = None,
) -> Figure:
    """Position error (and predicted positional uncertainty) against distance from the trained area.

    ``std_curves_mm`` maps a label to ``(distance_px, std_mm)`` for predictive standard deviations;
    each is drawn as the median over bins of distance (at one distance the uncertainty still varies
    a little along the boundary), so the curve reads as a function of distance alone. Arrays of any
    shape (e.g. a pixel grid) are flattened.
    """
    dist = np.ravel(np.asarray(distance_px, float))
    dd = np.ravel(np.asarray(delta_d_mm, float))
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    ok = dd < acceptance_mm
    ax.scatter(dist[ok], dd[ok], s=12, color="tab:green", label="Δd < acceptance radius")
    ax.scatter(dist[~ok], dd[~ok], s=12, color="tab:red", label="Δd ≥ acceptance radius")
    ax.axhline(
        acceptance_mm, color="k", linestyle="--", linewidth=1, label=f"acceptance radius {acceptance_mm:g} mm"
    )
    for i, (label, (d_curve, s_curve)) in enumerate((std_curves_mm or {}).items()):
        centres, medians = _binned_median(
            np.ravel(np.asarray(d_curve, float)), np.ravel(np.asarray(s_curve, float))
        )
        ax.plot(centres, medians, color=f"C{i + 4}", linewidth=2.5, label=label)
    ax.set(
        xlabel="distance from the trained area (px)",
        ylabel="mm",
        title="Error grows outside the trained area; eq. 18's uncertainty does not",
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


# ------------------------------------------------------------------- chapter 5: the simulation


def fig9_platform(camera_rgb: ArrayLike, external_rgb: ArrayLike) -> Figure:
    """Fig. 9: the simulated platform — the calibrated camera's view beside an external view."""
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax_cam, ax_ext = fig.subplots(1, 2)
    cam = np.asarray(camera_rgb)
    ax_cam.imshow(cam)
    h, w = cam.shape[:2]
    ax_cam.set(title=f"calibrated overhead camera ({w}×{h})", xlabel="pixel x", ylabel="pixel y")
    ax_ext.imshow(np.asarray(external_rgb))
    ax_ext.set(title="external view of the work cell")
    ax_ext.axis("off")
    fig.suptitle("The simulation platform (cf. paper Fig. 9, V-REP there, pybullet here)")
    return fig


def vision_pipeline(
    rgb: ArrayLike,
    mask: ArrayLike,
    edges: ArrayLike,
    center: tuple[float, float],
    *,
    expected: tuple[float, float] | None = None,
    half_width: int = 60,
) -> Figure:
    """The block-centre detection step by step, cropped around the block: image, mask, edges, centre."""
    rgb = np.asarray(rgb)
    u, v = center
    r0, r1 = max(int(v) - half_width, 0), min(int(v) + half_width, rgb.shape[0])
    c0, c1 = max(int(u) - half_width, 0), min(int(u) + half_width, rgb.shape[1])
    extent = (c0 - 0.5, c1 - 0.5, r1 - 0.5, r0 - 0.5)  # pixel centres at integer coordinates
    fig = Figure(figsize=(12, 3.6), layout="constrained")
    axes = fig.subplots(1, 4)
    panels = [
        (rgb, "rendered image", None),
        (np.asarray(mask), "segmented block", "gray"),
        (np.asarray(edges), "edge points (Canny)", "gray"),
        (rgb, "centre = mean of edge points", None),
    ]
    for ax, (img, title, cmap) in zip(axes, panels):
        ax.imshow(img[r0:r1, c0:c1], cmap=cmap, extent=extent, interpolation="nearest")
        ax.set_title(title, fontsize="medium")
    axes[-1].plot(u, v, "+", color="cyan", markersize=14, mew=2, label="detected")
    if expected is not None:
        axes[-1].plot(
            *expected, "x", color="yellow", markersize=10, mew=2, label="camera.project(top centre)"
        )
    axes[-1].legend(fontsize="x-small", loc="lower right")
    return fig


def trial_anatomy(
    t: ArrayLike,
    arm_q: ArrayLike,
    finger_travel_mm: ArrayLike,
    block_z_mm: ArrayLike,
    *,
    phases: dict[str, float] | None = None,
) -> Figure:
    """One physical grasp trial over time: arm joints (rad), finger travel (mm, 0 = open) and the
    block centre's height above the table (mm), with the trial's phases marked."""
    t = np.asarray(t, float)
    fig = Figure(figsize=(9, 7), layout="constrained")
    ax_q, ax_g, ax_z = fig.subplots(3, 1, sharex=True)
    for j, name in enumerate(JOINT_NAMES):
        ax_q.plot(t, np.asarray(arm_q)[:, j], label=JOINT_LABELS[name])
    ax_q.set_ylabel("joint angle (rad)")
    ax_q.legend(fontsize="x-small", ncol=3)
    ax_g.plot(t, np.asarray(finger_travel_mm), linewidth=1)
    ax_g.set_ylabel("finger travel (mm)")
    ax_z.plot(t, block_z_mm, color="tab:red")
    ax_z.set(ylabel="block centre height (mm)", xlabel="simulated time (s)")
    for ax in (ax_q, ax_g, ax_z):
        ax.grid(alpha=0.3)
        for start in (phases or {}).values():
            ax.axvline(start, color="0.5", linestyle=":", linewidth=1)
    for name, start in (phases or {}).items():
        ax_q.annotate(
            name,
            (start, 1.0),
            xycoords=("data", "axes fraction"),
            rotation=90,
            va="top",
            ha="right",
            fontsize="x-small",
            color="0.3",
        )
    fig.suptitle("Anatomy of one grasp trial")
    return fig


def capture_curve(
    offsets_mm: ArrayLike,
    success_rate: ArrayLike,
    *,
    capture_radius_mm: float | None = None,
    kinematic_rate: ArrayLike | None = None,
    acceptance_mm: float | None = None,
) -> Figure:
    """Success rate of physical grasps against the block's offset from the tool point (Δd)."""
    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(offsets_mm, 100 * np.asarray(success_rate, float), marker="o", label="physical trials")
    if kinematic_rate is not None:
        ax.plot(
            offsets_mm,
            100 * np.asarray(kinematic_rate, float),
            marker="s",
            linestyle="--",
            label="kinematic executor",
        )
    if capture_radius_mm is not None:
        ax.axvline(
            capture_radius_mm, color="k", linestyle=":", label=f"capture radius {capture_radius_mm:.1f} mm"
        )
    if acceptance_mm is not None:
        ax.axvline(
            acceptance_mm,
            color="tab:red",
            linestyle="--",
            linewidth=1,
            label=f"paper's Δd < {acceptance_mm:g} mm",
        )
    ax.set(
        xlabel="horizontal offset of the block from the tool point, Δd (mm)",
        ylabel="grasps that lift the block (%)",
        ylim=(-5, 105),
        title="The gripper's capture tolerance",
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


# Chapters 4, 6 and 7 (merged here when they land).
from gmm_grasp.book._plots_expansion import *  # noqa: E402, F403
from gmm_grasp.book._plots_outcomes import *  # noqa: E402, F403
