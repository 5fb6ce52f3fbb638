"""A trial whose marker fit misses the shoulder, elbow and wrist at once is no measurement
(issue 25, item 4): its misfit frames are flagged and it counts in no mean (``included = 0``,
the three medians in the summary), as under ``--min-reliable``.

No shipped trial reaches the 30 mm criterion (their per-trial medians reach 15 / 23 / 26 mm),
so the mechanism is shown on real data with the threshold lowered to 12 mm: ADL006's second
right drink (medians about 15 / 15 / 15 mm) becomes a misfit, its first (9 / 8 / 12 mm) does not.
"""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import UE_ADL

import rhubm_qp.datasets.mocap.pipeline as pipeline
import rhubm_qp.evaluate.results as results
from rhubm_qp.evaluate import evaluate
from rhubm_qp.evaluate.results import FitSummary, misfit_text

PID = "ADL006"


def test_the_criterion_is_all_three_medians_over_30_mm() -> None:
    assert results.MISFIT_MEDIAN_MM == pipeline.MISFIT_MEDIAN_M * 1e3 == 30.0

    def summary(sh: float, el: float, wr: float) -> FitSummary:
        return FitSummary(el, wr, 1.0, 0, 100, shoulder_median_mm=sh)

    assert "41 / 45 / 67 mm" in str(misfit_text(summary(41.0, 45.0, 67.0)))
    for fine in ((41.0, 45.0, 29.0), (29.0, 45.0, 67.0), (math.nan, 45.0, 67.0)):
        assert misfit_text(summary(*fine)) is None


def test_a_misfit_trial_is_flagged_and_kept_out_of_the_means(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if not (UE_ADL / PID).is_dir():
        pytest.skip(f"shared data folder not found at {UE_ADL}")
    folder = tmp_path / "data"
    (folder / PID).mkdir(parents=True)
    shutil.copy(UE_ADL / "ADLinfo.xlsx", folder)
    for name in ("_static", "DR1", "DR2"):
        shutil.copy(UE_ADL / PID / f"{PID}{name}.csv.gz", folder / PID)
    kwargs = dict(methods="ln", tasks=["drink"], sides="R", cache=False)
    before = evaluate(folder, **kwargs)
    assert [before.included(o) for o in before.outcomes] == [True, True]
    monkeypatch.setattr(pipeline, "MISFIT_MEDIAN_M", 0.012)
    monkeypatch.setattr(results, "MISFIT_MEDIAN_MM", 12.0)
    after = evaluate(folder, **kwargs)
    first, second = after.outcomes
    assert after.included(first) and not after.included(second)
    # the misfit criterion alone keeps it out, however few reliable frames are asked for
    # (its misfit frames are also flagged, which would exclude it under the default share)
    share_only = dataclasses.replace(after, min_reliable=0.0)
    assert share_only.included(first) and not share_only.included(second)
    assert "over 12 mm at all three" in str(share_only.exclusion_reason(second))
    reason = str(after.exclusion_reason(second))
    assert re.search(r"median 1[3-9] / 1[3-9] / 1[3-9] mm \(over 12 mm at all three\)", reason)
    assert any("marker fit misses" in r and "; cause: " in r for r in second.flag_reasons)
    # the frames flagged are those missing all three by more than 12 mm, and only in DR2
    flagged = int(second.measured_flags.sum())
    assert 0 < flagged < second.measured_flags.size and not first.measured_flags.any()
    rows = [r for r in after.rms_rows() if r["trial"] == 2]
    assert rows and all(r["included"] == 0 for r in rows)
    np.testing.assert_array_equal(first.q_measured, before.outcomes[0].q_measured)


def test_the_misfit_frames_are_those_missing_all_three_by_more_than_30_mm() -> None:
    """Frame by frame, every combination of the three misses over and under 30 mm (and a
    frame without a fit): only the frame over it at the shoulder, elbow *and* wrist is a
    misfit frame, and the trial's reason counts exactly that one."""
    from types import SimpleNamespace

    over, under = 0.045, 0.015
    rows = [(a, b, c) for a in (over, under) for b in (over, under) for c in (over, under)]
    rows.append((math.nan, over, over))
    sh, el, wr = (np.array(col) for col in zip(*rows, strict=True))
    fit = SimpleNamespace(shoulder_error=sh, elbow_error=el, wrist_error=wr)
    expected = [r == (over, over, over) for r in rows]
    np.testing.assert_array_equal(pipeline.misfit_frames(fit), expected)
    assert pipeline.misfit_reason(fit) is None  # medians 15 mm
    # every frame over at all three but one: the trial is a misfit, the frames counted
    many = SimpleNamespace(
        shoulder_error=np.r_[np.full(8, over), under],
        elbow_error=np.full(9, over),
        wrist_error=np.r_[np.full(8, over), over],
    )
    reason = str(pipeline.misfit_reason(many))
    assert "median 45 / 45 / 45 mm" in reason and ": 8 frames missing all three" in reason


def test_the_cause_named_is_the_girdle_past_30_mm_then_the_thorax() -> None:
    """misfit_cause on made-up kinematics (100 frames, the last 20 the misfit ones): the
    shoulder centre 45 mm off its place against a still thorax is the shoulder girdle; 20 mm
    off it is not, and with the thorax turned 30 deg about its vertical in those frames it is
    the thorax frame; neither, it says so."""
    from types import SimpleNamespace

    from scipy.spatial.transform import Rotation

    n = 100
    frames = np.arange(n) >= 80

    def kinematics(shift_m: float, turn_deg: float) -> SimpleNamespace:
        rotation = np.tile(np.eye(3), (n, 1, 1))
        rotation[frames] = Rotation.from_euler("y", turn_deg, degrees=True).as_matrix()
        shoulder = np.tile([0.0, 0.05, 0.18], (n, 1))
        shoulder[frames] = np.einsum("ij,j->i", rotation[-1], [shift_m, 0.05, 0.18])
        return SimpleNamespace(
            rotations={"thorax": rotation},
            points={"shoulder": shoulder, "sternum": np.zeros((n, 3))},
            cluster_rms={"thorax": np.full(n, 0.001)},
        )

    girdle = pipeline.misfit_cause(kinematics(0.045, 0.0), frames)
    assert girdle.startswith("the shoulder centre moves 45 mm against the thorax")
    thorax = pipeline.misfit_cause(kinematics(0.020, 30.0), frames)
    assert thorax.startswith("the thorax frame") and "turned by 30 deg" in thorax
    neither = pipeline.misfit_cause(kinematics(0.020, 0.0), frames)
    assert neither.startswith("neither")
