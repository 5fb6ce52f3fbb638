"""Every shipped UE ADL trial: elbow and wrist within 3 cm, hand within 10 degrees (medians),
and our elbow flexion against the database's own processed elbow angle (r >= 0.95).

Known exceptions, each checked for its stated cause rather than skipped:

* ADL004 CR1: its processed file does not belong to the raw trial (finger-velocity alignment
  r = 0.21; the file's angles hardly move while the raw hand travels 0.5 m), so there is
  nothing to correlate with.
* ADL008 CR1, CR2 (comb hair): r = 0.93 and 0.92. The database's elbow angle behaves as if its
  humerus axis ran from the elbow to a point straight below the acromion cluster; ours runs to
  the SCoRE GH centre, about 2 cm in front of that. In these two trials the arm is elevated
  above 100 degrees for most of the task, where the two axes differ most. Recomputing the
  elbow angle from the markers with an acromion-based axis gives r > 0.95 again, which the test
  checks: the gap is the shoulder-centre convention, not the fit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rhubm_qp.datasets import UEADL, align_processed
from rhubm_qp.mocap import cluster_fits
from rhubm_qp.model import JOINT_NAMES

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "ue_adl"
NOT_MATCHING = {("ADL004", "comb_hair", 1)}
CONVENTION = {("ADL008", "comb_hair", 1), ("ADL008", "comb_hair", 2)}


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cos = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


@pytest.mark.slow
def test_every_shipped_trial_meets_the_criteria() -> None:
    if not (DATA / "ADLinfo.xlsx").is_file():
        pytest.skip(f"UE ADL data not found at {DATA}")
    ds = UEADL(DATA)
    report: dict[str, list[list[float]]] = {}
    low = np.zeros(10, dtype=int)
    high = np.zeros(10, dtype=int)
    failures = []
    count = 0
    for trial in ds.trials():
        count += 1
        key = (trial.participant, trial.task, trial.number)
        fit = trial.fit
        elbow = float(np.median(fit.elbow_error))
        wrist = float(np.median(fit.wrist_error))
        hand = float(np.rad2deg(np.median(fit.hand_angle_error)))
        report.setdefault(trial.task, []).append([elbow * 1000, wrist * 1000, hand])
        if not (elbow < 0.03 and wrist < 0.03 and hand < 10.0):
            failures.append(f"{key}: elbow {elbow:.3f} m, wrist {wrist:.3f} m, hand {hand:.1f}")
        assert np.all(np.isfinite(trial.q)), key
        assert np.all(np.abs(np.diff(trial.q, axis=0)) < np.deg2rad(15.0)), key
        low += (trial.q < trial.model.lower).sum(axis=0)
        high += (trial.q > trial.model.upper).sum(axis=0)

        table = trial.processed_angles()
        align = align_processed(trial.raw, table)
        if key in NOT_MATCHING:
            assert align.r < 0.5, key  # still broken: then this exception is stale
            continue
        assert align.r > 0.9, key
        rows = slice(align.offset, align.offset + table.n_rows)
        theirs = table.column("elbow flexion-extension")
        r = float(np.corrcoef(trial.q[rows, 6], theirs)[0, 1])
        if key in CONVENTION:
            pts = trial.motion.kinematics.points
            cal = ds.setup(trial.participant).calibration
            # 60 mm below the acromion cluster's centre (static trial), carried by the cluster
            below = cal.references["acromion"].mean(axis=0) - 0.06 * cal.up
            fits = cluster_fits(trial.raw.positions, trial.raw.names, cal)
            acromion = fits["acromion"].apply(below)
            geometric = np.pi - _angle(acromion - pts["elbow"], pts["wrist"] - pts["elbow"])
            assert r > 0.90, (key, r)
            assert np.corrcoef(geometric[rows], theirs)[0, 1] > 0.95, key
        elif r < 0.95:
            failures.append(f"{key}: elbow r = {r:.3f}")
    assert count == 64
    lines = [
        f"{task}: median elbow/wrist [mm], hand [deg] = "
        f"{np.round(np.median(np.array(v), axis=0), 1)}"
        for task, v in report.items()
    ]
    lines += [
        f"{n}: below {lo}, above {hi}" for n, lo, hi in zip(JOINT_NAMES, low, high, strict=True)
    ]
    print("\n".join(lines))
    assert not failures, "\n".join(failures)
