"""Checks that the simulated platform reproduces the paper's set-up (shown in chapter 5).

* :func:`demonstration_trials` — the block placed under each demonstration's tool point, the
  demonstration's joint angles executed physically: does it grasp, and where does the camera
  see the tool point?
* :func:`detection_errors` — blocks placed across the work area, rendered by the calibrated
  camera and located by :func:`gmm_grasp.vision.detect_block_center`: how far is the detected
  centre from the projection of the block's top centre?
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gmm_grasp.data import SampleSet


def demonstration_trials(world, demos: SampleSet, *, offset_mm: ArrayLike = (0.0, 0.0)) -> dict[str, np.ndarray]:
    """Grasp each demonstration's block with its own joints (block shifted by ``offset_mm``).

    Returns arrays over the demonstrations: ``success`` (n,), ``reason`` (n,) object,
    ``observed_pixel`` (n, 2), ``pixel_error`` (n,) px (observed − the table's pixel, norm),
    ``delta_d_mm`` (n,), ``sim_time_s`` (n,).
    """
    offset = np.asarray(offset_mm, float) / 1000.0
    tcp = world.layout.tcp_position(demos.joints)
    out = {k: [] for k in ("success", "reason", "observed_pixel", "delta_d_mm", "sim_time_s")}
    for q, xy in zip(demos.joints, tcp[:, :2] + offset):
        world.place_cube(xy)
        r = world.grasp(q)
        for key in out:
            out[key].append(getattr(r, key))
    result = {k: np.array(v, dtype=object if k == "reason" else None) for k, v in out.items()}
    result["pixel_error"] = np.linalg.norm(result["observed_pixel"] - demos.pixels, axis=1)
    return result


def detection_errors(world, block_xy: ArrayLike, *, yaw: ArrayLike | float = 0.0,
                     noise_sigma: float = 0.0, rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
    """Render a block at each position and compare the detected centre with the projected top centre.

    ``noise_sigma`` adds Gaussian noise (grey levels, 0-255) to every pixel before detection, a
    stand-in for sensor noise. Returns ``detected`` (n, 2), ``expected`` (n, 2), ``error_px``
    (n,) and ``error_mm`` (n,) (the detected pixel back-projected onto the block-top plane).
    """
    from gmm_grasp.vision import detect_block_center

    xy = np.atleast_2d(np.asarray(block_xy, float))
    yaws = np.broadcast_to(np.asarray(yaw, float), (len(xy),))
    rng = np.random.default_rng(0) if rng is None else rng
    cam, top_z = world.layout.camera, world.layout.block_top_z
    detected = np.empty((len(xy), 2))
    for i, (p, a) in enumerate(zip(xy, yaws)):
        world.place_cube(p, a)
        img = world.render()
        if noise_sigma > 0:
            img = np.clip(img + rng.normal(0.0, noise_sigma, img.shape), 0, 255).astype(np.uint8)
        detected[i] = detect_block_center(img)
    tops = np.c_[xy, np.full(len(xy), top_z)]
    expected = cam.project(tops)
    on_plane = cam.backproject(detected, top_z)
    return {"detected": detected, "expected": expected,
            "error_px": np.linalg.norm(detected - expected, axis=1),
            "error_mm": np.linalg.norm(on_plane[:, :2] - xy, axis=1) * 1000}
