"""Benchmark the simulated work cell (gmm_grasp.sim): physical trials, rendering + detection,
kinematic trials, and the physical-vs-kinematic agreement.

(1) Physical trials per second on one core: each of Table 1's 12 demonstrations grasped with its
    block centred (a successful trial) and with it 30 mm off (a failing one, which ends on the
    descent), by the current GraspWorld and by the *reference*: gmm_grasp/sim/world.py as of
    commit 21325f2 (before the phased stepping and the lighter grasp physics; 45 N grip, 200
    solver iterations on every step), read from git into a temporary module together with that
    commit's gripper force and URDF. The two are interleaved trial by trial, so both see the same
    machine load; each round of the 24 trials gives one ratio, and the spread of the ratios over
    the rounds is printed. Wall time and the process's CPU time are both measured (the CPU time
    is the steadier on a shared machine). Also the real-time factor (simulated trial duration /
    wall time) next to the bare arm's (the same URDF and meshes alone in a world: no table,
    block or gear constraints, pybullet's default solver settings, the arm following a joint
    move), and the ratio of the two.
(2) Observing a block: the full 1600 x 1200 frame (TinyRenderer, composited over the cached
    table) + gmm_grasp.perception.vision.detect_block_center, against rendering and searching only
    the window around the block (GraspWorld.block_window, render(window=...)), what
    PhysicalTrials.observe_blocks does; frames per second, the ratio, and the difference between
    the two detections.
(3) Kinematic trials per second, vectorised over 1 000 000 trials (target >= 100 000).
(4) Agreement of physical and kinematic outcomes on 300 trials drawn around the capture
    boundary (``compare_executors``; the unit suite checks >= 95 % in a slow test, the target is
    >= 99 %), and how many of those trials end differently with the reference's physics.
(5) The gripper's capture tolerance: physical success rate vs offset of the block from the TCP,
    24 directions per offset (``measure_capture_curve``) - the book plots it.
(6) The physical executor (``PhysicalTrials``, default perturbation): place, observe (render +
    sensor noise + detection) and execute Table 1's 12 blocks; blocks per second for each.

It prints, never asserts. Run ``.venv/bin/python benchmarks/bench_sim.py``; ``--quick`` for fewer
repetitions. (The executor's measured parameters - the capture-radius table, the height
thresholds - are re-measured by ``.venv/bin/python -m gmm_grasp.sim.measured capture_radius`` /
``height_tolerance``, which print the difference to the stored files; see gmm_grasp.sim.measured.)
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np

from gmm_grasp.data import load_table1
from gmm_grasp.robot import assets as ra
from gmm_grasp.robot import gripper as G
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


#: The code the speed-up is measured against: world.py before the phased stepping.
REFERENCE_COMMIT = "21325f2"
_ROOT = Path(__file__).resolve().parents[1]


def _git_show(path: str) -> str:
    return subprocess.run(
        ["git", "show", f"{REFERENCE_COMMIT}:{path}"], cwd=_ROOT, capture_output=True, text=True, check=True
    ).stdout


def load_reference(tmp: Path) -> ModuleType | None:
    """gmm_grasp/sim/world.py as of :data:`REFERENCE_COMMIT`, imported from a temporary file as the
    module ``reference_world``, with that commit's gripper force and gripper URDF (the rest of the
    package is the current one: kinematics, layout, measured home pose are unchanged since).
    None (and a message) if git cannot provide it."""
    try:
        source = _git_show("gmm_grasp/sim/world.py")
        force = float(
            re.search(r"^GRIPPER_FORCE = ([0-9.]+)", _git_show("gmm_grasp/robot/gripper.py"), re.M)[1]
        )
        urdf = tmp / "three_finger_gripper.urdf"
        urdf.write_text(_git_show("gmm_grasp/robot/urdf/three_finger_gripper.urdf"), encoding="utf-8")
    except (OSError, subprocess.CalledProcessError, TypeError) as exc:
        print(f"    (reference {REFERENCE_COMMIT} not available from git: {exc}; not compared)")
        return None
    path = tmp / "reference_world.py"
    path.write_text(source, encoding="utf-8")
    spec = importlib.util.spec_from_file_location("reference_world", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["reference_world"] = mod
    spec.loader.exec_module(mod)
    mod.GRIPPER_FORCE = force

    def compose(tcp_offset: float) -> str:
        saved = G.GRIPPER_URDF
        G.GRIPPER_URDF = urdf
        try:
            return compose_robot_urdf(tcp_offset)
        finally:
            G.GRIPPER_URDF = saved

    mod.compose_robot_urdf = compose
    return mod


KEYS = (("centred", (0.0, 0.0)), ("30 mm off", (0.03, 0.0)))


def _trial(world, q, xy) -> tuple[float, float, float, tuple]:
    """(wall s, CPU s, simulated s, outcome) of place_cube + grasp."""
    t0, c0 = time.perf_counter(), time.process_time()
    world.place_cube(xy)
    r = world.grasp(q)
    return time.perf_counter() - t0, time.process_time() - c0, r.sim_time_s, (r.success, r.reason)


def bench_physical(world: GraspWorld, rounds: int) -> None:
    bare = bare_arm_rate(world)
    demos = load_table1()
    tcp = world.layout.tcp_position(demos.joints)
    with tempfile.TemporaryDirectory() as tmp:
        ref_mod = load_reference(Path(tmp))
        ref = None if ref_mod is None else ref_mod.GraspWorld(layout=world.layout)
        worlds = {"new": world} if ref is None else {"new": world, "reference": ref}
        try:
            for w in worlds.values():  # warm-up
                for i, q in enumerate(demos.joints[:4]):
                    _trial(w, q, tcp[i, :2])
            # [round][world][key] -> sums of wall, cpu, sim, n; outcomes per world
            per_round = []
            outcomes = {name: [] for name in worlds}
            for _ in range(rounds):
                acc = {name: {k: np.zeros(4) for k, _ in KEYS} for name in worlds}
                for i, q in enumerate(demos.joints):
                    for key, off in KEYS:
                        for name, w in worlds.items():  # interleaved trial by trial
                            wall, cpu, sim, out = _trial(w, q, tcp[i, :2] + off)
                            acc[name][key] += (wall, cpu, sim, 1)
                            outcomes[name].append(out)
                per_round.append(acc)
        finally:
            if ref is not None:
                ref.close()
    tot = {name: {k: sum(r[name][k] for r in per_round) for k, _ in KEYS} for name in worlds}
    new = tot["new"]
    n_all = sum(v[3] for v in new.values())
    tally: dict[str, int] = {}
    for ok, reason in outcomes["new"]:
        k = "success" if ok else reason
        tally[k] = tally.get(k, 0) + 1
    print(
        f"(1) physical trials (place_cube + grasp), {rounds} rounds of Table 1's 12 demonstrations, "
        f"centred and 30 mm off; outcomes {tally}"
    )
    print("                     trials/s (wall)      trials/s (CPU)     cost ratio reference/new")
    print("                     new   reference      new   reference    wall (rounds)         CPU (rounds)")

    def rate(v, col):
        return v[3] / v[col]

    keys = [k for k, _ in KEYS]
    for key in keys + ["all"]:
        pick = (lambda d, k=key: d[k]) if key != "all" else (lambda d: sum(d[k] for k in keys))
        v = pick(new)
        line = f"    {key:9s}  {rate(v, 0):8.1f}"
        if "reference" in tot:
            u = pick(tot["reference"])
            line += f"  {rate(u, 0):8.1f}   {rate(v, 1):8.1f}  {rate(u, 1):8.1f}"
            walls = [pick(r["reference"])[0] / pick(r["new"])[0] for r in per_round]
            cpus = [pick(r["reference"])[1] / pick(r["new"])[1] for r in per_round]
            line += (
                f"    {u[0] / v[0]:5.2f}x ({min(walls):.2f}-{max(walls):.2f})"
                f"    {u[1] / v[1]:5.2f}x ({min(cpus):.2f}-{max(cpus):.2f})"
            )
        else:
            line += f"  {'-':>8s}   {rate(v, 1):8.1f}"
        print(line)
    if "reference" in tot:
        same = sum(a == b for a, b in zip(outcomes["new"], outcomes["reference"]))
        print(
            f"    same outcome as the reference ({REFERENCE_COMMIT}): {same} of {len(outcomes['new'])} trials"
        )
    c = new["centred"]
    rtf_c = c[2] / c[0]
    rtf_all = sum(v[2] for v in new.values()) / sum(v[0] for v in new.values())
    print(
        f"    real-time factor (new): {rtf_all:5.1f}x overall, {rtf_c:5.1f}x centred "
        f"({c[2] / c[3]:.2f} s of robot time per centred trial; a real UR3: 1x); the bare arm steps at "
        f"{bare:5.1f}x real time, {bare / rtf_c:.1f}x a centred trial's rate ({int(n_all)} trials)"
    )


def bench_render(world: GraspWorld, frames: int) -> None:
    from gmm_grasp.perception.vision import detect_block_center

    xy = [0.32, -0.10]
    world.place_cube(xy)
    window = world.block_window()
    x0, y0, ww, hh = window
    world.render()  # warm-up (caches the table)
    world.render(window=window)
    times = {"full": [], "window": []}
    uv = {}
    for _ in range(frames):  # interleaved
        t0 = time.perf_counter()
        uv["full"] = np.array(detect_block_center(world.render()))
        times["full"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        uv["window"] = np.add(detect_block_center(world.render(window=window)), (x0, y0))
        times["window"].append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(frames):
        world.render(window=window)
    t_win_render = (time.perf_counter() - t0) / frames
    w, h = world.camera.image_size
    full, win = np.median(times["full"]), np.median(times["window"])
    ratios = [a / b for a, b in zip(times["full"], times["window"])]
    truth = world.camera.project([*xy, world.layout.block_top_z])
    print(
        f"(2) observe a block (render + detect_block_center, median of {frames}): full {w}x{h} frame "
        f"{1 / full:.1f}/s ({full * 1000:.0f} ms), {ww}x{hh} window around the block {1 / win:.1f}/s "
        f"({win * 1000:.1f} ms, of which rendering {t_win_render * 1000:.1f} ms): {full / win:.1f}x "
        f"({min(ratios):.1f}-{max(ratios):.1f}); the two detections differ by "
        f"{np.abs(uv['full'] - uv['window']).max():.1e} px, {np.hypot(*(uv['window'] - truth)):.2f} px from "
        f"the projected top centre"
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
        f"(target >= 0.99); physical success {out['physical'].mean():.3f}, kinematic "
        f"{out['kinematic'].mean():.3f}; {wall:.1f} s"
    )
    with tempfile.TemporaryDirectory() as tmp:
        mod = load_reference(Path(tmp))
        if mod is not None:
            with mod.GraspWorld(layout=world.layout) as ref:
                t0 = time.perf_counter()
                old = compare_executors(ref, n, seed=2024)
                wall_old = time.perf_counter() - t0
            print(
                f"    the reference's physics ({REFERENCE_COMMIT}) on the same trials: the same physical "
                f"outcome in {int(np.sum(old['physical'] == out['physical']))} of {n}; {wall_old:.1f} s "
                f"({wall_old / wall:.2f}x the time)"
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
    from gmm_grasp.sim.physical_trials import PhysicalTrials

    demos = load_table1()
    with PhysicalTrials(world.layout, Perturbation(), seed=0) as ph:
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
        f"(6) physical executor, default perturbation, {n} blocks: place {n / (t1 - t0):,.0f}/s, observe "
        f"(render + noise + detect) {n / (t2 - t1):.1f}/s, execute {n / (t3 - t2):.1f} trials/s; "
        f"{int(out.success.sum())} of {n} grasped, observed Δd {np.nanmean(out.delta_d_mm):.2f} mm mean"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    one_core()
    with GraspWorld() as world:
        bench_physical(world, 2 if args.quick else 5)
        bench_render(world, 3 if args.quick else 9)
        bench_kinematic(100_000 if args.quick else 1_000_000)
        bench_agreement(world, 60 if args.quick else 300)
        if not args.quick:
            bench_capture_curve(world)
        bench_platform(world)


if __name__ == "__main__":
    main()
