"""Tests for gmm_grasp.sim.measured: the stored measurements (JSON), their reader, writer and
regeneration command, and the checks of the modules that use them (executor, world)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest

from gmm_grasp.sim import executor as K
from gmm_grasp.sim import measured
from gmm_grasp.sim import world as W
from gmm_grasp.sim.measured import MeasurementFileError
from gmm_grasp.sim.measured.__main__ import main as regenerate


def _raw(name: str) -> dict:
    return json.loads(measured.path_of(name).read_text(encoding="utf-8"))


def _put(tmp_path: Path, record, name: str = "m.json") -> Path:
    path = tmp_path / name
    path.write_text(record if isinstance(record, str) else json.dumps(record), encoding="utf-8")
    return path


# ----------------------------------------------------------------- the stored files


@pytest.mark.parametrize("name", measured.NAMES)
def test_stored_files_load_once_read_only_with_their_provenance(name):
    m = measured.load(name)
    assert m is measured.load(name)  # cached
    assert m.path == measured.DATA_DIR / f"{name}.json" and m.path.is_file()
    assert m.command == f".venv/bin/python -m gmm_grasp.sim.measured {name}"
    assert m.quantity and m.description and m.conditions and m.date[:4].isdigit()
    for key, v in m.values.items():
        assert m.units[key] and m.meanings[key]
        if isinstance(v, np.ndarray):
            assert not v.flags.writeable
            with pytest.raises(ValueError):
                v[0] = 0.0
    with pytest.raises(TypeError):
        m.conditions["new"] = 1  # read-only too
    # the file is in the writer's canonical form, so a regeneration diffs cleanly
    assert measured.to_json(_raw(name)) == m.path.read_text(encoding="utf-8")


def test_module_constants_are_the_stored_values():
    cap, height = measured.load("capture_radius"), measured.load("height_tolerance")
    assert K.DEFAULT_CAPTURE_RADIUS_MM is cap.values["radius"]
    assert K.DEFAULT_CAPTURE_DIRECTIONS_DEG is cap.values["direction"]
    assert K.DEFAULT_CAPTURE_RELATIVE_YAW_DEG == cap.values["relative_yaw"]
    assert K.TIP_CLEARANCE_MIN == height.values["tip_clearance_min"] / 1000
    assert K.MIN_PAD_OVERLAP == height.values["min_pad_overlap"] / 1000
    assert W.HOME_Q is measured.load("home_q").values["home_q"]
    # the numbers the book's chapter 5 was computed with, bit for bit
    assert K.TIP_CLEARANCE_MIN == 0.00022 and K.MIN_PAD_OVERLAP == 0.00206
    assert K.DEFAULT_CAPTURE_RELATIVE_YAW_DEG == 8.14
    np.testing.assert_array_equal(K.DEFAULT_CAPTURE_DIRECTIONS_DEG, np.arange(0.0, 360.0, 5.0))
    assert K.DEFAULT_CAPTURE_RADIUS_MM[[0, 33, 48, 71]].tolist() == [16.64, 31.95, 11.48, 16.95]
    assert W.HOME_Q.tolist() == [0.2233, -1.2527, -1.7865, -1.6752, 1.5735, 0.3653]


# ----------------------------------------------------------------- malformed files


def _mutate(fn):
    rec = _raw("capture_radius")
    fn(rec)
    return rec


MALFORMED = {
    "not JSON": ('{"quantity": ', "not valid JSON"),
    "NaN": (
        json.dumps(_mutate(lambda r: r["values"]["relative_yaw"].update(value=float("nan")))),
        "not valid JSON (NaN is not a finite number)",
    ),
    "a list": ("[1, 2]", "the top level must be a JSON object, got list"),
    "no command": (_mutate(lambda r: r.pop("command")), "missing 'command'"),
    "empty command": (_mutate(lambda r: r.update(command=" ")), "'command' is empty"),
    "extra entry": (_mutate(lambda r: r.update(author="me")), "unknown entries ['author']"),
    "bad date": (_mutate(lambda r: r.update(date="14.12.2026")), "'date' must be an ISO date"),
    "conditions a list": (_mutate(lambda r: r.update(conditions=[])), "'conditions' must be dict"),
    "no unit": (
        _mutate(lambda r: r["values"]["radius"].pop("unit")),
        "values.radius must be an object with exactly ['meaning', 'unit', 'value']",
    ),
    "text value": (
        _mutate(lambda r: r["values"]["radius"]["value"].__setitem__(3, "16.5")),
        "values.radius.value[3] is '16.5', not a finite number",
    ),
    "bool value": (
        _mutate(lambda r: r["values"]["relative_yaw"].update(value=True)),
        "values.relative_yaw.value must be a finite number or a list of them, got True",
    ),
    "empty list": (
        _mutate(lambda r: r["values"]["radius"].update(value=[])),
        "values.radius.value is an empty list",
    ),
    "no values": (_mutate(lambda r: r.update(values={})), "'values' is empty"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_file_is_refused_naming_the_file_and_the_problem(tmp_path, case):
    content, what = MALFORMED[case]
    path = _put(tmp_path, content)
    with pytest.raises(MeasurementFileError) as info:
        measured.read(path)
    assert str(info.value).startswith(f"{path}: ")
    assert what in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(MeasurementFileError, match=r"nothere\.json: cannot be read"):
        measured.read(tmp_path / "nothere.json")
    with pytest.raises(ValueError, match="unknown measurement 'capture'"):
        measured.path_of("capture")


TABLE_ERRORS = {
    "fewer radii": (
        lambda r: r["values"]["radius"]["value"].pop(),
        "values.radius must hold 72 numbers, got 71 numbers",
    ),
    "radius in m": (
        lambda r: r["values"]["radius"].update(unit="m"),
        "values.radius is in 'm', expected 'mm'",
    ),
    "unsorted directions": (
        lambda r: r["values"]["direction"]["value"].reverse(),
        "values.direction must be strictly increasing within [0, 360) deg",
    ),
    "negative radius": (
        lambda r: r["values"]["radius"]["value"].__setitem__(5, -1.0),
        "values.radius must be > 0 mm",
    ),
    "yaw beyond 90": (
        lambda r: r["values"]["relative_yaw"].update(value=98.14),
        "values.relative_yaw must be in [0, 90) deg",
    ),
    "no yaw": (lambda r: r["values"].pop("relative_yaw"), "values has no entry 'relative_yaw'"),
}


@pytest.mark.parametrize("case", list(TABLE_ERRORS))
def test_capture_table_reader_checks_the_table(tmp_path, case):
    fn, what = TABLE_ERRORS[case]
    path = _put(tmp_path, _mutate(fn))
    with pytest.raises(MeasurementFileError) as info:
        K.read_capture_table(path)
    assert str(info.value).startswith(f"{path}: ") and what in str(info.value)


def test_height_and_home_readers_check_their_values(tmp_path):
    h = _raw("height_tolerance")
    h["values"]["min_pad_overlap"]["value"] = -0.5
    with pytest.raises(MeasurementFileError, match=r"h\.json: values\.min_pad_overlap must be a single"):
        K.read_height_thresholds(_put(tmp_path, h, "h.json"))
    h["values"].pop("min_pad_overlap")
    with pytest.raises(MeasurementFileError, match="values has no entry 'min_pad_overlap'"):
        K.read_height_thresholds(_put(tmp_path, h, "h.json"))
    assert K.read_height_thresholds(measured.path_of("height_tolerance")) == (
        K.TIP_CLEARANCE_MIN,
        K.MIN_PAD_OVERLAP,
    )

    home = _raw("home_q")
    five = copy.deepcopy(home)
    five["values"]["home_q"]["value"].pop()
    with pytest.raises(MeasurementFileError, match=r"q\.json: values\.home_q must hold 6 numbers, got 5"):
        W.read_home_q(_put(tmp_path, five, "q.json"))
    beyond = copy.deepcopy(home)
    beyond["values"]["home_q"]["value"][2] = -4.0
    with pytest.raises(MeasurementFileError, match="outside the UR3's joint limits"):
        W.read_home_q(_put(tmp_path, beyond, "q.json"))
    stale = copy.deepcopy(home)
    stale["conditions"]["home_tcp_m"] = [0.25, -0.06, 0.15]
    with pytest.raises(MeasurementFileError, match="is stale; regenerate it with .*sim.measured home_q"):
        W.read_home_q(_put(tmp_path, stale, "q.json"))
    np.testing.assert_array_equal(W.read_home_q(_put(tmp_path, home, "q.json")), W.HOME_Q)


# ----------------------------------------------------------------- writing and regenerating


def test_write_is_atomic_and_validated(tmp_path):
    rec = _raw("home_q")
    path = tmp_path / "home_q.json"
    written = measured.write(rec, path)
    assert path.read_text(encoding="utf-8") == measured.to_json(rec)
    assert written.values["home_q"].tobytes() == W.HOME_Q.tobytes()
    bad = copy.deepcopy(rec)
    bad["values"]["home_q"]["value"][0] = "x"
    with pytest.raises(MeasurementFileError, match="not a finite number"):
        measured.write(bad, path)
    bad["values"]["home_q"]["value"][0] = float("nan")
    with pytest.raises(MeasurementFileError, match="home_q.json: the record is not valid JSON"):
        measured.write(bad, path)
    assert path.read_text(encoding="utf-8") == measured.to_json(rec)  # untouched
    assert [p.name for p in tmp_path.iterdir()] == ["home_q.json"]  # no temporary file left
    assert path.stat().st_mode & 0o777 == 0o644  # not the temporary file's private 0600
    path.chmod(0o664)
    measured.write(rec, path)
    assert path.stat().st_mode & 0o777 == 0o664  # an existing file keeps its mode


def test_diff_names_each_changed_entry():
    old = measured.load("capture_radius")
    rec = _raw("capture_radius")
    rec["values"]["radius"]["value"][33] = 32.11
    rec["values"]["relative_yaw"]["value"] = 8.2
    new = measured.parse(measured.to_json(rec), "new.json")
    lines = measured.diff(old, new, {"radius": [f"{d:g} deg" for d in new.values["direction"]]})
    assert lines == [
        "radius: 1 of 72 entries differ, max |difference| 0.16 mm",
        "    [165 deg] 31.95 -> 32.11 (difference 0.16)",
        "relative_yaw: 8.14 -> 8.2 deg (difference 0.06)",
    ]
    assert measured.diff(old, old) == []


def test_regeneration_command_writes_the_file_and_prints_the_difference(tmp_path, capsys):
    """``python -m gmm_grasp.sim.measured home_q`` (the only cheap one: kinematics, no trials)."""
    out = tmp_path / "home_q.json"
    assert regenerate(["home_q", "--dry-run", "--output", str(out)]) == 0
    assert not out.exists()
    assert "identical to the stored values" in capsys.readouterr().out
    assert regenerate(["home_q", "--output", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    fresh = measured.read(out)
    assert measured.diff(measured.load("home_q"), fresh) == []
    assert fresh.command == measured.load("home_q").command
    assert regenerate([]) == 0  # lists the stored files
    listing = capsys.readouterr().out
    assert all(
        f"regenerate: .venv/bin/python -m gmm_grasp.sim.measured {n}" in listing for n in measured.NAMES
    )


# ----------------------------------------------------------------- the gripper family


def test_every_family_member_has_its_stored_capture_table():
    """Each member's record parses, passes the table's checks, names its gripper and its
    regeneration command, and the radii grow with the open span (minimum, median, mean and
    maximum over the directions)."""
    from gmm_grasp.cell import GRIPPER_MEMBERS
    from gmm_grasp.robot.gripper import GRIPPER_FAMILY

    stats = []
    for member in GRIPPER_MEMBERS:
        name = K.capture_table_name(member)
        assert name in measured.NAMES
        table = K.read_capture_table(name=name)
        m = table.source
        assert m is measured.load(name) and m.path.name == f"{name}.json"
        assert m.command == f".venv/bin/python -m gmm_grasp.sim.measured {name}"
        assert m.condition("reference_demonstration") == 10 and m.condition("block_yaw_deg") == 0.0
        assert table.relative_yaw_deg == K.DEFAULT_CAPTURE_RELATIVE_YAW_DEG
        spec = GRIPPER_FAMILY[member]
        if member != "default":
            assert m.condition("gripper") == member
            assert m.condition("gripper_spec_mm")["open_radius"] == pytest.approx(spec.open_radius * 1000)
            assert m.condition("hi_mm") == pytest.approx(spec.open_radius * 1000 + 8)
            assert m.condition("direction_step_deg") == 5.0
            assert f"CellSetup(gripper='{member}')" in m.condition("world")
            # the bisection never ended against its upper bound (hi_mm was a failure)
            assert table.radius_mm.max() < m.condition("hi_mm") - m.condition("tol_mm")
        r = table.radius_mm
        stats.append([r.min(), np.median(r), r.mean(), r.max()])
    stats = np.array(stats)
    assert np.all(np.diff(stats, axis=0) > 0), stats


@pytest.mark.parametrize("member", ["default", "narrow", "wide"])
@pytest.mark.parametrize("yaw", [15, 30, 45, 60, 75])
def test_each_yaw_table_is_stored_with_its_command_and_conditions(member, yaw):
    """Every member's tables at other block yaws: each parses, passes the table's checks, carries
    its regeneration command, was measured as the member's stored table but for the block's yaw
    (at a clean commit), and sits at relative yaw (block yaw - tool yaw) mod 90; the radii span
    the member's stored table's range (the yaw turns the pattern over the directions,
    :mod:`gmm_grasp.sim.executor`)."""
    from gmm_grasp.sim.measured.__main__ import BUILDERS

    base = K.capture_table_name(member)
    name = f"{base}_yaw{yaw}"
    assert K.CAPTURE_YAW_MEMBER_NAMES[member][float(yaw)] == name and name in BUILDERS
    if member == "default":
        assert K.CAPTURE_YAW_NAMES[float(yaw)] == name
    table = K.read_capture_table(name=name)
    m, ref = table.source, measured.load(base)
    assert m is measured.load(name)
    assert m.command == f".venv/bin/python -m gmm_grasp.sim.measured {name}"
    assert m.condition("block_yaw_deg") == float(yaw) and ref.condition("block_yaw_deg") == 0.0
    same = ["reference_demonstration", "tool_yaw_deg", "lo_mm", "hi_mm", "tol_mm", "trials", "world"]
    if member != "default":
        same += ["gripper", "gripper_spec_mm", "direction_step_deg"]
        assert m.condition("gripper") == member and member in m.quantity and f"{yaw} deg" in m.quantity
    for key in same:
        assert m.condition(key) == ref.condition(key), key
    assert m.commit is not None and not m.commit.endswith("+dirty")
    assert table.relative_yaw_deg == pytest.approx((yaw - m.condition("tool_yaw_deg")) % 90.0, abs=0.01)
    own = K.gripper_capture_table(member)
    np.testing.assert_array_equal(table.directions_deg, own.directions_deg)
    r, r0 = table.radius_mm, own.radius_mm
    assert r.max() < m.condition("hi_mm") - m.condition("tol_mm")  # hi_mm was a failure
    assert abs(np.median(r) - np.median(r0)) < 0.5 and abs(r.min() - r0.min()) < 0.5
    # but direction by direction the yaw matters (the 75 deg table is 15 deg from the 0 deg one,
    # mod 90, the least different; the narrow gripper's differs by a median of 2.0 mm)
    assert np.median(np.abs(r - r0)) > (2.0 if member == "default" else 1.5)


@pytest.mark.parametrize(("member", "max_mm"), [("default", 1.6), ("narrow", 1.6), ("wide", 2.7)])
def test_the_yaw_tables_show_the_grippers_threefold_symmetry(member, max_mm):
    """Turning gripper and block by 120° together changes nothing: r(ψ + 120°, θ + 30°) = r(ψ, θ).
    Each table against the one measured 30° of block yaw before it, rolled by 120° (24 entries):
    a median difference of at most one bisection step (0.16 mm default, 0.23 mm narrow, 0.19 mm
    wide) plus the rounding, at most ``max_mm`` (the sectors where the boundary is not a single
    radius: 1.56 mm default, 1.40 mm narrow, 2.62 mm wide)."""
    names = K.CAPTURE_YAW_MEMBER_NAMES[member]
    tables = {d: K.read_capture_table(name=n) for d, n in names.items()}
    src = tables[0.0].source
    step = (src.condition("hi_mm") - src.condition("lo_mm")) / 2 ** src.condition("trials_per_direction")
    for d, t in tables.items():
        later = tables[(d + 30.0) % 90.0].radius_mm
        diff = np.abs(later - np.roll(t.radius_mm, 24))
        assert np.median(diff) <= step + 0.01 and diff.max() < max_mm, (d, np.median(diff), diff.max())


def test_the_member_regeneration_commands_are_registered():
    from gmm_grasp.sim.measured.__main__ import BUILDERS

    assert set(BUILDERS) == set(measured.NAMES)
    assert "narrow" in BUILDERS["capture_radius_narrow"][0] and "wide" in BUILDERS["capture_radius_wide"][0]
    for member in ("narrow", "wide"):
        for yaw in (15, 30, 45, 60, 75):
            assert (
                f"{member} gripper, block yaw {yaw} deg" in BUILDERS[f"capture_radius_{member}_yaw{yaw}"][0]
            )
