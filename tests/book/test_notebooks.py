"""The chapter notebooks as stored in git: no outputs, one parameters cell, the project kernel, the
cell's assumptions declared with the defaults of their one definition (gmm_grasp.cell)."""

import json

import pytest
from chapters import CAMERA_CHAPTERS

from gmm_grasp.book.parameters import notebook_parameters, parameters_cell
from gmm_grasp.book.pipeline import KERNEL_NAME, NOTEBOOK_DIR, book_notebooks
from gmm_grasp.cell import CellSetup

NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: the chapters that calibrate a camera to Table 1 (and so depend on the lens)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_stored_without_outputs(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs", []) == [] and cell.get("execution_count") is None, f"cell {i}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_has_one_parameters_cell_and_the_project_kernel(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    parameters_cell(nb, where=path.name)  # raises unless exactly one
    assert nb["metadata"]["kernelspec"]["name"] == KERNEL_NAME


CELL_DEFAULTS = CellSetup().to_parameters()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_cell_parameters_default_to_the_one_definition(path):
    """A parameter named like a CellSetup field (focal_length_mm, acceptance_mm, ...) defaults to
    CellSetup's value: the 8.0 typed into a parameters cell cannot drift from cell.py."""
    for name, param in notebook_parameters(path).items():
        if name in CELL_DEFAULTS:
            assert param.default == pytest.approx(CELL_DEFAULTS[name], rel=1e-12), name
            assert type(param.default) is type(CELL_DEFAULTS[name]), name


def test_the_chapters_share_the_lens_and_the_acceptance_radius():
    """The names the book-wide test overrides are declared where a camera or Δd is used."""
    declared = {p.stem: set(notebook_parameters(p)) & set(CELL_DEFAULTS) for p in NOTEBOOKS}
    shared = {"focal_length_mm", "pixel_pitch_um", "acceptance_mm"}
    assert {stem for stem, names in declared.items() if shared <= names} == CAMERA_CHAPTERS


def test_every_notebook_is_in_the_book():
    assert sorted(book_notebooks()) == NOTEBOOKS
