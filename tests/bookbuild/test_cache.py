"""Tests for bookbuild.cache: which chapters read which, their order, and when one is stale."""

import json

import pytest

from bookbuild.cache import (
    DependencyError,
    Fingerprint,
    Manifest,
    chapter_reads,
    dependency_graph,
    execution_order,
)
from bookbuild.pipeline import NOTEBOOK_DIR, book_notebooks


def _nb(path, markdown="", metadata=None):
    nb = {
        "cells": [{"cell_type": "markdown", "id": "a", "metadata": {}, "source": markdown}],
        "metadata": metadata or {},
        "nbformat": 4,
        "nbformat_minor": 5,
    }
    path.write_text(json.dumps(nb), encoding="utf-8")
    return path


def test_the_books_chapters_read_what_they_glue():
    graph = dependency_graph(book_notebooks())
    assert graph["03_conditioning"] == ["01_data"]  # glues 01_data.ipynb::acceptance_mm
    assert graph["04_expansion"] == ["01_data", "05_simulation"]
    assert graph["01_data"] == [] and graph["02_em"] == []
    order = execution_order(list(graph), graph)
    assert order.index("05_simulation") < order.index("04_expansion")
    assert order.index("01_data") < order.index("03_conditioning")
    assert sorted(order) == sorted(graph)


def test_reads_are_discovered_from_glue_and_results_paths_and_declared_in_metadata(tmp_path):
    stems = ["a", "b", "c", "d"]
    nb = _nb(tmp_path / "d.ipynb", "{glue:text}`a.ipynb::x` and results/b.json and results/d.json")
    assert chapter_reads(nb, stems) == ["a", "b"]  # itself excluded
    nb = _nb(tmp_path / "d.ipynb", "", {"gmm_grasp": {"reads": ["c"]}})
    assert chapter_reads(nb, stems) == ["c"]
    nb = _nb(tmp_path / "d.ipynb", "", {"gmm_grasp": {"reads": ["zz"]}})
    with pytest.raises(DependencyError, match="d.ipynb: declares it reads unknown chapter"):
        chapter_reads(nb, stems)


def test_a_cycle_is_refused_naming_it():
    with pytest.raises(DependencyError, match="a -> b -> a"):
        execution_order(["a", "b"], {"a": ["b"], "b": ["a"]})


def test_order_keeps_reading_order_where_it_can():
    assert execution_order(["a", "b", "c", "d"], {"a": [], "b": ["d"], "c": [], "d": []}) == [
        "a",
        "d",
        "b",
        "c",
    ]


FP = Fingerprint("nb1", {"k": 10.0, "s": "x"}, "lib1", "lock1", "data1", {"01_data": "r1"})


@pytest.mark.parametrize(
    "changed, reason",
    [
        ({"notebook": "nb2"}, "its notebook changed"),
        ({"parameters": {"k": 5.0, "s": "x"}}, "parameters changed: k 10.0 → 5.0"),
        ({"parameters": {"k": 10.0, "s": "y"}}, 'parameters changed: s "x" → "y"'),
        ({"library": "lib2"}, "the library's source changed"),
        ({"lock": "lock2"}, "environment.lock changed"),
        ({"data": "data2"}, "its input data changed"),
        ({"reads": {"01_data": "r2"}}, "it reads 01_data, whose results changed"),
    ],
)
def test_each_input_change_is_a_named_reason(changed, reason):
    after = Fingerprint(**{**FP.to_json(), **changed})
    assert after.changes(FP) == [reason]
    assert FP.changes(FP) == []
    assert FP.changes(None) == ["never executed into this build"]


def test_the_manifest_remembers_and_notices_edited_outputs(tmp_path):
    nb, res = tmp_path / "c.ipynb", tmp_path / "c.json"
    nb.write_text("{}")
    res.write_text("{}")
    manifest = Manifest(tmp_path / "state" / "manifest.json")
    assert manifest.stale("c", FP, nb, res) == ["never executed into this build"]
    manifest.record("c", FP, nb, res, 1.5)
    again = Manifest(tmp_path / "state" / "manifest.json")  # read back from disk
    assert again.stale("c", FP, nb, res) == []
    assert again.chapters["c"].seconds == 1.5
    res.write_text('{"edited": 1}')
    assert again.stale("c", FP, nb, res) == [
        "its executed notebook or results file is missing or was modified"
    ]
    res.unlink()
    assert again.stale("c", FP, nb, res)


def test_an_unreadable_manifest_counts_as_empty(tmp_path):
    path = tmp_path / "manifest.json"
    path.write_text("{not json")
    assert Manifest(path).chapters == {}
    path.write_text(json.dumps({"version": 999, "chapters": {"x": 1}}))
    assert Manifest(path).chapters == {}


def test_every_stored_notebook_parses_for_dependencies():
    stems = [p.stem for p in NOTEBOOK_DIR.glob("*.ipynb")]
    for path in NOTEBOOK_DIR.glob("*.ipynb"):
        assert set(chapter_reads(path, stems)) <= set(stems)
