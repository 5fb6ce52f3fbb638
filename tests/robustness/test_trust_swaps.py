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


def _cluster(reference: Any, n: int = 40, seed: int = 1) -> Any:
    import numpy as np

    rng = np.random.default_rng(seed)
    return np.asarray(reference) + rng.normal(0.0, 2e-4, (n, len(reference), 3))


def test_a_marker_knocked_near_its_neighbour_is_left_out_not_called_a_swap() -> None:
    """A cluster whose markers 1 and 2 sit 6 mm apart, 0.2 mm jitter; in frame 35 marker 1
    moves 10 mm toward and past marker 2. The frame is an outlier, and exchanging the two
    fits better than the outlier threshold but not as well as the ordinary frames: that is no
    swap (quality docstring: the bar of the one-marker rescue); the marker is left out."""
    import numpy as np

    from rhubm_qp.datasets.mocap.quality import checked_fit
    from rhubm_qp.datasets.mocap.rigid import rigid_fit

    ref = np.array([[0.0, 0.0, 0.0], [0.006, 0.0, 0.0], [0.02, 0.06, 0.0], [-0.05, 0.03, 0.01]])
    meas = _cluster(ref)
    meas[35, 0] = ref[0] + [0.010, 0.0, 0.0]
    exchanged = meas[35].copy()
    exchanged[[0, 1]] = exchanged[[1, 0]]
    fit, quality = checked_fit(ref, meas, ("M1", "M2", "M3", "M4"))
    ordinary = quality.noise + max(3.0 * quality.spread, 1e-3)
    between = float(rigid_fit(ref, exchanged[None]).rms[0])
    assert ordinary < between <= quality.threshold < float(rigid_fit(ref, meas[35:36]).rms[0])
    assert quality.swapped[35] == -1 and quality.dropped[35] == 0
    assert not quality.outlier[35] and fit.rms[35] < ordinary
    assert "swapped" not in " ".join(quality.describe("test"))


def test_a_cross_cluster_swap_needs_each_marker_at_the_others_place() -> None:
    """Two clusters each leave one marker out in frames 32-39. When a's marker sits where
    cluster b puts b's and b's where a puts a's, that is a swap across (both flagged, named);
    when only a's marker sits at b's place (b's is 50 mm off anywhere: two separate faults),
    it is not."""
    import numpy as np

    from rhubm_qp.datasets.mocap.quality import checked_fit, swaps_across

    ref_a = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.07, 0.0], [0.02, 0.03, 0.04]])
    ref_b = ref_a * 1.2 + [0.25, 0.0, 0.0]
    frames = slice(32, 40)
    for both_ways in (True, False):
        a, b = _cluster(ref_a, seed=2), _cluster(ref_b, seed=3)
        a_at, b_at = a[frames, 0].copy(), b[frames, 0].copy()
        a[frames, 0] = b_at
        b[frames, 0] = a_at if both_ways else a_at + np.array([0.0, 0.0, 0.05])
        fa, qa = checked_fit(ref_a, a, ("A1", "A2", "A3", "A4"))
        fb, qb = checked_fit(ref_b, b, ("B1", "B2", "B3", "B4"))
        assert np.all(qa.dropped[frames] == 0) and np.all(qb.dropped[frames] == 0)
        out = swaps_across(
            {"a": qa, "b": qb}, {"a": fa, "b": fb}, {"a": ref_a, "b": ref_b}, {"a": a, "b": b}
        )
        for seg in ("a", "b"):
            assert not out[seg].outlier[:32].any()
            assert bool(np.all(out[seg].outlier[frames])) is both_ways, (seg, both_ways)
            assert bool(np.all(out[seg].swapped[frames] >= 0)) is both_ways
