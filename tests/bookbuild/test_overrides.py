"""Tests for bookbuild.overrides: parameter files and -p options, resolved per chapter."""

from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from bookbuild.overrides import cli_settings, file_settings, resolve
from bookbuild.parameters import ParameterError, parse_parameters_source

DECLARED = {
    "01_data": parse_parameters_source(
        "acceptance_mm: float = 10.0  # radius\n"
        "table1_path: str | None = None  # CSV\n"
        "fit_focal: bool = False  # fit f\n"
    ),
    "06_success_rates": parse_parameters_source(
        "acceptance_mm: float = 10.0  # radius\n"
        "n_seeds: int = 200  # seeds\n"
        "new_area_px: list[float] = [1.0, 2.0, 3.0, 4.0]  # area\n"
        "reading: str = 'fig11'  # reading\n"
    ),
}


def _file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "params.yml"
    path.write_text(text, encoding="utf-8")
    return path


def test_top_level_names_reach_every_chapter_that_declares_them_and_scopes_one(tmp_path):
    path = _file(
        tmp_path, "acceptance_mm: 5\n06_success_rates:\n  n_seeds: 20\n  new_area_px: [1, 2, 3, 5.5]\n"
    )
    out = resolve(DECLARED, file_settings(path))
    assert out["01_data"] == {"acceptance_mm": 5.0}
    assert out["06_success_rates"] == {
        "acceptance_mm": 5.0,
        "n_seeds": 20,
        "new_area_px": [1.0, 2.0, 3.0, 5.5],
    }
    assert type(out["01_data"]["acceptance_mm"]) is float  # YAML's int 5 is the declared float


def test_precedence_file_then_scope_then_command_line_then_scoped_command_line(tmp_path):
    path = _file(tmp_path, "06_success_rates:\n  acceptance_mm: 7\nacceptance_mm: 5\n")
    settings = file_settings(path)
    assert resolve(DECLARED, settings)["06_success_rates"]["acceptance_mm"] == 7.0  # scope beats file-wide
    cli = cli_settings([("acceptance_mm", "3")], tmp_path)
    out = resolve(DECLARED, cli + settings)  # the order given does not matter
    assert out["06_success_rates"]["acceptance_mm"] == 3.0 and out["01_data"]["acceptance_mm"] == 3.0
    cli = cli_settings([("06_success_rates.acceptance_mm", "2"), ("acceptance_mm", "3")], tmp_path)
    out = resolve(DECLARED, settings + cli)
    assert out["06_success_rates"]["acceptance_mm"] == 2.0 and out["01_data"]["acceptance_mm"] == 3.0


@pytest.mark.parametrize(
    "text, message",
    [
        ("acceptance_mm: 5\nno_such: 1\n", "params.yml, line 2: no chapter declares parameter 'no_such'"),
        ("06_success:\n  n_seeds: 3\n", "params.yml, line 2: unknown chapter '06_success'"),
        (
            "06_success_rates:\n  fit_focal: true\n",
            "line 2: chapter 06_success_rates has no parameter 'fit_focal'",
        ),
        ("06_success_rates:\n  n_seeds: 2.5\n", "line 2: parameter 'n_seeds' (int): 2.5 is not an integer"),
        ("06_success_rates:\n  n_seeds: true\n", "line 2: parameter 'n_seeds' (int): True is a boolean"),
        (
            "06_success_rates:\n  reading: 5\n",
            "line 2: parameter 'reading' (str): 5 is not a string (quote it)",
        ),
        ("06_success_rates:\n  new_area_px: 4\n", "parameter 'new_area_px' (list[float]): 4 is not a list"),
        ("06_success_rates:\n  new_area_px: [1, x]\n", "'x' is not a number"),
        ("acceptance_mm: null\n", "line 1: parameter 'acceptance_mm' (float): null is not allowed"),
        ("acceptance_mm: 5\nacceptance_mm: 6\n", "params.yml, line 2: 'acceptance_mm' given twice"),
        ("acceptance_mm: [5\n", "not valid YAML"),
        ("- 5\n", "line 1: expected a mapping of parameters"),
    ],
)
def test_bad_files_are_refused_with_the_file_and_line(tmp_path, text, message):
    path = _file(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        resolve(DECLARED, file_settings(path))
    assert message in str(info.value) and str(path) in str(info.value)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ParameterError, match=r"nope\.yml: cannot read the parameter file"):
        file_settings(tmp_path / "nope.yml")


def test_an_empty_file_sets_nothing(tmp_path):
    assert resolve(DECLARED, file_settings(_file(tmp_path, "# nothing\n"))) == {
        "01_data": {},
        "06_success_rates": {},
    }


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([("nope.acceptance_mm", "5")], "-p nope.acceptance_mm: unknown chapter 'nope'"),
        ([("01_data.n_seeds", "5")], "-p 01_data.n_seeds: chapter 01_data has no parameter 'n_seeds'"),
        ([("n_seeds", "five")], "-p n_seeds: parameter 'n_seeds' (int): 'five' is not an integer"),
        ([("n_seeds", "1"), ("n_seeds", "2")], "parameter 'n_seeds' given twice"),
    ],
)
def test_bad_command_line_settings_are_refused_naming_the_option(tmp_path, pairs, message):
    with pytest.raises(ParameterError) as info:
        resolve(DECLARED, cli_settings(pairs, tmp_path))
    assert message in str(info.value)


def test_path_parameters_resolve_against_the_callers_directory_and_must_exist(tmp_path):
    (tmp_path / "data").mkdir()
    csv = tmp_path / "data" / "t1.csv"
    csv.write_text("x\n")
    out = resolve(DECLARED, cli_settings([("table1_path", "data/t1.csv")], tmp_path))
    assert out["01_data"]["table1_path"] == str(csv.resolve())
    with pytest.raises(
        ParameterError, match=r"-p table1_path: parameter 'table1_path': no file .*missing\.csv"
    ):
        resolve(DECLARED, cli_settings([("table1_path", "missing.csv")], tmp_path))
    assert (
        resolve(DECLARED, cli_settings([("table1_path", "None")], tmp_path))["01_data"]["table1_path"] is None
    )


def test_path_parameters_in_a_file_resolve_against_the_files_directory(tmp_path):
    sub = tmp_path / "exercise"
    sub.mkdir()
    (sub / "t1.csv").write_text("x\n")
    path = sub / "p.yml"
    path.write_text("01_data:\n  table1_path: t1.csv\n")
    assert resolve(DECLARED, file_settings(path))["01_data"]["table1_path"] == str((sub / "t1.csv").resolve())


@given(
    st.lists(
        st.tuples(
            st.sampled_from([None, "01_data", "06_success_rates"]),
            st.floats(0.5, 50, allow_nan=False),
            st.booleans(),
        ),
        max_size=6,
    )
)
def test_the_strongest_setting_wins_whatever_the_order(entries):
    """Over any mix of file and command-line settings of acceptance_mm, each chapter gets the
    value of the highest-precedence setting that reaches it (the last of equal rank)."""
    from bookbuild.overrides import Setting

    settings = [
        Setting(chapter, "acceptance_mm", repr(v) if text else v, f"s{i}", Path("."), text)
        for i, (chapter, v, text) in enumerate(entries)
    ]
    out = resolve(DECLARED, settings)
    for stem in DECLARED:
        reaching = [(2 * s.from_text + (s.chapter is not None), i, s) for i, s in enumerate(settings)]
        reaching = [r for r in reaching if r[2].chapter in (None, stem)]
        if not reaching:
            assert "acceptance_mm" not in out[stem]
        else:
            best = max(reaching, key=lambda r: (r[0], r[1]))[2]
            assert out[stem]["acceptance_mm"] == float(best.value)
