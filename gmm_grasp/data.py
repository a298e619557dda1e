"""Load and validate the paper's sample tables.

The paper ("A method for robotic grasping based on improved Gaussian mixture model") prints
two tables of samples for a UR3 arm looking at a cube through a 1600x1200 camera:

* **Table 1** ("Set of training samples"): 12 demonstrations, shipped as ``data/table1.csv``
  with columns ``sample, pixel_x, pixel_y, base, shoulder, elbow, wrist1, wrist2, wrist3``.
* **Table 2** ("New sample set"): 6 self-taught samples in the untrained area, shipped as
  ``data/table2.csv`` with an extra column ``delta_d_mm`` (the positional error Δd of eq. 22,
  in millimetres) after the pixel columns.

Units: pixel coordinates in px (x = column, y = row, origin at the top-left of the
1600x1200 image); joint angles in rad, in the UR controller's order (base, shoulder, elbow,
wrist 1, wrist 2, wrist 3); Δd in mm. See ``data/README.md`` for provenance.

Every loader returns a :class:`SampleSet`; a malformed file raises :class:`DataError`, a
``ValueError`` that names the file, the 1-based line and the reason, e.g.
``data/table1.csv, line 4: pixel_x 'abc' is not a number``. What is read at all is bounded
(:data:`MAX_FILE_BYTES`, :data:`MAX_CELL_CHARS`, regular files only); see :func:`load_samples`.
"""

from __future__ import annotations

import array
import csv
import io
import math
import os
import re
import stat
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from gmm_grasp.cell import JOINT_DIMS, PIXEL_DIMS, SENSOR_SIZE_PX

__all__ = [
    "JOINT_NAMES",
    "PIXEL_NAMES",
    "TABLE1_COLUMNS",
    "TABLE2_COLUMNS",
    "DATA_DIR",
    "TABLE1_PATH",
    "TABLE2_PATH",
    "MAX_FILE_BYTES",
    "MAX_CELL_CHARS",
    "DataError",
    "SampleSet",
    "load_samples",
    "load_table1",
    "load_table2",
]

JOINT_NAMES: tuple[str, ...] = ("base", "shoulder", "elbow", "wrist1", "wrist2", "wrist3")
"""UR3 joints in controller order, as in the columns of Tables 1 and 2."""

PIXEL_NAMES: tuple[str, str] = ("pixel_x", "pixel_y")

TABLE1_COLUMNS: tuple[str, ...] = ("sample", *PIXEL_NAMES, *JOINT_NAMES)
TABLE2_COLUMNS: tuple[str, ...] = ("sample", *PIXEL_NAMES, "delta_d_mm", *JOINT_NAMES)

# The tables live in the repository next to the package, not inside it: they are data of the
# replication, shared with the book, and an editable install keeps this relation.
DATA_DIR: Path = Path(__file__).resolve().parent.parent / "data"
TABLE1_PATH: Path = DATA_DIR / "table1.csv"
TABLE2_PATH: Path = DATA_DIR / "table2.csv"

MAX_FILE_BYTES: int = 1 << 20
"""Largest sample table read, in bytes (1 MiB).

The paper's tables are 657 and 398 bytes; 1 MiB leaves room for over ten thousand rows of the
same layout, so no real sample set comes near it, while what the loader holds in memory (the
bytes, the decoded text and the csv reader's buffer, about 5x the file, plus 8 bytes a number
and a few dozen a row for the values read) stays within tens of MiB. A larger file is refused
from its size, before any of it is read."""

MAX_CELL_CHARS: int = 100
"""Longest cell read, in characters (after stripping surrounding spaces).

The longest shortest-round-trip repr of a float64 is 24 characters
(``-1.2345678901234567e-308``) and the paper prints at most 4 significant digits, so a longer
cell is damage. The limit also keeps every cell far below Python's 4300-digit limit for
``int()`` of a string (which would otherwise raise a bare ``ValueError`` for a long sample
number) and keeps error messages short."""

# How much of an over-long header name or cell an error message quotes, and how many unknown
# column names it lists.
_QUOTE_CHARS = 40
_LIST_NAMES = 5

# Any |angle| above one full turn in either direction cannot come from a UR controller
# reading in rad; the usual cause is a column typed in degrees.
_JOINT_LIMIT = 2.0 * math.pi

# Plain decimal notation only. float() alone would also accept "1_000", " nan", "infinity"
# and non-ASCII digits, which would let a damaged cell through silently.
_NUMBER_RE = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_POSITIVE_INT_RE = re.compile(r"[0-9]+")
_INT64_MAX = int(np.iinfo(np.int64).max)


class DataError(ValueError):
    """A sample table is malformed.

    Attributes
    ----------
    path : pathlib.Path
        The offending file.
    line : int or None
        1-based line number in the file, or None when the problem concerns the whole file.
    reason : str
        What is wrong, in words a user can act on.
    """

    def __init__(self, path: str | os.PathLike[str], line: int | None, reason: str) -> None:
        # Passing all three to ValueError keeps the exception picklable (e.g. across
        # multiprocessing workers), since pickling re-calls __init__ with self.args.
        super().__init__(path, line, reason)
        self.path = Path(path)
        self.line = line
        self.reason = reason

    def __str__(self) -> str:
        if self.line is None:
            return f"{self.path}: {self.reason}"
        return f"{self.path}, line {self.line}: {self.reason}"


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


# eq=False: the generated __eq__/__hash__ would compare tuples of arrays, which raises
# ("truth value of an array is ambiguous") instead of answering.
@dataclass(frozen=True, eq=False)
class SampleSet:
    """Samples of the map from pixel coordinates to UR3 joint angles.

    Attributes
    ----------
    sample : ndarray of int64, shape (n,)
        Sample numbers as printed in the paper's "No." column.
    pixels : ndarray of float, shape (n, 2)
        Block centre (pixel x, pixel y) in px; x is the image column, y the row, origin
        top-left of the 1600x1200 image.
    joints : ndarray of float, shape (n, 6)
        Joint angles in rad, ordered as :data:`JOINT_NAMES`.
    delta_d_mm : ndarray of float, shape (n,), or None
        Positional error Δd of eq. 22 in mm (Table 2 only), None for Table 1.
    source : pathlib.Path or None
        File the samples were read from, if any.

    All arrays are copies marked read-only, so a SampleSet can be shared between chapters
    without one of them changing another's data.
    """

    sample: np.ndarray
    pixels: np.ndarray
    joints: np.ndarray
    delta_d_mm: np.ndarray | None = None
    source: Path | None = None

    def __post_init__(self) -> None:
        sample = np.array(self.sample)
        if sample.ndim != 1 or not np.issubdtype(sample.dtype, np.integer):
            raise ValueError(f"sample must be a 1-d integer array, got {sample.dtype} {sample.shape}")
        n = sample.shape[0]
        pixels = np.array(self.pixels, dtype=float)
        joints = np.array(self.joints, dtype=float)
        if pixels.shape != (n, 2):
            raise ValueError(f"pixels must have shape ({n}, 2), got {pixels.shape}")
        if joints.shape != (n, len(JOINT_NAMES)):
            raise ValueError(f"joints must have shape ({n}, {len(JOINT_NAMES)}), got {joints.shape}")
        arrays = {"pixels": pixels, "joints": joints}
        delta = None
        if self.delta_d_mm is not None:
            delta = np.array(self.delta_d_mm, dtype=float)
            if delta.shape != (n,):
                raise ValueError(f"delta_d_mm must have shape ({n},), got {delta.shape}")
            arrays["delta_d_mm"] = delta
        for name, a in arrays.items():
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} contains NaN or infinity")
        # frozen=True forbids normal assignment; __post_init__ is the one sanctioned place
        # to replace the caller's arrays by private read-only copies.
        object.__setattr__(self, "sample", _readonly(sample.astype(np.int64, copy=False)))
        object.__setattr__(self, "pixels", _readonly(pixels))
        object.__setattr__(self, "joints", _readonly(joints))
        object.__setattr__(self, "delta_d_mm", None if delta is None else _readonly(delta))
        if self.source is not None:
            object.__setattr__(self, "source", Path(self.source))

    @property
    def X(self) -> np.ndarray:
        """Sample vectors x = [a, o], shape (n, 8), read-only.

        Columns :data:`~gmm_grasp.cell.JOINT_DIMS` (0-5) are the joint angles a (rad,
        :data:`JOINT_NAMES` order), columns :data:`~gmm_grasp.cell.PIXEL_DIMS` (6-7) the
        observable pixel coordinates o = (pixel x, pixel y) in px: the partition of eq. 15,
        which conditions the joint block on the pixel block.
        """
        X = np.empty((len(self), len(JOINT_DIMS) + len(PIXEL_DIMS)))
        X[:, list(JOINT_DIMS)] = self.joints
        X[:, list(PIXEL_DIMS)] = self.pixels
        return _readonly(X)

    def __len__(self) -> int:
        return int(self.sample.shape[0])

    def to_frame(self) -> pd.DataFrame:
        """The samples as a DataFrame with the CSV files' column names and order.

        Columns are :data:`TABLE1_COLUMNS`, or :data:`TABLE2_COLUMNS` when ``delta_d_mm`` is
        present; writing the frame with ``to_csv(index=False)`` gives a file that
        :func:`load_samples` reads back to the same arrays.
        """
        data: dict[str, np.ndarray] = {"sample": np.array(self.sample)}
        data["pixel_x"] = np.array(self.pixels[:, 0])
        data["pixel_y"] = np.array(self.pixels[:, 1])
        if self.delta_d_mm is not None:
            data["delta_d_mm"] = np.array(self.delta_d_mm)
        for j, name in enumerate(JOINT_NAMES):
            data[name] = np.array(self.joints[:, j])
        return pd.DataFrame(data)


def load_table1(path: str | os.PathLike[str] | None = None) -> SampleSet:
    """Load Table 1 of the paper ("Set of training samples").

    Parameters
    ----------
    path : path-like, optional
        A CSV with the columns :data:`TABLE1_COLUMNS`; defaults to the shipped
        ``data/table1.csv`` (12 demonstrations).

    Returns
    -------
    SampleSet
        ``pixels`` (n, 2) px, ``joints`` (n, 6) rad, ``X`` (n, 8) in the order of eq. 15,
        ``delta_d_mm`` None.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    DataError
        The file is malformed (see :func:`load_samples`).
    """
    return load_samples(TABLE1_PATH if path is None else path, with_delta_d=False)


def load_table2(path: str | os.PathLike[str] | None = None) -> SampleSet:
    """Load Table 2 of the paper ("New sample set"): the self-taught samples in the new area.

    Parameters
    ----------
    path : path-like, optional
        A CSV with the columns :data:`TABLE2_COLUMNS`; defaults to the shipped
        ``data/table2.csv`` (6 samples).

    Returns
    -------
    SampleSet
        As :func:`load_table1`, plus ``delta_d_mm`` (n,) in mm (eq. 22).

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    DataError
        The file is malformed (see :func:`load_samples`).
    """
    return load_samples(TABLE2_PATH if path is None else path, with_delta_d=True)


def load_samples(path: str | os.PathLike[str], *, with_delta_d: bool) -> SampleSet:
    """Read and validate a sample table in the layout of the paper's Table 1 or Table 2.

    The first line is a header naming exactly the columns :data:`TABLE1_COLUMNS`
    (``with_delta_d=False``) or :data:`TABLE2_COLUMNS` (``with_delta_d=True``), in any order;
    each further line is one sample. The file is UTF-8 (a byte-order mark is accepted),
    comma-separated, and may end with blank lines.

    Limits: ``path`` must name a regular file (a symbolic link to one is followed); a
    directory, FIFO, socket or device is refused without being opened for reading, so a FIFO
    cannot block the call. The file may hold at most :data:`MAX_FILE_BYTES` bytes (1 MiB; the
    paper's tables are under 1 kB), checked from its size before it is read, and each cell at
    most :data:`MAX_CELL_CHARS` characters (100; a float64 needs at most 24). Rows are
    validated as they are read, so memory stays a small multiple of the (capped) file size.

    Parameters
    ----------
    path : path-like
        The CSV file.
    with_delta_d : bool
        Whether the file carries the ``delta_d_mm`` column (Table 2) or must not (Table 1).

    Returns
    -------
    SampleSet
        Rows in file order: ``sample`` (n,) int, ``pixels`` (n, 2) px, ``joints`` (n, 6) rad,
        ``delta_d_mm`` (n,) mm or None, ``source`` = ``path``.

    Raises
    ------
    FileNotFoundError
        The file does not exist (``PermissionError`` and other ``OSError`` likewise pass
        through: nothing in the file is at fault).
    DataError
        With the file, the 1-based line (None for whole-file problems) and the reason, when:
        the path is not a regular file; the file is larger than :data:`MAX_FILE_BYTES`; it is
        not valid UTF-8 or not well-formed CSV; it is empty or has no data rows; a column is
        missing, unknown or duplicated; a row is short or long, or blank before the last data
        row; a cell is empty, longer than :data:`MAX_CELL_CHARS`, not a plain decimal number,
        NaN or infinite; a sample number is not a positive integer or repeats an earlier one;
        a joint angle lies outside [-2π, 2π] rad; a pixel lies outside the 1600x1200 sensor
        (0 <= x < 1600, 0 <= y < 1200); Δd is negative. The first problem in file order is
        reported.
    """
    path = Path(path)
    raw = _read_capped(path)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise DataError(path, line, f"not valid UTF-8 (byte {raw[exc.start]:#04x})") from None
    del raw

    expected = TABLE2_COLUMNS if with_delta_d else TABLE1_COLUMNS
    names: list[str] | None = None
    values: dict[str, array.array] = {}  # 8 bytes a number, not a Python object each
    first_seen: dict[int, int] = {}
    # Blank rows are only counted, not kept (a capped file can still hold a million of them);
    # this is the first line of the current run of blank rows, an error only if a row follows.
    blank_since: int | None = None
    for line, cells in _rows(path, text):
        if _is_blank(cells):
            if blank_since is None:
                blank_since = line
            continue
        if names is None:
            if blank_since is not None:
                raise DataError(path, blank_since, "blank line where the header row was expected")
            names = _check_header(path, line, cells, expected, with_delta_d)
            values = {name: array.array("q" if name == "sample" else "d") for name in names}
            continue
        if blank_since is not None:
            raise DataError(
                path, blank_since, "blank line inside the table (only trailing blank lines are allowed)"
            )
        if len(cells) != len(names):
            size = "short" if len(cells) < len(names) else "long"
            raise DataError(
                path, line, f"row too {size}: {len(cells)} cells, but the header has {len(names)}"
            )
        for name, cell in zip(names, cells):
            values[name].append(_parse_cell(path, line, name, cell.strip()))
        number = int(values["sample"][-1])
        if number in first_seen:
            raise DataError(
                path, line, f"duplicate sample number {number} (already on line {first_seen[number]})"
            )
        first_seen[number] = line
    if names is None:
        raise DataError(path, None, "file is empty (expected a header row and data rows)")
    if not first_seen:
        raise DataError(path, None, "header row but no data rows")

    columns = {name: np.array(v, dtype=np.int64 if name == "sample" else float) for name, v in values.items()}
    return SampleSet(
        sample=columns["sample"],
        pixels=np.column_stack([columns[c] for c in PIXEL_NAMES]),
        joints=np.column_stack([columns[c] for c in JOINT_NAMES]),
        delta_d_mm=columns["delta_d_mm"] if with_delta_d else None,
        source=path,
    )


def _read_capped(path: Path) -> bytes:
    """The bytes of ``path``, after checking that it is a regular file of at most MAX_FILE_BYTES.

    The checks come from ``os.stat`` before the file is opened, so a FIFO (whose open() would
    wait for a writer) or a device such as /dev/zero (which never ends) is refused unopened.
    They are repeated on the open descriptor, which is opened non-blocking, in case the path
    was replaced in between; and at most MAX_FILE_BYTES + 1 bytes are ever read, in case the
    file grew.
    """
    _check_file(path, os.stat(path))  # FileNotFoundError / PermissionError name the path
    flags = (
        os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    )
    fd = os.open(path, flags)
    try:
        _check_file(path, os.fstat(fd))
        chunks: list[bytes] = []
        remaining = MAX_FILE_BYTES + 1
        while remaining > 0:
            chunk = os.read(fd, remaining)
            if not chunk:
                break
            chunks.append(chunk)
            remaining -= len(chunk)
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > MAX_FILE_BYTES:
        raise DataError(
            path, None, f"file grew past the {MAX_FILE_BYTES}-byte limit for a sample table while read"
        )
    return raw


_FILE_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
)


def _check_file(path: Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        kind = next((k for is_kind, k in _FILE_KINDS if is_kind(st.st_mode)), "a special file")
        raise DataError(path, None, f"not a regular file but {kind}; a sample table must be a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise DataError(
            path,
            None,
            f"file is {st.st_size} bytes, more than the {MAX_FILE_BYTES}-byte limit for a sample table "
            "(the paper's tables are under 1 kB): wrong file?",
        )


def _rows(path: Path, text: str) -> Iterator[tuple[int, list[str]]]:
    """Rows of the CSV, one at a time, each with the 1-based line on which it starts."""
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    end = 0
    try:
        for cells in reader:
            # line_num counts physical lines consumed so far; a quoted cell may span lines,
            # so the row starts just after where the previous one ended.
            yield end + 1, cells
            end = reader.line_num
    except csv.Error as exc:
        raise DataError(path, reader.line_num or 1, f"malformed CSV: {exc}") from None


def _quote(s: str) -> str:
    """repr(s), shortened for a message when s is long."""
    if len(s) <= _QUOTE_CHARS:
        return repr(s)
    return f"{s[:_QUOTE_CHARS]!r}... ({len(s)} characters)"


def _is_blank(cells: list[str]) -> bool:
    return all(not c.strip() for c in cells)


def _check_header(
    path: Path, line: int, header: list[str], expected: tuple[str, ...], with_delta_d: bool
) -> list[str]:
    names = [h.strip() for h in header]
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise DataError(path, line, f"duplicated column {_quote(name)} in the header")
        seen.add(name)
    missing = [c for c in expected if c not in seen]
    unknown = [c for c in names if c not in expected]
    problems = []
    if missing:
        problems.append("missing column(s) " + ", ".join(map(repr, missing)))
    if unknown:
        shown = ", ".join(map(_quote, unknown[:_LIST_NAMES]))
        if len(unknown) > _LIST_NAMES:
            shown += f" and {len(unknown) - _LIST_NAMES} more"
        msg = "unknown column(s) " + shown
        if "delta_d_mm" in unknown and not with_delta_d:
            msg += " (delta_d_mm belongs to Table 2 files: use load_table2 or with_delta_d=True)"
        problems.append(msg)
    if problems:
        raise DataError(path, line, "; ".join(problems) + f"; expected {', '.join(expected)}")
    return names


def _parse_cell(path: Path, line: int, name: str, cell: str) -> int | float:
    if not cell:
        raise DataError(path, line, f"{name} is empty")
    if len(cell) > MAX_CELL_CHARS:
        # Checked before any conversion: int() refuses more than 4300 digits with a bare
        # ValueError, and float() accepts any length although no number here needs 25 characters.
        raise DataError(
            path,
            line,
            f"{name} is {len(cell)} characters long ({cell[:_QUOTE_CHARS]!r}...), more than the "
            f"{MAX_CELL_CHARS} allowed for a cell: damaged file?",
        )
    if name == "sample":
        # Sample numbers identify rows of the paper; "1.5" or "-2" means a damaged file,
        # so they are refused rather than rounded or abs()-ed.
        if not _POSITIVE_INT_RE.fullmatch(cell) or int(cell) == 0:
            raise DataError(path, line, f"sample {cell!r} is not a positive integer")
        if int(cell) > _INT64_MAX:
            raise DataError(path, line, f"sample {cell!r} is too large")
        return int(cell)

    if not _NUMBER_RE.fullmatch(cell):
        try:
            nonfinite = not math.isfinite(float(cell))
        except ValueError:
            nonfinite = False
        if nonfinite:
            raise DataError(path, line, f"{name} {cell!r} is not finite (NaN or infinity)")
        raise DataError(path, line, f"{name} {cell!r} is not a number")
    value = float(cell)
    if not math.isfinite(value):  # e.g. 1e999 overflows
        raise DataError(path, line, f"{name} {cell!r} is not finite (NaN or infinity)")

    if name in JOINT_NAMES and abs(value) > _JOINT_LIMIT:
        raise DataError(
            path, line, f"{name} {cell!r} rad is outside [-2pi, 2pi]: degrees? (joint angles must be in rad)"
        )
    if name in PIXEL_NAMES:
        axis = PIXEL_NAMES.index(name)
        size = SENSOR_SIZE_PX[axis]
        if not 0.0 <= value < size:
            w, h = SENSOR_SIZE_PX
            xy = "xy"[axis]
            raise DataError(path, line, f"{name} {cell!r} is outside the {w}x{h} sensor (0 <= {xy} < {size})")
    if name == "delta_d_mm" and value < 0.0:
        raise DataError(path, line, f"delta_d_mm {cell!r} is negative (a distance is >= 0 mm)")
    return value
