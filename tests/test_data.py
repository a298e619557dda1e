"""Tests for gmm_grasp.data: the shipped tables, the SampleSet container, the validation."""

from __future__ import annotations

import csv
import dataclasses
import errno
import math
import os
import pickle
import re
import socket
import threading
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gmm_grasp import data
from gmm_grasp.cell import SENSOR_SIZE_PX
from gmm_grasp.data import (
    JOINT_NAMES,
    TABLE1_COLUMNS,
    TABLE2_COLUMNS,
    DataError,
    SampleSet,
    load_samples,
    load_table1,
    load_table2,
)

# The paper's tables, as printed (sample, pixel x, pixel y, [Δd,] six joints). Kept here as a
# second record so an accidental edit of data/*.csv fails a test.
PAPER_TABLE1 = [
    (1, 239, 88, -0.134, -1.730, -2.022, -0.965, 1.573, 0.007),
    (2, 347, 88, 0.003, -1.661, -2.103, -0.951, 1.574, 0.145),
    (3, 455, 87, 0.149, -1.609, -2.161, -0.944, 1.575, 0.291),
    (4, 455, 191, 0.130, -1.768, -1.976, -0.970, 1.574, 0.271),
    (5, 347, 192, 0.003, -1.810, -1.920, -0.985, 1.573, 0.145),
    (6, 239, 192, -0.118, -1.868, -1.841, -1.008, 1.572, 0.023),
    (7, 239, 297, -0.105, -2.004, -1.639, -1.073, 1.571, 0.036),
    (8, 347, 297, 0.003, -1.953, -1.717, -1.045, 1.572, 0.144),
    (9, 454, 296, 0.116, -1.917, -1.772, -1.026, 1.573, 0.257),
    (10, 401, 244, 0.062, -1.861, -1.852, -1.003, 1.573, 0.204),
    (11, 293, 245, -0.055, -1.907, -1.785, -1.024, 1.572, 0.086),
    (12, 293, 140, -0.062, -1.767, -1.977, -0.973, 1.573, 0.079),
]
PAPER_TABLE2 = [
    (1, 560, 88, 5.26, 0.253, -1.568, -2.232, -0.912, 1.576, 0.395),
    (2, 668, 192, 1.63, 0.378, -1.662, -2.107, -0.942, 1.576, 0.520),
    (3, 560, 192, 8.86, 0.252, -1.713, -2.041, -0.960, 1.575, 0.394),
    (4, 722, 244, 8.64, 0.440, -1.709, -2.045, -0.957, 1.576, 0.582),
    (5, 615, 245, 4.02, 0.316, -1.761, -1.977, -0.975, 1.575, 0.458),
    (6, 614, 140, 7.57, 0.315, -1.615, -2.170, -0.927, 1.576, 0.457),
]


# --------------------------------------------------------------------------- shipped tables


def test_constants():
    assert JOINT_NAMES == ("base", "shoulder", "elbow", "wrist1", "wrist2", "wrist3")
    assert SENSOR_SIZE_PX == (1600, 1200)
    assert TABLE1_COLUMNS == ("sample", "pixel_x", "pixel_y", *JOINT_NAMES)
    assert TABLE2_COLUMNS == ("sample", "pixel_x", "pixel_y", "delta_d_mm", *JOINT_NAMES)
    assert data.DATA_DIR.is_dir()
    assert data.TABLE1_PATH == data.DATA_DIR / "table1.csv"
    assert data.TABLE2_PATH == data.DATA_DIR / "table2.csv"
    assert (data.DATA_DIR / "README.md").is_file()


def test_table1_shapes_and_values():
    t = load_table1()
    assert len(t) == 12
    assert t.sample.shape == (12,) and t.sample.dtype == np.int64
    assert t.pixels.shape == (12, 2)
    assert t.joints.shape == (12, 6)
    assert t.X.shape == (12, 8)
    assert t.delta_d_mm is None
    assert t.source == data.TABLE1_PATH
    np.testing.assert_array_equal(t.sample, np.arange(1, 13))
    expected = np.array(PAPER_TABLE1, dtype=float)
    np.testing.assert_array_equal(t.pixels, expected[:, 1:3])
    np.testing.assert_array_equal(t.joints, expected[:, 3:9])


def test_table1_sample10_spot_value():
    t = load_table1()
    (i,) = np.flatnonzero(t.sample == 10)
    assert tuple(t.pixels[i]) == (401.0, 244.0)
    assert tuple(t.joints[i]) == (0.062, -1.861, -1.852, -1.003, 1.573, 0.204)


def test_table2_shapes_and_values():
    t = load_table2()
    assert len(t) == 6
    assert t.pixels.shape == (6, 2)
    assert t.joints.shape == (6, 6)
    assert t.X.shape == (6, 8)
    assert t.delta_d_mm is not None and t.delta_d_mm.shape == (6,)
    assert t.source == data.TABLE2_PATH
    np.testing.assert_array_equal(t.sample, np.arange(1, 7))
    expected = np.array(PAPER_TABLE2, dtype=float)
    np.testing.assert_array_equal(t.pixels, expected[:, 1:3])
    np.testing.assert_array_equal(t.delta_d_mm, expected[:, 3])
    np.testing.assert_array_equal(t.joints, expected[:, 4:10])


def test_table2_spot_values_and_acceptance_rule():
    t = load_table2()
    (i,) = np.flatnonzero(t.sample == 4)
    assert t.delta_d_mm[i] == 8.64
    assert tuple(t.pixels[i]) == (722.0, 244.0)
    # The paper only accepted self-taught samples with Δd < 10 mm.
    assert np.all(t.delta_d_mm < 10.0)
    # The new area lies to the right of the trained area in the image.
    assert t.pixels[:, 0].min() > load_table1().pixels[:, 0].max()


@pytest.mark.parametrize(
    ("path", "columns"), [(data.TABLE1_PATH, TABLE1_COLUMNS), (data.TABLE2_PATH, TABLE2_COLUMNS)]
)
def test_shipped_files_keep_printed_decimals(path, columns):
    """Pixels are printed as integers, joints with 3 decimals, Δd with 2."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == columns
    for row in rows[1:]:
        cells = dict(zip(columns, row, strict=True))
        assert re.fullmatch(r"[1-9][0-9]*", cells["sample"])
        assert re.fullmatch(r"[0-9]+", cells["pixel_x"]) and re.fullmatch(r"[0-9]+", cells["pixel_y"])
        for name in JOINT_NAMES:
            assert re.fullmatch(r"-?[0-9]\.[0-9]{3}", cells[name]), (name, cells[name])
        if "delta_d_mm" in cells:
            assert re.fullmatch(r"[0-9]+\.[0-9]{2}", cells["delta_d_mm"])


# --------------------------------------------------------------------------- SampleSet


def test_X_is_joints_then_pixels_eq15():
    t = load_table1()
    np.testing.assert_array_equal(t.X[:, :6], t.joints)
    np.testing.assert_array_equal(t.X[:, 6:], t.pixels)
    (i,) = np.flatnonzero(t.sample == 10)
    assert tuple(t.X[i]) == (0.062, -1.861, -1.852, -1.003, 1.573, 0.204, 401.0, 244.0)


@pytest.mark.parametrize("loader", [load_table1, load_table2])
def test_arrays_are_read_only(loader):
    t = loader()
    arrays = [t.sample, t.pixels, t.joints, t.X]
    if t.delta_d_mm is not None:
        arrays.append(t.delta_d_mm)
    for a in arrays:
        assert not a.flags.writeable
        with pytest.raises(ValueError):
            a[0] = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.pixels = np.zeros((len(t), 2))


def test_sampleset_copies_its_inputs():
    pixels = np.array([[1.0, 2.0]])
    joints = np.zeros((1, 6))
    s = SampleSet(sample=np.array([1]), pixels=pixels, joints=joints)
    pixels[0, 0] = 99.0
    assert s.pixels[0, 0] == 1.0
    assert pixels.flags.writeable  # the caller's array is left alone


def test_sampleset_rejects_bad_shapes():
    with pytest.raises(ValueError, match="joints"):
        SampleSet(sample=np.array([1, 2]), pixels=np.zeros((2, 2)), joints=np.zeros((2, 5)))
    with pytest.raises(ValueError, match="pixels"):
        SampleSet(sample=np.array([1, 2]), pixels=np.zeros((3, 2)), joints=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="sample"):
        SampleSet(sample=np.array([1.0]), pixels=np.zeros((1, 2)), joints=np.zeros((1, 6)))
    with pytest.raises(ValueError, match="delta_d_mm"):
        SampleSet(np.array([1]), np.zeros((1, 2)), np.zeros((1, 6)), delta_d_mm=np.zeros(2))


@pytest.mark.parametrize(
    ("loader", "columns", "with_delta_d"),
    [(load_table1, TABLE1_COLUMNS, False), (load_table2, TABLE2_COLUMNS, True)],
)
def test_to_frame_round_trip(tmp_path, loader, columns, with_delta_d):
    t = loader()
    frame = t.to_frame()
    assert tuple(frame.columns) == columns
    assert len(frame) == len(t)
    np.testing.assert_array_equal(frame["pixel_x"].to_numpy(), t.pixels[:, 0])
    np.testing.assert_array_equal(frame["wrist3"].to_numpy(), t.joints[:, 5])
    out = tmp_path / "out.csv"
    frame.to_csv(out, index=False)
    back = load_samples(out, with_delta_d=with_delta_d)
    np.testing.assert_array_equal(back.sample, t.sample)
    np.testing.assert_array_equal(back.X, t.X)
    if with_delta_d:
        np.testing.assert_array_equal(back.delta_d_mm, t.delta_d_mm)
    else:
        assert back.delta_d_mm is None


# --------------------------------------------------------------------------- valid variants

H1 = ",".join(TABLE1_COLUMNS)
H2 = ",".join(TABLE2_COLUMNS)
J = "-0.134,-1.730,-2.022,-0.965,1.573,0.007"


def row1(sample="1", x="239", y="88", joints=J):
    return f"{sample},{x},{y},{joints}"


def row2(sample="1", x="560", y="88", d="5.26", joints=J):
    return f"{sample},{x},{y},{d},{joints}"


VALID1 = "\n".join([H1, row1("1"), row1("2", "347"), row1("3", "455", "87")]) + "\n"
VALID2 = "\n".join([H2, row2("1"), row2("2", "668", "192", "1.63")]) + "\n"


def write(tmp_path, text, name="t.csv", encoding="utf-8"):
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode(encoding))
    return p


def test_valid_base_files_load(tmp_path):
    """The fixtures the malformed cases start from are valid themselves."""
    t = load_samples(write(tmp_path, VALID1), with_delta_d=False)
    np.testing.assert_array_equal(t.sample, [1, 2, 3])
    np.testing.assert_array_equal(t.pixels, [[239, 88], [347, 88], [455, 87]])
    t2 = load_samples(write(tmp_path, VALID2), with_delta_d=True)
    np.testing.assert_array_equal(t2.delta_d_mm, [5.26, 1.63])


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("\ufeff" + VALID1, id="utf8-bom"),
        pytest.param(VALID1 + "\n\n   \n", id="trailing-blank-lines"),
        pytest.param(VALID1.rstrip("\n"), id="no-final-newline"),
        pytest.param(VALID1.replace("\n", "\r\n"), id="crlf"),
        pytest.param(VALID1.replace(",", " , "), id="spaces-around-cells"),
    ],
)
def test_accepted_variants(tmp_path, text):
    t = load_samples(write(tmp_path, text), with_delta_d=False)
    np.testing.assert_array_equal(t.sample, [1, 2, 3])
    np.testing.assert_array_equal(t.pixels[:, 0], [239, 347, 455])
    np.testing.assert_array_equal(t.joints[0], [-0.134, -1.730, -2.022, -0.965, 1.573, 0.007])


def test_column_order_is_free(tmp_path):
    cols = list(reversed(TABLE1_COLUMNS))
    text = ",".join(cols) + "\n" + ",".join(reversed(row1("7", "300", "100").split(","))) + "\n"
    t = load_samples(write(tmp_path, text), with_delta_d=False)
    assert t.sample.tolist() == [7]
    assert t.pixels.tolist() == [[300.0, 100.0]]
    assert t.joints[0].tolist() == [-0.134, -1.730, -2.022, -0.965, 1.573, 0.007]


def test_boundaries_accepted(tmp_path):
    two_pi = repr(2 * math.pi)
    joints = f"{two_pi},-{two_pi},0,0,0,0"
    text = "\n".join([H2, row2("1", "0", "0", "0", joints), row2("2", "1599.5", "1199.99")]) + "\n"
    t = load_samples(write(tmp_path, text), with_delta_d=True)
    assert t.joints[0, 0] == 2 * math.pi and t.joints[0, 1] == -2 * math.pi
    assert t.pixels.tolist() == [[0.0, 0.0], [1599.5, 1199.99]]
    assert t.delta_d_mm.tolist() == [0.0, 5.26]


# --------------------------------------------------------------------------- malformed files

MALFORMED = [
    # (id, text, with_delta_d, expected line, keyword in the reason)
    ("empty-file", "", False, None, "empty"),
    ("only-blank-lines", "\n \n\n", False, None, "empty"),
    ("header-without-rows", H1 + "\n", False, None, "no data rows"),
    ("header-without-rows-trailing-blank", H1 + "\n\n\n", False, None, "no data rows"),
    ("leading-blank-line", "\n" + VALID1, False, 1, "header"),
    (
        "missing-column",
        H1.replace(",wrist3", "") + "\n" + row1(joints=J.rsplit(",", 1)[0]) + "\n",
        False,
        1,
        "missing column(s) 'wrist3'",
    ),
    ("missing-delta-d", VALID1, True, 1, "missing column(s) 'delta_d_mm'"),
    ("unknown-delta-d-in-table1", VALID2, False, 1, "unknown column(s) 'delta_d_mm'"),
    ("unknown-column", H1 + ",colour\n" + row1() + ",red\n", False, 1, "unknown column(s) 'colour'"),
    ("renamed-column", VALID1.replace("pixel_y", "Pixel_Y"), False, 1, "'Pixel_Y'"),
    ("duplicated-column", H1 + ",pixel_x\n" + row1() + ",239\n", False, 1, "duplicated column 'pixel_x'"),
    ("short-row", "\n".join([H1, row1("1"), row1("2").rsplit(",", 1)[0]]), False, 3, "short"),
    ("long-row", "\n".join([H1, row1("1"), row1("2") + ",0.5"]), False, 3, "long"),
    ("trailing-comma", "\n".join([H1, row1("1") + ","]), False, 2, "long"),
    ("empty-cell", "\n".join([H1, row1("1"), row1("2", y="")]), False, 3, "pixel_y is empty"),
    ("empty-sample", "\n".join([H1, row1("")]), False, 2, "sample is empty"),
    (
        "non-numeric",
        "\n".join([H1, row1("1"), row1("2"), row1("3", "abc")]),
        False,
        4,
        "pixel_x 'abc' is not a number",
    ),
    ("underscore-number", "\n".join([H1, row1("1", "2_39")]), False, 2, "not a number"),
    (
        "comma-decimal",
        "\n".join([H1, row1("1"), '2,239,88,"0,5",0,0,0,0,0']),
        False,
        3,
        "base '0,5' is not a number",
    ),
    (
        "nan",
        "\n".join([H1, row1("1", joints=J.replace("1.573", "nan"))]),
        False,
        2,
        "wrist2 'nan' is not finite",
    ),
    ("NaN-delta", "\n".join([H2, row2("1"), row2("2", d="NaN")]), True, 3, "delta_d_mm 'NaN' is not finite"),
    ("inf", "\n".join([H1, row1("1", y="inf")]), False, 2, "pixel_y 'inf' is not finite"),
    (
        "minus-infinity",
        "\n".join([H1, row1("1", joints=J.replace("-1.730", "-Infinity"))]),
        False,
        2,
        "not finite",
    ),
    ("overflow", "\n".join([H1, row1("1", joints=J.replace("0.007", "1e999"))]), False, 2, "not finite"),
    (
        "sample-fraction",
        "\n".join([H1, row1("1"), row1("1.5")]),
        False,
        3,
        "sample '1.5' is not a positive integer",
    ),
    ("sample-negative", "\n".join([H1, row1("-2")]), False, 2, "sample '-2' is not a positive integer"),
    ("sample-zero", "\n".join([H1, row1("0")]), False, 2, "sample '0' is not a positive integer"),
    ("sample-float-int", "\n".join([H1, row1("3.0")]), False, 2, "not a positive integer"),
    ("sample-text", "\n".join([H1, row1("one")]), False, 2, "not a positive integer"),
    ("sample-too-large", "\n".join([H1, row1(str(2**64))]), False, 2, "too large"),
    (
        "duplicate-sample",
        "\n".join([H1, row1("1"), row1("2"), row1("3"), row1("2", "347")]),
        False,
        5,
        "duplicate sample number 2 (already on line 3)",
    ),
    (
        "joint-degrees",
        "\n".join([H1, row1("1", joints="7.7,-99.1,-115.8,-55.3,90.1,0.4")]),
        False,
        2,
        "degrees?",
    ),
    (
        "joint-below-minus-2pi",
        "\n".join([H1, row1("1"), row1("2", joints=J.replace("-2.022", "-6.3"))]),
        False,
        3,
        "elbow '-6.3' rad",
    ),
    (
        "pixel-x-at-width",
        "\n".join([H1, row1("1", x="1600")]),
        False,
        2,
        "pixel_x '1600' is outside the 1600x1200 sensor",
    ),
    ("pixel-y-at-height", "\n".join([H1, row1("1", y="1200")]), False, 2, "0 <= y < 1200"),
    ("pixel-x-negative", "\n".join([H1, row1("1"), row1("2", x="-1")]), False, 3, "0 <= x < 1600"),
    ("pixel-y-negative", "\n".join([H1, row1("1", y="-0.5")]), False, 2, "sensor"),
    (
        "negative-delta-d",
        "\n".join([H2, row2("1"), row2("2"), row2("3", d="-0.01")]),
        True,
        4,
        "delta_d_mm '-0.01' is negative",
    ),
    ("blank-line-inside", "\n".join([H1, row1("1"), "", row1("2")]), False, 3, "blank line inside"),
    ("unterminated-quote", "\n".join([H1, row1("1"), '2,"239,88']), False, 3, "malformed CSV"),
    ("not-utf8", (H1 + "\n" + row1("1") + "\n").encode() + b"3,\xff\xfe\n", False, 3, "UTF-8"),
]


@pytest.mark.parametrize(
    ("text", "with_delta_d", "line", "keyword"),
    [pytest.param(*case[1:], id=case[0]) for case in MALFORMED],
)
def test_malformed_file_is_refused(tmp_path, text, with_delta_d, line, keyword):
    path = write(tmp_path, text, name="bad_table.csv")
    with pytest.raises(DataError) as info:
        load_samples(path, with_delta_d=with_delta_d)
    e = info.value
    assert isinstance(e, ValueError)
    assert e.line == line
    assert e.path == path
    assert "bad_table.csv" in str(e)
    assert keyword in e.reason
    assert keyword in str(e)
    if line is None:
        assert str(e) == f"{path}: {e.reason}"
    else:
        assert str(e) == f"{path}, line {line}: {e.reason}"


def test_load_table1_and_table2_pass_their_layout(tmp_path):
    t1 = write(tmp_path, VALID1, "t1.csv")
    t2 = write(tmp_path, VALID2, "t2.csv")
    assert load_table1(t1).delta_d_mm is None
    assert load_table2(t2).delta_d_mm is not None
    with pytest.raises(DataError, match="unknown column"):
        load_table1(t2)
    with pytest.raises(DataError, match="missing column"):
        load_table2(t1)


def test_error_message_format_with_relative_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data").mkdir()
    write(tmp_path / "data", "\n".join([H1, row1("1"), row1("2"), row1("3", "abc")]), "table1.csv")
    with pytest.raises(DataError) as info:
        load_table1("data/table1.csv")
    assert str(info.value) == "data/table1.csv, line 4: pixel_x 'abc' is not a number"
    assert info.value.line == 4
    assert info.value.reason == "pixel_x 'abc' is not a number"


def test_data_error_pickles():
    e = DataError("data/x.csv", 3, "sample '0' is not a positive integer")
    e2 = pickle.loads(pickle.dumps(e))
    assert (str(e2), e2.line, e2.reason, e2.path) == (str(e), 3, e.reason, e.path)


def test_missing_file_raises_file_not_found(tmp_path):
    missing = tmp_path / "no_such_table.csv"
    with pytest.raises(FileNotFoundError) as info:
        load_table1(missing)
    assert "no_such_table.csv" in str(info.value)
    with pytest.raises(FileNotFoundError, match="no_such_table"):
        load_samples(missing, with_delta_d=True)


def test_with_delta_d_is_keyword_only(tmp_path):
    with pytest.raises(TypeError):
        load_samples(write(tmp_path, VALID1), False)  # type: ignore[misc]


# --------------------------------------------------------------------------- what is read at all
#
# The loader refuses, before reading anything large: a file above data.MAX_FILE_BYTES, anything
# that is not a regular file (a FIFO would block open() forever, /dev/zero would never end), and
# cells longer than data.MAX_CELL_CHARS (int() refuses more than 4300 digits with a bare
# ValueError). Every refusal is a DataError in the file/line/reason form.

# Upper bound on a DataError's reason: a refusal quotes at most a short piece of the offending cell.
_REASON_CHARS = 300


def _call_with_deadline(fn, seconds=10.0):
    """Run fn() in a daemon thread for at most ``seconds``; return the thread and its outcome.

    ``outcome`` holds ``"value"`` or ``"error"`` once fn() has ended; the thread is still alive if
    it has not. A loader that opens a FIFO for reading blocks until a writer appears; the deadline
    turns that regression into a failure instead of a hung test run.
    """
    outcome = {}

    def target():
        try:
            outcome["value"] = fn()
        except BaseException as exc:  # handed back to the test thread
            outcome["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    return thread, outcome


def _refusal(path, **kwargs):
    with pytest.raises(DataError) as info:
        load_samples(path, with_delta_d=kwargs.get("with_delta_d", False))
    e = info.value
    assert e.path == Path(path)
    assert len(e.reason) < _REASON_CHARS, e.reason[:_REASON_CHARS]
    return e


def test_size_cap_constant_is_generous_for_a_table():
    # Table 1 is well under 1 kB; the cap leaves three orders of magnitude for longer sample sets.
    assert data.MAX_FILE_BYTES == 1 << 20
    assert data.TABLE1_PATH.stat().st_size * 1000 < data.MAX_FILE_BYTES
    # The longest shortest-round-trip repr of a double is 24 characters ('-1.2345678901234567e-308');
    # the cell cap must leave room for it and stay far below int()'s 4300-digit limit.
    assert 24 <= data.MAX_CELL_CHARS < 4300


def test_file_at_the_cap_loads(tmp_path):
    # Trailing blank lines are allowed, so padding a valid table to exactly the cap is valid.
    text = VALID1 + "\n" * (data.MAX_FILE_BYTES - len(VALID1))
    path = write(tmp_path, text)
    assert path.stat().st_size == data.MAX_FILE_BYTES
    assert load_samples(path, with_delta_d=False).sample.tolist() == [1, 2, 3]


def test_file_above_the_cap_is_refused_before_reading(tmp_path):
    # A sparse 256 MiB file costs no disk; the old loader read it whole (and decoded it) before
    # refusing it. The refusal must come from its size, without reading it.
    path = tmp_path / "huge.csv"
    with open(path, "wb") as f:
        f.write(VALID1.encode())
        f.truncate(256 << 20)
    tracemalloc.start()
    try:
        e = _refusal(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert e.line is None
    assert str(256 << 20) in e.reason and str(data.MAX_FILE_BYTES) in e.reason
    assert peak < data.MAX_FILE_BYTES, peak


def test_file_one_byte_above_the_cap_is_refused(tmp_path):
    path = write(tmp_path, VALID1 + "\n" * (data.MAX_FILE_BYTES - len(VALID1) + 1))
    e = _refusal(path)
    assert e.line is None and "limit" in e.reason


@pytest.mark.slow  # tracemalloc slows the parse of a million lines ~6x: ~30 s of CPU
def test_memory_stays_a_small_multiple_of_the_file(tmp_path):
    # A capped file can still hold a million lines; rows must not be kept as Python lists
    # (the old loader peaked at ~160x the file size for blank lines). At the cap, not below it:
    # the loader's fixed buffers are ~1 MiB, so a smaller file would measure them, not the rows.
    path = write(tmp_path, VALID1 + "\n" * (data.MAX_FILE_BYTES - len(VALID1)))
    inner = write(tmp_path, H1 + "\n" + "\n" * (data.MAX_FILE_BYTES - 200) + row1("1") + "\n", "inner.csv")
    refused = {}
    for p in (path, inner):
        tracemalloc.start()
        try:
            try:
                load_samples(p, with_delta_d=False)
            except DataError as e:
                refused[p] = e
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert peak < 10 * p.stat().st_size, (p.name, peak / p.stat().st_size)
    # trailing blank lines are allowed; the blank-line rule still names the first blank line
    assert list(refused) == [inner] and refused[inner].line == 2


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs os.mkfifo")
def test_fifo_is_refused_without_blocking(tmp_path, monkeypatch):
    fifo = tmp_path / "table.csv"
    os.mkfifo(fifo)
    opened = []
    real_open = os.open
    monkeypatch.setattr(
        os, "open", lambda path, *a, **k: opened.append(Path(path)) or real_open(path, *a, **k)
    )
    thread, outcome = _call_with_deadline(lambda: load_samples(fifo, with_delta_d=False))
    if thread.is_alive():
        # Unblock the reader stuck in open() (a writer appearing and closing gives it EOF),
        # so the thread ends, then fail.
        os.close(real_open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        thread.join(10)
        pytest.fail("load_samples blocked on a FIFO")
    e = outcome.get("error")
    assert isinstance(e, DataError), outcome
    assert e.line is None and e.path == fifo
    assert "not a regular file" in e.reason and "FIFO" in e.reason
    assert fifo not in opened  # refused from its file type, never opened
    # Nothing holds the FIFO open for reading: a non-blocking writer finds no reader.
    with pytest.raises(OSError) as info:
        os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
    assert info.value.errno == errno.ENXIO


def test_directory_is_refused(tmp_path):
    d = tmp_path / "table.csv"
    d.mkdir()
    e = _refusal(d)
    assert e.line is None and "not a regular file" in e.reason and "directory" in e.reason


@pytest.mark.skipif(not hasattr(socket, "AF_UNIX"), reason="needs AF_UNIX sockets")
def test_socket_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # bind a short relative name: AF_UNIX paths are limited to ~108 bytes
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.bind("t.sock")
        thread, outcome = _call_with_deadline(lambda: load_samples(tmp_path / "t.sock", with_delta_d=False))
        assert not thread.is_alive(), "load_samples blocked on a socket"
    e = outcome.get("error")
    assert isinstance(e, DataError), outcome
    assert e.line is None and "not a regular file" in e.reason and "socket" in e.reason


@pytest.mark.skipif(not os.path.exists("/dev/null"), reason="needs /dev/null")
def test_character_device_is_refused():
    # /dev/null reads as empty (the old loader called it an empty table); /dev/zero never ends.
    e = _refusal("/dev/null")
    assert e.line is None and "not a regular file" in e.reason and "character device" in e.reason


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symlinks")
def test_symlinks_are_followed(tmp_path):
    target = write(tmp_path, VALID1, "real.csv")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    t = load_samples(link, with_delta_d=False)
    assert t.sample.tolist() == [1, 2, 3] and t.source == link
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to(tmp_path / "gone.csv")
    with pytest.raises(FileNotFoundError, match="dangling.csv"):
        load_samples(dangling, with_delta_d=False)
    d = tmp_path / "dir"
    d.mkdir()
    to_dir = tmp_path / "to_dir.csv"
    to_dir.symlink_to(d)
    assert "directory" in _refusal(to_dir).reason


def test_unreadable_file_is_still_an_os_error(tmp_path):
    # Permission problems stay OSError, as for a missing file: nothing in the file is wrong.
    path = write(tmp_path, VALID1)
    path.chmod(0)
    try:
        if os.access(path, os.R_OK):
            pytest.skip("running with privileges that ignore file modes")
        with pytest.raises(PermissionError):
            load_samples(path, with_delta_d=False)
    finally:
        path.chmod(0o644)


LONG = 5000  # above int()'s 4300-digit limit


@pytest.mark.parametrize(
    ("name", "row", "with_delta_d"),
    [
        pytest.param("sample", row1("9" * LONG), False, id="sample-5000-digits"),
        pytest.param("sample", row1("0" * (LONG - 1) + "1"), False, id="sample-leading-zeros"),
        pytest.param("pixel_x", row1("1", x="1" * LONG), False, id="pixel-5000-digits"),
        pytest.param("pixel_y", row1("1", y="0." + "1" * LONG), False, id="pixel-long-fraction"),
        pytest.param(
            "wrist3", row1("1", joints=J.replace("0.007", "0." + "0" * LONG + "7")), False, id="joint"
        ),
        pytest.param("delta_d_mm", row2("1", d="1" + "0" * LONG), True, id="delta-d"),
        pytest.param("base", row1("1", joints="abc" * LONG + J[6:]), False, id="long-text"),
    ],
)
def test_over_long_cell_is_refused(tmp_path, name, row, with_delta_d):
    header = H2 if with_delta_d else H1
    path = write(tmp_path, "\n".join([header, row2("2") if with_delta_d else row1("2"), row]) + "\n")
    e = _refusal(path, with_delta_d=with_delta_d)
    assert e.line == 3
    assert e.reason.startswith(name + " ")
    assert "characters" in e.reason and str(data.MAX_CELL_CHARS) in e.reason


def test_cell_at_the_length_limit_is_accepted(tmp_path):
    n = data.MAX_CELL_CHARS
    x = "0" * (n - 3) + "239"  # leading zeros are plain decimal notation
    joints = J.replace("0.007", "0.007" + "0" * (n - 5))
    sample = "0" * (n - 1) + "1"
    t = load_samples(write(tmp_path, "\n".join([H1, row1(sample, x, "88", joints)])), with_delta_d=False)
    assert t.sample.tolist() == [1] and t.pixels.tolist() == [[239.0, 88.0]] and t.joints[0, 5] == 0.007
    e = _refusal(write(tmp_path, "\n".join([H1, row1(sample, "0" + x, "88", joints)]), "over.csv"))
    assert e.line == 2 and e.reason.startswith("pixel_x ")


def test_cell_above_the_csv_field_limit_is_a_data_error(tmp_path):
    # csv refuses fields above its own limit (131072 characters) before the cell check sees them.
    path = write(tmp_path, "\n".join([H1, row1("1"), row1("2", x="1" * 200_000)]) + "\n")
    e = _refusal(path)
    assert e.line == 3


def test_long_header_name_is_quoted_briefly(tmp_path):
    path = write(tmp_path, H1 + "," + "c" * 100_000 + "\n" + row1("1") + ",0\n")
    e = _refusal(path)
    assert e.line == 1 and "unknown column(s)" in e.reason and "100000 characters" in e.reason
    many = ",".join(f"extra{i}" for i in range(10_000))
    e = _refusal(write(tmp_path, H1 + "," + many + "\n" + row1("1") + ",0" * 10_000 + "\n", "many.csv"))
    assert e.line == 1 and "'extra0'" in e.reason and "and 9995 more" in e.reason
    e = _refusal(write(tmp_path, H1 + ",pixel_x" + "\n" + row1("1") + ",0\n", "dup.csv"))
    assert e.reason == "duplicated column 'pixel_x' in the header"


# --------------------------------------------------------------------------- property test

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def sample_tables(draw):
    n = draw(st.integers(1, 25))
    samples = draw(st.lists(st.integers(1, 2**62), min_size=n, max_size=n, unique=True))
    pixels = draw(
        st.lists(
            st.tuples(
                st.floats(0.0, SENSOR_SIZE_PX[0], exclude_max=True, **finite),
                st.floats(0.0, SENSOR_SIZE_PX[1], exclude_max=True, **finite),
            ),
            min_size=n,
            max_size=n,
        )
    )
    joints = draw(
        st.lists(st.tuples(*[st.floats(-2 * math.pi, 2 * math.pi, **finite)] * 6), min_size=n, max_size=n)
    )
    with_delta_d = draw(st.booleans())
    delta = draw(st.lists(st.floats(0.0, 1e6, **finite), min_size=n, max_size=n)) if with_delta_d else None
    columns = TABLE2_COLUMNS if with_delta_d else TABLE1_COLUMNS
    order = draw(st.permutations(columns))
    return samples, pixels, joints, delta, order


@settings(max_examples=150, deadline=None)
@given(table=sample_tables(), bom=st.booleans(), crlf=st.booleans())
def test_valid_tables_round_trip(tmp_path_factory, table, bom, crlf):
    samples, pixels, joints, delta, order = table
    records = []
    for i, s in enumerate(samples):
        rec = {"sample": str(s), "pixel_x": repr(pixels[i][0]), "pixel_y": repr(pixels[i][1])}
        rec.update({name: repr(v) for name, v in zip(JOINT_NAMES, joints[i])})
        if delta is not None:
            rec["delta_d_mm"] = repr(delta[i])
        records.append(rec)
    eol = "\r\n" if crlf else "\n"
    text = ("\ufeff" if bom else "") + ",".join(order) + eol
    text += "".join(",".join(rec[c] for c in order) + eol for rec in records)
    path = tmp_path_factory.mktemp("prop") / "table.csv"
    path.write_text(text, encoding="utf-8", newline="")

    t = load_samples(path, with_delta_d=delta is not None)
    np.testing.assert_array_equal(t.sample, np.array(samples, dtype=np.int64))
    np.testing.assert_array_equal(t.pixels, np.array(pixels, dtype=float))
    np.testing.assert_array_equal(t.joints, np.array(joints, dtype=float))
    np.testing.assert_array_equal(t.X, np.hstack([np.array(joints), np.array(pixels)]))
    if delta is None:
        assert t.delta_d_mm is None
    else:
        np.testing.assert_array_equal(t.delta_d_mm, np.array(delta, dtype=float))
