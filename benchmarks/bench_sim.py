"""Benchmark the simulated work cell (gmm_grasp.sim): physical trials, rendering + detection,
kinematic trials, and the physical-vs-kinematic agreement.

(1) Physical trials per second on one core (target >= 10): each of Table 1's 12 demonstrations
    grasped with its block centred, and with it 30 mm off (a failing trial, which ends early),
    in one GraspWorld; plus the speed-up over a real UR3 executing the same motions in real time
    (sum of the simulated trial durations / wall time).
(2) Render at 1600 x 1200 (TinyRenderer) + block detection (gmm_grasp.perception.vision.detect_block_center
    if that module exists, else render only - said so), frames per second (target >= 4).
(3) Kinematic trials per second, vectorised over 1 000 000 trials (target >= 100 000).
(4) Agreement of physical and kinematic outcomes on 300 trials drawn around the capture
    boundary (``compare_executors``; the unit suite checks >= 95 % in a slow test).
(5) The gripper's capture tolerance: physical success rate vs offset of the block from the TCP,
    24 directions per offset (``measure_capture_curve``) - the book plots it.

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_sim.py``; ``--quick`` for fewer
repetitions. (The executor's measured parameters - the capture-radius table, the height
thresholds - are re-measured by ``.venv/bin/python -m gmm_grasp.sim.measured capture_radius`` /
``height_tolerance``, which print the difference to the stored files; see gmm_grasp.sim.measured.)
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from gmm_grasp.data import load_table1
from gmm_grasp.sim import executor as K
from gmm_grasp.sim.capture import measure_capture_curve
from gmm_grasp.sim.validation import compare_executors
from gmm_grasp.sim.world import GraspWorld


def one_core() -> None:
    """Pin this process to one CPU (the target is per core) and keep BLAS single-threaded."""
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        pass


def bench_physical(world: GraspWorld, rounds: int) -> None:
    demos = load_table1()
    tcp = world.layout.tcp_position(demos.joints)
    wall = {"centred": 0.0, "30 mm off": 0.0}
    sim = {"centred": 0.0, "30 mm off": 0.0}
    count = {"centred": 0, "30 mm off": 0}
    outcomes: dict[str, int] = {}
    for _ in range(rounds):
        for i, q in enumerate(demos.joints):
            for key, off in (("centred", (0.0, 0.0)), ("30 mm off", (0.03, 0.0))):
                t0 = time.perf_counter()
                world.place_cube(tcp[i, :2] + off)
                r = world.grasp(q)
                wall[key] += time.perf_counter() - t0
                sim[key] += r.sim_time_s
                count[key] += 1
                k = "success" if r.success else r.reason
                outcomes[k] = outcomes.get(k, 0) + 1
    n, w_all, s_all = sum(count.values()), sum(wall.values()), sum(sim.values())
    print(
        f"(1) physical trials (place_cube + grasp): {n} in {w_all:.2f} s = {n / w_all:.1f} "
        f"trials/s on one core (target >= 10); outcomes {outcomes}"
    )
    for key in wall:
        print(
            f"    {key:9s}: {count[key] / wall[key]:5.1f} trials/s, {sim[key] / count[key]:.2f} s "
            f"of robot time per trial"
        )
    print(
        f"    simulated {s_all:.1f} s of robot time: {s_all / w_all:.1f}x faster than a real UR3 "
        "doing the same motions in real time"
    )


def bench_render(world: GraspWorld, frames: int) -> None:
    try:
        from gmm_grasp.perception.vision import detect_block_center
    except ImportError:
        detect_block_center = None
    world.place_cube([0.32, -0.10])
    world.render()  # warm-up
    t0 = time.perf_counter()
    for _ in range(frames):
        img = world.render()
    t_render = (time.perf_counter() - t0) / frames
    w, h = world.layout.camera.image_size
    if detect_block_center is None:
        print(
            f"(2) render {w}x{h}: {1 / t_render:.2f} frames/s (gmm_grasp.perception.vision not available: "
            "render only, no detection)"
        )
        return
    t0 = time.perf_counter()
    for _ in range(frames):
        uv = detect_block_center(world.render())
    t_both = (time.perf_counter() - t0) / frames
    truth = world.layout.camera.project([0.32, -0.10, world.layout.block_top_z])
    print(
        f"(2) render {w}x{h}: {1 / t_render:.2f} frames/s; render + detect_block_center: "
        f"{1 / t_both:.2f} frames/s (target >= 4); detection error "
        f"{np.hypot(*(np.asarray(uv) - truth)):.2f} px; image {img.shape}"
    )


def bench_kinematic(n: int) -> None:
    ex = K.KinematicExecutor()
    rng = np.random.default_rng(0)
    demos = load_table1()
    q = demos.joints[rng.integers(12, size=n)] + rng.normal(0, 0.002, (n, 6))
    xy = ex.layout.tcp_position(q)[:, :2] + rng.normal(0, 0.015, (n, 2))
    ex.run(q[:1000], xy[:1000])  # warm-up
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        r = ex.run(q, xy)
        best = min(best, time.perf_counter() - t0)
    print(
        f"(3) kinematic trials: {n} in {best:.3f} s = {n / best:,.0f} trials/s "
        f"(target >= 100 000); success rate {r.success_rate:.3f}"
    )


def bench_agreement(world: GraspWorld, n: int) -> None:
    t0 = time.perf_counter()
    out = compare_executors(world, n, seed=2024)
    wall = time.perf_counter() - t0
    dis = out["physical"] != out["kinematic"]
    print(
        f"(4) physical vs kinematic on {n} boundary trials: agreement {out['agreement']:.3f} "
        f"(target >= 0.95); physical success {out['physical'].mean():.3f}, kinematic "
        f"{out['kinematic'].mean():.3f}; {wall:.1f} s"
    )
    if dis.any():
        r = K.KinematicExecutor(world.layout).capture_radius(out["direction_deg"][dis])
        gap = out["offset_mm"][dis] - r
        print(
            f"    disagreements: {int(dis.sum())}, offset - capture radius (mm): "
            f"{np.array2string(np.sort(gap), precision=1)}"
        )


def bench_capture_curve(world: GraspWorld) -> None:
    offsets = np.arange(0.0, 34.0, 2.0)
    t0 = time.perf_counter()
    out = measure_capture_curve(world, offsets, 24)
    wall = time.perf_counter() - t0
    print(
        f"(5) capture tolerance (demonstration 10's pose, 24 directions per offset, "
        f"{out['success'].size} physical trials, {wall:.1f} s):"
    )
    print("    offset mm  success rate   per direction (S success, c collision, m missed, s slipped)")
    code = {"collision": "c", "missed": "m", "slipped": "s", "physics error": "E", "joint limit": "J"}
    for i, o in enumerate(offsets):
        row = "".join("S" if s else code.get(x, "?") for s, x in zip(out["success"][i], out["reasons"][i]))
        print(f"    {o:9.1f}  {out['success_rate'][i]:12.2f}   {row}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    one_core()
    with GraspWorld() as world:
        bench_physical(world, 1 if args.quick else 4)
        bench_render(world, 2 if args.quick else 6)
        bench_kinematic(100_000 if args.quick else 1_000_000)
        bench_agreement(world, 60 if args.quick else 300)
        if not args.quick:
            bench_capture_curve(world)


if __name__ == "__main__":
    main()
