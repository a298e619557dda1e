"""Tests for bookbuild.reproducible: two builds with the same parameters give the same bytes.

A tiny notebook is executed twice by papermill in the project's kernel, set up as the pipeline sets
up every kernel it starts (``bookbuild.kernel.kernel_arguments``; the notebook imports nothing of
the project): the raw executed notebooks differ (timing metadata), the normalised ones are equal,
including a pandas Styler table, a figure and the import of pybullet. The slow test builds the whole book a second time and compares it with
the session's build."""

from __future__ import annotations

import copy
import io
import json
import os
import re
import shutil
import sys
from pathlib import Path

import matplotlib
import nbformat
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from bookbuild.kernel import kernel_arguments
from bookbuild.pages import REPRODUCING_PAGE
from bookbuild.pipeline import BOOK_DIR, KERNEL_NAME, book_notebooks, build_book
from bookbuild.reproducible import (
    INJECTED_CELL_ID,
    configure_kernel,
    figure_bytes,
    import_quietly,
    normalise_notebook,
    notebook_differences,
    save_figure,
    styler_html,
)

BODY = """\
%matplotlib inline
import pandas as pd
from IPython.display import display
from matplotlib.figure import Figure

table = pd.DataFrame({"a": [x, 2.5], "b": [0.125, -0.25]}, index=["r0", "r1"])
display(table.style.format("{:+.3f}").background_gradient(cmap="RdBu", vmin=-3, vmax=3))
fig = Figure(figsize=(3, 2))
fig.subplots().plot([0, 1, 2], [x, 2, 1])
display(fig)
print("x =", x)
"""
# pybullet's C code prints a banner to file descriptor 2 on import; the kernel captures that
# descriptor (outside pytest), as the marker written next shows
PYBULLET = """\
import os
import sys
import time

import pybullet  # noqa: F401

written = os.write(2, b"fd 2 reaches the notebook\\n")
time.sleep(0.5)  # ipykernel reads fd 2 in a thread: bytes it has not read when the cell ends are lost
sys.stderr.flush()
"""


def _notebook(path: Path) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": KERNEL_NAME,
        "display_name": "Python (gmm-grasp)",
        "language": "python",
    }
    params = nbformat.v4.new_code_cell("x: int = 1  # a number")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [nbformat.v4.new_markdown_cell("# tiny"), params]
    nb.cells += [nbformat.v4.new_code_cell(BODY), nbformat.v4.new_code_cell(PYBULLET)]
    nbformat.write(nb, path)
    return path


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """The tiny notebook executed twice by papermill (x = 3 injected), as ``gmm-grasp`` runs it: the
    kernel captures file descriptors 1 and 2 only without pytest's PYTEST_CURRENT_TEST."""
    import papermill as pm

    root = tmp_path_factory.mktemp("tiny")
    source = _notebook(root / "tiny.ipynb")
    runs = []
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("PYTEST_CURRENT_TEST", raising=False)
        for name in ("a", "b"):
            runs.append(_papermill(pm, source, root / name))
    return runs


def _papermill(pm, source: Path, where: Path):
    where.mkdir()
    target = where / source.name
    pm.execute_notebook(
        str(source),
        str(target),
        parameters={"x": 3},
        kernel_name=KERNEL_NAME,
        cwd=str(where),
        progress_bar=False,
        extra_arguments=kernel_arguments(),
    )
    return nbformat.read(target, as_version=4)  # multi-line strings joined


def _outputs(nb: dict) -> list[dict]:
    return [o for c in nb["cells"] if c["cell_type"] == "code" for o in c.get("outputs", [])]


def _mime(nb: dict, mime: str) -> list:
    return [o["data"][mime] for o in _outputs(nb) if mime in o.get("data", {})]


# ----------------------------------------------------------------------------- normalise_notebook


@pytest.mark.slow
def test_two_runs_differ_before_and_agree_after_normalising(executed):
    a, b = executed
    raw = notebook_differences(a, b)
    assert any("notebook metadata 'papermill'" in line for line in raw), raw
    assert any("metadata" in line and line.startswith("cell") for line in raw), raw
    assert notebook_differences(normalise_notebook(a), normalise_notebook(b)) == []
    # what the pipeline writes is then the same file
    dump = [json.dumps(normalise_notebook(nb), sort_keys=True, indent=1, ensure_ascii=False) for nb in (a, b)]
    assert dump[0] == dump[1]


def test_normalise_removes_the_timing_and_keeps_what_a_reader_needs(executed):
    a = executed[0]
    before = copy.deepcopy(a)
    n = normalise_notebook(a)
    assert a == before  # pure: the input is not modified
    pm = n["metadata"]["papermill"]
    assert not {"start_time", "end_time", "duration"} & set(pm)
    assert pm["parameters"] == {"x": 3} and pm["input_path"] == pm["output_path"] == "tiny.ipynb"
    assert pm["version"] == a["metadata"]["papermill"]["version"]
    assert n["metadata"]["kernelspec"] == a["metadata"]["kernelspec"]
    assert len(n["cells"]) == len(a["cells"]) == 5  # markdown, parameters, injected, body, pybullet
    for cell, original in zip(n["cells"], a["cells"]):
        assert "execution" not in cell["metadata"]
        assert set(cell["metadata"]["papermill"]) == {"exception", "status"}
        assert cell["metadata"]["papermill"]["status"] == "completed"
        assert cell["metadata"].get("tags") == original["metadata"].get("tags")
        assert (cell["source"], cell.get("outputs")) == (original["source"], original.get("outputs"))
        assert cell.get("execution_count") == original.get("execution_count")
    injected = n["cells"][2]
    assert (
        injected["metadata"]["tags"] == ["injected-parameters"]
        and injected["source"] == "# Parameters\nx = 3\n"
    )
    assert injected["id"] == INJECTED_CELL_ID != a["cells"][2]["id"]  # papermill's id is random
    assert [c["id"] for c in n["cells"][:2] + n["cells"][3:]] == [
        c["id"] for c in a["cells"][:2] + a["cells"][3:]
    ]
    nbformat.validate(nbformat.from_dict(n))
    assert normalise_notebook(n) == n  # idempotent


def test_normalise_keeps_a_notebook_node_and_a_unique_injected_id():
    nb = nbformat.v4.new_notebook()
    taken = nbformat.v4.new_code_cell("y = 1", id=INJECTED_CELL_ID)
    injected = nbformat.v4.new_code_cell("x = 2")
    injected.metadata["tags"] = ["injected-parameters"]
    nb.cells = [taken, injected]
    n = normalise_notebook(nb)
    assert isinstance(n, nbformat.NotebookNode)
    assert [c.id for c in n.cells] == [INJECTED_CELL_ID, f"{INJECTED_CELL_ID}-2"]
    nbformat.validate(n)


@pytest.mark.parametrize("bad", [None, [], {"metadata": {}}, {"cells": "no"}])
def test_normalise_refuses_what_is_not_a_notebook(bad):
    with pytest.raises(TypeError, match="notebook mapping with a 'cells' list"):
        normalise_notebook(bad)


def test_notebook_differences_name_the_cell_output_and_bytes(executed):
    a = normalise_notebook(executed[0])
    b = copy.deepcopy(a)
    body = b["cells"][3]
    styler = next(i for i, o in enumerate(body["outputs"]) if "text/html" in o.get("data", {}))
    html = body["outputs"][styler]["data"]["text/html"]
    body["outputs"][styler]["data"]["text/html"] = html.replace("#T_", "#T_x", 1)
    (line,) = notebook_differences(a, b)
    at = html.index("#T_") + 3
    assert line.startswith(
        f"cell 3 (id {a['cells'][3]['id']!r}) output {styler} text/html: "
        f"first difference at {at} of {len(html)}/{len(html) + 1}: "
    )
    changed = b["cells"][3]["outputs"][styler]["data"]["text/html"]
    lo = max(0, at - 40)
    assert line.endswith(f"{html[lo : at + 40]!r} vs {changed[lo : at + 40]!r}")


# ----------------------------------------------------------------------------- inside the kernel


def test_the_kernel_renders_styler_tables_with_content_ids_and_no_addresses(executed):
    a, b = executed
    (html,) = _mime(a, "text/html")
    assert _mime(b, "text/html") == [html]
    (uuid,) = set(re.findall(r'<table id="T_([0-9a-f]+)"', html))
    assert len(uuid) == 10 and html.count(f"#T_{uuid}_row") == 4  # the CSS of each coloured cell
    # ... the id pandas would have given the same table with our rendering
    table = pd.DataFrame({"a": [3, 2.5], "b": [0.125, -0.25]}, index=["r0", "r1"])
    assert (
        styler_html(table.style.format("{:+.3f}").background_gradient(cmap="RdBu", vmin=-3, vmax=3)) == html
    )
    for text in _mime(a, "text/plain"):
        assert not re.search(r"0x[0-9a-f]{6,}", text), text
    assert any("+3.000" in text and "r1" in text for text in _mime(a, "text/plain"))  # Styler.to_string


def test_the_kernel_renders_the_same_figure_bytes(executed):
    a, b = executed
    (png,) = _mime(a, "image/png")
    assert len(png) > 1000 and _mime(b, "image/png") == [png]


def test_the_kernel_imports_pybullet_without_its_banner(executed):
    for nb in executed:
        (stream,) = nb["cells"][4]["outputs"]
        assert (stream["name"], stream["text"]) == ("stderr", "fd 2 reaches the notebook\n")  # captured ...
        assert not any("pybullet build time" in json.dumps(o) for o in _outputs(nb))  # ... yet no banner


def test_import_quietly_silences_file_descriptor_2_during_the_import_only(tmp_path, monkeypatch, capfd):
    (tmp_path / "loud_module_for_test.py").write_text("import os\nos.write(2, b'BANNER\\n')\n")
    (tmp_path / "broken_module_for_test.py").write_text("import os\nos.write(2, b'BANNER\\n')\n1 / 0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in ("loud_module_for_test", "broken_module_for_test"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    import_quietly("loud_module_for_test")
    assert "loud_module_for_test" in sys.modules
    with pytest.raises(ZeroDivisionError):  # a failing import is not hidden
        import_quietly("broken_module_for_test")
    import_quietly("no_such_module_for_test")  # not installed: nothing to do
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"  # the banners are gone, fd 2 works again


def test_configure_kernel_does_nothing_outside_ipython():
    salt = matplotlib.rcParams["svg.hashsalt"]
    assert configure_kernel() is False
    assert matplotlib.rcParams["svg.hashsalt"] == salt


# ----------------------------------------------------------------------------- tables and figures


def _deviation_styler():
    values = np.linspace(-0.003, 0.003, 12 * 6).reshape(12, 6)
    table = pd.DataFrame(values, columns=[f"q{j}" for j in range(1, 7)])
    table.index.name = "sample"
    return table.style.format("{:+.4f}").background_gradient(cmap="RdBu", vmin=-0.003, vmax=0.003)


def test_a_styler_table_renders_the_same_html_twice():
    first, second = _deviation_styler(), _deviation_styler()
    assert first.uuid != second.uuid  # pandas draws a random uuid for every Styler ...
    html = styler_html(first)
    assert styler_html(second) == html == styler_html(first)  # ... which styler_html replaces
    uuid = first.uuid
    assert second.uuid == uuid and f'<table id="T_{uuid}">' in html
    ids = re.findall(r'id="(T_[^"]+)"', html)
    assert len(ids) == len(set(ids)) > 6 * 6  # unique within the table
    assert all(i.startswith(f"T_{uuid}") for i in ids)
    other = styler_html(pd.DataFrame({"a": [1.0]}).style.format("{:.1f}"))
    assert f"T_{uuid}" not in other  # another table gets other ids


def test_styler_html_respects_pandas_repr_option():
    with pd.option_context("styler.render.repr", "latex"):
        assert styler_html(_deviation_styler()) is None


@pytest.fixture(scope="module")
def figure():
    def make():
        """Six panels of lines, markers and text: a figure of the book's kind and size."""
        fig = Figure(figsize=(10, 6))
        x = np.linspace(0.0, 1.0, 12)
        for j, ax in enumerate(fig.subplots(2, 3).ravel()):
            ax.plot(x, np.sin(x * (j + 1)), "o-", label=f"q{j + 1}")
            ax.set(title=f"joint {j + 1}", xlabel="sample", ylabel="angle (rad)")
            ax.legend()
        return fig

    return make


@pytest.mark.parametrize("fmt", ["png", "svg", "pdf"])
def test_a_figure_saved_twice_gives_identical_bytes(figure, fmt, tmp_path):
    data = figure_bytes(figure(), fmt)
    assert len(data) > 10_000
    assert figure_bytes(figure(), fmt) == data  # a fresh figure
    path = save_figure(figure(), tmp_path / f"figure.{fmt}")
    assert path.read_bytes() == data
    assert b"Matplotlib v" not in data  # no version string: the bytes depend on the drawing only
    if fmt == "svg":
        assert b"<dc:date>" not in data
    if fmt == "pdf":
        assert b"/CreationDate" not in data


def test_without_the_fixes_an_svg_differs_between_saves(figure):
    """What save_figure removes: Matplotlib's SVG ids are random without svg.hashsalt."""
    fig = figure()
    with matplotlib.rc_context({"svg.hashsalt": None}):
        saves = []
        for _ in range(2):
            buffer = io.BytesIO()
            fig.savefig(buffer, format="svg")
            saves.append(buffer.getvalue())
    assert saves[0] != saves[1]


def test_save_figure_refuses_other_formats_and_unnamed_targets(tmp_path):
    fig = Figure()
    fig.subplots().plot([0, 1])
    with pytest.raises(ValueError, match="format 'jpg' is not one of png, svg, pdf"):
        save_figure(fig, tmp_path / "a.jpg")
    with pytest.raises(ValueError, match="give fmt="):
        save_figure(fig, io.BytesIO())


def test_save_figure_keeps_the_caller_metadata():
    fig = Figure()
    fig.subplots().plot(np.arange(3))
    data = figure_bytes(fig, "png", metadata={"Title": "fig"})
    assert b"Title" in data and b"Software" not in data


# ----------------------------------------------------------------------------- the whole book


def _byte_difference(x: bytes, y: bytes) -> str:
    i = next((k for k, (p, q) in enumerate(zip(x, y)) if p != q), min(len(x), len(y)))
    lo = max(0, i - 40)
    return f"first difference at byte {i} of {len(x)}/{len(y)}: {x[lo : i + 40]!r} vs {y[lo : i + 40]!r}"


def _compare_files(
    first: Path, second: Path, pattern: str, describe=None, mask=lambda data: data
) -> tuple[int, list[str]]:
    """Compare the files matching ``pattern`` under two folders byte for byte (after ``mask``); return
    how many there are and one line per difference (``describe(a, b)`` explains a differing pair)."""
    names = sorted(p.relative_to(first).as_posix() for p in first.glob(pattern))
    others = sorted(p.relative_to(second).as_posix() for p in second.glob(pattern))
    problems = [f"{pattern}: {sorted(set(names) ^ set(others))} in one build only"] if names != others else []
    for name in sorted(set(names) & set(others)):
        x, y = mask((first / name).read_bytes()), mask((second / name).read_bytes())
        if x != y:
            details = describe(x, y) if describe is not None else []
            problems += [f"{name}: {line}" for line in details or [_byte_difference(x, y)]]
    return len(names), problems


def _notebook_details(x: bytes, y: bytes) -> list[str]:
    a, b = json.loads(x), json.loads(y)
    return notebook_differences(normalise_notebook(a), normalise_notebook(b)) or notebook_differences(a, b)


def _without_provenance(data: bytes) -> bytes:
    return re.sub(rb'"provenance": \{[^{}]*\}', b'"provenance": {...}', data)


@pytest.mark.slow
@pytest.mark.reproducible
def test_two_builds_of_the_book_give_identical_files(built_book, book_test_parameters, tmp_path, monkeypatch):
    """A second build of the book (the shared build's parameters, into a copy) gives byte-identical results
    JSONs, executed notebooks (the pipeline normalises them), figure files and HTML pages (but the
    "Reproducing this book" page, which has the build's timings); a failure lists every difference:
    file, chapter cell and output, MIME type, first differing bytes.

    The session's build runs as the tests run it, this one as ``gmm-grasp book`` does: without
    PYTEST_CURRENT_TEST, so its kernels capture file descriptors 1 and 2 (C libraries' output).
    The results record the git commit and the lock's hash (``provenance``): when the commit changed
    during the builds (someone committed to this working tree meanwhile), the provenance is left out
    of the comparison; CI's clone cannot change."""
    monkeypatch.delenv("PYTEST_CURRENT_TEST", raising=False)
    html, results, _ = built_book
    book = html.parent.parent
    copy_dir = tmp_path / "book"
    shutil.copytree(BOOK_DIR, copy_dir, ignore=shutil.ignore_patterns("_build", "chapters", ".staging-*"))
    build_book(
        params_file=book_test_parameters,
        book_dir=copy_dir,
        results_dir=tmp_path / "results",
        jobs=os.cpu_count() or 1,
        log=lambda *a: None,
    )
    commits = {
        json.loads(path.read_text(encoding="utf-8")).get("provenance", {}).get("git_commit")
        for folder in (results, tmp_path / "results")
        for path in folder.glob("*.json")
    }
    mask = _without_provenance if len(commits) > 1 else (lambda data: data)
    n_results, problems = _compare_files(results, tmp_path / "results", "*.json", mask=mask)
    n_notebooks, more = _compare_files(book / "chapters", copy_dir / "chapters", "*.ipynb", _notebook_details)
    problems += more
    n_images, more = _compare_files(html / "_images", copy_dir / "_build" / "html" / "_images", "*")
    problems += more
    # the tables chapters save beside their results (chapter 8's sweep), byte for byte
    n_tables, more = _compare_files(results, tmp_path / "results", "*.csv")
    problems += more
    # every page but the reproducing page, which lists this build's timings
    n_pages, more = _compare_files(html, copy_dir / "_build" / "html", "**/*.html")
    problems += [line for line in more if not line.startswith(f"{Path(REPRODUCING_PAGE).stem}.html:")]
    assert problems == [], "\n".join(problems)
    chapters = len(book_notebooks(copy_dir))
    assert n_results == n_notebooks == chapters and n_tables >= 1 and n_images >= 30 and n_pages > chapters
