"""Measured and derived constants of the simulated cell: one JSON file per quantity, and its reader.

The fast executor's rule (:mod:`gmm_grasp.sim.executor`) and the physical trial's home pose
(:mod:`gmm_grasp.sim.world`) use numbers that are measurements (or derivations) rather than
choices. Each lives in ``gmm_grasp/sim/measured/<name>.json`` together with how it was obtained:

* ``capture_radius.json`` - the capture radius per direction (:mod:`gmm_grasp.sim.executor`) of
  the default gripper; ``capture_radius_<member>.json`` the same for the other members of the
  gripper family (:data:`gmm_grasp.robot.gripper.GRIPPER_FAMILY`: ``narrow``, ``wide``);
  ``capture_radius_yaw<d>.json`` (d = 15, 30, 45, 60, 75) the default gripper's at block yaw d°
  (the stored table's placement turned by d°) and ``capture_radius_<member>_yaw<d>.json`` the
  other members' at the same yaws: the relative-yaw axis of the executor's tables;
* ``height_tolerance.json`` - the fingertips' minimum clearance above the table and the pads'
  minimum overlap with the block (:mod:`gmm_grasp.sim.executor`);
* ``home_q.json`` - the home pose :data:`gmm_grasp.sim.world.HOME_Q`.

Format (every file)::

    {
      "quantity": "capture radius",            # what it is, in words
      "description": "...",                    # what the numbers mean and how they are used
      "values": {                              # the numbers, each with its unit
        "<key>": {"unit": "mm", "meaning": "...", "value": 16.64 | [16.64, ...]},
        ...
      },
      "conditions": {...},                     # how they were obtained (pose, block yaw,
                                               #   tolerance, number of trials, rounding, ...)
      "command": ".venv/bin/python -m gmm_grasp.sim.measured <name>",   # regenerates the file
      "date": "YYYY-MM-DD",                    # when the values were measured
      "commit": "287c4d5" | null,              # the code they were measured with, if known
      "notes": "..."                           # anything a reader should know (may be "")
    }

Every value is a finite number or a non-empty list of finite numbers. :func:`load` reads a
file once (cached) and returns a :class:`Measurement` whose arrays are read-only;
:func:`read` reads any path, uncached. A malformed file raises :class:`MeasurementFileError`
naming the file and what is wrong; the module that uses the values checks their shape and range
on top (e.g. :func:`gmm_grasp.sim.executor.read_capture_table`).

Regenerate a file with ``python -m gmm_grasp.sim.measured <name>`` (``--dry-run`` to only print the
difference to the stored values; ``python -m gmm_grasp.sim.measured`` lists the files). The file is
written atomically (a temporary file in the same folder, validated, then renamed over the old one).
"""

from __future__ import annotations

import datetime as _dt
import functools
import json
import math
import os
import re
import subprocess
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "DATA_DIR",
    "NAMES",
    "Measurement",
    "MeasurementFileError",
    "code_version",
    "diff",
    "load",
    "parse",
    "path_of",
    "read",
    "to_json",
    "write",
]

#: The folder holding the JSON files (shipped as package data).
DATA_DIR = Path(__file__).resolve().parent
#: The stored quantities, by file stem.
NAMES: tuple[str, ...] = (
    "capture_radius",
    "capture_radius_narrow",
    *(f"capture_radius_narrow_yaw{d}" for d in (15, 30, 45, 60, 75)),
    "capture_radius_wide",
    *(f"capture_radius_wide_yaw{d}" for d in (15, 30, 45, 60, 75)),
    "capture_radius_yaw15",
    "capture_radius_yaw30",
    "capture_radius_yaw45",
    "capture_radius_yaw60",
    "capture_radius_yaw75",
    "height_tolerance",
    "home_q",
)

_REQUIRED: dict[str, type | tuple[type, ...]] = {
    "quantity": str,
    "description": str,
    "values": dict,
    "conditions": dict,
    "command": str,
    "date": str,
    "commit": (str, type(None)),
    "notes": str,
}
_VALUE_KEYS = {"unit", "meaning", "value"}


class MeasurementFileError(ValueError):
    """A measurement file is missing, is not valid JSON, or does not follow the format."""


def _freeze(obj: Any) -> Any:
    if isinstance(obj, dict):
        return MappingProxyType({k: _freeze(v) for k, v in obj.items()})
    if isinstance(obj, list):
        return tuple(_freeze(v) for v in obj)
    return obj


@dataclass(frozen=True, eq=False)
class Measurement:
    """One measurement file, validated. ``values`` maps each key to a float or a read-only
    1-D float array; ``units`` and ``meanings`` map the same keys to strings; ``conditions``
    is the file's ``conditions`` object, read-only."""

    path: Path
    quantity: str
    description: str
    values: Mapping[str, float | NDArray[np.float64]]
    units: Mapping[str, str]
    meanings: Mapping[str, str]
    conditions: Mapping[str, Any]
    command: str
    date: str
    commit: str | None
    notes: str

    def error(self, what: str) -> MeasurementFileError:
        """A :class:`MeasurementFileError` about this file (for checks by the module using it)."""
        return MeasurementFileError(f"{self.path}: {what}")

    def get(self, key: str, unit: str, *, size: int | None = None) -> float | NDArray[np.float64]:
        """The value ``key``, checked to be stored in ``unit``; ``size``: it must be an array of
        that many numbers (``size=None``: a single number, unless it is stored as a list)."""
        if key not in self.values:
            raise self.error(f"values has no entry {key!r} (it has {sorted(self.values)})")
        if self.units[key] != unit:
            raise self.error(f"values.{key} is in {self.units[key]!r}, expected {unit!r}")
        v = self.values[key]
        if size is not None and (np.ndim(v) != 1 or len(v) != size):
            got = "a single number" if np.ndim(v) == 0 else f"{len(v)} numbers"
            raise self.error(f"values.{key} must hold {size} numbers, got {got}")
        return v

    def condition(self, key: str) -> Any:
        """The condition ``key``; a clear error if the file does not state it."""
        if key not in self.conditions:
            raise self.error(f"conditions has no entry {key!r}")
        return self.conditions[key]


def path_of(name: str) -> Path:
    """The stored file of quantity ``name`` (one of :data:`NAMES`)."""
    if name not in NAMES:
        raise ValueError(f"unknown measurement {name!r}; known: {', '.join(NAMES)}")
    return DATA_DIR / f"{name}.json"


def _finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _refuse_constant(name: str) -> None:
    raise ValueError(f"{name} is not a finite number")


def parse(text: str, path: str | os.PathLike) -> Measurement:
    """Validate the text of a measurement file; errors name ``path``."""
    path = Path(path)

    def bad(what: str) -> MeasurementFileError:
        return MeasurementFileError(f"{path}: {what}")

    try:
        raw = json.loads(text, parse_constant=_refuse_constant)
    except ValueError as exc:
        raise bad(f"not valid JSON ({exc})") from None
    if not isinstance(raw, dict):
        raise bad(f"the top level must be a JSON object, got {type(raw).__name__}")
    missing = [k for k in _REQUIRED if k not in raw]
    if missing:
        raise bad(f"missing {', '.join(repr(k) for k in missing)}")
    unknown = sorted(set(raw) - set(_REQUIRED))
    if unknown:
        raise bad(f"unknown entries {unknown} (allowed: {list(_REQUIRED)})")
    for key, typ in _REQUIRED.items():
        if not isinstance(raw[key], typ):
            want = typ.__name__ if isinstance(typ, type) else " or ".join(t.__name__ for t in typ)
            raise bad(f"{key!r} must be {want}, got {type(raw[key]).__name__}")
    try:
        _dt.date.fromisoformat(raw["date"])
    except ValueError:
        raise bad(f"'date' must be an ISO date YYYY-MM-DD, got {raw['date']!r}") from None
    if not raw["command"].strip():
        raise bad("'command' is empty: say how the file is regenerated")
    if not raw["values"]:
        raise bad("'values' is empty")
    values, units, meanings = {}, {}, {}
    for key, entry in raw["values"].items():
        where = f"values.{key}"
        if not isinstance(entry, dict) or set(entry) != _VALUE_KEYS:
            got = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
            raise bad(f"{where} must be an object with exactly {sorted(_VALUE_KEYS)}, got {got}")
        if not isinstance(entry["unit"], str) or not entry["unit"].strip():
            raise bad(f"{where}.unit must be a non-empty string, got {entry['unit']!r}")
        if not isinstance(entry["meaning"], str):
            raise bad(f"{where}.meaning must be a string")
        v = entry["value"]
        if isinstance(v, list):
            if not v:
                raise bad(f"{where}.value is an empty list")
            wrong = [i for i, x in enumerate(v) if not _finite_number(x)]
            if wrong:
                raise bad(f"{where}.value[{wrong[0]}] is {v[wrong[0]]!r}, not a finite number")
            arr = np.array(v, dtype=float)
            arr.flags.writeable = False
            values[key] = arr
        elif _finite_number(v):
            values[key] = float(v)
        else:
            raise bad(f"{where}.value must be a finite number or a list of them, got {v!r}")
        units[key], meanings[key] = entry["unit"], entry["meaning"]
    return Measurement(
        path=path,
        quantity=raw["quantity"],
        description=raw["description"],
        values=MappingProxyType(values),
        units=MappingProxyType(units),
        meanings=MappingProxyType(meanings),
        conditions=_freeze(raw["conditions"]),
        command=raw["command"],
        date=raw["date"],
        commit=raw["commit"],
        notes=raw["notes"],
    )


def read(path: str | os.PathLike) -> Measurement:
    """Read and validate a measurement file (uncached)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise MeasurementFileError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    return parse(text, p)


@functools.cache
def load(name: str) -> Measurement:
    """The stored measurement ``name`` (one of :data:`NAMES`), read once per process."""
    return read(path_of(name))


def _number_list(indent: str, numbers: list[Any], width: int = 100) -> str:
    """A JSON list of numbers, on one line if it fits in ``width`` columns, else wrapped."""
    items = [json.dumps(x) for x in numbers]
    one = "[" + ", ".join(items) + "]"
    if len(indent) + len(one) + 20 <= width:
        return one
    inner, lines, line = indent + "  ", [], []
    for it in items:
        if line and len(inner) + len(", ".join([*line, it])) + 1 > width:
            lines.append(inner + ", ".join(line) + ",")
            line = []
        line.append(it)
    lines.append(inner + ", ".join(line))
    return "[\n" + "\n".join(lines) + "\n" + indent + "]"


def to_json(record: Mapping[str, Any]) -> str:
    """The file text of a record (a dict in the format above): two-space indented JSON, lists of
    numbers wrapped, floats written as their shortest round-trip decimal (so the values read
    back bit-identical)."""
    text = json.dumps(record, indent=2, ensure_ascii=False, allow_nan=False)

    def collapse(m: re.Match) -> str:
        indent = m.group(1)
        numbers = json.loads("[" + m.group(3) + "]")
        return f"{indent}{m.group(2)}{_number_list(indent, numbers)}"

    # a list whose items are all numbers, one per line as json.dumps writes them
    pattern = re.compile(r'^( *)("[^"\n]*": )\[\n((?: *-?[0-9][0-9.eE+-]*,?\n)+) *\]', re.M)
    return pattern.sub(collapse, text) + "\n"


def write(record: Mapping[str, Any], path: str | os.PathLike) -> Measurement:
    """Validate ``record`` and write it to ``path`` atomically (temporary file in the same folder,
    then renamed over ``path``); returns the :class:`Measurement` as it will be read back. An
    invalid record raises :class:`MeasurementFileError` and leaves ``path`` untouched."""
    p = Path(path)
    try:
        text = to_json(record)
    except (TypeError, ValueError) as exc:
        raise MeasurementFileError(f"{p}: the record is not valid JSON ({exc})") from None
    parsed = parse(text, p)
    p.parent.mkdir(parents=True, exist_ok=True)
    mode = p.stat().st_mode & 0o777 if p.exists() else 0o644
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        os.fchmod(fd, mode)  # mkstemp's file is private (0600); keep the file's own mode
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    if p.resolve().parent == DATA_DIR and p.stem in NAMES:
        load.cache_clear()
    return parsed


def code_version() -> str | None:
    """The package checkout's short git commit, with ``+dirty`` if tracked files differ from it;
    None outside a git checkout (for the ``commit`` of a freshly measured record)."""

    def git(*args: str) -> str | None:
        try:
            r = subprocess.run(
                ["git", "-C", str(DATA_DIR), *args], capture_output=True, text=True, timeout=30, check=True
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return r.stdout.strip()

    head = git("rev-parse", "--short", "HEAD")
    if not head:
        return None
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return head + ("+dirty" if dirty else "")


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def diff(old: Measurement | None, new: Measurement, labels: Mapping[str, Any] | None = None) -> list[str]:
    """Human-readable differences of ``new``'s values from ``old``'s (empty: identical values).

    Arrays are compared entry by entry (bit for bit); the lines name each differing entry (by
    index, or by ``labels[key][i]`` if given), with the old and new value and the largest
    absolute difference.
    """
    labels = {} if labels is None else labels
    if old is None:
        return ["no stored values to compare with"]
    out = []
    for key in sorted(set(old.values) | set(new.values)):
        if key not in new.values:
            out.append(f"{key}: dropped (was {old.units[key]})")
            continue
        if key not in old.values:
            out.append(f"{key}: new ({new.units[key]})")
            continue
        a, b, unit = old.values[key], new.values[key], new.units[key]
        if old.units[key] != unit:
            out.append(f"{key}: unit changed {old.units[key]!r} -> {unit!r}")
            continue
        if np.ndim(a) != np.ndim(b) or np.shape(a) != np.shape(b):
            out.append(f"{key}: shape changed {np.shape(a)} -> {np.shape(b)}")
            continue
        if np.ndim(a) == 0:
            if a != b:
                out.append(f"{key}: {_fmt(a)} -> {_fmt(b)} {unit} (difference {_fmt(b - a)})")
            continue
        idx = np.flatnonzero(np.asarray(a) != np.asarray(b))
        if idx.size:
            d = np.abs(np.asarray(b) - np.asarray(a))
            out.append(
                f"{key}: {idx.size} of {len(a)} entries differ, max |difference| "
                f"{_fmt(float(d.max()))} {unit}"
            )
            names = labels.get(key)
            out += [
                f"    [{i if names is None else names[i]}] {_fmt(a[i])} -> {_fmt(b[i])} "
                f"(difference {_fmt(b[i] - a[i])})"
                for i in idx
            ]
    return out
