"""Marker label swaps are found and flagged (issue 25, item 4).

ADL003's drink (the shipped sample, 833 frames) with two labels exchanged from frame 300 on:
RLAR1 <-> RLAR2 inside the forearm cluster (on main: "0 of 833 frames flagged", RLAR4 blamed,
the elbow RMS 16.7 -> 29.9 deg, the trial in the means), and RLAR1 <-> RHAN1 across the
forearm and hand clusters. Each swap is named with its markers and frames, the frames after it
are flagged, and the trial leaves the means; the intact trial has no flag.
"""

from __future__ import annotations

import gzip
import shutil
import warnings
from pathlib import Path
from typing import Any

import pytest

from rhubm_qp.datasets.sample import sample_folder
from rhubm_qp.evaluate import evaluate

START = 300


def _swapped(tmp_path: Path, a: str | None, b: str | None) -> Any:
    folder = tmp_path / f"data-{a}-{b}"
    shutil.copytree(sample_folder(), folder)
    (folder / "ADL003" / "ADL003FR1.csv.gz").unlink()
    path = folder / "ADL003" / "ADL003DR1.csv.gz"
    lines = gzip.decompress(path.read_bytes()).decode("utf-8-sig").splitlines()
    if a is not None and b is not None:
        names = lines[2].split(",")
        ia, ib = names.index(f"ADL003:{a}"), names.index(f"ADL003:{b}")
        for k in range(5 + START, len(lines)):
            c = lines[k].split(",")
            c[ia : ia + 3], c[ib : ib + 3] = c[ib : ib + 3], c[ia : ia + 3]
            lines[k] = ",".join(c)
        path.write_bytes(gzip.compress(("\n".join(lines) + "\n").encode()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return evaluate(folder, methods="ln", cache=False)


@pytest.mark.parametrize(
    ("a", "b", "told"),
    [
        ("RLAR1", "RLAR2", ["forearm cluster (RLAR1, RLAR2, RLAR3, RLAR4): markers RLAR1 and "
                            "RLAR2 swapped (each fits the other's place)"]),
        ("RLAR1", "RHAN1", ["markers RLAR1 and RHAN1 (hand) swapped", "markers RHAN1 and RLAR1 "
                            "(forearm) swapped"]),
    ],
)  # fmt: skip
def test_a_label_swap_is_named_flagged_and_left_out_of_the_means(
    tmp_path: Path, a: str, b: str, told: list[str]
) -> None:
    clean = _swapped(tmp_path, None, None).outcomes[0]
    assert not clean.measured_flags.any() and not clean.flag_reasons
    evaluation = _swapped(tmp_path, a, b)
    outcome = evaluation.outcomes[0]
    reasons = " | ".join(outcome.flag_reasons)
    for text in told:
        assert text in reasons
    flags = outcome.measured_flags
    assert not flags[: START - 5].any()  # before the swap (the filter smears 2-3 frames)
    assert flags[START + 5 :].mean() > 0.95  # after it
    assert not evaluation.included(outcome)
    assert "swapped" in str(evaluation.exclusion_reason(outcome))
