"""Tests for gmm_grasp.book.results: values are stored as JSON-ready numbers, atomically."""

import json

import numpy as np
import pytest

from gmm_grasp.book.results import Results, load_results, to_plain


def test_to_plain_converts_numpy_recursively():
    value = {"a": np.float64(1.5), "b": np.arange(3), "c": [np.int64(2), np.bool_(True)]}
    plain = to_plain(value)
    assert plain == {"a": 1.5, "b": [0, 1, 2], "c": [2, True]}
    assert type(plain["a"]) is float and type(plain["c"][0]) is int and type(plain["c"][1]) is bool
    json.dumps(plain)


@pytest.mark.parametrize("bad", [float("nan"), np.inf, [1.0, np.nan]])
def test_non_finite_values_are_refused(bad):
    with pytest.raises(ValueError, match="not finite"):
        to_plain(bad)


def test_record_writes_json_and_returns_value(tmp_path):
    res = Results("01_data", tmp_path / "results", glue=False)
    assert res.record("rms_px", np.float64(0.25)) == 0.25
    res.record("n", 12)
    data = json.loads((tmp_path / "results" / "01_data.json").read_text())
    assert data == {"notebook": "01_data", "results": {"n": 12, "rms_px": 0.25}}
    assert load_results(tmp_path / "results" / "01_data.json") == {"n": 12, "rms_px": 0.25}
    assert [p.name for p in (tmp_path / "results").iterdir()] == ["01_data.json"]  # no temp files left


def test_conflicting_rerecord_is_refused(tmp_path):
    res = Results("x", tmp_path, glue=False)
    res.record("k", 1.0)
    res.record("k", 1.0)  # same value: idempotent
    with pytest.raises(ValueError, match="recorded twice"):
        res.record("k", 2.0)


def test_failed_write_keeps_previous_file(tmp_path):
    res = Results("x", tmp_path, glue=False)
    res.record("good", 1)
    with pytest.raises(TypeError):
        res.record("bad", object())
    assert load_results(tmp_path / "x.json") == {"good": 1}


def test_glue_emits_a_plain_literal(tmp_path, monkeypatch):
    glued = {}
    import myst_nb

    monkeypatch.setattr(myst_nb, "glue", lambda key, value, display: glued.setdefault(key, value))
    res = Results("x", tmp_path)
    res.record("rate", np.float64(0.5))
    res.record("grid", np.array([1, 2]))
    assert glued == {"rate": 0.5, "grid": "[1, 2]"} and type(glued["rate"]) is float


def test_record_many_records_every_item(tmp_path):
    res = Results("x", tmp_path, glue=False)
    assert res.record_many({"a": 1, "b": np.float64(2.5)}) == {"a": 1, "b": 2.5}
    assert load_results(tmp_path / "x.json") == {"a": 1, "b": 2.5}
