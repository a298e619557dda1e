"""Regenerate a stored measurement: ``python -m gmm_grasp.sim.measured NAME [--dry-run] [--output PATH]``.

Measures (or derives) the quantity afresh in a default world, prints the difference to the stored
values, and writes the file atomically (default: the package's ``measured/NAME.json``). Without NAME,
lists the stored files. See :mod:`gmm_grasp.sim.measured`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gmm_grasp.sim import measured


def _capture_radius() -> dict[str, Any]:
    from gmm_grasp.sim.capture import capture_radius_record

    return capture_radius_record()


def _capture_radius_member(member: str) -> Callable[[], dict[str, Any]]:
    def build() -> dict[str, Any]:
        from gmm_grasp.sim.capture import capture_radius_record

        return capture_radius_record(gripper=member)

    return build


def _capture_radius_yaw(block_yaw_deg: float, member: str = "default") -> Callable[[], dict[str, Any]]:
    def build() -> dict[str, Any]:
        from gmm_grasp.sim.capture import capture_radius_record

        return capture_radius_record(gripper=member, block_yaw_deg=block_yaw_deg)

    return build


def _height_tolerance() -> dict[str, Any]:
    from gmm_grasp.sim.capture import height_tolerance_record

    return height_tolerance_record()


def _home_q() -> dict[str, Any]:
    from gmm_grasp.sim.world import home_q_record

    return home_q_record()


#: name -> (what regenerating it costs, the function returning the fresh record)
BUILDERS: dict[str, tuple[str, Callable[[], dict[str, Any]]]] = {
    "capture_radius": ("576 physical trials, ~15 s", _capture_radius),
    "capture_radius_narrow": (
        "504 physical trials (narrow gripper), ~15 s",
        _capture_radius_member("narrow"),
    ),
    "capture_radius_wide": ("576 physical trials (wide gripper), ~20 s", _capture_radius_member("wide")),
    **{
        f"capture_radius_yaw{d}": (
            f"576 physical trials (block yaw {d} deg), ~20 s",
            _capture_radius_yaw(float(d)),
        )
        for d in (15, 30, 45, 60, 75)
    },
    **{
        f"capture_radius_{member}_yaw{d}": (
            f"{trials} physical trials ({member} gripper, block yaw {d} deg), ~{seconds} s",
            _capture_radius_yaw(float(d), member),
        )
        for member, trials, seconds in (("narrow", 504, 12), ("wide", 576, 13))
        for d in (15, 30, 45, 60, 75)
    },
    "height_tolerance": ("351 physical trials, ~13 s", _height_tolerance),
    "home_q": ("kinematics only, < 1 s", _home_q),
}


def _labels(m: measured.Measurement) -> dict[str, list[str]]:
    """Name the entries of arrays tabulated against another array (radius by direction)."""
    if "direction" in m.values and "radius" in m.values:
        return {"radius": [f"{d:g} deg" for d in m.values["direction"]]}
    return {}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m gmm_grasp.sim.measured",
        description="Re-measure a stored constant of the simulated cell, print the difference to "
        "the stored values and write the file.",
    )
    ap.add_argument("name", nargs="?", choices=measured.NAMES, help="the quantity (omit to list them)")
    ap.add_argument("--dry-run", action="store_true", help="print the difference, write nothing")
    ap.add_argument("--output", type=Path, help="write here instead of the package's data file")
    args = ap.parse_args(argv)
    if args.name is None:
        for name in measured.NAMES:
            m = measured.load(name)
            print(f"{name:20s} {m.quantity}; measured {m.date}; {BUILDERS[name][0]}")
            print(f"{'':20s} {m.path}\n{'':20s} regenerate: {m.command}")
        return 0
    stored_path = measured.path_of(args.name)
    target = stored_path if args.output is None else args.output
    try:
        old = measured.read(stored_path)
    except measured.MeasurementFileError as exc:
        print(f"stored file unusable, not compared: {exc}")
        old = None
    t0 = time.perf_counter()
    record = BUILDERS[args.name][1]()
    seconds = time.perf_counter() - t0
    new = measured.parse(measured.to_json(record), target)
    changes = measured.diff(old, new, _labels(new))
    print(f"{args.name}: measured in {seconds:.1f} s")
    if changes:
        print(f"difference to the stored values ({stored_path}):")
        print("\n".join("  " + line for line in changes))
    else:
        print(f"identical to the stored values ({stored_path})")
    if args.dry_run:
        print("dry run: nothing written")
    else:
        measured.write(record, target)
        print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
