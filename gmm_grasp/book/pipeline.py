"""Execute the chapter notebooks with papermill and build the book: the ``gmm-grasp`` CLI.

::

    gmm-grasp run NOTEBOOK [-p NAME VALUE]... [--output-dir DIR]
    gmm-grasp book [-p NAME VALUE]...
    gmm-grasp params NOTEBOOK

``run`` executes one notebook (a path such as ``notebooks/01_data.ipynb`` or a stem such as
``01_data``) and writes ``DIR/<stem>.ipynb`` and ``DIR/results/<stem>.json``. ``book`` executes
every notebook named in ``book/_toc.yml``, in order, into ``book/chapters/`` and ``results/``,
then builds the HTML with Jupyter Book, which does not execute anything again (papermill is the
only executor). Parameter names and values are checked against each notebook's declared
``parameters`` cell before any kernel starts. Everything is first written to a staging folder and
moved into place only when the whole step succeeded, so a failed run leaves nothing half-written.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gmm_grasp.book.parameters import ParameterError, convert_overrides, notebook_parameters

REPO_ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK_DIR = REPO_ROOT / "notebooks"
BOOK_DIR = REPO_ROOT / "book"
RESULTS_DIR = REPO_ROOT / "results"
#: The Jupyter kernel the Makefile registers inside .venv, so papermill always runs the
#: notebooks with the project's interpreter, never a user-level "python3" kernel.
KERNEL_NAME = "gmm-grasp"


class PipelineError(RuntimeError):
    """A notebook run or the book build failed; the message says which step and why."""


def resolve_notebook(name: str | Path, notebook_dir: Path = NOTEBOOK_DIR) -> Path:
    """Find a notebook from a path (``notebooks/01_data.ipynb``) or a stem (``01_data``)."""
    candidate = Path(name)
    if candidate.suffix == ".ipynb":
        if candidate.is_file():
            return candidate.resolve()
        raise PipelineError(f"notebook {str(name)!r} does not exist")
    stem_path = notebook_dir / f"{candidate.name}.ipynb"
    if stem_path.is_file():
        return stem_path
    available = ", ".join(sorted(p.stem for p in notebook_dir.glob("*.ipynb"))) or "none"
    raise PipelineError(f"no notebook {str(name)!r} in {notebook_dir} (available: {available})")


def kernel_name() -> str:
    """The project's kernel, refusing to fall back silently to some other interpreter."""
    from jupyter_client.kernelspec import KernelSpecManager

    if KERNEL_NAME not in KernelSpecManager().find_kernel_specs():
        raise PipelineError(
            f"Jupyter kernel {KERNEL_NAME!r} is not registered; run 'make install' "
            f"(or: {sys.executable} -m ipykernel install --sys-prefix --name {KERNEL_NAME})"
        )
    return KERNEL_NAME


def _execute(notebook: Path, parameters: dict[str, Any], staging: Path) -> None:
    """Run ``notebook`` with papermill inside ``staging`` (its working directory)."""
    import papermill as pm

    target = staging / notebook.name
    try:
        pm.execute_notebook(
            str(notebook),
            str(target),
            parameters=parameters,
            kernel_name=kernel_name(),
            cwd=str(staging),
            progress_bar=False,
            log_output=False,
            report_mode=False,
        )
    except pm.PapermillExecutionError as exc:
        raise PipelineError(
            f"{notebook.name} failed in cell {exc.exec_count}: {exc.ename}: {exc.evalue}"
        ) from None
    results = staging / "results" / f"{notebook.stem}.json"
    if not results.is_file():
        raise PipelineError(f"{notebook.name} ran but wrote no results/{notebook.stem}.json")


def _staging_dir(near: Path) -> Path:
    near.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=".staging-", dir=near))


def run_notebook(
    notebook: str | Path, overrides: dict[str, str] | None = None, output_dir: str | Path = "output"
) -> tuple[Path, Path]:
    """Execute one notebook; return the paths of the executed notebook and its results JSON.

    ``overrides`` maps parameter names to their command-line text; they are checked and
    converted against the notebook's declarations before anything runs.
    """
    path = resolve_notebook(notebook)
    params = convert_overrides(notebook_parameters(path), overrides or {}, where=path.name)
    output_dir = Path(output_dir).resolve()
    staging = _staging_dir(output_dir)
    try:
        _execute(path, params, staging)
        (output_dir / "results").mkdir(exist_ok=True)
        out_nb = output_dir / path.name
        out_json = output_dir / "results" / f"{path.stem}.json"
        os.replace(staging / "results" / f"{path.stem}.json", out_json)
        os.replace(staging / path.name, out_nb)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return out_nb, out_json


def book_notebooks(book_dir: Path = BOOK_DIR, notebook_dir: Path = NOTEBOOK_DIR) -> list[Path]:
    """The source notebooks of the table of contents, in reading order.

    A TOC entry ``chapters/<stem>`` is the executed copy of ``notebooks/<stem>.ipynb``.
    """
    import yaml

    toc = yaml.safe_load((book_dir / "_toc.yml").read_text(encoding="utf-8"))
    files: list[str] = []

    def walk(node: Any) -> None:
        if isinstance(node, dict):
            if "file" in node:
                files.append(node["file"])
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(toc.get("parts", toc.get("chapters", [])))
    notebooks = []
    for entry in files:
        entry_path = Path(entry)
        if entry_path.parts[:1] == ("chapters",):
            source = notebook_dir / f"{entry_path.stem}.ipynb"
            if not source.is_file():
                raise PipelineError(f"_toc.yml lists {entry!r} but {source} does not exist")
            notebooks.append(source)
    return notebooks


@dataclass
class BookTiming:
    """Seconds spent per notebook and on the Sphinx build."""

    notebooks: dict[str, float]
    build: float


def _book_parameters(notebooks: list[Path], overrides: dict[str, str]) -> dict[Path, dict[str, Any]]:
    """Per-notebook converted overrides; a name no chapter declares is refused."""
    declared = {nb: notebook_parameters(nb) for nb in notebooks}
    unknown = sorted(set(overrides) - set().union(*[set(d) for d in declared.values()]))
    if unknown:
        raise ParameterError(f"no chapter declares parameter(s) {', '.join(unknown)}")
    return {
        nb: convert_overrides(decl, {k: v for k, v in overrides.items() if k in decl}, where=nb.name)
        for nb, decl in declared.items()
    }


def _replace_dir(new: Path, old: Path) -> None:
    """Swap directory ``new`` into place at ``old`` (same filesystem)."""
    trash = old.with_name(f".old-{old.name}-{os.getpid()}")
    if old.exists():
        os.replace(old, trash)
    os.replace(new, old)
    shutil.rmtree(trash, ignore_errors=True)


def execute_book(
    overrides: dict[str, str] | None = None,
    *,
    book_dir: Path = BOOK_DIR,
    results_dir: Path = RESULTS_DIR,
    notebook_dir: Path = NOTEBOOK_DIR,
    log=print,
) -> dict[str, float]:
    """Execute every TOC notebook with papermill; return the seconds each took, by stem.

    A book-wide override reaches every chapter that declares the parameter (a name no chapter
    declares is refused). Executed notebooks go to ``<book_dir>/chapters/`` and their results
    JSONs to ``results_dir``; both are replaced only after every notebook succeeded. A TOC
    entry ``chapters/<stem>`` is executed from ``<notebook_dir>/<stem>.ipynb``.
    """
    book_dir = Path(book_dir).resolve()
    results_dir = Path(results_dir).resolve()
    notebooks = book_notebooks(book_dir, notebook_dir)
    params = _book_parameters(notebooks, overrides or {})
    staging = _staging_dir(book_dir)
    timing: dict[str, float] = {}
    try:
        for nb in notebooks:
            start = time.perf_counter()
            log(f"executing {nb.name} ...")
            _execute(nb, params[nb], staging)
            timing[nb.stem] = time.perf_counter() - start
            log(f"  {nb.name}: {timing[nb.stem]:.1f} s")
        chapters = staging / "chapters"
        chapters.mkdir()
        for nb in notebooks:
            os.replace(staging / nb.name, chapters / nb.name)
        _replace_dir(chapters, book_dir / "chapters")
        results_dir.mkdir(parents=True, exist_ok=True)
        for json_file in (staging / "results").glob("*.json"):
            os.replace(json_file, results_dir / json_file.name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return timing


def build_book(
    overrides: dict[str, str] | None = None,
    *,
    book_dir: Path = BOOK_DIR,
    results_dir: Path = RESULTS_DIR,
    log=print,
) -> BookTiming:
    """Execute every TOC notebook (:func:`execute_book`), then build ``<book_dir>/_build/html``
    with Jupyter Book, which executes nothing again."""
    book_dir = Path(book_dir).resolve()
    timing = execute_book(overrides, book_dir=book_dir, results_dir=results_dir, log=log)
    start = time.perf_counter()
    log("building the HTML with Jupyter Book ...")
    _sphinx_build(book_dir)
    build = time.perf_counter() - start
    log(f"  build: {build:.1f} s -> {book_dir / '_build' / 'html' / 'index.html'}")
    return BookTiming(timing, build)


def _sphinx_build(book_dir: Path) -> None:
    """Run ``jupyter-book build`` into a staging folder; swap the HTML in on success."""
    jb = Path(sys.executable).with_name("jupyter-book")
    staging = _staging_dir(book_dir)
    try:
        cmd = [
            str(jb),
            "build",
            str(book_dir),
            "--builder",
            "html",
            "--path-output",
            str(staging),
            "-W",
            "--keep-going",
            "--all",
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT)
        if proc.returncode != 0:
            tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-40:])
            raise PipelineError(f"jupyter-book build failed (exit {proc.returncode}):\n{tail}")
        (book_dir / "_build").mkdir(exist_ok=True)
        _replace_dir(staging / "_build" / "html", book_dir / "_build" / "html")
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def _parse_overrides(pairs: Sequence[Sequence[str]] | None) -> dict[str, str]:
    overrides: dict[str, str] = {}
    for name, value in pairs or []:
        if name in overrides:
            raise ParameterError(f"parameter {name!r} given twice")
        overrides[name] = value
    return overrides


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="gmm-grasp", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    param_help = "override a parameter of the notebook's 'parameters' cell (repeatable)"

    run_p = sub.add_parser("run", help="execute one notebook with papermill")
    run_p.add_argument("notebook", help="path (notebooks/01_data.ipynb) or stem (01_data)")
    run_p.add_argument(
        "-p", "--parameter", nargs=2, action="append", metavar=("NAME", "VALUE"), help=param_help
    )
    run_p.add_argument(
        "--output-dir", default="output", help="where <stem>.ipynb and results/ go (default: output)"
    )

    book_p = sub.add_parser("book", help="execute every chapter and build the HTML book")
    book_p.add_argument(
        "-p", "--parameter", nargs=2, action="append", metavar=("NAME", "VALUE"), help=param_help
    )

    params_p = sub.add_parser("params", help="list a notebook's parameters")
    params_p.add_argument("notebook")

    args = parser.parse_args(argv)
    try:
        if args.command == "run":
            nb, js = run_notebook(args.notebook, _parse_overrides(args.parameter), args.output_dir)
            print(f"wrote {nb}\nwrote {js}")
        elif args.command == "book":
            timing = build_book(_parse_overrides(args.parameter))
            total = sum(timing.notebooks.values()) + timing.build
            print(f"book built in {total:.1f} s")
        else:
            for p in notebook_parameters(resolve_notebook(args.notebook)).values():
                print(f"{p.name}: {p.annotation} = {p.default!r}  # {p.doc}")
    except (ParameterError, PipelineError) as exc:
        print(f"gmm-grasp: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
