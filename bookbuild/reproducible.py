"""Byte-for-byte reproducible builds: the same parameters give the same files.

Two builds of the book with the same parameters must give byte-identical results JSONs, figures
and executed notebooks, so that a diff between two builds shows what changed in the science and
nothing else. Executing the book twice and comparing cell by cell found these sources of
difference; each is removed where it arises:

* **papermill's timing metadata** -- ``start_time``, ``end_time`` and ``duration`` of the
  notebook and of every cell, the absolute ``input_path`` / ``output_path`` (the latter a random
  staging folder) -- and nbclient's ``execution`` timestamps in every cell's metadata:
  :func:`normalise_notebook`, which the pipeline applies to every executed notebook.
* **papermill's injected-parameters cell** gets a random cell id (``nbformat`` draws one for every
  new cell): :func:`normalise_notebook` names it ``injected-parameters``.
* **pandas Styler tables** draw a random ``uuid`` for their HTML ids (``#T_6dcc5_row0_col0``) and
  have no ``text/plain`` repr but the object's address (``<... Styler at 0x7f...>``):
  :func:`configure_kernel` makes the kernel's display formatters render a Styler with an id derived
  from the table's content (:func:`styler_html`) and as text with ``Styler.to_string``.
* **meshcat scene objects** (chapter 5's 3-D view) carry ``uuid.uuid1()`` ids (time and MAC
  address): the project's 3-D view module gives every object, geometry and material an id derived
  from its scene path.
* **pybullet's import banner** (``pybullet build time: <date>``, written by its C code to file
  descriptor 2) became a stderr output of the cell that first imported pybullet -- but only when the
  kernel captures file descriptors, which ipykernel does except under pytest: a book built by
  ``gmm-grasp book`` differed from one built by the tests. :func:`configure_kernel` imports pybullet
  with :func:`import_quietly`.
* **Matplotlib's SVG ids** are random unless ``svg.hashsalt`` is set, and SVG/PDF files carry the
  date of saving: :func:`configure_figures` sets the salt in the book's kernel, and
  :func:`save_figure` / :func:`figure_bytes` write files without dates or version strings.

What was checked and found deterministic: the results JSONs (written with sorted keys), the
inline PNG figures (Matplotlib's Agg PNG holds no timestamp, only the Matplotlib version), every
other text output, the cell ids of the source notebooks, and the floating-point results: two
builds agree to the last bit, and so did a build with one BLAS thread (``OPENBLAS_NUM_THREADS=1``)
and one with two (OpenBLAS 0.3.31, Haswell kernels; another CPU may select other BLAS kernels).

The kernel side needs no notebook change and happens on no import: the executor runs
:func:`configure_kernel` in every kernel it starts (:mod:`bookbuild.kernel`); outside IPython it
does nothing.
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import importlib.util
import io
import json
import os
import sys
from collections.abc import Mapping
from pathlib import Path, PurePath
from typing import IO, Any

from bookbuild.config import CONFIG

#: papermill's per-notebook and per-cell timing keys (``metadata.papermill``).
PAPERMILL_TIMING_KEYS = ("start_time", "end_time", "duration")
#: papermill's per-notebook keys that hold absolute paths (kept as file names only).
PAPERMILL_PATH_KEYS = ("input_path", "output_path")
#: The id :func:`normalise_notebook` gives papermill's injected-parameters cell.
INJECTED_CELL_ID = "injected-parameters"

#: The salt of Matplotlib's SVG element ids (``svg.hashsalt``); any fixed string will do.
SVG_HASHSALT = CONFIG.command
#: File metadata per format for :func:`save_figure`: no dates and no software version, so a figure
#: file depends only on what is drawn. (``None`` removes a key Matplotlib would otherwise write.)
FIGURE_METADATA: dict[str, dict[str, None]] = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None},
}


# ------------------------------------------------------------------------------- executed notebooks


def normalise_notebook(nb: Mapping[str, Any]) -> Any:
    """An executed notebook without what differs between two runs of the same parameters.

    Removes papermill's ``start_time``, ``end_time`` and ``duration`` (notebook and cells),
    nbclient's ``execution`` timestamps of every cell, and shortens papermill's ``input_path`` and
    ``output_path`` to file names (they are absolute paths, the output one in a random staging
    folder). The cell papermill injected (tag ``injected-parameters``) gets the id
    ``injected-parameters`` instead of a random one (a suffix keeps it unique if a source cell
    already uses that id). Everything a reader needs is kept: sources, outputs, tags, cell ids,
    execution counts, the parameters papermill injected and its ``status`` and ``exception``
    records.

    Parameters
    ----------
    nb : the notebook as a JSON mapping (a ``dict`` or an ``nbformat.NotebookNode``).

    Returns
    -------
    A normalised deep copy of the same type; ``nb`` is not modified. Normalising twice changes
    nothing more.
    """
    if not isinstance(nb, Mapping) or not isinstance(nb.get("cells"), list):
        raise TypeError(
            f"normalise_notebook expects a notebook mapping with a 'cells' list, got {type(nb).__name__}"
        )
    out = copy.deepcopy(nb)
    papermill = out.get("metadata", {}).get("papermill")
    if isinstance(papermill, dict):
        for key in PAPERMILL_TIMING_KEYS:
            papermill.pop(key, None)
        for key in PAPERMILL_PATH_KEYS:
            if isinstance(papermill.get(key), str):
                papermill[key] = PurePath(papermill[key]).name
    ids = {cell.get("id") for cell in out["cells"] if "injected-parameters" not in _tags(cell)}
    for cell in out["cells"]:
        meta = cell.get("metadata", {})
        meta.pop("execution", None)
        cell_papermill = meta.get("papermill")
        if isinstance(cell_papermill, dict):
            for key in PAPERMILL_TIMING_KEYS:
                cell_papermill.pop(key, None)
        if "id" in cell and "injected-parameters" in _tags(cell):
            cell["id"] = _unique_id(INJECTED_CELL_ID, ids)
            ids.add(cell["id"])
    return out


def notebook_differences(a: Mapping[str, Any], b: Mapping[str, Any], *, context: int = 40) -> list[str]:
    """Where two notebooks differ, one line per difference (empty if they are equal).

    Compares the notebook metadata key by key, then cell by cell: id, type, source, metadata
    and each output -- its type, each MIME type of its data (``image/png`` base64,
    ``text/html``, ``text/plain``, ...), stream text and output metadata. A line names the cell
    (index and id), the output and the MIME type, and shows ``context`` characters either side
    of the first differing character, e.g. ``cell 4 (id 'c6da1673') output 7 text/html: first
    difference at 27 of 6229/6229: '...#T_6dcc5_row0...' vs '...#T_18378_row0...'``.
    """
    out: list[str] = []
    meta_a, meta_b = a.get("metadata", {}), b.get("metadata", {})
    for key in sorted(set(meta_a) | set(meta_b)):
        if meta_a.get(key) != meta_b.get(key):
            out.append(
                f"notebook metadata {key!r}: {_first_difference(meta_a.get(key), meta_b.get(key), context)}"
            )
    cells_a, cells_b = a.get("cells", []), b.get("cells", [])
    if len(cells_a) != len(cells_b):
        out.append(f"{len(cells_a)} cells vs {len(cells_b)}")
    for i, (ca, cb) in enumerate(zip(cells_a, cells_b)):
        where = f"cell {i} (id {ca.get('id')!r})"
        for key in ("id", "cell_type", "source", "execution_count", "metadata"):
            if ca.get(key) != cb.get(key):
                out.append(f"{where} {key}: {_first_difference(ca.get(key), cb.get(key), context)}")
        outs_a, outs_b = ca.get("outputs", []), cb.get("outputs", [])
        if len(outs_a) != len(outs_b):
            # an output more or less shifts all the others: name the first one that differs only
            j = next(
                (k for k, (oa, ob) in enumerate(zip(outs_a, outs_b)) if oa != ob),
                min(len(outs_a), len(outs_b)),
            )
            out.append(
                f"{where}: {len(outs_a)} outputs vs {len(outs_b)}; output {j} is "
                f"{_output_summary(outs_a, j)} vs {_output_summary(outs_b, j)}"
            )
            continue
        for j, (oa, ob) in enumerate(zip(outs_a, outs_b)):
            if oa == ob:
                continue
            here = f"{where} output {j}"
            if oa.get("output_type") != ob.get("output_type"):
                out.append(f"{here}: output type {oa.get('output_type')!r} vs {ob.get('output_type')!r}")
                continue
            data_a, data_b = oa.get("data", {}), ob.get("data", {})
            for mime in sorted(set(data_a) | set(data_b)):
                if data_a.get(mime) != data_b.get(mime):
                    out.append(
                        f"{here} {mime}: {_first_difference(data_a.get(mime), data_b.get(mime), context)}"
                    )
            for key in sorted((set(oa) | set(ob)) - {"data", "output_type"}):
                if oa.get(key) != ob.get(key):
                    out.append(f"{here} {key}: {_first_difference(oa.get(key), ob.get(key), context)}")
    return out


def _output_summary(outputs: list, j: int) -> str:
    if j >= len(outputs):
        return "missing"
    output = outputs[j]
    if output.get("output_type") == "stream":
        return f"a {output.get('name')} stream {_as_text(output.get('text', ''))[:80]!r}"
    return f"{output.get('output_type')} ({', '.join(sorted(output.get('data', {})))})"


def _as_text(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return "".join(value)  # multi-line strings as nbformat stores them on disk
    return json.dumps(value, sort_keys=True, ensure_ascii=False)


def _first_difference(a: Any, b: Any, context: int) -> str:
    ta, tb = _as_text(a), _as_text(b)
    i = next((k for k, (x, y) in enumerate(zip(ta, tb)) if x != y), min(len(ta), len(tb)))
    lo = max(0, i - context)
    return (
        f"first difference at {i} of {len(ta)}/{len(tb)}: "
        f"{ta[lo : i + context]!r} vs {tb[lo : i + context]!r}"
    )


def _tags(cell: Mapping[str, Any]) -> list[str]:
    return list(cell.get("metadata", {}).get("tags", []))


def _unique_id(base: str, taken: set) -> str:
    candidate, n = base, 1
    while candidate in taken:
        n += 1
        candidate = f"{base}-{n}"
    return candidate


# ----------------------------------------------------------------------------------------- kernel


def configure_kernel(shell: Any = None) -> bool:
    """Make the displays of the running IPython kernel reproducible (idempotent).

    Registers :func:`styler_html` as the ``text/html`` and ``Styler.to_string`` as the
    ``text/plain`` formatter of :class:`pandas.io.formats.style.Styler`, applies
    :func:`configure_figures` and imports :data:`QUIET_IMPORTS` with :func:`import_quietly`. ``shell`` defaults to the running IPython shell; without one
    (plain Python, pytest) nothing is changed. Returns whether a shell was configured.
    """
    if shell is None:
        ipython = sys.modules.get("IPython")  # never import IPython just to find it absent
        shell = ipython.get_ipython() if ipython is not None else None
    if shell is None:
        return False
    # by name, so the kernel imports pandas' Styler (0.8 s) only when a chapter does
    formatters = shell.display_formatter.formatters
    formatters["text/html"].for_type_by_name(*_STYLER, styler_html)
    formatters["text/plain"].for_type_by_name(*_STYLER, _styler_text)
    configure_figures()
    for module in QUIET_IMPORTS:
        import_quietly(module)
    return True


#: Where pandas defines :class:`~pandas.io.formats.style.Styler` (module, class name).
_STYLER = ("pandas.io.formats.style", "Styler")

#: C extensions that write a banner to the process's stderr when imported; :func:`configure_kernel`
#: imports them with :func:`import_quietly` before any chapter does.
QUIET_IMPORTS = CONFIG.quiet_imports


def import_quietly(module: str) -> None:
    """Import ``module`` with file descriptor 2 on ``/dev/null`` (nothing if imported or not installed).

    pybullet's C code writes ``pybullet build time: <date>`` to the process's stderr on import,
    past Python's ``sys.stderr``. A Jupyter kernel captures file descriptors, except under pytest
    (ipykernel checks ``PYTEST_CURRENT_TEST``), so a chapter executed by ``gmm-grasp book`` had the
    banner as a stderr output of the cell that first imported pybullet, and the same chapter
    executed by the tests had not. Errors of the import are exceptions and are not silenced.
    """
    if module in sys.modules or importlib.util.find_spec(module) is None:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        importlib.import_module(module)
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def configure_figures() -> None:
    """Fix the one random part of Matplotlib's output: the ids in SVG files (``svg.hashsalt``)."""
    import matplotlib

    matplotlib.rcParams["svg.hashsalt"] = SVG_HASHSALT


#: The uuid a Styler is first rendered with by :func:`styler_html`; replaced by the content digest.
_PLACEHOLDER_UUID = "gmmgraspplaceholder"


def styler_html(styler: Any) -> str | None:
    """A Styler's HTML with ids derived from its content instead of a random uuid.

    The table is rendered with a placeholder uuid; the first 10 hex digits of the SHA-256 of that
    HTML become the uuid (``<table id="T_<digest>">``, ``#T_<digest>_row0_col0``), which is also
    set on ``styler``. The same table therefore always gets the same ids, and different tables on
    one page get different ones. Returns None, like ``Styler._repr_html_``, when pandas' option
    ``styler.render.repr`` is not ``"html"``.
    """
    import pandas as pd

    if pd.get_option("styler.render.repr") != "html":
        return None
    styler.set_uuid(_PLACEHOLDER_UUID)
    html = styler.to_html()
    digest = hashlib.sha256(html.encode("utf-8")).hexdigest()[:10]
    styler.set_uuid(digest)
    return html.replace(f"T_{_PLACEHOLDER_UUID}", f"T_{digest}")


def _styler_text(styler: Any, printer: Any, cycle: bool) -> None:
    # IPython's pretty-printer protocol; the default would print the object's memory address.
    printer.text(styler.to_string())


# ---------------------------------------------------------------------------------------- figures


def figure_bytes(fig: Any, fmt: str = "png", **savefig_kwargs: Any) -> bytes:
    """The bytes of ``fig`` saved as ``fmt`` (``png``, ``svg`` or ``pdf``) by :func:`save_figure`."""
    buffer = io.BytesIO()
    save_figure(fig, buffer, fmt=fmt, **savefig_kwargs)
    return buffer.getvalue()


def save_figure(fig: Any, target: str | Path | IO[bytes], *, fmt: str | None = None, **savefig_kwargs: Any):
    """``fig.savefig`` without anything that differs between two saves of the same figure.

    The file metadata of :data:`FIGURE_METADATA` (no date, no software version) and SVG ids
    salted with :data:`SVG_HASHSALT`; other keyword arguments go to ``savefig``. ``fmt`` defaults
    to the file's suffix. Returns ``target``.
    """
    if fmt is None:
        if not isinstance(target, (str, Path)):
            raise ValueError("save_figure: give fmt= when saving to a file object")
        fmt = Path(target).suffix.lstrip(".").lower()
    if fmt not in FIGURE_METADATA:
        raise ValueError(
            f"save_figure: format {fmt!r} is not one of {', '.join(FIGURE_METADATA)} "
            "(the formats whose metadata is fixed)"
        )
    import matplotlib

    metadata = {**FIGURE_METADATA[fmt], **savefig_kwargs.pop("metadata", {})}
    with matplotlib.rc_context({"svg.hashsalt": SVG_HASHSALT}):
        fig.savefig(target, format=fmt, metadata=metadata, **savefig_kwargs)
    return target
