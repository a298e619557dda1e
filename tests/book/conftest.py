"""Fixtures of the tests of the book as a whole: the chapters that calibrate a camera, read from
the toc and the chapters' parameters cells. (The one build of the book, ``built_book``, is in
tests/conftest.py; the chapters' own fixtures are in tests/chapters/conftest.py.)"""

import pytest

from bookbuild.parameters import notebook_parameters
from bookbuild.pipeline import book_notebooks


@pytest.fixture(scope="session")
def camera_chapters():
    """The stems of the book's chapters (``book/_toc.yml``) that calibrate a camera from Table 1:
    those whose parameters cell declares the lens (``focal_length_mm``)."""
    return frozenset(nb.stem for nb in book_notebooks() if "focal_length_mm" in notebook_parameters(nb))
