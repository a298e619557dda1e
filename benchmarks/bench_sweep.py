"""Benchmark the sweep engine (gmm_grasp.experiments.sweep): trials per second on Dask.

A trial is one grasp decided by the platform. One whole experiment (a grid point x a seed) is its
self-taught tries plus 60 test points x 2 models x 2 platforms; the table's ``n_trials`` column
counts them, and throughput is the sum of ``n_trials`` over the sweep's compute time (from the
first task submitted to the last row in; cluster start-up is reported separately).

Measured in the same run, on the same sweep (by default chapter 8's ``default`` sensitivity
sweep, 41 tasks, 1640 experiments):

(1) the serial in-process reference (``run_sweep(..., serial=True)``: no Dask, BLAS on one thread
    as on a worker);
(2) a LocalCluster of 1 worker;
(3) a LocalCluster of 2 workers;

then the parallel efficiency throughput_2 / (2 x throughput_1), the per-run cost of each sweep,
and what the ``full`` size (and a 100-seed x full-grid sweep on a 64-core cluster) should take:
the measured per-run cost of each sweep x its runs, shared by the workers at the measured
2-worker efficiency (perfect scaling minus the efficiency loss measured here), never shorter
than the longest task.

The machine's load average is printed: other processes on a shared machine slow the parallel runs
more than the serial one. It prints, never asserts. Run
``.venv/bin/python benchmarks/bench_sweep.py``; ``--quick`` runs three of the sweeps with 20 seeds,
``--repeat N`` keeps the best of N runs of each mode.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

from gmm_grasp.experiments.sweep import (
    SENSITIVITY_SIZES,
    SweepTable,
    estimate_run_time,
    per_run_seconds,
    run_sweep,
    sensitivity_task,
    sensitivity_tasks,
)


def _load() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:  # pragma: no cover - not Unix
        return "n/a"


def _spin(n: int) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def machine_efficiency(n: int = 3_000_000) -> float:
    """What the machine itself gives two processes now: the time of a pure-Python loop alone over
    its time when two processes run it at once (1.0: two free cores; ~0.5: one core's worth, e.g.
    when other processes share the machine). The ceiling for the sweep's parallel efficiency."""
    alone = min(_spin(n) for _ in range(2))
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [1000, 1000])  # start both processes before timing
        pair = max(pool.map(_spin, [n, n]))
    return alone / pair


def _trials_per_s(result: SweepTable) -> float:
    return result.throughput("n_trials")


def _best(mode: dict, tasks, repeat: int) -> SweepTable:
    runs = [run_sweep(sensitivity_task, tasks, progress=False, **mode) for _ in range(repeat)]
    for r in runs:
        if r.n_failed:
            raise SystemExit(f"{r.n_failed} task(s) failed:\n" + "\n".join(r.failure_lines()))
    return max(runs, key=_trials_per_s)


def _hms(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three sweeps, 20 seeds")
    parser.add_argument("--repeat", type=int, default=1, help="best of N runs per mode")
    args = parser.parse_args()
    if args.quick:
        tasks = sensitivity_tasks(
            "default", sweeps=["kappa", "lam", "n_demos"], n_seeds=20, seeds_per_task=10
        )
    else:
        tasks = sensitivity_tasks("default")
    runs = sum(len(t.seeds) for t in tasks)
    print(f"sweep: {len(tasks)} tasks, {runs} whole experiments; load average before: {_load()}")

    capacity_before = machine_efficiency()
    # warm-up: the first experiment in a process pays for lazy imports and caches
    run_sweep(sensitivity_task, tasks[:1], serial=True, progress=False)
    serial = _best({"serial": True}, tasks, args.repeat)
    one = _best({"n_workers": 1}, tasks, args.repeat)
    two = _best({"n_workers": 2}, tasks, args.repeat)
    trials = int(serial.table["n_trials"].sum())
    assert trials == int(one.table["n_trials"].sum()) == int(two.table["n_trials"].sum())
    print(
        f"trials in the sweep: {trials} ({trials / runs:.0f} per experiment); load average after: {_load()}"
    )
    print()
    print(
        f"{'mode':<26}{'start-up s':>12}{'compute s':>12}{'trials/s':>12}{'experiments/s':>15}"
        f"{'task s (sum)':>14}{'busy':>7}"
    )
    modes = (
        ("serial (in process)", serial),
        ("LocalCluster, 1 worker", one),
        ("LocalCluster, 2 workers", two),
    )
    for name, r in modes:
        # task s: the tasks' own compute time summed over the workers; busy: that over the wall time, i.e.
        # how many workers were computing on average (it tells slower tasks from idle workers)
        busy = r.tasks["seconds"].sum()
        print(
            f"{name:<26}{r.startup_s:>12.2f}{r.compute_s:>12.2f}{_trials_per_s(r):>12.0f}{r.throughput():>15.1f}"
            f"{busy:>14.2f}{busy / r.compute_s:>7.2f}"
        )
    t_serial, t1, t2 = _trials_per_s(serial), _trials_per_s(one), _trials_per_s(two)
    efficiency = t2 / (2 * t1)
    capacity_after = machine_efficiency()
    print()
    print(
        f"the machine's own 2-process efficiency (a pure-Python loop, 2 at once vs alone): "
        f"{capacity_before:.2f} before, {capacity_after:.2f} after"
    )
    print(f"1 worker / serial:            {t1 / t_serial:.2f}  (Dask's per-task overhead on one core)")
    print(f"2 workers / 1 worker:         {t2 / t1:.2f}")
    print(f"parallel efficiency t2/(2 t1): {efficiency:.2f}")
    print(f"2 workers / serial:           {t2 / t_serial:.2f}")

    # per-run cost from the 1-worker run: what one worker spends on one experiment of each sweep
    cost = per_run_seconds(one)
    print()
    print(
        "per-run cost (1 worker), ms per experiment: "
        + ", ".join(f"{k} {1e3 * v:.1f}" for k, v in cost.items())
    )
    if args.quick:
        print("(--quick: no estimates; they need every sweep's cost)")
        return
    full = SENSITIVITY_SIZES["full"]
    eff = min(efficiency, 1.0)
    print()
    print(f"estimates at the measured parallel efficiency {eff:.2f}:")
    for what, size, workers, n_seeds in (
        ("default size, 2 workers (this machine)", "default", 2, None),
        ("full size, 2 workers (this machine)", "full", 2, None),
        ("full grid x 100 seeds, 64 workers", "full", 64, 100),
    ):
        e = estimate_run_time(size, cost, workers, efficiency=eff, n_seeds=n_seeds, startup_s=two.startup_s)
        print(
            f"  {what:<40} {e['n_runs']:>6} experiments in {e['n_tasks']:>4} tasks: "
            f"{_hms(e['cpu_s'])} of compute -> {_hms(e['wall_s'])} wall (longest task {_hms(e['longest_task_s'])})"
        )
    print(
        f"assumption: each sweep's experiments cost what they cost on one worker here (its per-run cost), shared "
        f"by the workers at the efficiency above (perfect scaling minus the measured loss); a sweep cannot end "
        f"before its longest task ({full.seeds_per_task} seeds of the full size); start-up as measured here "
        f"({two.startup_s:.1f} s); a real cluster's start-up, network and slower or faster cores are not in it."
    )


if __name__ == "__main__":
    main()
