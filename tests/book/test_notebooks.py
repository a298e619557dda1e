"""The chapter notebooks as stored in git: no outputs, one parameters cell, the project kernel."""

import json

import pytest

from gmm_grasp.book.parameters import parameters_cell
from gmm_grasp.book.pipeline import KERNEL_NAME, NOTEBOOK_DIR, book_notebooks

NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))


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


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_records_its_results_under_its_own_stem(path):
    source = "".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"])
    assert f'Results("{path.stem}")' in source


def test_every_notebook_is_in_the_book():
    assert sorted(book_notebooks()) == NOTEBOOKS
