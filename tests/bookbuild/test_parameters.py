"""Tests for bookbuild.parameters: the parameters cell is parsed, typed and enforced."""

import json

import pytest

from bookbuild.parameters import (
    ParameterError,
    convert_overrides,
    notebook_parameters,
    parse_parameters_source,
)
from bookbuild.pipeline import NOTEBOOK_DIR

SOURCE = """\
seed: int = 0  # random seed
acceptance_mm: float = 10.0  # acceptance radius, mm
label: str = "x"  # a label
fit_focal: bool = False  # also fit the focal length
grid: list[float] = [1.0, 2.0]  # grid spacing
table1_path: str | None = None  # path to Table 1 (None: the shipped file)
"""


def test_parse_reads_types_defaults_and_docs():
    params = parse_parameters_source(SOURCE)
    assert list(params) == ["seed", "acceptance_mm", "label", "fit_focal", "grid", "table1_path"]
    assert params["acceptance_mm"].default == 10.0
    assert params["acceptance_mm"].doc == "acceptance radius, mm"
    assert params["grid"].base_type == "list"
    assert params["table1_path"].optional and params["table1_path"].base_type == "str"
    assert params["seed"].line == 1


@pytest.mark.parametrize(
    "name, text, expected",
    [
        ("seed", "7", 7),
        ("acceptance_mm", "2.5", 2.5),
        ("acceptance_mm", "3", 3.0),
        ("label", "hello world", "hello world"),
        ("fit_focal", "true", True),
        ("fit_focal", "0", False),
        ("grid", "[3, 4.5]", [3, 4.5]),
        ("table1_path", "None", None),
        ("table1_path", "data/x.csv", "data/x.csv"),
    ],
)
def test_convert_accepts_well_typed_values(name, text, expected):
    params = parse_parameters_source(SOURCE)
    value = params[name].convert(text)
    assert value == expected and type(value) is type(expected)


@pytest.mark.parametrize(
    "name, text, reason",
    [
        ("seed", "1.5", "not an integer"),
        ("seed", "abc", "not an integer"),
        ("acceptance_mm", "ten", "not a number"),
        ("fit_focal", "maybe", "not a boolean"),
        ("grid", "{'a': 1}", "not a list"),
        ("grid", "[1, ", "not a list"),
    ],
)
def test_convert_refuses_wrong_types(name, text, reason):
    params = parse_parameters_source(SOURCE)
    with pytest.raises(ParameterError, match=reason):
        params[name].convert(text)


def test_overrides_refuse_unknown_names_listing_known_ones():
    params = parse_parameters_source(SOURCE)
    with pytest.raises(ParameterError, match=r"nb\.ipynb: unknown parameter\(s\) sed \(known: .*seed"):
        convert_overrides(params, {"sed": "1"}, where="nb.ipynb")


def test_overrides_name_the_notebook_on_bad_value():
    params = parse_parameters_source(SOURCE)
    with pytest.raises(ParameterError, match=r"^nb\.ipynb: parameter 'seed'"):
        convert_overrides(params, {"seed": "x"}, where="nb.ipynb")


@pytest.mark.parametrize(
    "source, reason",
    [
        ("seed = 0  # no type\n", "expected 'name: type = value"),
        ("seed: int = 0\n", "has no '# description'"),
        ("seed: int = len('ab')  # call\n", "is not a literal"),
        ("seed: int = 0  # a\nseed: int = 1  # b\n", "declared twice"),
        ("seed: set = {1}  # s\n", "unsupported type"),
        ("seed: int = (  # broken\n", "not valid Python"),
    ],
)
def test_bad_declarations_are_refused(source, reason):
    with pytest.raises(ParameterError, match=reason):
        parse_parameters_source(source)


def _write_nb(path, cells):
    path.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))


def test_exactly_one_parameters_cell_is_required(tmp_path):
    nb = tmp_path / "nb.ipynb"
    cell = {
        "cell_type": "code",
        "metadata": {"tags": ["parameters"]},
        "source": "a: int = 1  # a",
        "outputs": [],
    }
    _write_nb(nb, [cell, cell])
    with pytest.raises(ParameterError, match="found 2"):
        notebook_parameters(nb)
    _write_nb(nb, [cell])
    assert notebook_parameters(nb)["a"].default == 1


@pytest.mark.parametrize("notebook", sorted(NOTEBOOK_DIR.glob("*.ipynb")), ids=lambda p: p.stem)
def test_every_chapter_declares_typed_documented_parameters(notebook):
    params = notebook_parameters(notebook)
    assert params, f"{notebook.name} declares no parameters"
    for p in params.values():
        # the default itself must pass the declared type
        if p.default is not None:
            assert p.convert(json.dumps(p.default) if p.base_type != "str" else p.default) == p.default


def test_a_declaration_wrapped_by_the_formatter_keeps_its_description():
    wrapped = "offsets: list[float] = [\n    0.0,\n    5.0,\n]  # offsets, mm\nnoise: float = (\n    0.0  # noise std\n)\n"
    params = parse_parameters_source(wrapped)
    assert params["offsets"].default == [0.0, 5.0] and params["offsets"].doc == "offsets, mm"
    assert params["noise"].doc == "noise std" and params["noise"].line == 5


def test_every_parameters_cell_is_stable_under_the_formatter():
    """ruff format must leave each declaration on its one line (docs within the line length)."""
    import subprocess
    import sys
    from pathlib import Path

    from bookbuild.parameters import parameters_cell

    ruff = Path(sys.executable).with_name("ruff")
    for path in sorted(NOTEBOOK_DIR.glob("*.ipynb")):
        _, source = parameters_cell(json.loads(path.read_text(encoding="utf-8")), where=str(path))
        out = subprocess.run(
            [str(ruff), "format", "-"],
            input=source,
            capture_output=True,
            text=True,
            check=True,
            cwd=NOTEBOOK_DIR.parent,
        )
        assert out.stdout.rstrip("\n") == source.rstrip("\n"), (
            f"{path.name}: the formatter rewraps its parameters"
        )
