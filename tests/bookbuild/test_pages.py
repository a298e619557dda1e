"""Tests for bookbuild.pages: the parameters box and the reproducing page."""

import re

from bookbuild.pages import ChapterRun, insert_parameter_box, parameter_box, reproducing_page
from bookbuild.parameters import parse_parameters_source

DECLARED = parse_parameters_source(
    "seed: int = 0  # the seed\nreading: str = 'fig11'  # which <points>\narea: list[float] = [1.0, 2.0]  # px\n"
)


def test_the_box_lists_every_parameter_and_marks_the_changed_ones():
    box = parameter_box("07_x", DECLARED, {"seed": 3, "reading": "fig11", "area": [1.0, 2.0]})
    spans = re.findall(r'<span class="([^"]+)" title="([^"]*)"><code>(\w+) = ([^<]*)</code>', box)
    assert [(name, value) for _, _, name, value in spans] == [
        ("seed", "3"),
        ("reading", "fig11"),
        ("area", "[1.0, 2.0]"),
    ]
    assert [cls for cls, *_ in spans] == ["gmm-param gmm-param-changed", "gmm-param", "gmm-param"]
    assert "which &lt;points&gt; (default: fig11)" in box  # the doc is escaped
    assert "1 changed from the default" in box and "gmm-grasp run 07_x -p NAME VALUE" in box
    assert "\n\n" not in box  # one HTML block for MyST


def test_the_box_goes_right_under_the_title():
    nb = {
        "cells": [
            {"cell_type": "code", "id": "c0", "metadata": {}, "source": "x = 1"},
            {"cell_type": "markdown", "id": "t", "metadata": {}, "source": ["# 7. Title\n", "\n", "Intro."]},
        ]
    }
    insert_parameter_box(nb, "<div>box</div>")
    assert [c["source"] for c in nb["cells"]] == ["x = 1", "# 7. Title", "<div>box</div>", "Intro."]
    insert_parameter_box(nb, "<div>new</div>")  # again: replaces, never duplicates
    assert [c["source"] for c in nb["cells"]].count("<div>new</div>") == 1
    assert "<div>box</div>" not in [c["source"] for c in nb["cells"]]
    assert len({c["id"] for c in nb["cells"]}) == len(nb["cells"])


def test_the_reproducing_page_lists_chapters_parameters_and_provenance():
    runs = [
        ChapterRun("01_a", "1. A", {"seed": 3, "k": 1.0}, {"seed": 0, "k": 1.0}, 12.34, False),
        ChapterRun("02_b", "2. B", {"k": 1.0}, {"k": 1.0}, 5.0, True),
    ]
    text = reproducing_page(
        runs,
        provenance={"git_commit": "abc123", "lock_sha256": "f00"},
        machine={"cores": 2, "python": "3.11.7", "platform": "Linux"},
        build_date="2026-12-16 17:00 UTC",
        command="gmm-grasp book",
    )
    assert text.startswith("# Reproducing this book")
    for expected in ("`abc123`", "`f00`", "2026-12-16 17:00 UTC", "2 cores, Python 3.11.7", "gmm-grasp book"):
        assert expected in text
    assert "| 1. A (`01_a`) | 12.3 | executed in this build | `seed = 3` |" in text
    assert "| 2. B (`02_b`) | 5.0 | from the cache (time of its last execution) | none |" in text
