"""Names never break a writer and no CSV cell runs in a spreadsheet (issue 25, item 2).

Three participant folders named ``=HYPERLINK("x")|a b``, ``ADL=3`` and ``A,D"L@3`` (a copy of the
shipped sample's forward reach each): ``evaluate`` writes the whole report (on main the ``.mot``
writer refused the ``=`` of a header line and nothing was written), every text cell of every
table that a spreadsheet would run begins with ``'``, numbers (``-0.5``) stay numbers, and the
measured folder of ``measure`` reads back under the same names.
"""

from __future__ import annotations

import csv
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

from rhubm_qp.datasets.io.csv_cells import safe_cell, unescape_cell
from rhubm_qp.datasets.sample import sample_folder

NAMES = ('=HYPERLINK("x")|a b', "ADL=3", 'A,D"L@3')
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|[+-]?(inf|nan)", re.I)


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("names") / "data"
    source = sample_folder() / "ADL003"
    for name in NAMES:
        (folder / name).mkdir(parents=True)
        shutil.copy(source / "ADL003_static.csv.gz", folder / name / f"{name}_static.csv.gz")
        shutil.copy(source / "ADL003FR1.csv.gz", folder / name / f"{name}FR1.csv.gz")
    return folder


def _cells(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        return list(csv.reader(handle))


def _runs_in_a_spreadsheet(cell: str) -> bool:
    return cell[:1] in ("=", "+", "-", "@", "\t", "\r") and _NUMBER.fullmatch(cell) is None


def test_a_cell_that_would_run_is_escaped_and_a_number_stays_a_number() -> None:
    for text in ("=1+1", "+cmd", "-x", "@SUM(A1)", "\t=1", "\r=1", "'=1", "''", "'x", "ok"):
        assert not _runs_in_a_spreadsheet(str(safe_cell(text)))
        assert unescape_cell(str(safe_cell(text))) == text
    assert safe_cell("=1+1") == "'=1+1" and safe_cell("'x") == "'x"
    for number in ("-0.5", "-1e-03", "+2", "-inf", "nan", "-.5"):
        assert safe_cell(number) == number
    assert safe_cell(-0.5) == -0.5 and safe_cell(3) == 3


def test_names_with_equals_commas_and_quotes_never_break_the_report(
    data: Path, tmp_path: Path, cli: Any
) -> None:
    out = tmp_path / "out"
    code, _, err = cli("evaluate", data, "--out", out, "--methods", "ln", "--trajectory-figures",
                       "none", "--no-cache", "--quiet")  # fmt: skip
    assert code == 0, err
    tables = sorted(out.glob("*.csv"))
    assert {p.name for p in tables} >= {"rms.csv", "frames.csv", "measures.csv", "fit.csv"}
    for table in tables:
        rows = _cells(table)
        assert not [c for row in rows for c in row if _runs_in_a_spreadsheet(c)], table.name
        assert {unescape_cell(row[0]) for row in rows[1:]} == set(NAMES), table.name
    rms = _cells(out / "rms.csv")
    assert "'" + NAMES[0] in {row[0] for row in rms}
    for name in NAMES:  # every trial's files, its header a setting-free line
        mot = sorted((out / "mot").glob(f"{name}_forward_reach_1_R_*.mot"))
        assert mot, name
        head = mot[0].read_text().split("endheader")[0].splitlines()
        assert all(line.count("=") <= 1 for line in head)
        assert "=" not in head[0] and "=" not in head[-1]


def test_a_measured_folder_reads_back_under_the_same_names(
    data: Path, tmp_path: Path, cli: Any
) -> None:
    measured = tmp_path / "measured"
    code, _, err = cli("measure", data, "--out", measured, "--no-cache", "--quiet")
    assert code == 0, err
    trials = _cells(measured / "trials.csv")
    assert not [c for row in trials for c in row if _runs_in_a_spreadsheet(c)]
    out = tmp_path / "out"
    code, _, err = cli("evaluate", measured, "--out", out, "--methods", "ln", "--figures",
                       "none", "--quiet")  # fmt: skip
    assert code == 0, err
    assert {unescape_cell(r[0]) for r in _cells(out / "rms.csv")[1:]} == set(NAMES)


def test_a_method_label_becomes_a_file_name_of_letters_digits_dashes_and_underscores() -> None:
    """The .mot files of a method with options are named from its label with every other
    character replaced (names.safe_label): no '=', ',', brackets, quotes or separators."""
    from rhubm_qp.evaluate.report.names import safe_label

    assert safe_label("qp_cwm[solver=osqp,A=2]") == "qp_cwm_solver_osqp_A_2"
    assert safe_label("my.recipe:build[w='1/2']") == "my_recipe_build_w__1_2"
    assert safe_label("wln-cwm") == "wln-cwm"
