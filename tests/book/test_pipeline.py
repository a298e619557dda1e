"""Tests for gmm_grasp.book.pipeline: the CLI checks parameters first and writes atomically."""

import json
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from gmm_grasp.book import pipeline
from gmm_grasp.book.pipeline import PipelineError, book_notebooks, main, resolve_notebook

CLI = [str(Path(sys.executable).with_name("gmm-grasp"))]


def _notebook(path: Path, body: str, params: str = "x: int = 1  # a number") -> Path:
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {
        "name": "gmm-grasp",
        "display_name": "Python (gmm-grasp)",
        "language": "python",
    }
    cell = nbformat.v4.new_code_cell(params)
    cell.metadata["tags"] = ["parameters"]
    nb.cells = [cell, nbformat.v4.new_code_cell(body)]
    nbformat.write(nb, path)
    return path


RECORD = (
    "from gmm_grasp.book.results import Results\n"
    "res = Results('{stem}', glue=False)\n"
    "res.record('x_squared', x * x)\n"
)


def test_resolve_notebook_by_stem_and_path():
    assert resolve_notebook("01_data") == pipeline.NOTEBOOK_DIR / "01_data.ipynb"
    assert resolve_notebook("notebooks/01_data.ipynb").name == "01_data.ipynb"
    with pytest.raises(PipelineError, match=r"no notebook 'nope' .*available: .*01_data"):
        resolve_notebook("nope")
    with pytest.raises(PipelineError, match="does not exist"):
        resolve_notebook("missing.ipynb")


def test_book_notebooks_follow_the_toc():
    notebooks = book_notebooks()
    assert notebooks and notebooks[0].name == "01_data.ipynb"
    assert all(nb.parent == pipeline.NOTEBOOK_DIR for nb in notebooks)


def test_run_executes_and_writes_notebook_and_results(tmp_path):
    nb = _notebook(tmp_path / "sq.ipynb", RECORD.format(stem="sq"))
    out = tmp_path / "out"
    assert main(["run", str(nb), "-p", "x", "7", "--output-dir", str(out)]) == 0
    assert json.loads((out / "results" / "sq.json").read_text())["results"] == {"x_squared": 49}
    executed = nbformat.read(out / "sq.ipynb", as_version=4)
    assert any("injected-parameters" in c.metadata.get("tags", []) for c in executed.cells)
    assert sorted(p.name for p in out.iterdir()) == ["results", "sq.ipynb"]  # no staging left


@pytest.mark.parametrize(
    "args, message",
    [
        (["-p", "y", "1"], "unknown parameter(s) y (known: x)"),
        (["-p", "x", "one"], "parameter 'x' (int): 'one' is not an integer"),
        (["-p", "x", "1", "-p", "x", "2"], "given twice"),
    ],
)
def test_bad_parameters_are_refused_before_anything_runs(tmp_path, capsys, args, message):
    nb = _notebook(tmp_path / "sq.ipynb", "raise SystemExit('must not run')")
    out = tmp_path / "out"
    assert main(["run", str(nb), *args, "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1  # one line
    assert not out.exists()


def test_failed_run_leaves_no_outputs(tmp_path, capsys):
    nb = _notebook(tmp_path / "bad.ipynb", RECORD.format(stem="bad") + "raise RuntimeError('boom')\n")
    out = tmp_path / "out"
    out.mkdir()
    assert main(["run", str(nb), "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad.ipynb failed in cell" in err and "RuntimeError: boom" in err
    assert list(out.iterdir()) == []


def test_notebook_without_results_is_a_failure(tmp_path):
    nb = _notebook(tmp_path / "quiet.ipynb", "y = x + 1")
    with pytest.raises(PipelineError, match="wrote no results/quiet.json"):
        pipeline.run_notebook(nb, {}, tmp_path / "out")
    assert list((tmp_path / "out").iterdir()) == []


def test_notebook_recording_under_another_stem_is_a_failure(tmp_path):
    nb = _notebook(tmp_path / "mine.ipynb", RECORD.format(stem="someone_else"))
    with pytest.raises(PipelineError, match="wrote no results/mine.json"):
        pipeline.run_notebook(nb, {}, tmp_path / "out")


def _toc(book: Path, stems: list[str]) -> Path:
    book.mkdir()
    chapters = "".join(f"  - file: chapters/{stem}\n" for stem in stems)
    (book / "_toc.yml").write_text(f"format: jb-book\nroot: intro\nchapters:\n{chapters}", encoding="utf-8")
    return book


def test_execute_book_gives_an_override_to_every_chapter_that_declares_it(tmp_path):
    """A book-wide parameter reaches each chapter declaring it; the others keep their defaults,
    and each chapter's results go to results/<its stem>.json."""
    src = tmp_path / "notebooks"
    src.mkdir()
    body = "from gmm_grasp.book.results import Results\nres = Results('{stem}', glue=False)\nres.record('x', x)\n"
    _notebook(src / "a.ipynb", body.format(stem="a"), params="x: int = 1  # shared")
    _notebook(
        src / "b.ipynb",
        body.format(stem="b") + "res.record('y', y)\n",
        params="x: int = 1  # shared\ny: int = 5  # b only",
    )
    _notebook(
        src / "c.ipynb",
        "from gmm_grasp.book.results import Results\nResults('c', glue=False).record('z', z)\n",
        params="z: int = 0  # c only",
    )
    book = _toc(tmp_path / "book", ["a", "b", "c"])
    results = tmp_path / "results"
    timing = pipeline.execute_book(
        {"x": "7", "y": "9"}, book_dir=book, results_dir=results, notebook_dir=src, log=lambda *a: None
    )
    assert list(timing) == ["a", "b", "c"]
    assert sorted(p.name for p in results.iterdir()) == ["a.json", "b.json", "c.json"]
    values = {stem: json.loads((results / f"{stem}.json").read_text()) for stem in "abc"}
    assert {stem: v["notebook"] for stem, v in values.items()} == {"a": "a", "b": "b", "c": "c"}
    assert values["a"]["results"] == {"x": 7}
    assert values["b"]["results"] == {"x": 7, "y": 9}
    assert values["c"]["results"] == {"z": 0}
    assert sorted(p.name for p in (book / "chapters").iterdir()) == ["a.ipynb", "b.ipynb", "c.ipynb"]
    assert not list(book.glob(".staging-*"))


def test_book_refuses_a_parameter_no_chapter_declares(capsys):
    assert main(["book", "-p", "no_such_parameter", "1"]) == 2
    assert "no chapter declares parameter(s) no_such_parameter" in capsys.readouterr().err


def test_params_lists_declarations(capsys):
    assert main(["params", "01_data"]) == 0
    out = capsys.readouterr().out
    assert "focal_length_mm: float = 8.0" in out


@pytest.mark.slow
def test_cli_runs_the_data_chapter(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [*CLI, "run", "01_data", "-p", "focal_length_mm", "12", "--output-dir", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr
    results = json.loads((out / "results" / "01_data.json").read_text())["results"]
    assert results["n_demonstrations"] == 12 and results["n_new_samples"] == 6
    assert results["focal_length_mm"] == 12.0  # the override reached the kernel
    # Table 1's demonstrations lie on a ~40 mm grid at one height; the camera explains them to
    # a fraction of a millimetre, whatever the assumed lens.
    assert 150 < results["flange_height_mean_mm"] < 230
    assert results["camera_rms_mm"] < 2.0
    assert len(results["table2_check_mm"]) == 6
