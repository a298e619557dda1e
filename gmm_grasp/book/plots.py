"""Figures: one function per paper figure, plus the chapters' diagnostic figures.

Every function takes plain arrays (or a :class:`~gmm_grasp.data.SampleSet`), draws on a new
:class:`matplotlib.figure.Figure` and returns it; nothing is shown or saved here, so the
notebooks decide how figures are displayed and tests can inspect them. Distances are drawn in
millimetres, angles in radians, pixels in the sensor's coordinates (x right, y down).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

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


#: How the new area is outlined on every pixel-plane figure.
NEW_AREA_STYLE = dict(edgecolor="tab:orange", linestyle="--", linewidth=1.6, fill=False)


def _draw_areas(
    ax,
    new_area: ArrayLike | None,
    trained_vertices: ArrayLike | None = None,
    *,
    train_pixels: ArrayLike | None = None,
    label: bool = True,
) -> None:
    """Draw the areas of the pixel plane the way every figure does: the trained area (hull of
    Table 1) filled light blue, the demonstrations as squares (if given), and the new area outlined
    dashed orange. ``new_area`` is either its bounds (x_min, x_max, y_min, y_max) or its vertices
    (m, 2); None draws no new area."""
    from matplotlib.patches import Polygon

    if trained_vertices is not None:
        ax.add_patch(
            Polygon(
                np.asarray(trained_vertices, float),
                closed=True,
                facecolor="tab:blue",
                alpha=0.10,
                edgecolor="tab:blue",
                label="trained area (hull of Table 1)" if label else None,
            )
        )
    if train_pixels is not None:
        t = np.asarray(train_pixels, float)
        ax.scatter(
            t[:, 0], t[:, 1], marker="s", s=22, color="tab:blue", label="demonstration" if label else None
        )
    if new_area is not None:
        v = np.asarray(new_area, float)
        if v.shape == (4,):
            x0, x1, y0, y1 = v
            v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        ax.add_patch(Polygon(v, closed=True, label="new area" if label else None, **NEW_AREA_STYLE))


def _scatter_outcomes(
    ax, points: ArrayLike, ok: ArrayLike, *, size: float, grasped: str, missed: str
) -> None:
    """Test points on the pixel plane in Fig. 7's convention: hollow green = grasped, solid red =
    missed (the legend names them; chapter 6's Figs. 10-12 use the paper's opposite convention)."""
    p, ok = np.asarray(points, float), np.asarray(ok, bool)
    ax.scatter(
        p[ok, 0], p[ok, 1], s=size, facecolors="none", edgecolors="tab:green", linewidths=1.5, label=grasped
    )
    ax.scatter(p[~ok, 0], p[~ok, 1], s=size, color="tab:red", label=missed)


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
    new_area: ArrayLike | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 7: training samples (squares) and test points, successes and failures, on the pixel plane
    (with the trained and, if given, the new area: bounds or vertices).

    A legend names every symbol, because the paper's Fig. 7 and Figs. 10-12 use opposite
    conventions for hollow and solid circles.
    """
    train = np.asarray(train_pixels, float)
    test = np.asarray(test_pixels, float)
    ok = np.asarray(success, bool)
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    _draw_areas(ax, new_area, trained_vertices)
    ax.scatter(train[:, 0], train[:, 1], marker="s", s=45, color="tab:blue", label="training sample")
    _scatter_outcomes(
        ax,
        test,
        ok,
        size=40,
        grasped=f"test point, grasped ({ok.sum()})",
        missed=f"test point, missed ({(~ok).sum()})",
    )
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
    new_area: ArrayLike | None = None,
) -> Figure:
    """Δd (mm) of a model's prediction over a pixel grid, with the contour Δd = ``acceptance_mm``
    (and the new area, bounds or vertices, if given)."""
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
    _draw_areas(ax, new_area)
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


# ------------------------------------------------------------------- chapter 4: the expansion

#: Colours of the vertical markers of :func:`sweep_panels` (the chapter's value, the paper's reading).
_MARKER_COLORS = ("k", "tab:red", "tab:brown")


def _pixel_limits(ax, xx: ArrayLike, yy: ArrayLike) -> None:
    ax.set_xlim(float(np.min(xx)), float(np.max(xx)))
    ax.set_ylim(float(np.max(yy)), float(np.min(yy)))  # rows grow downwards
    ax.set_aspect("equal")


def expansion_tries(
    train_pixels: ArrayLike,
    block_pixels: ArrayLike,
    accepted: ArrayLike,
    *,
    new_area_px: Sequence[float],
    trained_vertices: ArrayLike | None = None,
    sample_pixels: ArrayLike | None = None,
    table2_pixels: ArrayLike | None = None,
    contour: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None,
    acceptance_mm: float | None = None,
    title: str | None = None,
) -> Figure:
    """Every try of a self-taught run on the pixel plane: accepted (filled, numbered in the order
    they were accepted) and rejected (crosses), over the trained and the new area.

    ``block_pixels`` (n, 2) are where the robot saw each block; ``accepted`` (n,) bool.
    ``sample_pixels`` (n, 2), if given, are the pixels the accepted samples were recorded at
    (``relabel="observed"``: where the tool went), joined to the block pixel by a thin line.
    ``contour = (xx, yy, Δd)`` draws the line Δd = ``acceptance_mm`` of a model's grasps (the
    original model's: inside it the try is accepted).
    """

    train = np.asarray(train_pixels, float)
    seen = np.asarray(block_pixels, float).reshape(-1, 2)
    ok = np.asarray(accepted, bool).reshape(-1)
    if len(ok) != len(seen):
        raise ValueError(f"accepted ({len(ok)}) must have one entry per try ({len(seen)})")
    fig = Figure(figsize=(9, 5), layout="constrained")
    ax = fig.subplots()
    _draw_areas(ax, new_area_px, trained_vertices)
    if contour is not None:
        if acceptance_mm is None:
            raise ValueError("a contour needs acceptance_mm")
        xx, yy, dd = (np.asarray(a, float) for a in contour)
        ax.contour(xx, yy, np.nan_to_num(dd, nan=1e9), levels=[acceptance_mm], colors="k", linewidths=1.5)
        ax.plot([], [], color="k", linewidth=1.5, label=f"original model: Δd = {acceptance_mm:g} mm")
    ax.scatter(train[:, 0], train[:, 1], marker="s", s=40, color="tab:blue", label="Table 1 (demonstrations)")
    if table2_pixels is not None:
        t2 = np.asarray(table2_pixels, float)
        ax.scatter(
            t2[:, 0],
            t2[:, 1],
            marker="D",
            s=45,
            facecolors="none",
            edgecolors="tab:purple",
            label="Table 2 pixels",
        )
    ax.scatter(
        seen[~ok, 0], seen[~ok, 1], marker="x", s=40, color="tab:red", label=f"try rejected ({(~ok).sum()})"
    )
    ax.scatter(
        seen[ok, 0],
        seen[ok, 1],
        marker="o",
        s=50,
        color="tab:green",
        edgecolors="k",
        zorder=3,
        label=f"try accepted ({ok.sum()})",
    )
    for k, p in enumerate(seen[ok], start=1):
        ax.annotate(str(k), p, textcoords="offset points", xytext=(5, 4), fontsize=8)
    if sample_pixels is not None:
        sp = np.asarray(sample_pixels, float).reshape(-1, 2)[ok]
        for a, b in zip(seen[ok], sp):
            ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:green", linewidth=0.8)
        ax.scatter(
            sp[:, 0], sp[:, 1], marker=".", s=30, color="k", zorder=4, label="pixel the sample records"
        )
    _finish_pixel_axes(ax, title or "The self-taught run on the pixel plane", legend_loc="upper left")
    ax.legend(fontsize="small", loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def new_area_tests(
    train_pixels: ArrayLike,
    test_pixels: ArrayLike,
    success: Mapping[str, ArrayLike],
    *,
    new_area_px: Sequence[float],
    trained_vertices: ArrayLike | None = None,
) -> Figure:
    """The same test points of the new area, grasped or missed, one panel per model (cf. the
    paper's Figs. 10-11). ``success``: model label -> (n,) bool."""

    train = np.asarray(train_pixels, float)
    test = np.asarray(test_pixels, float).reshape(-1, 2)
    fig = Figure(figsize=(6.2 * len(success), 4.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(success)))  # not shared: each axes inverts its own y
    for ax, (label, ok) in zip(axes, success.items()):
        ok = np.asarray(ok, bool).reshape(-1)
        if len(ok) != len(test):
            raise ValueError(f"success of {label!r} has {len(ok)} entries for {len(test)} test points")
        _draw_areas(ax, new_area_px, trained_vertices)
        ax.scatter(train[:, 0], train[:, 1], marker="s", s=30, color="tab:blue", label="training sample")
        _scatter_outcomes(
            ax,
            test,
            ok,
            size=36,
            grasped=f"grasped ({ok.sum()} of {len(ok)})",
            missed=f"missed ({(~ok).sum()})",
        )
        _finish_pixel_axes(ax, label, legend_loc="lower left")
    return fig


def reward_curve(
    cumulative_reward: ArrayLike,
    accepted: ArrayLike,
    kappa: float,
    *,
    references: Mapping[str, ArrayLike] | None = None,
    other_kappas: Mapping[str, float] | None = None,
) -> Figure:
    """Eq. 23's running sum R against κ: per try (left) and per accepted sample (right).

    ``cumulative_reward`` (n,) is R after each try, ``accepted`` (n,) which tries added a sample.
    ``references`` maps a label to R after each of *its* samples (e.g. Table 2's six, scored with
    the same eq. 22), drawn in the right panel; ``other_kappas`` labels further thresholds
    (e.g. the paper-matching reading's), drawn dotted.
    """
    R = np.asarray(cumulative_reward, float).reshape(-1)
    ok = np.asarray(accepted, bool).reshape(-1)
    if len(R) != len(ok):
        raise ValueError(f"cumulative_reward ({len(R)}) and accepted ({len(ok)}) must have one entry per try")
    fig = Figure(figsize=(11, 4), layout="constrained")
    ax_t, ax_n = fig.subplots(1, 2, sharey=True)
    tries = np.arange(1, len(R) + 1)
    ax_t.step(np.r_[0, tries], np.r_[0.0, R], where="post", color="tab:green", label="R after each try")
    ax_t.scatter(tries[ok], R[ok], color="tab:green", edgecolors="k", zorder=3, label="accepted try")
    ax_t.scatter(tries[~ok], R[~ok], marker="x", color="tab:red", zorder=3, label="rejected try (r = 0)")
    ax_t.set(xlabel="try", ylabel="cumulative reward R (eq. 23)", title="R per try")
    R_samples = R[ok]
    ax_n.plot(
        np.arange(0, len(R_samples) + 1),
        np.r_[0.0, R_samples],
        marker="o",
        color="tab:green",
        label="this run",
    )
    for i, (label, ref) in enumerate((references or {}).items()):
        ref = np.asarray(ref, float).reshape(-1)
        ax_n.plot(np.arange(0, len(ref) + 1), np.r_[0.0, ref], marker="D", color=f"C{i + 4}", label=label)
    ax_n.set(xlabel="accepted samples", title="R per accepted sample")
    for ax in (ax_t, ax_n):
        ax.axhline(kappa, color="k", linestyle="--", linewidth=1.2, label=f"κ = {kappa:g}")
        for j, (label, value) in enumerate((other_kappas or {}).items()):
            ax.axhline(
                value, color=f"C{j + 7}", linestyle=":", linewidth=1.2, label=f"{label}: κ = {value:g}"
            )
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small", loc="upper left")
    return fig


def fig8_joint_maps(
    xx: ArrayLike,
    yy: ArrayLike,
    before: ArrayLike,
    after: ArrayLike,
    *,
    new_area_px: Sequence[float],
    trained_vertices: ArrayLike | None = None,
    train_pixels: ArrayLike | None = None,
    sample_pixels: ArrayLike | None = None,
    difference: bool = True,
) -> Figure:
    """Fig. 8: each predicted joint angle over the pixel plane, before (row 1) and after (row 2)
    the update, on one colour scale per joint; with ``difference``, a third row shows
    after − before in mrad on a symmetric scale per joint.

    ``before``, ``after``: (ny, nx, 6) rad on the grid ``xx``, ``yy`` (ny, nx). The trained area,
    the new area, the demonstrations (``train_pixels``) and the new samples (``sample_pixels``)
    are drawn on every panel.
    """
    xx, yy = np.asarray(xx, float), np.asarray(yy, float)
    a0, a1 = np.asarray(before, float), np.asarray(after, float)
    if a0.shape != xx.shape + (len(JOINT_NAMES),) or a1.shape != a0.shape:
        raise ValueError(f"before {a0.shape} and after {a1.shape} must be grids of shape {xx.shape + (6,)}")
    from gmm_grasp.book.plots import JOINT_LABELS

    rows = 3 if difference else 2
    fig = Figure(figsize=(17, 2.0 * rows + 1.2), layout="constrained")
    axes = fig.subplots(rows, len(JOINT_NAMES), sharex=True, sharey=True)
    row_titles = ["before (eq. 17)", "after the update"]
    for j, name in enumerate(JOINT_NAMES):
        vmin = float(np.nanmin([a0[..., j].min(), a1[..., j].min()]))
        vmax = float(np.nanmax([a0[..., j].max(), a1[..., j].max()]))
        for r, grid in enumerate((a0, a1)):
            mesh = axes[r, j].pcolormesh(
                xx, yy, grid[..., j], shading="nearest", cmap="viridis", vmin=vmin, vmax=vmax
            )
        fig.colorbar(mesh, ax=axes[:2, j], location="bottom", shrink=0.9, label=f"{JOINT_LABELS[name]} (rad)")
        axes[0, j].set_title(JOINT_LABELS[name])
        if difference:
            diff = (a1[..., j] - a0[..., j]) * 1000
            lim = max(float(np.nanmax(np.abs(diff))), 1e-9)
            dm = axes[2, j].pcolormesh(xx, yy, diff, shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
            fig.colorbar(dm, ax=axes[2, j], location="bottom", shrink=0.9, label="after − before (mrad)")
    for ax in axes.ravel():
        _draw_areas(ax, new_area_px, trained_vertices, label=False)
        if train_pixels is not None:
            t = np.asarray(train_pixels, float)
            ax.scatter(t[:, 0], t[:, 1], marker="s", s=8, color="w", edgecolors="k", linewidths=0.4)
        _pixel_limits(ax, xx, yy)
    if sample_pixels is not None and len(np.asarray(sample_pixels)):
        s = np.asarray(sample_pixels, float).reshape(-1, 2)
        for ax in axes[1:].ravel():
            ax.scatter(s[:, 0], s[:, 1], marker="o", s=10, color="tab:orange", edgecolors="k", linewidths=0.4)
    for r, label in enumerate(row_titles + (["after − before"] if difference else [])):
        axes[r, 0].set_ylabel(f"{label}\npixel y", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("pixel x")
    fig.suptitle(
        "Predicted joint angles over the pixel plane (cf. paper Fig. 8): squares = Table 1, dots = new "
        "samples, dashed = new area"
    )
    return fig


def delta_d_maps(
    xx: ArrayLike,
    yy: ArrayLike,
    maps: Mapping[str, ArrayLike],
    *,
    acceptance_mm: float,
    new_area_px: Sequence[float],
    trained_vertices: ArrayLike | None = None,
    sample_pixels: Mapping[str, ArrayLike | None] | None = None,
    vmax_mm: float | None = None,
) -> Figure:
    """Δd (mm) of several models' grasps over the pixel plane, one panel each, on one colour scale
    (capped at ``vmax_mm``, default three acceptance radii), with the contour Δd = acceptance.

    ``maps``: label -> (ny, nx) Δd grid; ``sample_pixels``: label -> (m, 2) samples to overlay.
    """
    xx, yy = np.asarray(xx, float), np.asarray(yy, float)
    vmax = 3 * acceptance_mm if vmax_mm is None else vmax_mm
    fig = Figure(figsize=(5.2 * len(maps), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(maps), sharex=True, sharey=True))
    mesh = None
    for ax, (label, dd) in zip(axes, maps.items()):
        dd = np.asarray(dd, float)
        if dd.shape != xx.shape:
            raise ValueError(f"map {label!r} has shape {dd.shape}, the grid {xx.shape}")
        mesh = ax.pcolormesh(xx, yy, dd, shading="nearest", cmap="magma_r", vmin=0, vmax=vmax)
        if np.nanmin(dd) < acceptance_mm < np.nanmax(dd):
            ax.contour(xx, yy, np.nan_to_num(dd, nan=1e9), levels=[acceptance_mm], colors="c", linewidths=1.5)
        _draw_areas(ax, new_area_px, trained_vertices, label=False)
        pts = (sample_pixels or {}).get(label)
        if pts is not None and len(np.asarray(pts)):
            p = np.asarray(pts, float).reshape(-1, 2)
            ax.scatter(p[:, 0], p[:, 1], s=14, color="tab:green", edgecolors="k", linewidths=0.5)
        _pixel_limits(ax, xx, yy)
        ax.set(title=label, xlabel="pixel x")
    axes[0].set_ylabel("pixel y")
    fig.colorbar(mesh, ax=axes, label=f"Δd (mm); cyan: Δd = {acceptance_mm:g} mm", shrink=0.9)
    return fig


def sweep_panels(
    sweeps: Sequence[Mapping[str, Any]],
    *,
    title: str | None = None,
    success_ylim: tuple[float, float] | None = None,
) -> Figure:
    """Monte Carlo sweeps of one parameter each (one column per sweep): accepted samples to
    termination (top) and the success rate in the new area (bottom), with the spread across seeds.

    Each sweep is a mapping with ``x`` (values), ``xlabel``, ``samples`` = (median, low, high),
    ``success`` = (mean, low, high) in %, and optionally ``band_label`` (what low-high is; default
    "5–95 % of seeds"), ``samples_label`` (default "median"), ``success_label`` (the curve's model,
    default "improved"), ``baseline`` (the original model's mean
    success, %), ``markers`` (label -> x, drawn as vertical lines: the default, the paper's
    reading), ``samples_refs`` / ``success_refs`` (label -> y, horizontal lines: the paper's
    numbers) and ``log_x``. The success panels share one scale; ``success_ylim`` fixes it (e.g. to
    compare two figures of sweeps).
    """
    fig = Figure(figsize=(4.4 * len(sweeps), 6.2), layout="constrained")
    axes = np.asarray(fig.subplots(2, len(sweeps), sharex="col", squeeze=False))
    for ax in axes[1, 1:]:
        ax.sharey(axes[1, 0])  # one success scale, so the sweeps can be compared
    for c, sw in enumerate(sweeps):
        x = np.asarray(sw["x"], float)
        ax_n, ax_s = axes[0, c], axes[1, c]
        band = sw.get("band_label", "5–95 % of seeds")
        what = sw.get("success_label", "improved")
        med, lo, hi = (np.asarray(a, float) for a in sw["samples"])
        ax_n.fill_between(x, lo, hi, color="tab:green", alpha=0.2, label=band)
        ax_n.plot(x, med, marker="o", color="tab:green", label=sw.get("samples_label", "median"))
        mean, slo, shi = (np.asarray(a, float) for a in sw["success"])
        ax_s.fill_between(x, slo, shi, color="tab:green", alpha=0.2, label=f"{what}, {band}")
        ax_s.plot(x, mean, marker="o", color="tab:green", label=f"{what}, mean")
        if sw.get("baseline") is not None:
            ax_s.plot(
                x, np.asarray(sw["baseline"], float), color="0.4", linestyle="-.", label="original, mean"
            )
        for ax, refs in ((ax_n, sw.get("samples_refs")), (ax_s, sw.get("success_refs"))):
            for label, y in (refs or {}).items():
                ax.axhline(y, color="tab:purple", linestyle=":", linewidth=1.4, label=label)
        for j, (label, xv) in enumerate((sw.get("markers") or {}).items()):
            for ax in (ax_n, ax_s):
                ax.axvline(
                    xv,
                    color=_MARKER_COLORS[j % len(_MARKER_COLORS)],
                    linestyle="--",
                    linewidth=1,
                    label=label if ax is ax_n else None,
                )
        if sw.get("log_x"):
            from matplotlib.ticker import NullFormatter

            ax_n.set_xscale("log")
            ax_s.set_xticks(x, [f"{v:.3g}" for v in x])
            ax_s.xaxis.set_minor_formatter(NullFormatter())
        ax_s.set_xlabel(sw["xlabel"])
        for ax in (ax_n, ax_s):
            ax.grid(alpha=0.3)
            ax.legend(fontsize="x-small", loc="best")
    if success_ylim is not None:
        axes[1, 0].set_ylim(*success_ylim)
    axes[0, 0].set_ylabel("accepted samples at the end of the run")
    axes[1, 0].set_ylabel("grasp success in the new area (%)")
    if title:
        fig.suptitle(title)
    return fig


def samples_distribution(
    n_new_samples: ArrayLike, *, paper_samples: int | None = 6, shown: int | None = None
) -> Figure:
    """How many accepted samples the runs of many seeds took (bar per count), with the paper's
    number and the chapter's shown run marked."""
    n = np.asarray(n_new_samples).astype(int).reshape(-1)
    values, counts = np.unique(n, return_counts=True)
    fig = Figure(figsize=(6.5, 3.6), layout="constrained")
    ax = fig.subplots()
    ax.bar(values, 100 * counts / n.size, color="tab:green", alpha=0.8, label=f"{n.size} seeds")
    if paper_samples is not None:
        ax.axvline(
            paper_samples, color="tab:purple", linestyle=":", linewidth=2, label=f"paper: {paper_samples}"
        )
    if shown is not None:
        ax.axvline(shown, color="k", linestyle="--", linewidth=1.2, label=f"the run shown: {shown}")
    ax.set(xlabel="accepted samples when the run stopped", ylabel="seeds (%)")
    ax.set_xticks(np.arange(min(values.min(), paper_samples or values.min()), values.max() + 1))
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig


# ------------------------------------------------------- chapters 6 and 7: success and failures

#: Figs. 10-12's convention: a red solid circle is a successful grasp, a hollow one a failed grasp.
GRASPED_STYLE = dict(marker="o", s=36, color="tab:red", edgecolors="tab:red")
FAILED_STYLE = dict(marker="o", s=36, facecolors="none", edgecolors="0.25", linewidths=1.2)


def success_maps(
    test_pixels: ArrayLike,
    success: Mapping[str, ArrayLike],
    *,
    trained_vertices: ArrayLike | None = None,
    new_area_vertices: ArrayLike | None = None,
    train_pixels: ArrayLike | None = None,
    ncols: int = 2,
) -> Figure:
    """Figs. 10-12: the test points of one draw on the pixel plane, grasped or not, one panel per
    entry of ``success`` (panel title -> (n,) bool), all panels on the same test points.

    Markers follow Figs. 10-12 (red solid = grasped, hollow = failed), named in each legend.
    """
    pix = np.asarray(test_pixels, float)
    n_panels = len(success)
    if n_panels == 0:
        raise ValueError("success must name at least one panel")
    ncols = min(ncols, n_panels)
    nrows = -(-n_panels // ncols)
    fig = Figure(figsize=(5.6 * ncols, 3.9 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).ravel()

    for ax, (title, ok) in zip(axes, success.items()):
        ok = np.asarray(ok, bool)
        if ok.shape != (len(pix),):
            raise ValueError(f"panel {title!r}: {ok.shape} outcomes for {len(pix)} test points")
        _draw_areas(ax, new_area_vertices, trained_vertices, train_pixels=train_pixels)
        ax.scatter(pix[ok, 0], pix[ok, 1], label="test point, grasped (red solid)", **GRASPED_STYLE)
        ax.scatter(pix[~ok, 0], pix[~ok, 1], label="test point, failed (hollow)", **FAILED_STYLE)
        _finish_pixel_axes(ax, f"{title}\n{ok.sum()} of {len(ok)} grasped ({ok.mean():.1%})")
        ax.get_legend().remove()
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5), fontsize="small")
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig


def rate_distributions(
    rates: Mapping[str, ArrayLike],
    *,
    n_test: int,
    paper: Mapping[str, float] | None = None,
    single: Mapping[str, float] | None = None,
    ncols: int = 2,
) -> Figure:
    """Histograms of success rates over Monte Carlo seeds, one panel per entry of ``rates``
    (title -> (S,) fractions), with bins one test point wide (1 / ``n_test``); the paper's value
    and the single draw's, where given for a title, as vertical lines."""
    n_panels = len(rates)
    ncols = min(ncols, n_panels)
    nrows = -(-n_panels // ncols)
    fig = Figure(figsize=(5.4 * ncols, 3.2 * nrows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True)).ravel()
    edges = (np.arange(n_test + 2) - 0.5) / n_test * 100
    for ax, (title, r) in zip(axes, rates.items()):
        r = np.asarray(r, float) * 100
        ax.hist(r, bins=edges, color="tab:gray", alpha=0.8, label=f"{len(r)} seeds (mean {r.mean():.1f} %)")
        if paper and title in paper and paper[title] is not None:
            ax.axvline(
                paper[title] * 100, color="k", linestyle="--", zorder=3, label=f"paper {paper[title]:.1%}"
            )
        if single and title in single:
            ax.axvline(single[title] * 100, color="tab:red", label=f"single draw {single[title]:.1%}")
        ax.set(title=title, xlabel="success rate (%)", ylabel="seeds", xlim=(0, 100))
        ax.legend(fontsize="small", loc="upper left")
        ax.grid(alpha=0.3)
    for ax in axes[n_panels:]:
        ax.set_visible(False)
    return fig


def sample_count_distribution(
    counts: ArrayLike,
    *,
    paper_value: float | None = None,
    single: float | None = None,
    label: str = "new samples",
) -> Figure:
    """Histogram of an integer count over Monte Carlo seeds (e.g. the self-taught run's new
    samples), with the paper's value and the single draw's as vertical lines."""
    c = np.asarray(counts, int)
    fig = Figure(figsize=(6, 3.4), layout="constrained")
    ax = fig.subplots()
    edges = np.arange(c.min(), c.max() + 2) - 0.5
    ax.hist(c, bins=edges, color="tab:gray", alpha=0.8, label=f"{len(c)} seeds (mean {c.mean():.2f})")
    if paper_value is not None:
        ax.axvline(paper_value, color="k", linestyle="--", zorder=3, label=f"paper {paper_value:g}")
    if single is not None:
        ax.axvline(single, color="tab:red", label=f"single draw {single:g}")
    ax.set(xlabel=label, ylabel="seeds", title=f"Number of {label} per self-taught run")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def perturbation_sensitivity(
    factors: ArrayLike,
    rates: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike]],
    gap: tuple[ArrayLike, ArrayLike, ArrayLike],
    *,
    paper: Mapping[str, float] | None = None,
    paper_gap: float | None = None,
    unvalidated: ArrayLike | None = None,
) -> Figure:
    """Success rates (left) and the plain-minus-perturbed gap of the improved model (right) against
    the factor by which every error magnitude is scaled. ``rates`` maps a label to (mean, p5,
    p95) per factor (fractions), ``gap`` is (mean, p5, p95); bands are the 5-95 % range over
    seeds. ``unvalidated`` (per factor, bool) marks factors where the kinematic rule warned."""
    f = np.asarray(factors, float)
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    ax_r, ax_g = fig.subplots(1, 2, sharex=True)
    for i, (label, (mean, lo, hi)) in enumerate(rates.items()):
        color = f"C{i}"
        ax_r.plot(f, np.asarray(mean) * 100, "o-", color=color, label=label)
        ax_r.fill_between(f, np.asarray(lo) * 100, np.asarray(hi) * 100, color=color, alpha=0.15)
        if paper and paper.get(label) is not None:
            ax_r.axhline(paper[label] * 100, color=color, linestyle=":")
    if paper and any(v is not None for v in paper.values()):
        ax_r.plot([], [], color="0.3", linestyle=":", label="paper's value (same colour)")
    mean, lo, hi = (np.asarray(a, float) * 100 for a in gap)
    ax_g.plot(f, mean, "o-", color="k", label="mean over seeds")
    ax_g.fill_between(f, lo, hi, color="k", alpha=0.12, label="5-95 % of seeds")
    if paper_gap is not None:
        ax_g.axhline(
            paper_gap * 100, color="tab:red", linestyle="--", label=f"paper {paper_gap * 100:.1f} points"
        )
    ax_g.axhline(0, color="0.5", linewidth=0.8)
    if unvalidated is not None and np.any(unvalidated):
        u = np.asarray(unvalidated, bool)
        for ax in (ax_r, ax_g):
            ax.axvspan(
                f[u].min(), f.max(), color="tab:orange", alpha=0.08, label="kinematic rule extrapolated"
            )
    for ax in (ax_r, ax_g):
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xticks(f, [f"{v:g}" for v in f])
        ax.set_xlabel("factor on every stated error magnitude (mean; band: 5-95 % of seeds)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    ax_r.set(ylabel="success rate (%)", title="Success rates in the new area", ylim=(0, 100))
    ax_g.set(ylabel="percentage points", title="Improved model: plain minus perturbed")
    return fig


def fig13_failure_deviation(
    point_labels: Sequence,
    delta_d_mm: Mapping[str, ArrayLike],
    *,
    acceptance_mm: float | None = None,
    title: str = "Positional deviation at the points where grasping failed (cf. paper Fig. 13)",
) -> Figure:
    """Fig. 13: Δd (mm) of each method (``delta_d_mm``: label -> (n,) values) at each of n failed
    points, as grouped bars; the acceptance radius as a dashed line."""
    labels = [str(x) for x in point_labels]
    n, k = len(labels), len(delta_d_mm)
    fig = Figure(figsize=(max(7.0, 0.45 * n * k / 2 + 3), 4.2), layout="constrained")
    ax = fig.subplots()
    x = np.arange(n)
    width = 0.8 / max(k, 1)
    for i, (label, dd) in enumerate(delta_d_mm.items()):
        dd = np.asarray(dd, float)
        if dd.shape != (n,):
            raise ValueError(f"{label!r}: {dd.shape} values for {n} points")
        ax.bar(
            x + (i - (k - 1) / 2) * width,
            dd,
            width,
            color=f"C{i}",
            label=f"{label} (mean {np.nanmean(dd):.1f} mm)",
        )
    if acceptance_mm is not None:
        ax.axhline(acceptance_mm, color="k", linestyle="--", linewidth=1, label=f"Δd = {acceptance_mm:g} mm")
    ax.set_xticks(x, labels, rotation=90 if n > 20 else 0, fontsize="small")
    ax.set(xlabel="test point", ylabel="Δd (mm)", title=title)
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig


def failure_map(
    test_pixels: ArrayLike,
    n_failed: ArrayLike,
    *,
    labels: Mapping[int, str] | None = None,
    trained_vertices: ArrayLike | None = None,
    new_area_vertices: ArrayLike | None = None,
    train_pixels: ArrayLike | None = None,
    n_methods: int = 3,
) -> Figure:
    """The test points on the pixel plane, coloured by how many of ``n_methods`` methods failed
    there (0 = all grasped); ``labels`` (point index -> text) annotates points, e.g. with their
    number in Fig. 13."""
    pix = np.asarray(test_pixels, float)
    nf = np.asarray(n_failed, int)
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    _draw_areas(ax, new_area_vertices, trained_vertices, train_pixels=train_pixels)
    colors = ["tab:green", "gold", "tab:orange", "tab:red", "darkred"]
    for k in range(n_methods + 1):
        sel = nf == k
        text = "grasped by all" if k == 0 else f"failed in {k} of {n_methods}"
        ax.scatter(
            pix[sel, 0],
            pix[sel, 1],
            s=40,
            color=colors[min(k, 4)],
            edgecolors="k",
            linewidths=0.4,
            label=f"{text} ({sel.sum()})",
        )
    for i, text in (labels or {}).items():
        ax.annotate(text, pix[i], textcoords="offset points", xytext=(4, 3), fontsize=7)

    _finish_pixel_axes(ax, "Where grasping failed", legend_loc="lower left")
    return fig


def failure_profiles(
    profiles: Mapping[str, tuple[ArrayLike, Mapping[str, ArrayLike]]],
) -> Figure:
    """Failure rates against covariates, one panel per entry of ``profiles``: x label ->
    (bin centres, {method label: failure rate per bin (fractions)})."""
    n = len(profiles)
    fig = Figure(figsize=(5.5 * n, 3.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True)).ravel()
    for ax, (xlabel, (centres, curves)) in zip(axes, profiles.items()):
        c = np.asarray(centres, float)
        for i, (label, rate) in enumerate(curves.items()):
            ax.plot(c, np.asarray(rate, float) * 100, "o-", color=f"C{i}", label=label)
        ax.set(xlabel=xlabel, ylim=(0, 100))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("failure rate (%)")
    axes[0].legend(fontsize="small")
    fig.suptitle("How often grasping fails, over all Monte Carlo seeds")
    return fig


def worst_joint_counts(counts: Mapping[str, Mapping[str, int]]) -> Figure:
    """Grouped bars: for each method (``counts``: method -> {joint: count}), how many failed
    trials had each joint as the one deviating most from the oracle."""
    from gmm_grasp.book.plots import JOINT_LABELS
    from gmm_grasp.data import JOINT_NAMES

    fig = Figure(figsize=(7.5, 3.8), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(JOINT_NAMES))
    k = len(counts)
    width = 0.8 / max(k, 1)
    for i, (label, by_joint) in enumerate(counts.items()):
        ax.bar(
            x + (i - (k - 1) / 2) * width,
            [by_joint.get(j, 0) for j in JOINT_NAMES],
            width,
            color=f"C{i}",
            label=label,
        )
    ax.set_xticks(x, [JOINT_LABELS[j] for j in JOINT_NAMES])
    ax.set(ylabel="failed trials", title="The joint deviating most from the oracle at each failure")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig


def deviation_differences(differences: Mapping[str, ArrayLike], *, bins: int = 30) -> Figure:
    """Histograms of per-seed differences of mean Δd (mm), one panel per entry of
    ``differences`` (title -> (S,) values), with zero marked: the share right of zero is how
    often the paper's ordering holds for that pair."""
    n = len(differences)
    fig = Figure(figsize=(5.2 * n, 3.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n)).ravel()
    for ax, (title, d) in zip(axes, differences.items()):
        d = np.asarray(d, float)
        d = d[np.isfinite(d)]
        ax.hist(d, bins=bins, color="tab:gray", alpha=0.8, label=f"{len(d)} seeds; {np.mean(d > 0):.0%} > 0")
        ax.axvline(0, color="k", linewidth=1)
        ax.set(title=title, xlabel="difference of mean Δd (mm)", ylabel="seeds")
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    return fig


def failure_rate_maps(
    pixels: Mapping[str, ArrayLike],
    failed: Mapping[str, ArrayLike],
    *,
    bin_px: float = 15.0,
    trained_vertices: ArrayLike | None = None,
    new_area_vertices: ArrayLike | None = None,
    min_count: int = 3,
) -> Figure:
    """The failure rate over the pixel plane, one panel per method: ``pixels`` and ``failed`` map a
    method label to (N, 2) test pixels and (N,) booleans pooled over many draws; square bins of
    ``bin_px`` with fewer than ``min_count`` points are left blank."""
    n = len(pixels)
    fig = Figure(figsize=(5.2 * n, 3.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, n)).ravel()
    all_px = np.concatenate([np.asarray(p, float) for p in pixels.values()])
    x_edges = np.arange(all_px[:, 0].min(), all_px[:, 0].max() + bin_px, bin_px)
    y_edges = np.arange(all_px[:, 1].min(), all_px[:, 1].max() + bin_px, bin_px)

    mesh = None
    for ax, label in zip(axes, pixels):
        px = np.asarray(pixels[label], float)
        f = np.asarray(failed[label], bool)
        total, _, _ = np.histogram2d(px[:, 0], px[:, 1], [x_edges, y_edges])
        bad, _, _ = np.histogram2d(px[f, 0], px[f, 1], [x_edges, y_edges])
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(total >= min_count, bad / total, np.nan)
        mesh = ax.pcolormesh(x_edges, y_edges, rate.T * 100, cmap="Reds", vmin=0, vmax=100)
        _draw_areas(ax, new_area_vertices, trained_vertices)
        _finish_pixel_axes(ax, f"{label}: {f.mean():.1%} failed", legend_loc="lower left", grid=False)
    fig.colorbar(mesh, ax=list(axes), label="failure rate (%)", shrink=0.9)
    return fig


MODEL_COLORS = {
    "improved": "tab:green",
    "gpr": "tab:blue",
    "gmr": "tab:orange",
    "knn": "tab:purple",
    "oracle": "0.3",
}


def sample_efficiency(
    curves: Mapping[str, tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike]],
    *,
    labels: Mapping[str, str] | None = None,
    paper: tuple[int, float] | None = None,
) -> Figure:
    """Success in the new area against the number of self-taught samples, one line per model
    (model -> (k, mean, low, high), success in %) with its band across seeds; ``paper`` = (the
    paper's sample count, its success in %) is drawn as a point."""
    if not curves:
        raise ValueError("curves must name at least one model")
    fig = Figure(figsize=(8.0, 4.6), layout="constrained")
    ax = fig.subplots()
    for model, (k, mean, lo, hi) in curves.items():
        k, mean, lo, hi = (np.asarray(a, float) for a in (k, mean, lo, hi))
        if not (k.shape == mean.shape == lo.shape == hi.shape):
            raise ValueError(f"model {model!r}: k, mean, low and high must have the same shape")
        color = MODEL_COLORS.get(model)
        label = (labels or {}).get(model, model)
        ax.fill_between(k, lo, hi, color=color, alpha=0.15, linewidth=0)
        ax.plot(k, mean, marker="o", markersize=3, color=color, label=f"{label}: mean, 5–95 % of seeds")
    if paper is not None:
        ax.plot(*paper, marker="*", markersize=14, color="tab:red", linestyle="none",
                label=f"the paper: {paper[0]} samples, {paper[1]:g} % (V-REP)")  # fmt: skip
    ax.set_xlabel("self-taught samples added to Table 1's 12 demonstrations")
    ax.set_ylabel("grasp success in the new area (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    return fig
