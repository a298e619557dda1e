"""Benchmark the simulated work cell (gmm_grasp.sim): physical trials, rendering + detection,
kinematic trials, and the physical-vs-kinematic agreement.

(1) Physical trials per second on one core (target >= 10): each of Table 1's 12 demonstrations
    grasped with its block centred, and with it 30 mm off (a failing trial, which ends early),
    in one GraspWorld; their real-time factor (simulated trial durations / wall time: the
    speed-up over a real UR3 doing the same motions) next to the real-time factor of stepping the
    bare arm (the same URDF and meshes alone in a world: no table, block or gripper contacts,
    pybullet's default solver settings, the arm following a joint move) measured in the same run,
    and the ratio of the two. Both stepping modes of GraspWorld in the same run: "phased" (the
    default) and "uniform" (the former settings: 200 solver iterations, every check on every step,
    one time step), with the cost ratio; the outcomes must be the same.
(2) Render at 1600 x 1200 (TinyRenderer) + block detection (gmm_grasp.perception.vision.detect_block_center
    if that module exists, else render only - said so), frames per second (target >= 4).
(3) Kinematic trials per second, vectorised over 1 000 000 trials (target >= 100 000).
(4) Agreement of physical and kinematic outcomes on 300 trials drawn around the capture
    boundary (``compare_executors``; the unit suite checks >= 95 % in a slow test).
(5) The gripper's capture tolerance: physical success rate vs offset of the block from the TCP,
    24 directions per offset (``measure_capture_curve``) - the book plots it.
(6) The physical platform (``PhysicalPlatform``, default perturbation): place, observe (render +
    sensor noise + detection) and execute Table 1's 12 blocks; blocks per second for each.

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_sim.py``; ``--quick`` for fewer
repetitions. (The executor's measured parameters - the capture-radius table, the height
thresholds - are re-measured by ``.venv/bin/python -m gmm_grasp.sim.measured capture_radius`` /
``height_tolerance``, which print the difference to the stored files; see gmm_grasp.sim.measured.)
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from gmm_grasp.data import load_table1
from gmm_grasp.robot import assets as ra
from gmm_grasp.robot.gripper import compose_robot_urdf
from gmm_grasp.sim import executor as K
from gmm_grasp.sim import world as W
from gmm_grasp.sim.capture import measure_capture_curve
from gmm_grasp.sim.validation import compare_executors
from gmm_grasp.sim.world import GraspWorld


def one_core() -> None:
    """Pin this process to one CPU (the target is per core) and keep BLAS single-threaded."""
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        pass


def bare_arm_rate(world: GraspWorld, steps: int = 480) -> float:
    """Real-time factor of stepping the bare arm: the robot of ``world`` (same URDF, meshes and
    inertias) alone in a new pybullet client - no table, no block, no gear constraints, pybullet's
    default solver settings - with its arm motors following the joint move from the home pose to
    demonstration 10's pose and back (references set every step, as in a trial). Best of 3."""
    p = ra.pybullet_module()
    c = p.connect(p.DIRECT)
    try:
        p.setPhysicsEngineParameter(fixedTimeStep=world.time_step, physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "ur3_three_finger.urdf"
            path.write_text(compose_robot_urdf(world.layout.tcp_offset), encoding="utf-8")
            robot = p.loadURDF(
                str(path),
                [0, 0, 0],
                [0, 0, 1, 0],
                useFixedBase=True,
                flags=p.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=c,
            )
        ra.check_meshes_loaded(robot, c)
        arm = ra.arm_joint_indices(robot, c)
        for j, q in zip(arm, W.HOME_Q):
            p.resetJointState(robot, j, float(q), 0.0, physicsClientId=c)
        s = 0.5 - 0.5 * np.cos(np.linspace(0.0, 2 * np.pi, steps))  # home -> demo 10 -> home
        path = (W.HOME_Q + s[:, None] * (world.layout.reference_joints - W.HOME_Q)).tolist()
        forces, kp, kd = W.ARM_MAX_TORQUE.tolist(), [0.3] * 6, [1.0] * 6
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            for q in path:
                p.setJointMotorControlArray(
                    robot,
                    arm,
                    p.POSITION_CONTROL,
                    targetPositions=q,
                    forces=forces,
                    positionGains=kp,
                    velocityGains=kd,
                    physicsClientId=c,
                )
                p.stepSimulation(physicsClientId=c)
            best = min(best, time.perf_counter() - t0)
        return steps * world.time_step / best
    finally:
        p.disconnect(c)


def _physical_trials(world: GraspWorld, rounds: int) -> dict:
    demos = load_table1()
    tcp = world.layout.tcp_position(demos.joints)
    keys = (("centred", (0.0, 0.0)), ("30 mm off", (0.03, 0.0)))
    out = {k: {"wall": 0.0, "sim": 0.0, "n": 0} for k, _ in keys}
    outcomes: list = []
    for _ in range(rounds):
        for i, q in enumerate(demos.joints):
            for key, off in keys:
                t0 = time.perf_counter()
                world.place_cube(tcp[i, :2] + off)
                r = world.grasp(q)
                out[key]["wall"] += time.perf_counter() - t0
                out[key]["sim"] += r.sim_time_s
                out[key]["n"] += 1
                outcomes.append((r.success, r.reason, r.block_pose_final[0].tolist()))
    return {"per": out, "outcomes": outcomes}


def bench_physical(world: GraspWorld, rounds: int) -> None:
    bare = bare_arm_rate(world)
    with GraspWorld(layout=world.layout, stepping="uniform") as old:
        _physical_trials(world, 1)  # warm-up
        _physical_trials(old, 1)
        # interleave the two modes round by round, so that both see the same machine load
        runs = {"phased": [], "uniform": []}
        for _ in range(rounds):
            runs["phased"].append(_physical_trials(world, 1))
            runs["uniform"].append(_physical_trials(old, 1))
    stats = {}
    for mode, rs in runs.items():
        per = {k: {f: sum(r["per"][k][f] for r in rs) for f in ("wall", "sim", "n")} for k in rs[0]["per"]}
        n = sum(v["n"] for v in per.values())
        wall, sim = sum(v["wall"] for v in per.values()), sum(v["sim"] for v in per.values())
        stats[mode] = {
            "per": per,
            "n": n,
            "wall": wall,
            "sim": sim,
            "outcomes": [o for r in rs for o in r["outcomes"]],
        }
    new, old_s = stats["phased"], stats["uniform"]
    tally: dict[str, int] = {}
    for ok, reason, _ in new["outcomes"]:
        k = "success" if ok else reason
        tally[k] = tally.get(k, 0) + 1
    same = sum(a[:2] == b[:2] for a, b in zip(new["outcomes"], old_s["outcomes"]))
    drift = max(np.max(np.abs(np.subtract(a[2], b[2]))) for a, b in zip(new["outcomes"], old_s["outcomes"]))
    print(
        f"(1) physical trials (place_cube + grasp), stepping 'phased' (default): {new['n']} in "
        f"{new['wall']:.2f} s = {new['n'] / new['wall']:.1f} trials/s on one core (target >= 10); "
        f"outcomes {tally}"
    )
    print("    trials/s                 phased  uniform (former)  cost ratio uniform/phased")
    for key in new["per"]:
        a, b = new["per"][key], old_s["per"][key]
        ra_, rb = a["n"] / a["wall"], b["n"] / b["wall"]
        print(
            f"    {key:9s} ({a['sim'] / a['n']:.2f} s robot time) {ra_:6.1f}  {rb:16.1f}  {ra_ / rb:10.2f}x"
        )
    ra_, rb = new["n"] / new["wall"], old_s["n"] / old_s["wall"]
    print(f"    all                        {ra_:6.1f}  {rb:16.1f}  {ra_ / rb:10.2f}x")
    print(
        f"    same outcome in both modes: {same} of {new['n']} trials; final block positions within "
        f"{drift:.1e} m"
    )
    for mode, st in stats.items():
        c = st["per"]["centred"]
        rtf_c = c["sim"] / c["wall"]
        print(
            f"    real-time factor ({mode:7s}): {st['sim'] / st['wall']:5.1f}x overall, {rtf_c:5.1f}x centred "
            f"(a real UR3 doing the same motions in real time: 1x); the bare arm {bare:5.1f}x, "
            f"{bare / rtf_c:.1f}x a centred trial's"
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
    with GraspWorld(layout=world.layout, stepping="uniform") as old:
        t0 = time.perf_counter()
        ref = compare_executors(old, n, seed=2024)
        wall_old = time.perf_counter() - t0
    print(
        f"(4) physical vs kinematic on {n} boundary trials: agreement {out['agreement']:.3f} "
        f"(target >= 0.99); physical success {out['physical'].mean():.3f}, kinematic "
        f"{out['kinematic'].mean():.3f}; {wall:.1f} s"
    )
    print(
        f"    with 'uniform' stepping (the former settings): agreement {ref['agreement']:.3f}, the same "
        f"physical outcome in {int(np.sum(ref['physical'] == out['physical']))} of {n} trials; "
        f"{wall_old:.1f} s ({wall_old / wall:.2f}x the time)"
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


def bench_platform(world: GraspWorld) -> None:
    from gmm_grasp.sim.perturbation import Perturbation
    from gmm_grasp.sim.physical_platform import PhysicalPlatform

    demos = load_table1()
    with PhysicalPlatform(world.layout, Perturbation(), seed=0) as ph:
        rng = np.random.default_rng(0)
        t0 = time.perf_counter()
        xy = ph.place_blocks(demos.pixels, rng)
        t1 = time.perf_counter()
        seen = ph.observe_blocks(xy, rng)
        t2 = time.perf_counter()
        out = ph.execute(demos.joints, xy, seen, rng)
        t3 = time.perf_counter()
    n = len(demos.pixels)
    print(
        f"(6) physical platform, default perturbation, {n} blocks: place {n / (t1 - t0):,.0f}/s, observe "
        f"(render + noise + detect) {n / (t2 - t1):.1f}/s, execute {n / (t3 - t2):.1f} trials/s; "
        f"{int(out.success.sum())} of {n} grasped, observed Δd {np.nanmean(out.delta_d_mm):.2f} mm mean"
    )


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
        bench_platform(world)


if __name__ == "__main__":
    main()
