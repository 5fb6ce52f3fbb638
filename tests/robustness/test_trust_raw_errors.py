"""Raw errors of issue 25 (item 6): a frozen hand cluster is flagged and named, with the trial's
file (on main: "q: |angle| up to 23.3 rad ... look like degrees", naming nothing); ``inf`` cells
are gaps said in a note, with no numpy RuntimeWarning. (The user Task of the wrong Jacobian
shape: ``test_trust_detection.py``.)"""

from __future__ import annotations

import gzip
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import evaluate


def _edited(tmp_path: Path, trial: str, edit: Callable[[list[str], list[str]], None]) -> Path:
    folder = tmp_path / "data"
    shutil.copytree(sample_folder(), folder)
    for other in ("DR1", "FR1"):
        if other != trial:
            (folder / "ADL003" / f"ADL003{other}.csv.gz").unlink()
    path = folder / "ADL003" / f"ADL003{trial}.csv.gz"
    lines = gzip.decompress(path.read_bytes()).decode("utf-8-sig").splitlines()
    edit(lines, lines[2].split(","))
    path.write_bytes(gzip.compress(("\n".join(lines) + "\n").encode()))
    return folder


def _frozen_from(start: int) -> Callable[[list[str], list[str]], None]:
    def edit(lines: list[str], names: list[str]) -> None:
        cols = [names.index(f"ADL003:RHAN{k}") + i for k in range(1, 5) for i in range(3)]
        held = lines[5 + start].split(",")
        for k in range(5 + start, len(lines)):
            cells = lines[k].split(",")
            if len(cells) == len(held):
                for i in cols:
                    cells[i] = held[i]
                lines[k] = ",".join(cells)

    return edit


def _run(folder: Path) -> tuple[Any, list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        evaluation = evaluate(folder, methods="ln", cache=False)
    return evaluation, caught


def test_a_fully_frozen_hand_cluster_is_named_with_the_file(tmp_path: Path) -> None:
    evaluation, _ = _run(_edited(tmp_path, "DR1", _frozen_from(0)))
    error = str(evaluation.outcomes[0].error)
    assert "ADL003DR1.csv.gz" in error and "look like degrees" not in error
    assert "hand cluster (RHAN1, RHAN2, RHAN3, RHAN4): markers frozen" in error


def test_a_hand_cluster_frozen_from_a_frame_on_flags_those_frames(tmp_path: Path) -> None:
    evaluation, _ = _run(_edited(tmp_path, "FR1", _frozen_from(200)))
    outcome = evaluation.outcomes[0]
    assert outcome.ok
    flags = outcome.measured_flags
    assert not flags[:199].any() and flags[200:].all()
    assert any("markers frozen" in r for r in outcome.flag_reasons), outcome.flag_reasons


def test_inf_cells_are_gaps_with_a_note_and_no_runtime_warning(tmp_path: Path) -> None:
    def infinite(lines: list[str], names: list[str]) -> None:
        col = names.index("ADL003:RSHO1")
        for k in range(5, len(lines)):
            cells = lines[k].split(",")
            if len(cells) > col:
                cells[col] = "inf" if k % 2 else "-inf"
                lines[k] = ",".join(cells)

    evaluation, caught = _run(_edited(tmp_path, "FR1", infinite))
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], [
        str(w.message) for w in caught
    ]
    outcome = evaluation.outcomes[0]
    assert outcome.ok
    assert any("infinite coordinate in the file read as gaps" in n for n in outcome.notes)


def test_frozen_means_five_frames_in_a_row_exactly_alike() -> None:
    """A 4-marker cluster, jittering, holds exactly still in frames 10-14 (five frames: a run)
    and in frames 30-33 (four: not one); NaN gaps are not frozen."""
    import numpy as np

    from rhubm_qp.datasets.mocap.quality import FROZEN_FRAMES, frozen_frames

    assert FROZEN_FRAMES == 5
    raw = np.random.default_rng(5).normal(0.0, 1e-4, (50, 4, 3)) + np.array([0.1, 0.2, 0.3])
    raw[11:15] = raw[10]
    raw[31:34] = raw[30]
    raw[40:48] = np.nan
    expected = np.zeros(50, bool)
    expected[10:15] = True
    np.testing.assert_array_equal(frozen_frames(raw), expected)
